"""Paired comparisons against a reference: the pairs, the tests each metric gets, Holm over a table,
the files, checked against hand-counted cases and the independent statistics of scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as scipy_stats

from smc_gym.paired import (
    PAIRED_COLUMNS,
    PAIRED_METRICS,
    check_reference,
    default_reference,
    episode_differences,
    paired_markdown,
    paired_rows,
    paired_section,
    read_paired_csv,
    table_rows,
    write_paired_csv,
)
from smc_gym.stats import holm


def _metrics(rng, n, success, settled=None, rmse_shift=0.0, adaptive=False):
    """One run's per-episode metrics: every metric of the summary table, on ``n`` episodes."""
    success = np.asarray(success, dtype=np.float64)
    settled = success.copy() if settled is None else np.asarray(settled, dtype=np.float64)
    shared = np.linspace(0.1, 0.5, n)  # the episodes' difficulty, shared by every policy
    return {"success": success, "settled": settled, "rmse_x": shared + rmse_shift + rng.normal(0, 0.01, n),
            "rmse_theta": rng.normal(0.03, 0.005, n), "max_abs_theta": rng.normal(0.1, 0.01, n),
            "settling_time_settled": np.where(settled == 1, rng.uniform(2, 6, n), np.nan),
            "control_energy": rng.normal(50, 5, n), "chattering": rng.normal(2, 0.2, n),
            "return": rng.normal(-100, 3, n), "final_K_hat": rng.normal(3, 0.1, n) if adaptive else np.full(n, np.nan)}


def _table():
    rng = np.random.default_rng(0)
    ones = np.ones(10)
    reference = (_metrics(rng, 10, ones, adaptive=True),)
    # Fails 6 of the 10 episodes, where the reference succeeds in all: 6 discordant pairs, all one way.
    failing = (_metrics(rng, 10, [0, 0, 0, 0, 0, 0, 1, 1, 1, 1], rmse_shift=0.2),)
    # A trained policy of three seeds, each 0.05 m better than the reference on every episode.
    trained = tuple(_metrics(rng, 10, ones, rmse_shift=-0.05) for _ in range(3))
    return {"asmc": reference, "pendulum-smc": failing, "ppo": trained}


def test_rows_of_a_table():
    runs = _table()
    rows = table_rows("square", "nominal", runs, "asmc")
    by = {(r["policy"], r["metric"]): r for r in rows}
    # Every metric but the adaptive gain, which only the reference has; the reference is not compared.
    assert {r["policy"] for r in rows} == {"pendulum-smc", "ppo"}
    assert {m for _, m in by} == set(PAIRED_METRICS) - {"final_K_hat"}
    success = by[("pendulum-smc", "success")]
    assert (success["test"], success["n_episodes"], success["n_pairs"], success["policy_only"],
            success["reference_only"]) == ("mcnemar", 10, 10, 0, 6)
    assert success["mean_diff"] == pytest.approx(-0.6) and success["better"] == "asmc"
    assert success["p_value"] == 2 / 2 ** 6 == scipy_stats.binomtest(0, 6, 0.5).pvalue
    # settling* pairs only the episodes where both settled: the 4 successes x the reference's.
    assert by[("pendulum-smc", "settling_time_settled")]["n_pairs"] == 4
    # The trained policy: 3 seeds x 10 episodes, each paired with the reference's run of the episode.
    rmse = by[("ppo", "rmse_x")]
    differences = np.concatenate([s["rmse_x"] - runs["asmc"][0]["rmse_x"] for s in runs["ppo"]])
    assert (rmse["n_episodes"], rmse["n_pairs"], rmse["test"]) == (10, 30, "bootstrap")
    assert rmse["mean_diff"] == pytest.approx(differences.mean())
    assert rmse["mean_diff"] == pytest.approx(-0.05, abs=0.01)
    assert rmse["ci_low"] < rmse["mean_diff"] < rmse["ci_high"] < 0 and rmse["better"] == "ppo"
    # Holm over the whole table (both policies, every metric), and separated where adjusted <= 0.05.
    assert [r["p_holm"] for r in rows] == holm([r["p_value"] for r in rows]).tolist()
    assert all(r["separated"] == (r["p_holm"] <= 0.05) for r in rows)
    assert rmse["separated"] and by[("pendulum-smc", "rmse_x")]["separated"]
    assert by[("pendulum-smc", "rmse_x")]["p_value"] == 2 / 2 ** 10
    # 6 discordant episodes give p = 0.03125, which the correction over the table's 18 comparisons does
    # not let through; the cart error's 10 episodes of one sign give 2 / 2^10 (the sign-flip bound), x 16.
    assert success["p_holm"] > 0.05 and not success["separated"]
    assert not by[("ppo", "success")]["separated"] and by[("ppo", "success")]["p_value"] == 1.0


