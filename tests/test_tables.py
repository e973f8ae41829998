"""The tables: a summary row from a record whose metrics are known by hand,
the CSV's number format and round trip, and the Markdown / text tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smc_gym.rollouts import Rollouts
from smc_gym.tables import (
    COMPACT_METRICS,
    overview_markdown,
    read_summary_csv,
    scenario_markdown,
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
