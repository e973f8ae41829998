"""The evaluation grid behind baselines/evaluate.py: policy selection (PPO
only where a checkpoint exists), row order, independence of the worker count,
the thesis runs' initial state, and the report's files."""

import numpy as np
import pytest

from smc_gym.controllers import BASELINES
from smc_gym.report import (
    THESIS_INITIAL_STATE,
    factories,
    figure_jobs,
    policy_names,
    run_grid,
    validate_names,
    write_report,
)
from smc_gym.tables import read_summary_csv


def test_ppo_is_offered_only_where_a_checkpoint_exists(tmp_path):
    assert policy_names(tmp_path, ["stabilise", "track"]) == list(BASELINES)
    (tmp_path / "track").mkdir()
    (tmp_path / "track" / "model.zip").write_bytes(b"not loaded until used")
    assert policy_names(tmp_path, ["stabilise", "track"]) == [*BASELINES, "ppo"]
    assert policy_names(tmp_path, ["stabilise"]) == list(BASELINES)
    assert list(factories(["smc", "ppo"], "stabilise", tmp_path)) == ["smc"]  # skipped where missing
    assert list(factories(["smc", "ppo"], "track", tmp_path)) == ["smc", "ppo"]
    with pytest.raises(FileNotFoundError, match="no PPO checkpoint for task 'stabilise'"):
        factories(["ppo"], "stabilise", tmp_path, require_ppo=True)
    with pytest.raises(ValueError, match="policy must be one of"):
        factories(["mpc"], "track", tmp_path)


def test_validate_names():
    assert validate_names("--tasks", ["track", "square", "track"], ["stabilise", "track", "square"]) == \
        ["track", "square"]
    with pytest.raises(ValueError, match="unknown --tasks value 'balance'; allowed: stabilise, track"):
        validate_names("--tasks", ["balance"], ["stabilise", "track"])
    with pytest.raises(ValueError, match="at least one"):
        validate_names("--tasks", [], ["stabilise"])


@pytest.fixture(scope="module")
def grids(tmp_path_factory):
    policies = {task: factories(["smc", "asmc", "lqr"], task, tmp_path_factory.mktemp("models"))
                for task in ("stabilise", "square")}
    one = run_grid(policies, ["none", "nominal"], n_episodes=2, seed=3, jobs=1)
    two = run_grid(policies, ["none", "nominal"], n_episodes=2, seed=3, jobs=2)
    return one, two


def test_rows_nest_task_scenario_policy_and_do_not_depend_on_jobs(grids):
    one, two = grids
    keys = [(r["task"], r["scenario"], r["policy"]) for r in one.rows]
    assert keys == [(t, s, p) for t in ("stabilise", "square") for s in ("none", "nominal")
                    for p in ("smc", "asmc", "lqr")]
    assert [r["seed"] for r in one.rows] == [3] * 12 and {r["episodes"] for r in one.rows} == {2}
    for a, b in zip(one.rows, two.rows):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k] == b[k] or (isinstance(a[k], float) and np.isnan(a[k]) and np.isnan(b[k])), k


def test_kept_and_thesis_runs(grids):
    one, _ = grids
    assert set(one.kept) == {("stabilise", "nominal"), ("square", "nominal")}
    kept = one.kept[("square", "nominal")]
    assert list(kept) == ["smc", "asmc", "lqr"] and kept["smc"].n_episodes == 1 and "S1" in kept["smc"].diagnostics
    assert set(one.thesis) == {("stabilise", "asmc"), ("square", "smc"), ("square", "asmc")}
    for r in one.thesis.values():
        assert tuple(r.state[0, 0]) == THESIS_INITIAL_STATE and r.scenario == "nominal"


def test_report_files(grids, tmp_path):
    one, _ = grids
    names = [name for name, _ in figure_jobs(one)]
    assert "thesis_square_fixed_vs_adaptive.png" in names and "thesis_stabilise_phase.png" in names
    assert "metrics_square.png" in names and "overlay_stabilise_nominal.png" in names
    paths = write_report(one, tmp_path, 2, 3, "python baselines/evaluate.py --seed 3", figures=False)
    assert [p.name for p in paths] == ["summary.csv", "summary.md"]
    rows = read_summary_csv(tmp_path / "summary.csv")
    assert len(rows) == 12 and rows[0]["rmse_x_mean"] == pytest.approx(one.rows[0]["rmse_x_mean"], rel=1e-5)
    md = (tmp_path / "summary.md").read_text()
    assert "python baselines/evaluate.py --seed 3" in md and "seeds 3..4" in md
    overview, full = md.split("## All runs")
    assert full.count("\n| square |") == 6  # 2 scenarios x 3 policies
    assert "## Overview" in overview and overview.count("\n| square |") == 3 + 3  # nominal table + RMSE pivot
