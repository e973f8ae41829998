"""The tables: a summary row from a record whose metrics are known by hand,
the pooled row of two training seeds (mean, IQM and intervals by hand,
including an interval that stratification makes a point), the CSV's columns,
number format and round trip, and the Markdown / text tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smc_gym.rollouts import Rollouts
from smc_gym.stats import stratified_bootstrap, wilson_interval
from smc_gym.tables import (
    BOOTSTRAP_SEED,
    COMPACT_METRICS,
    INTERVAL_METRICS,
    SEED_LABEL_KEYS,
    compact_markdown,
    interval_estimates,
    is_seed_row,
    overview_markdown,
    pooled_row,
    read_summary_csv,
    scenario_markdown,
    seed_label,
    summarise,
    summary_columns,
    summary_markdown,
    summary_row,
    summary_text,
    write_summary_csv,
)


def _two_episodes(scenario: str = "windy") -> Rollouts:
    """Two 2-step episodes of dt = 0.5 s on x_d = 0: a constant 2 N force and a constant cart error of
    0.1 m (episode 0) or 0.3 m (episode 1), theta = 0; episode 1 fell at its last step."""
    r = Rollouts.empty(2, 2, 0.5, [5, 6], policy="p", task="stabilise", scenario=scenario)
    r.length[:] = 2
    r.state[:] = 0.0
    r.state[0, :, 2], r.state[1, :, 2] = 0.1, 0.3
    r.reference[:] = 0.0
    r.force[:] = 2.0
    r.reward[:] = [[1.0, 1.0], [1.0, 0.0]]
    r.terminated[1], r.failure[1] = True, "fallen"
    return r


def test_summary_row_by_hand() -> None:
    row = summary_row(_two_episodes())
    assert {k: row[k] for k in ("policy", "task", "scenario", "episodes", "seed")} == {
        "policy": "p", "task": "stabilise", "scenario": "windy", "episodes": 2, "seed": 5}
    assert row["success_mean"] == 0.5 and row["success_worst10"] == 0.0
    assert row["rmse_x_mean"] == pytest.approx(0.2) and row["rmse_x_std"] == pytest.approx(0.1)
    assert row["rmse_x_worst10"] == pytest.approx(0.3)  # ceil(2/10) = 1 episode, the larger error
    assert row["control_energy_mean"] == pytest.approx(2.0**2 * 0.5 * 2)  # sum u^2 dt
    assert row["chattering_mean"] == 0.0
    assert row["return_mean"] == pytest.approx(1.5) and row["return_worst10"] == pytest.approx(1.0)
    assert row["settling_time_mean"] == math.inf  # both errors stay outside the 5 cm band
    assert math.isnan(row["settling_time_settled_mean"]) and math.isnan(row["final_K_hat_mean"])
    assert summary_row(_two_episodes(), seed=99)["seed"] == 99
    assert list(summarise({"a": _two_episodes()})[0]) == list(row)


def test_csv_format_and_round_trip(tmp_path) -> None:
    rows = summarise([_two_episodes(), _two_episodes("calm")])
    rows[0]["rmse_x_mean"] = 1.0 / 3.0
    path = write_summary_csv(rows, tmp_path / "s.csv")
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == summary_columns() and len(lines) == 3
    cells = dict(zip(summary_columns(), lines[1].split(",")))
    assert cells["rmse_x_mean"] == "0.333333" and cells["settling_time_mean"] == "inf"
    assert cells["final_K_hat_mean"] == "nan" and cells["episodes"] == "2"
    back = read_summary_csv(path)
    assert back[1]["scenario"] == "calm" and back[0]["episodes"] == 2 and isinstance(back[0]["seed"], int)
    assert back[0]["rmse_x_mean"] == pytest.approx(1.0 / 3.0, rel=1e-6)


def test_markdown_and_text_tables() -> None:
    rows = summarise([_two_episodes()])
    md = summary_markdown(rows)
    header, rule, line = md.splitlines()
    assert header.startswith("| task | scenario | policy | success |") and "RMSE x-x_d [m]" in header
    assert rule.startswith("|---|---|---|---:|")
    assert line.startswith("| stabilise | windy | p | 0.50 (0.00) | 0.200 (0.300) |")
    assert "| - |" in line  # final K_hat does not apply
    text = summary_text(rows).splitlines()
    assert len(text) == 3 and set(text[1]) <= {"-", " "} and text[2].split()[:4] == ["stabilise", "windy", "p", "0.50"]
    compact = summary_markdown(rows, COMPACT_METRICS, worst=False, keys=("task", "policy"))
    assert compact.splitlines()[2].startswith("| stabilise | p | 0.50 | 0.200 |")


def test_scenario_and_overview_tables() -> None:
    nominal, windy = summary_row(_two_episodes("nominal")), summary_row(_two_episodes("windy"))
    windy["success_mean"] = 1.0
    table = scenario_markdown([nominal, windy]).splitlines()
    assert table[0] == "| task | policy | nominal | windy |"
    assert table[2] == "| stabilise | p | 0.200 (50 %) | 0.200 |"
    overview = overview_markdown([nominal, windy])
    assert overview.startswith("Scenario `nominal`") and "RMSE of x - x_d [m] in every scenario" in overview
    assert not overview_markdown([windy]).startswith("Scenario `nominal`")
    assert np.isfinite(nominal["rmse_x_mean"])


def _episodes(errors: list[float], force: float, seeds: list[int], policy: str = "algo") -> Rollouts:
    """Episodes of 6 steps of dt = 0.5 s on x_d = 0, theta = 0: episode i keeps the cart error
    errors[i] (an error within the 5 cm band settles at once: settling time 0; outside: never)
    under a constant force (N), and reaches the horizon."""
    n = len(errors)
    r = Rollouts.empty(n, 6, 0.5, seeds, policy=policy, task="stabilise", scenario="nominal")
    r.length[:] = 6
    r.state[:] = 0.0
    r.state[:, :, 2] = np.asarray(errors)[:, None]
    r.reference[:] = 0.0
    r.force[:] = force
    r.reward[:] = 1.0
    return r


def test_pooled_row_over_two_training_seeds_by_hand() -> None:
    # Seed 0: errors 0.1 and 0.3 m under 2 N; seed 1: 0.01 and 0.6 m under 4 N.
    seed0 = _episodes([0.1, 0.3], 2.0, [1000, 1001])
    seed1 = _episodes([0.01, 0.6], 4.0, [1000, 1001])
    row = pooled_row([seed0, seed1], [0, 1], "algo")
    assert {k: row[k] for k in ("policy", "episodes", "seed", "training_seeds")} == {
        "policy": "algo", "episodes": 4, "seed": 1000, "training_seeds": "0,1"}
    # RMSE of a constant error is the error: pooled mean (0.1 + 0.3 + 0.01 + 0.6) / 4 = 0.2525; the IQM
    # trims one value at each end of the sorted 0.01, 0.1, 0.3, 0.6: (0.1 + 0.3) / 2 = 0.2.
    assert row["rmse_x_mean"] == pytest.approx(0.2525) and row["rmse_x_iqm"] == pytest.approx(0.2)
    assert row["rmse_x_n"] == 4
    assert row["rmse_x_mean_low"] < 0.2525 < row["rmse_x_mean_high"]
    # Energy sum u^2 dt over 6 steps of 0.5 s: 12 N^2 s for every episode of seed 0, 48 for seed 1.
    # Resampling within each seed always keeps two of each: the interval is the point (a bootstrap
    # that pooled the episodes as runs would spread over [12, 48]).
    assert (row["control_energy_mean"], row["control_energy_mean_low"], row["control_energy_mean_high"]) == \
        pytest.approx((30.0, 30.0, 30.0))
    assert (row["control_energy_iqm_low"], row["control_energy_iqm_high"]) == pytest.approx((30.0, 30.0))
    # Success 4/4: the Wilson interval [n / (n + z^2), 1] = [4 / 7.841459, 1] = [0.510109, 1].
    assert (row["success_mean"], row["success_mean_low"], row["success_mean_high"]) == \
        pytest.approx((1.0, 0.510109, 1.0), abs=1e-6)
    # Settling is defined (finite) only for the episode with the 1 cm error: summarised over it, n = 1.
    assert row["settled_mean"] == 0.25 and row["settling_time_mean"] == math.inf
    assert row["settling_time_settled_n"] == 1 and row["settling_time_settled_mean"] == 0.0
    assert row["settling_time_settled_mean_low"] == row["settling_time_settled_mean_high"] == 0.0
    # Not adaptive: no final gain anywhere.
    assert row["final_K_hat_n"] == 0 and math.isnan(row["final_K_hat_mean_low"])
    # The per-episode aggregates are the plain means of the pooled episodes.
    plain = summary_row(_episodes([0.1, 0.3, 0.01, 0.6], 3.0, [1, 2, 3, 4]))
    assert row["rmse_x_std"] == pytest.approx(plain["rmse_x_std"]) and row["settled_mean"] == plain["settled_mean"]
    with pytest.raises(ValueError, match="one record per training seed"):
        pooled_row([seed0], [0, 1], "algo")
    with pytest.raises(ValueError, match="one task and scenario"):
        pooled_row([seed0, _two_episodes()], [0, 1], "algo")


def test_a_controller_row_has_one_stratum_intervals() -> None:
    row = summary_row(_episodes([0.1, 0.3, 0.2], 2.0, [7, 8, 9]))
    assert row["training_seeds"] == "" and row["rmse_x_n"] == 3
    assert row["rmse_x_mean"] == pytest.approx(0.2) and row["rmse_x_iqm"] == pytest.approx(0.2)
    # Percentile bootstrap of 3 values: the end points are means of resamples, inside [0.1, 0.3].
    assert 0.1 <= row["rmse_x_mean_low"] < 0.2 < row["rmse_x_mean_high"] <= 0.3
    again = summary_row(_episodes([0.1, 0.3, 0.2], 2.0, [7, 8, 9]))  # a fixed resampling seed
    assert str(again) == str(row)  # (NaN != NaN: compare the spelling)


def test_tables_show_intervals_and_leave_seed_rows_out_of_the_overview() -> None:
    runs = [_episodes([0.1, 0.3], 2.0, [1000, 1001]), _episodes([0.01, 0.6], 4.0, [1000, 1001])]
    rows = [pooled_row(runs, [0, 1], "algo"),
            *(summary_row(r, training_seeds=str(k)) for k, r in enumerate(runs))]
    rows[1]["policy"], rows[2]["policy"] = seed_label("algo", 0), seed_label("algo", 1)
    assert [is_seed_row(r) for r in rows] == [False, True, True]
    compact = compact_markdown(rows).splitlines()
    assert compact[0].startswith("| task | policy | training seeds | success |") and len(compact) == 3
    low, high = rows[0]["rmse_x_mean_low"], rows[0]["rmse_x_mean_high"]
    assert compact[2].startswith(f"| stabilise | algo | 0,1 | 1.00 [0.51, 1.00] | 0.253 [{low:.3f}, {high:.3f}] |")
    assert "| 30 [30, 30] |" in compact[2]
    full = summary_markdown(rows, keys=SEED_LABEL_KEYS).splitlines()
    assert [line.split(" | ")[2:4] for line in full[2:]] == [["algo", "0,1"], ["algo/seed0", "0"], ["algo/seed1", "1"]]
    text = summary_text(rows[:1]).splitlines()
    assert text[2].split()[3:6] == ["1.00", "[0.51,", "1.00]"]


def test_interval_columns_and_their_csv_round_trip(tmp_path) -> None:
    columns = summary_columns()
    assert columns[:6] == ["policy", "task", "scenario", "episodes", "seed", "training_seeds"]
    assert "rmse_x_iqm_high" in columns and "success_mean_low" in columns and "settling_time_n" not in columns
    assert len(columns) == 6 + 3 * 12 + 6 * 11
    row = pooled_row([_episodes([0.1, 0.3], 2.0, [1, 2]), _episodes([0.01, 0.6], 4.0, [1, 2])], [0, 2], "algo")
    path = write_summary_csv([row], tmp_path / "s.csv")
    back = read_summary_csv(path)[0]
    assert back["training_seeds"] == "0,2" and back["rmse_x_n"] == 4 and isinstance(back["rmse_x_n"], int)
    assert back["rmse_x_iqm"] == pytest.approx(0.2)
    assert write_summary_csv([row], tmp_path / "t.csv").read_bytes() == path.read_bytes()


def _one_bootstrap_per_column(strata):
    """The interval columns the plain way: one :func:`stratified_bootstrap` per metric and statistic over
    the metric's finite values (a stratum without any left out), the Wilson interval for ``success``."""
    out = {}
    for m in INTERVAL_METRICS:
        defined = [v[np.isfinite(v)] for v in (np.asarray(s[m], dtype=np.float64) for s in strata)]
        defined = [v for v in defined if v.size]
        out[f"{m}_n"] = sum(v.size for v in defined)
        if not defined:
            out.update({f"{m}_{c}": math.nan for c in ("mean_low", "mean_high", "iqm", "iqm_low", "iqm_high")})
            continue
        mean = stratified_bootstrap(defined, "mean", seed=BOOTSTRAP_SEED)
        iqm = stratified_bootstrap(defined, "iqm", seed=BOOTSTRAP_SEED)
        low, high = mean.low, mean.high
        if m == "success":
            low, high = wilson_interval(int(sum(v.sum() for v in defined)), out[f"{m}_n"])
        out.update({f"{m}_mean_low": low, f"{m}_mean_high": high, f"{m}_iqm": iqm.value,
                    f"{m}_iqm_low": iqm.low, f"{m}_iqm_high": iqm.high})
    return out


