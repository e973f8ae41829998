"""The evaluation grid behind baselines/evaluate.py: policy selection (a
trained algorithm only where it has checkpoints, the user's beside the shipped
under their own labels), row order, a trained algorithm's pooled and per-seed
rows, the baselines' means equal to the harness's, independence of the
backend and worker count, a failing cell, the thesis runs' initial state, and
the report's files."""

from pathlib import Path

import numpy as np
import pytest

from smc_gym import checkpoints
from smc_gym.controllers import BASELINES, DEFAULT_BASELINES
from smc_gym.evaluation import compare
from smc_gym.metrics import METRICS, episode_metrics
from smc_gym.paired import read_paired_csv
from smc_gym.report import (
    RL_ALGORITHMS,
    THESIS_INITIAL_STATE,
    GridResult,
    TrainedSeeds,
    factories,
    figure_jobs,
    find_checkpoints,
    policy_names,
    report_preamble,
    resolve_policy_names,
    run_grid,
    validate_names,
    write_report,
)
from smc_gym.rollouts import Rollouts
from smc_gym.runner import JobError, local_workers
from smc_gym.tables import is_seed_row, read_summary_csv, seed_label

pytestmark = pytest.mark.slow


def _checkpoint(folder):
    folder.mkdir(parents=True)
    (folder / "model.zip").write_bytes(b"not loaded until used")


def test_trained_algorithms_are_offered_only_where_checkpoints_exist(tmp_path):
    assert policy_names(["stabilise", "track"], tmp_path, shipped=False) == list(DEFAULT_BASELINES)
    _checkpoint(tmp_path / "ppo" / "track" / "seed0")
    mine = f"ppo@{tmp_path}"
    assert policy_names(["stabilise", "track"], tmp_path, shipped=False) == [*DEFAULT_BASELINES, mine]
    assert policy_names(["stabilise"], tmp_path, shipped=False) == list(DEFAULT_BASELINES)
    assert list(factories(["smc", mine], "stabilise", tmp_path, shipped=False)) == ["smc"]  # skipped where missing
    assert list(factories(["smc", mine], "track", tmp_path, shipped=False)) == ["smc", mine]
    with pytest.raises(FileNotFoundError, match="ppo is the package.s checkpoint, which --no-shipped leaves out$"):
        factories(["ppo"], "stabilise", tmp_path, require_trained=True, shipped=False)
    with pytest.raises(FileNotFoundError, match=f"no checkpoint {mine} for task 'stabilise'"):
        factories([mine], "stabilise", tmp_path, require_trained=True, shipped=False)
    with pytest.raises(ValueError, match="policy must be one of"):
        factories(["mpc"], "track", tmp_path)


def test_checkpoint_layouts_and_seeds(tmp_path):
    for k in (2, 0):
        _checkpoint(tmp_path / "sac" / "square" / f"seed{k}")
    (tmp_path / "sac" / "square" / "seed5").mkdir()  # no model.zip: not a checkpoint
    _checkpoint(tmp_path / "ppo" / "square" / "seed1")
    _checkpoint(tmp_path / "td3" / "square" / "seed0")  # any folder name is a user's policy
    found = find_checkpoints("square", tmp_path, shipped=False)
    sac, ppo = f"sac@{tmp_path}", f"ppo@{tmp_path}"
    assert list(found) == [ppo, sac, f"td3@{tmp_path}"]  # the user's by name
    assert found[sac].seeds == (0, 2) and found[sac].folders[1][1] == str(tmp_path / "sac" / "square" / "seed2")
    assert found[ppo].seeds == (1,)
    assert factories([sac], "square", tmp_path, shipped=False)[sac] == found[sac]


def test_the_shipped_checkpoints_and_a_users_beside_them(tmp_path):
    shipped = {(a, k) for a in checkpoints.SHIPPED_ALGORITHMS
               for k in range(10) if (checkpoints.SHIPPED_ROOT / a / "square" / f"seed{k}" / "model.zip").is_file()}
    found = find_checkpoints("square")
    assert {(a, k) for a, t in found.items() for k in t.seeds} == shipped
    for algo, trained in found.items():
        for _, folder in trained.folders:
            assert (Path(folder) / "model.zip").is_file() and Path(folder).parts[-3] == algo
    assert policy_names(["square"]) == [*DEFAULT_BASELINES, *(a for a in RL_ALGORITHMS if a in found)]
    _checkpoint(tmp_path / "sac" / "square" / "seed7")
    _checkpoint(tmp_path / "myppo" / "square" / "seed0")
    mine = find_checkpoints("square", tmp_path)
    # The user's sac runs beside the shipped sac under its own label; every shipped one stays.
    assert mine[f"sac@{tmp_path}"].folders == ((7, str(tmp_path / "sac" / "square" / "seed7")),)
    assert {a: t for a, t in mine.items() if a in found} == found
    assert policy_names(["square"], tmp_path) == [*DEFAULT_BASELINES, *found, f"myppo@{tmp_path}",
                                                  f"sac@{tmp_path}"]
    assert resolve_policy_names(["smc", "myppo", "sac", f"sac@{tmp_path}"], ["square"], tmp_path) == \
        ["smc", f"myppo@{tmp_path}", "sac", f"sac@{tmp_path}"]
    with pytest.raises(ValueError, match=r"unknown --policies value 'mypo' \(did you mean 'myppo'\?\)"):
        resolve_policy_names(["mypo"], ["square"], tmp_path)