def test_a_reference_that_did_not_run_gives_no_rows_and_a_wrong_one_is_refused():
    runs = _table()
    assert table_rows("square", "nominal", runs, "lqr") == []
    assert paired_rows({("square", "nominal"): runs, ("square", "none"): runs}, "ppo")[0]["reference"] == "ppo"
    assert default_reference(["smc", "asmc"]) == "asmc" and default_reference(["smc", "lqr"]) == "smc"
    with pytest.raises(ValueError, match=r"--reference must be one of the run's policies \(smc, lqr\), got 'asmc'"):
        check_reference("asmc", ["smc", "lqr"])
    with pytest.raises(ValueError, match="metrics must be names"):
        table_rows("square", "nominal", runs, "asmc", metrics=("rmse",))


def test_every_run_against_every_run_on_the_same_episode():
    policy = ({"m": np.array([1.0, 2.0, np.nan])}, {"m": np.array([3.0, 4.0, 5.0])})
    reference = ({"m": np.array([0.5, np.nan, 1.0])},)
    # Episode 0: both seeds' runs against the reference's; episode 1: the reference is undefined, no pair;
    # episode 2: only the second seed's run is defined.
    got = episode_differences(policy, reference, "m")
    assert [e.tolist() for e in got] == [[0.5, 2.5], [4.0]]
    # Two trained policies: every pair of runs (2 x 2) of an episode, the episode resampled as one.
    two = ({"m": np.array([1.0, 1.0, 1.0])}, {"m": np.array([2.0, 2.0, 2.0])})
    assert [sorted(e.tolist()) for e in episode_differences(policy[1:], two, "m")] == [[1.0, 2.0], [2.0, 3.0],
                                                                                     [3.0, 4.0]]
    assert [e.size for e in episode_differences(two, two, "m")] == [4, 4, 4]
    with pytest.raises(ValueError, match="paired runs must have the same episodes"):
        episode_differences(policy, ({"m": np.ones(2)},), "m")


def test_a_trained_policy_against_a_trained_reference():
    rng = np.random.default_rng(1)
    ones = np.ones(8)
    mine = tuple(_metrics(rng, 8, ones) for _ in range(2))
    theirs = tuple(_metrics(rng, 8, ones) for _ in range(3))
    rows = {r["metric"]: r for r in table_rows("track", "none", {"sac": theirs, "ppo": mine}, "sac")}
    # The mean over every pair is the difference of the two policies' means over their runs.
    expected = np.mean([m["return"] for m in mine]) - np.mean([t["return"] for t in theirs])
    assert (rows["return"]["n_episodes"], rows["return"]["n_pairs"]) == (8, 48)
    assert rows["return"]["mean_diff"] == pytest.approx(expected)


def test_csv_round_trip_and_markdown(tmp_path):
    rows = table_rows("square", "nominal", _table(), "asmc")
    path = write_paired_csv(rows, tmp_path / "paired.csv")
    assert path.read_text().splitlines()[0] == ",".join(PAIRED_COLUMNS)
    back = read_paired_csv(path)
    assert len(back) == len(rows)
    for a, b in zip(rows, back):
        assert (a["policy"], a["metric"], a["n_pairs"], a["separated"], a["policy_only"]) == \
            (b["policy"], b["metric"], b["n_pairs"], b["separated"], b["policy_only"])
        assert b["p_holm"] == pytest.approx(a["p_holm"], rel=1e-5)
    text = paired_markdown(rows)
    lines = text.splitlines()
    assert len(lines) == 2 + 2  # header, rule, one line per policy
    ppo = next(line for line in lines if "| ppo |" in line)
    assert "**-0.05" in ppo  # the separated cart error, in bold
    assert "final K_hat" not in lines[0]  # compared nowhere
    section = paired_section(rows, "asmc")
    assert section.startswith("## Paired differences against `asmc`")
    assert f"{sum(r['separated'] for r in rows)} of {len(rows)} comparisons separated" in section
    assert "No comparison" in paired_section([], "asmc") and paired_markdown([]) == ""