def test_interval_estimates_equal_one_bootstrap_per_column_exactly() -> None:
    # Three training seeds of 20, 20 and 13 episodes: the metrics defined everywhere share their
    # resamples; a settling time defined on some episodes only (one seed: on one episode), a gain
    # defined nowhere, a metric constant within each seed, 0/1 flags.
    rng = np.random.default_rng(60)
    strata = []
    for k, n in enumerate((20, 20, 13)):
        values = {m: rng.lognormal(0, 1, n) for m in INTERVAL_METRICS}
        values["success"] = (rng.random(n) < 0.8).astype(np.float64)
        values["settled"] = (rng.random(n) < 0.5).astype(np.float64)
        settling = np.where(rng.random(n) < 0.6, rng.uniform(0, 10, n), np.nan)
        if k == 2:
            settling[1:] = np.nan
        values["settling_time_settled"] = settling
        values["final_K_hat"] = np.full(n, np.nan)
        values["control_energy"] = np.full(n, 10.0 * (k + 1))
        strata.append(values)
    for rows in (strata, strata[:1], [strata[2]]):
        got, expected = interval_estimates(rows), _one_bootstrap_per_column(rows)
        assert list(got) == list(expected)
        assert str(got) == str(expected)  # every number to the last digit (NaN != NaN: compare the spelling)
    assert interval_estimates(strata)["final_K_hat_n"] == 0
    assert interval_estimates(strata)["settling_time_settled_n"] < 53


def test_the_overview_is_one_line_per_policy_and_one_column_per_task():
    from smc_gym.tables import overview_text

    def row(task, policy, scenario, rmse, success):
        return {"task": task, "policy": policy, "scenario": scenario, "rmse_x_mean": rmse, "success_mean": success}

    rows = [row("stabilise", "smc", "nominal", 0.1234, 1.0), row("stabilise", "ppo", "nominal", 0.5, 0.25),
            row("stabilise", "ppo/seed0", "nominal", 9.0, 1.0), row("square", "smc", "nominal", 1.0, 0.95),
            row("square", "smc", "none", 7.0, 1.0)]
    lines = overview_text(rows, "nominal").splitlines()
    assert [line.split() for line in lines] == [["policy", "stabilise", "square"],
                                                ["smc", "0.123", "1.000", "(95", "%)"],
                                                ["ppo", "0.500", "(25", "%)", "-"]]
    assert len({len(line) for line in lines}) == 1  # aligned columns
    assert overview_text(rows, "noise") == ""