def test_a_users_rows_and_the_report_name_where_they_came_from(tmp_path):
    assert seed_label("ppo", 1) == "ppo/seed1" and seed_label("ppo@models", 1) == "ppo/seed1@models"
    assert [is_seed_row({"policy": p}) for p in ("ppo/seed1@models", "ppo@/data/seeds", "ppo@models")] == \
        [True, False, False]
    text = report_preamble(20, 1000, "smc-gym evaluate --models models", ["smc", "ppo", "ppo@models"])
    assert "`smc`: baseline controllers" in text and "`ppo`: the checkpoints shipped in the package" in text
    assert "`ppo@models`: your checkpoints `models/ppo/<task>/seed<k>/` (not shipped)" in text


def test_validate_names():
    assert validate_names("--tasks", ["track", "square", "track"], ["stabilise", "track", "square"]) == \
        ["track", "square"]
    with pytest.raises(ValueError, match="unknown --tasks value 'balance'; allowed: stabilise, track"):
        validate_names("--tasks", ["balance"], ["stabilise", "track"])
    with pytest.raises(ValueError, match="at least one"):
        validate_names("--tasks", [], ["stabilise"])


@pytest.fixture(scope="module")
def grids(tmp_path_factory):
    policies = {task: factories(["smc", "asmc", "lqr"], task, tmp_path_factory.mktemp("models"), shipped=False)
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
    assert list(kept) == ["smc", "asmc", "lqr"] and kept["smc"].n_episodes == 1
    # What the overlay figures read, and no diagnostics (nothing reads them: the laws run compiled).
    assert np.isfinite(kept["smc"].force[0]).all() and kept["smc"].diagnostics == {}
    assert set(one.thesis) == {("stabilise", "asmc"), ("square", "smc"), ("square", "asmc")}
    for r in one.thesis.values():
        assert tuple(r.state[0, 0]) == THESIS_INITIAL_STATE and r.scenario == "nominal"


def test_report_files(grids, tmp_path):
    one, _ = grids
    names = [name for name, _ in figure_jobs(one)]
    assert "thesis_square_fixed_vs_adaptive.png" in names and "thesis_stabilise_phase.png" in names
    assert "metrics_square.png" in names and "overlay_stabilise_nominal.png" in names
    paths = write_report(one, tmp_path, 2, 3, "python baselines/evaluate.py --seed 3", figures=False)
    assert [p.name for p in paths] == ["summary.csv", "paired.csv", "summary.md", "compute.csv", "compute.md"]
    rows = read_summary_csv(tmp_path / "summary.csv")
    assert len(rows) == 12 and rows[0]["rmse_x_mean"] == pytest.approx(one.rows[0]["rmse_x_mean"], rel=1e-5)
    md = (tmp_path / "summary.md").read_text()
    assert "python baselines/evaluate.py --seed 3" in md and "seeds 3..4" in md
    overview, rest = md.split("## Paired differences against `asmc`")
    paired, full = rest.split("## All runs")
    assert full.count("\n| square |") == 6  # 2 scenarios x 3 policies
    assert "## Overview" in overview and overview.count("\n| square |") == 3 + 3  # nominal table + RMSE pivot
    assert paired.count("\n| square |") == 2 * 2  # 2 scenarios x the 2 policies that are not the reference


def test_the_episodes_behind_the_rows_and_their_paired_differences(grids, tmp_path):
    one, two = grids
    assert list(one.episodes) == [(t, s) for t in ("stabilise", "square") for s in ("none", "nominal")]
    rows = {(r["task"], r["scenario"], r["policy"]): r for r in one.rows}
    for (task, scenario), runs in one.episodes.items():
        assert list(runs) == ["smc", "asmc", "lqr"]
        for label, (run,) in runs.items():  # controllers: one run each
            row = rows[(task, scenario, label)]
            assert run["rmse_x"].size == 2 and np.mean(run["rmse_x"]) == row["rmse_x_mean"]
            assert np.array_equal(run["settling_time_settled"] < np.inf, np.isfinite(run["settling_time"]))
    write_report(one, tmp_path, 2, 3, "cmd", figures=False)
    paired = read_paired_csv(tmp_path / "paired.csv")
    assert {r["reference"] for r in paired} == {"asmc"} and {r["policy"] for r in paired} == {"smc", "lqr"}
    for r in paired:  # every pair is defined: the mean difference is that of the rows' means
        if r["metric"] in ("rmse_x", "control_energy", "return"):
            expected = rows[(r["task"], r["scenario"], r["policy"])][f"{r['metric']}_mean"] - \
                rows[(r["task"], r["scenario"], "asmc")][f"{r['metric']}_mean"]
            assert r["n_pairs"] == 2 and r["mean_diff"] == pytest.approx(expected, rel=1e-5, abs=1e-9)
            assert r["p_value"] >= 0.5  # 2 episodes: the sign-flip bound, 2 / 2^2
    assert not any(r["separated"] for r in paired)
    md = (tmp_path / "summary.md").read_text()
    assert "## Paired differences against `asmc`" in md and f"0 of {len(paired)} comparisons separated" in md
    # Another reference, and one that did not run.
    write_report(one, tmp_path / "lqr", 2, 3, "cmd", figures=False, reference="lqr")
    assert {r["reference"] for r in read_paired_csv(tmp_path / "lqr" / "paired.csv")} == {"lqr"}
    with pytest.raises(ValueError, match=r"--reference must be one of the run's policies \(smc, asmc, lqr\)"):
        write_report(one, tmp_path / "x", 2, 3, "cmd", figures=False, reference="ppo")
    assert not (tmp_path / "x").exists()
    b = write_report(two, tmp_path / "two", 2, 3, "cmd", figures=False)[1]
    assert b.read_bytes() == (tmp_path / "paired.csv").read_bytes()


def _same_rows(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for k in x:
            assert x[k] == y[k] or (isinstance(x[k], float) and np.isnan(x[k]) and np.isnan(y[k])), k


def test_baseline_means_are_the_harness_plain_means(grids):
    one, _ = grids
    row = next(r for r in one.rows if (r["task"], r["scenario"], r["policy"]) == ("square", "nominal", "asmc"))
    values = episode_metrics(compare({"asmc": BASELINES["asmc"]}, "square", "nominal", 2, 3)["asmc"])
    for m in METRICS:
        v = values[m][~np.isnan(values[m])]
        expected = float(np.mean(v)) if v.size else float("nan")
        assert row[f"{m}_mean"] == expected or (np.isnan(expected) and np.isnan(row[f"{m}_mean"])), m
    assert row["training_seeds"] == "" and row["rmse_x_n"] == 2


def test_the_csv_is_byte_identical_for_one_and_two_workers(grids, tmp_path):
    one, two = grids
    a = write_report(one, tmp_path / "a", 2, 3, "cmd", figures=False)[0]
    b = write_report(two, tmp_path / "b", 2, 3, "cmd", figures=False)[0]
    assert a.read_bytes() == b.read_bytes()


def _assert_same_rollouts(a, b):
    for name in Rollouts.ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=getattr(a, name).dtype.kind == "f"), name
    assert a.diagnostics.keys() == b.diagnostics.keys()
    for key in a.diagnostics:
        assert np.array_equal(a.diagnostics[key], b.diagnostics[key], equal_nan=True), key


def test_thesis_runs_and_kept_episodes_do_not_depend_on_jobs(grids):
    one, two = grids
    assert list(one.thesis) == list(two.thesis) and list(one.controllers) == list(two.controllers)
    for key in one.thesis:
        _assert_same_rollouts(one.thesis[key], two.thesis[key])
    for cell in one.kept:
        for label in one.kept[cell]:
            _assert_same_rollouts(one.kept[cell][label], two.kept[cell][label])


def test_figures_drawn_by_two_workers_are_the_same_files(grids, tmp_path):
    one, _ = grids
    task = "stabilise"
    part = GridResult(rows=[r for r in one.rows if r["task"] == task],
                      kept={cell: runs for cell, runs in one.kept.items() if cell[0] == task})
    here = write_report(part, tmp_path / "here", 2, 3, "cmd", jobs=1)
    there = write_report(part, tmp_path / "there", 2, 3, "cmd", jobs=2)
    with local_workers(2):  # as evaluate.py draws them: on the workers that ran the rollouts
        run_grid({task: factories(["smc"], task, shipped=False)}, ["none"], n_episodes=1, jobs=2)
        kept = write_report(part, tmp_path / "kept", 2, 3, "cmd", jobs=2)
    pngs = [p.name for p in here if p.suffix == ".png"]
    assert pngs == ["overlay_stabilise_nominal.png", "metrics_stabilise.png"]
    for other in (there, kept):
        assert [p.name for p in other] == [p.name for p in here]
        for a, b in zip(here, other):
            assert a.read_bytes() == b.read_bytes(), a.name


def test_ray_gives_the_same_rows(grids, ray_runtime):
    one, _ = grids
    policies = {task: factories(["smc", "asmc", "lqr"], task, shipped=False) for task in ("stabilise", "square")}
    _same_rows(one.rows, run_grid(policies, ["none", "nominal"], n_episodes=2, seed=3, backend="ray").rows)


def test_a_trained_algorithm_pools_its_seeds_and_keeps_its_seed_rows():
    seeds = find_checkpoints("stabilise").get("sac")
    if seeds is None or len(seeds.folders) < 2:
        pytest.skip("needs two shipped sac checkpoints for stabilise")
    pytest.importorskip("stable_baselines3")
    from smc_gym.checkpoints import load

    two = TrainedSeeds("sac", seeds.folders[:2])
    result = run_grid({"stabilise": {"lqr": BASELINES["lqr"], "sac": two}}, ["none"], n_episodes=2, seed=5,
                      thesis_runs=False)
    labels = [(r["policy"], r["training_seeds"], r["episodes"]) for r in result.rows]
    k0, k1 = two.seeds
    assert labels == [("lqr", "", 2), ("sac", f"{k0},{k1}", 4), (f"sac/seed{k0}", str(k0), 2),
                      (f"sac/seed{k1}", str(k1), 2)]
    pooled, first, second = result.rows[1:]
    # A seed's row is the harness's run of that checkpoint; the pooled mean over 2 + 2 episodes is the
    # mean of the two seeds' means.
    direct = episode_metrics(compare({"sac": load(two.folders[0][1])}, "stabilise", "none", 2, 5)["sac"])
    assert first["rmse_x_mean"] == pytest.approx(float(np.mean(direct["rmse_x"])), rel=1e-12)
    for m in ("rmse_x", "control_energy", "return"):
        assert pooled[f"{m}_mean"] == pytest.approx((first[f"{m}_mean"] + second[f"{m}_mean"]) / 2, rel=1e-12)
        assert pooled[f"{m}_mean_low"] <= pooled[f"{m}_mean"] <= pooled[f"{m}_mean_high"]
    assert pooled["rmse_x_n"] == 4 and list(result.kept) == []


def test_a_failing_cell_is_named_and_returns_nothing(broken_checkpoint):
    models = broken_checkpoint("sac")
    policies = {"stabilise": factories(["smc", f"sac@{models}"], "stabilise", models, shipped=False)}
    with pytest.raises(JobError, match=r"task=stabilise scenario=none policies=smc,sac@.* seeds=5\.\.6"):
        run_grid(policies, ["none"], n_episodes=2, seed=5, thesis_runs=False)


def test_a_tasks_scenarios_share_a_job_as_far_as_its_record_fits():
    from smc_gym import report

    fifteen = {f"p{k}": BASELINES["lqr"] for k in range(15)}
    scenarios = ["nominal", "none", "noise", "mismatch"]
    # The default evaluation's largest task, square: 15 x 4 x 20 x 6000 = 7.2 million env-steps, one job.
    assert report.scenario_groups(fifteen, 6000, scenarios, 20) == [tuple(scenarios)]
    # Twice as many policies: 3.6 million per scenario, two fit into a job.
    thirty = {**fifteen, **{f"q{k}": BASELINES["lqr"] for k in range(15)}}
    assert report.scenario_groups(thirty, 6000, scenarios, 20) == [("nominal", "none"), ("noise", "mismatch")]
    # Five scenarios, two per job at most: as even as the count allows.
    assert [len(g) for g in report.scenario_groups(thirty, 6000, [*scenarios, "none2"], 20)] == [2, 2, 1]
    # A scenario larger than a job alone still runs, as one job.
    assert report.scenario_groups(thirty, 6000, scenarios, 100) == [(s,) for s in scenarios]
    # The nonlinear MPC declares a step cost of 1000: each scenario a job, even at 2 episodes.
    assert report.scenario_groups({"nmpc": BASELINES["nmpc"], "lqr": BASELINES["lqr"]}, 6000, scenarios, 2) \
        == [(s,) for s in scenarios]
    trained = TrainedSeeds("ppo", ((0, "a"), (1, "b"), (2, "c")))  # a trained algorithm runs each seed
    assert report.scenario_groups({"ppo": trained}, 1_000_000, scenarios, 1) == [("nominal", "none"),
                                                                               ("noise", "mismatch")]


def test_a_large_task_splits_its_policies_first_each_group_in_every_scenario():
    from smc_gym import report

    scenarios = ("nominal", "none", "noise", "mismatch")
    trained = TrainedSeeds("ppo", ((0, "a"), (1, "b"), (2, "c")))
    named = {**{f"b{k}": BASELINES["lqr"] for k in range(16)}, **{f"t{k}": trained for k in range(5)}}
    # The default evaluation's layout: 16 controllers and 5 algorithms of 3 seeds, 31 runs x 80 envs.
    # Track, 7.4 million env-steps, is one job; square, 14.9 million, two of about 15 runs each,
    # consecutive, each in every scenario.
    assert report.cell_groups(named, 3000, scenarios, 20) == [(scenarios, tuple(named))]
    assert report.cell_groups(named, 6000, scenarios, 20) == [(scenarios, tuple(f"b{k}" for k in range(15))),
                                                              (scenarios, ("b15", "t0", "t1", "t2", "t3", "t4"))]
    # A policy too large for a job alone (the nonlinear MPC's step cost) splits its scenarios; the
    # others keep theirs together.
    mpc = {"nmpc": BASELINES["nmpc"], "lqr": BASELINES["lqr"]}
    assert report.cell_groups(mpc, 6000, scenarios, 2) == [*(((s,), ("nmpc",)) for s in scenarios),
                                                           (scenarios, ("lqr",))]


def test_rows_and_kept_episodes_do_not_depend_on_how_the_policies_and_scenarios_are_grouped(grids, monkeypatch):
    """One job per task (the default here) or one per policy and scenario: the same rows in the same
    order, the same kept records and episodes, and both the rows of one record per cell
    (tables.summary_row of compare's run)."""
    from smc_gym import report
    from smc_gym.tables import summary_row

    one, _ = grids
    policies = {task: factories(["smc", "asmc", "lqr"], task, shipped=False) for task in ("stabilise", "square")}
    monkeypatch.setattr(report, "MAX_CELL_ENV_STEPS", 1)
    assert len(report.cell_groups(policies["square"], 6000, ["none", "nominal"], 2)) == 6
    apart = run_grid(policies, ["none", "nominal"], n_episodes=2, seed=3, jobs=1, thesis_runs=False)
    _same_rows(one.rows, apart.rows)
    assert list(apart.kept) == list(one.kept)
    assert {c: list(runs) for c, runs in apart.episodes.items()} == {c: list(runs) for c, runs in one.episodes.items()}
    for cell in one.kept:
        assert list(apart.kept[cell]) == list(one.kept[cell])
        for label in one.kept[cell]:
            _assert_same_rollouts(apart.kept[cell][label], one.kept[cell][label])
            assert apart.kept[cell][label].policy == label
    runs = compare({"smc": BASELINES["smc"], "asmc": BASELINES["asmc"]}, "square", "none", 2, 3)
    by_key = {(r["task"], r["scenario"], r["policy"]): r for r in one.rows}
    _same_rows([summary_row(runs["smc"]), summary_row(runs["asmc"])],
               [by_key[("square", "none", "smc")], by_key[("square", "none", "asmc")]])
    alone = compare({"asmc": BASELINES["asmc"]}, "square", "nominal", 2, 3)["asmc"].select([0])
    alone.diagnostics = {}  # the grid keeps none (the overlay figures do not read them)
    _assert_same_rollouts(one.kept[("square", "nominal")]["asmc"], alone)


def test_the_two_figures_to_open_first_are_the_square_waves_overlay_and_metrics():
    from smc_gym.report import first_figures

    names = ["thesis_stabilise_states.png", "metrics_stabilise.png", "overlay_stabilise_nominal.png",
             "metrics_square.png", "overlay_square_nominal.png", "summary.csv"]
    assert [p.name for p in first_figures(Path("out") / n for n in names)] == ["overlay_square_nominal.png",
                                                                              "metrics_square.png"]
    assert [p.name for p in first_figures(names[:3])] == ["overlay_stabilise_nominal.png", "metrics_stabilise.png"]
    assert [p.name for p in first_figures(["metrics_track.png"])] == ["metrics_track.png"]
    assert first_figures(["summary.csv"]) == []
