"""Robustness sweeps (smc_gym/robustness.py) and their script (baselines/robustness.py).

The breaking-point rule and the worst-corner search are checked on hand-made
tables whose answers are read off by eye; the region of attraction on a case
whose answer is physics (LQR holds a pole 0.05 rad off upright, nothing holds
one at 1.4 rad falling at 3 rad/s); the nominal level of a sweep against the
baseline evaluation's own numbers on the same seeds; the script end to end on
its --quick setting (flags, exit codes, byte-identical CSVs whatever --jobs).
"""

import csv
import importlib
import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reference_backends import lockstep

from smc_gym.controllers import BASELINES
from smc_gym.dynamics import CartPoleParams
from smc_gym.evaluation import compare, episode_seeds, make_env
from smc_gym.metrics import episode_metrics
from smc_gym.robustness import (
    METRIC_COLUMNS,
    ROA_GRIDS,
    SURVIVAL_RATE,
    SWEEP_SEED,
    SWEEPS,
    RoaGrid,
    Sweep,
    box_corners,
    breaking_point,
    build_policy,
    cell_row,
    roa_area,
    roa_job,
    run_cells,
    sweeps_job,
    worst_corner,
)
from smc_gym.stats import wilson_interval
from smc_gym.tables import summary_row

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "baselines" / "robustness.py"


# ---------------------------------------------------------- breaking point


def test_breaking_point_upwards_stops_at_the_first_level_below_095():
    levels = [0.4, 2.0, 4.0, 8.0]
    (bp,) = breaking_point(levels, [50, 50, 48, 10], [50] * 4, "up")
    # 48/50 = 0.96 survives, 10/50 does not.
    assert bp.direction == "up" and bp.level == 4.0 and bp.first_failure == 8.0 and bp.in_range
    assert bp.success == pytest.approx(0.96)
    assert (bp.success_lo, bp.success_hi) == wilson_interval(48, 50)
    assert bp.success_lo < 0.96 < bp.success_hi
    (bp,) = breaking_point(levels, [50, 50, 47, 50], [50] * 4, "up")  # 0.94: fails, even if 8 is survived
    assert bp.level == 2.0 and bp.first_failure == 4.0


def test_breaking_point_of_a_non_monotone_table_claims_nothing_beyond_the_first_failure():
    (bp,) = breaking_point([1, 2, 3, 4, 5], [20, 18, 20, 20, 0], [20] * 5, "up")
    assert bp.level == 1 and bp.first_failure == 2  # 18/20 = 0.9 < 0.95; levels 3 and 4 do not count


def test_breaking_point_threshold_is_inclusive_and_the_edges():
    (bp,) = breaking_point([1, 2], [19, 19], [20, 20], "up")  # 19/20 = 0.95 exactly: survived
    assert bp.level == 2 and bp.first_failure is None and not bp.in_range
    (bp,) = breaking_point([1, 2], [18, 20], [20, 20], "up")  # the first level already fails
    assert bp.level is None and bp.first_failure == 1 and math.isnan(bp.success)
    assert SURVIVAL_RATE == 0.95


def test_breaking_point_downwards_walks_from_the_largest_level():
    # An actuator limit: 50 N is nominal, weaker is harder.
    levels = [0.5, 5.0, 20.0, 50.0]
    (bp,) = breaking_point(levels, [0, 9, 10, 10], [10] * 4, "down")
    assert bp.direction == "down" and bp.level == 20.0 and bp.first_failure == 5.0
    (bp,) = breaking_point(levels, [10, 10, 10, 10], [10] * 4, "down")
    assert bp.level == 0.5 and not bp.in_range


def test_breaking_point_both_ways_from_the_nominal_level():
    levels = [0.1, 0.3, 1.0, 3.0, 10.0]
    down, up = breaking_point(levels, [0, 10, 10, 10, 2], [10] * 5, "both", nominal=1.0)
    assert (down.direction, down.level, down.first_failure) == ("down", 0.3, 0.1)
    assert (up.direction, up.level, up.first_failure) == ("up", 3.0, 10.0)
    down, up = breaking_point(levels, [10, 10, 5, 10, 10], [10] * 5, "both", nominal=1.0)
    assert down.level is None and up.level is None and down.first_failure == up.first_failure == 1.0


@pytest.mark.parametrize("kwargs", [
    {"levels": [1, 2], "successes": [1], "episodes": [1, 1], "harder": "up"},
    {"levels": [2, 1], "successes": [1, 1], "episodes": [1, 1], "harder": "up"},
    {"levels": [1, 2], "successes": [2, 1], "episodes": [1, 1], "harder": "up"},
    {"levels": [1, 2], "successes": [1, 1], "episodes": [1, 1], "harder": "sideways"},
    {"levels": [1, 2], "successes": [1, 1], "episodes": [1, 1], "harder": "both", "nominal": 1.5},
])
def test_breaking_point_refuses_bad_tables(kwargs):
    with pytest.raises(ValueError):
        breaking_point(**kwargs)


# ------------------------------------------------------------ worst corner


def test_box_corners_are_the_eight_sign_patterns():
    corners = box_corners(0.5)
    assert len(corners) == 8 and len(set(corners)) == 8
    assert set(corners) == {(a, b, c) for a in (0.5, 1.5) for b in (0.5, 1.5) for c in (0.5, 1.5)}
    assert box_corners(0.0) == [(1.0, 1.0, 1.0)]
    for bad in (-0.1, 1.0, "0.2"):
        with pytest.raises(ValueError, match="r must be"):
            box_corners(bad)


def test_worst_corner_is_lowest_success_then_highest_metric():
    seen = []

    def evaluate(corner):
        seen.append(corner)
        success = {(1.5, 0.5, 1.5): 0.4, (0.5, 0.5, 0.5): 0.4}.get(corner, 1.0)
        rmse = {(1.5, 0.5, 1.5): 2.0, (0.5, 0.5, 0.5): 1.0, (1.5, 1.5, 1.5): 9.0}.get(corner, 0.5)
        return {"success": success, "rmse_x_mean": rmse}

    corner, row = worst_corner(0.5, evaluate)
    assert corner == (1.5, 0.5, 1.5) and row["success"] == 0.4  # tie at 0.4 broken by rmse 2 > 1
    assert sorted(seen) == sorted(itertools.product((0.5, 1.5), repeat=3))  # each of the 8 exactly once
    corner, _ = worst_corner(0.5, lambda c: {"success": 1.0, "rmse_x_mean": 9.0 if c == (1.5, 1.5, 0.5) else 1.0})
    assert corner == (1.5, 1.5, 0.5)


# ----------------------------------------------------- region of attraction


def test_roa_area_is_the_fraction_times_the_extent():
    grid = RoaGrid("test", ("theta", "x"), (-1.0, -2.0), (1.0, 2.0))
    success = np.zeros((5, 5), dtype=bool)
    success.ravel()[:10] = True
    assert grid.extent == 8.0 and grid.area_unit == "rad x m"
    assert roa_area(success, grid) == pytest.approx(10 / 25 * 8.0)
    with pytest.raises(ValueError, match="square"):
        roa_area(np.ones((2, 3), dtype=bool), grid)


def test_roa_grid_states_cover_both_end_points_first_axis_slowest():
    grid = ROA_GRIDS["roa-theta-theta_dot"]
    assert grid.points >= 41 and grid.task == "stabilise"
    states = grid.initial_states(3)
    assert states.shape == (9, 4) and np.all(states[:, 2:] == 0.0)
    assert states[0, :2].tolist() == [grid.low[0], grid.low[1]]
    assert states[1, :2].tolist() == [grid.low[0], 0.5 * (grid.low[1] + grid.high[1])]
    assert states[-1, :2].tolist() == [grid.high[0], grid.high[1]]
    assert ROA_GRIDS["roa-theta-x"].initial_states(3)[-1].tolist() == [grid.high[0], 0.0,
                                                                       ROA_GRIDS["roa-theta-x"].high[1], 0.0]


def test_lqr_holds_a_small_angle_and_loses_a_falling_pole():
    lqr = build_policy("lqr", "stabilise")
    states = np.array([[0.05, 0.0, 0.0, 0.0], [-0.05, 0.1, 0.0, 0.0], [1.4, 3.0, 0.0, 0.0]])
    (cell,) = run_cells(lqr, "stabilise", [{"disturbance": "none"}], [SWEEP_SEED, SWEEP_SEED + 1, SWEEP_SEED + 2],
                        states)
    assert cell.in_band.tolist() == [True, True, False]
    assert cell.metrics["success"].tolist() == [1.0, 1.0, 0.0]


def test_run_cells_refuses_seeds_it_cannot_pass_to_the_harness():
    lqr = build_policy("lqr", "stabilise")
    with pytest.raises(ValueError, match="consecutive"):
        run_cells(lqr, "stabilise", [{}], [5000, 5002])
    with pytest.raises(ValueError, match="initial_states"):
        run_cells(lqr, "stabilise", [{}], [5000, 5001], np.zeros((3, 4)))


@pytest.mark.slow
def test_run_cells_batch_gives_the_numbers_of_one_rollout_per_setting():
    # Against the reference: one lockstep run of single envs per setting.
    settings = [{"disturbance": {"kind": "sine", "amplitude": 6.0}}, {"params": CartPoleParams().scaled(L=1.5)},
                {"disturbance": {"kind": "noise", "bound": 8.0}, "param_noise": 0.3},
                {"action_delay": 6, "obs_noise": 1.0, "actuator_limit": 10.0}]
    asmc = build_policy("asmc", "square")
    seeds = episode_seeds(3, SWEEP_SEED)
    cells = run_cells(asmc, "square", settings, seeds)
    for setting, cell in zip(settings, cells):
        r = lockstep(asmc, "square", "nominal", 3, seeds[0], env_kwargs=setting, record_diagnostics=False)
        expected = episode_metrics(r)
        assert set(cell.metrics) == set(expected)
        for name, values in expected.items():
            assert np.array_equal(cell.metrics[name], values, equal_nan=True), name


@pytest.mark.slow
def test_run_cells_splits_large_batches_without_changing_a_number(monkeypatch):
    import smc_gym.robustness as robustness

    lqr = build_policy("lqr", "stabilise")
    settings = [{"disturbance": {"kind": "sine", "amplitude": a}} for a in (0.4, 24.0, 48.0)]
    whole = run_cells(lqr, "stabilise", settings, episode_seeds(2, SWEEP_SEED))
    monkeypatch.setattr(robustness, "MAX_BATCH_ENVS", 2)  # one setting (2 seeds) per batch
    monkeypatch.setattr(robustness, "BATCH_ENV_STEPS", 1)
    assert robustness._cell_batches(3, 2, 2000) == [range(0, 1), range(1, 2), range(2, 3)]
    assert robustness._cell_batches(3, 2, 2000, "rollouts") == [range(0, 1), range(1, 2), range(2, 3)]
    for record in robustness.RECORDS:
        split = run_cells(lqr, "stabilise", settings, episode_seeds(2, SWEEP_SEED), record=record)
        for a, b in zip(whole, split):
            assert np.array_equal(a.in_band, b.in_band)
            assert all(np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True) for k in a.metrics)


def test_run_cells_runs_a_configuration_once_however_many_settings_name_it(monkeypatch):
    from smc_gym.vector_env import CartPoleVectorEnv

    built = []
    from_configs = CartPoleVectorEnv.from_configs.__func__

    def counted(cls, configs, **kwargs):
        built.append(len(configs))
        return from_configs(cls, configs, **kwargs)

    monkeypatch.setattr(CartPoleVectorEnv, "from_configs", classmethod(counted))
    lqr = build_policy("lqr", "stabilise")
    # The nominal plant three ways (the sine-amplitude, mass-pole and delay sweeps' nominal levels), and a heavier pole.
    settings = [SWEEPS["sine-amplitude"].env_kwargs(0.4), SWEEPS["mass-pole"].env_kwargs(1.0),
                SWEEPS["delay"].env_kwargs(0.0), SWEEPS["mass-pole"].env_kwargs(10.0)]
    cells = run_cells(lqr, "stabilise", settings, episode_seeds(3, SWEEP_SEED))
    assert built == [2 * 3]  # two configurations of three episodes each
    alone = run_cells(lqr, "stabilise", [settings[0]], episode_seeds(3, SWEEP_SEED))[0]
    for cell in cells[:3]:
        assert all(np.array_equal(cell.metrics[k], alone.metrics[k], equal_nan=True) for k in alone.metrics)
    assert not np.array_equal(cells[3].metrics["rmse_theta"], alone.metrics["rmse_theta"])


def _one_level(sweep: str, policy: str, level: float, seeds: tuple[int, ...]) -> dict:
    (row,) = sweeps_job("stabilise", policy, ((sweep, (level,)),), seeds)
    return row


@pytest.mark.slow
def test_sweeps_job_equals_one_job_per_sweep_and_level():
    # Several sweeps in one batch (a corner sweep among them, sharing the nominal plant): the rows of
    # one job per sweep, and of one job per level, in order.
    seeds = episode_seeds(2, SWEEP_SEED)
    sweeps = tuple((name, SWEEPS[name].quick_levels) for name in ("mass-cart", "mismatch-box-worst", "delay"))
    rows = sweeps_job("stabilise", "asmc", sweeps, seeds)
    assert rows == [row for one in sweeps for row in sweeps_job("stabilise", "asmc", (one,), seeds)]
    assert rows == [_one_level(name, "asmc", level, seeds) for name, levels in sweeps for level in levels]


def test_roa_job_rows_on_a_coarse_grid():
    # 3 x 3 over theta in [-pi/2, pi/2], theta_dot in [-12, 12]: the centre (the
    # equilibrium itself) is inside, the corner (pi/2 rad, falling at 12 rad/s) is not.
    grid = roa_job("roa-theta-theta_dot", "lqr", 3, 1, 2, SWEEP_SEED)
    assert grid.shape == (2, 3) and grid.dtype == bool
    assert grid[0, 1] and not grid[1, 2]


# ------------------------------------------------- same numbers, same seeds


@pytest.mark.slow
@pytest.mark.parametrize("sweep, level, scenario", [
    ("sine-amplitude", 0.4, "nominal"), ("mass-pole", 1.0, "nominal"), ("noise-bound", 0.4, "noise"),
    ("mismatch-box", 0.2, "mismatch"),
])
def test_a_sweep_level_reproduces_the_baseline_evaluation(sweep, level, scenario):
    # baselines/evaluate.py's cell: the factory's comparison on (task, scenario, n, seed), then summary_row.
    seeds = episode_seeds(3, 1000)
    assert level in SWEEPS[sweep].levels
    row = _one_level(sweep, "asmc", level, seeds)
    expected = summary_row(compare({"asmc": BASELINES["asmc"]}, "stabilise", scenario, 3, 1000)["asmc"])
    assert row["episodes"] == 3 and row["success"] == expected["success_mean"]
    for column in METRIC_COLUMNS:
        assert row[column] == pytest.approx(expected[column], rel=0, abs=0, nan_ok=True), column


def test_plant_sweeps_keep_the_nominal_model_in_the_controller():
    # A heavier true pole changes the episode, not the controller: the policy
    # is built from the nominal env, so its gains are those of the nominal plant.
    seeds = episode_seeds(2, SWEEP_SEED)
    heavy = _one_level("mass-pole", "smc", min(v for v in SWEEPS["mass-pole"].levels if v > 2), seeds)
    nominal = _one_level("mass-pole", "smc", 1.0, seeds)
    assert heavy["rmse_theta_mean"] != nominal["rmse_theta_mean"]
    assert build_policy("smc", "stabilise").params == BASELINES["smc"](__import__("smc_gym").CartPoleEnv()).params


# ------------------------------------------------------------- sweeps data


def test_every_sweep_is_well_formed():
    for sweep in SWEEPS.values():
        assert all(b > a for a, b in zip(sweep.levels, sweep.levels[1:])) and sweep.nominal in sweep.levels
        assert set(sweep.quick_levels) <= set(sweep.levels) and sweep.nominal in sweep.quick_levels
        # A one-way sweep starts at its nominal level (its easy end), so its
        # breaking point is measured from the nominal conditions.
        if sweep.harder == "up":
            assert sweep.nominal == sweep.levels[0], sweep.name
        if sweep.harder == "down":
            assert sweep.nominal == sweep.levels[-1], sweep.name
    assert SWEEPS["actuator-limit"].harder == "down" and SWEEPS["actuator-limit"].nominal == 50.0
    assert SWEEPS["sine-frequency"].levels[0] == 0.1 and SWEEPS["sine-frequency"].levels[-1] == 30.0
    assert SWEEPS["mismatch-box"].levels[0] == 0.0 and SWEEPS["mismatch-box"].levels[-1] == 0.9
    assert SWEEPS["delay"].levels[0] == 0.0
    # Factor sweeps reach both sides of the nominal plant.
    for name in ("mass-pole", "mass-cart", "length"):
        assert SWEEPS[name].levels[0] < 1.0 < SWEEPS[name].levels[-1] and SWEEPS[name].harder == "both"
    assert min(SWEEP_SEED, SWEEP_SEED + 10_000) > 1019  # disjoint from baselines/evaluate.py's 1000..1019


def test_every_level_of_every_sweep_builds_its_env():
    for sweep in SWEEPS.values():
        for level in sweep.levels:
            settings = [sweep.env_kwargs(c) for c in box_corners(level)] if sweep.corners else [sweep.env_kwargs(level)]
            for kwargs in settings:
                make_env("square", **kwargs)
    assert make_env("square", **SWEEPS["mass-pole"].env_kwargs(30.0)).params.m_p == pytest.approx(3.0)
    assert make_env("square", **SWEEPS["length"].env_kwargs(0.01)).params.L == pytest.approx(0.005)
    assert make_env("square", **SWEEPS["sine-frequency"].env_kwargs(30.0)).disturbance.frequency == 30.0
    assert make_env("square", **SWEEPS["mismatch-box"].env_kwargs(0.9)).param_noise == 0.9


def test_a_bad_sweep_says_what_is_wrong():
    make = dict(description="d", env_kwargs=lambda v: {}, levels=(0.0, 1.0), nominal=0.0)
    with pytest.raises(ValueError, match="nominal"):
        Sweep("c", **{**make, "nominal": 0.5})
    with pytest.raises(ValueError, match="increasing"):
        Sweep("d", **{**make, "levels": (1.0, 0.0)})


# ------------------------------------------------------------------ script


def run_script(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def load_script():
    return importlib.import_module("smc_gym.commands.robustness")


@pytest.mark.parametrize("args, flag", [
    (["--sweeps", "sine-amplitude,nope"], "--sweeps"), (["--tasks", "balance"], "--tasks"),
    (["--episodes", "0"], "--episodes"), (["--jobs", "0"], "--jobs"), (["--seed", "-1"], "--seed"),
    (["--episodes", "many"], "--episodes"), (["--sweeps", ""], "--sweeps"),
])
def test_bad_flags_exit_2_naming_the_flag(args, flag, capsys):
    script = load_script()
    with pytest.raises(SystemExit) as exit_info:
        script.parse_args(args)
    assert exit_info.value.code == 2
    assert flag in capsys.readouterr().err


@pytest.mark.slow
def test_bad_paths_and_policies_exit_2_before_any_work(tmp_path, capsys):
    script = load_script()
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for args, text in ((["--models", str(tmp_path / "missing")], "--models"), (["--out", str(a_file)], "--out"),
                       (["--out", str(a_file / "below")], "--out"),
                       (["--policies", "smc,nope", "--models", str(tmp_path)], "--policies")):
        try:
            code = script.main([*args, "--quick", "--out", str(tmp_path / "results")] if args[0] != "--out"
                               else [*args, "--quick"])
        except SystemExit as exit_info:
            code = exit_info.code
        assert code == 2, args
        err = capsys.readouterr().err
        assert text in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "results").exists()
    # The real process: a bad flag's exit status.
    result = run_script("--tasks", "balance")
    assert result.returncode == 2 and "--tasks" in result.stderr and "balance" in result.stderr


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_quick_run_writes_everything_and_is_reproducible_whatever_the_jobs(tmp_path, capsys):
    from matplotlib.image import imread

    script = load_script()
    common = ["--quick", "--sweeps", "sine-amplitude,mismatch-box-worst,roa,delay", "--tasks", "stabilise",
              "--policies", "lqr", "--episodes", "2", "--models", str(tmp_path)]
    assert script.main([*common, "--out", str(tmp_path / "a"), "--jobs", "2"]) == 0
    first = capsys.readouterr()
    assert script.main([*common, "--out", str(tmp_path / "b"), "--jobs", "1", "--no-figures"]) == 0
    for name in ("robustness.csv", "breaking_points.csv", "roa_area.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert "| sine-amplitude [m/s^2] | up |" in first.out

    ran = ["sine-amplitude", "mismatch-box-worst", "delay"]
    rows = read_csv(tmp_path / "a" / "robustness.csv")
    assert [(r["sweep"], float(r["level"])) for r in rows] == [
        (name, v) for name in ran for v in SWEEPS[name].quick_levels]
    assert len(rows) == 3 * len(ran)
    assert {r["episodes"] for r in rows} == {"2"} and {r["policy"] for r in rows} == {"lqr"}
    for r in rows:
        k = int(r["successes"])
        assert float(r["success"]) == k / 2
        lo, hi = wilson_interval(k, 2)
        assert float(r["success_lo"]) == pytest.approx(lo, rel=1e-5) and float(r["success_hi"]) == pytest.approx(hi,
                                                                                                             rel=1e-5)
    corners = [r["detail"] for r in rows if r["sweep"] == "mismatch-box-worst"]
    assert corners[0] == "m_p*1 m_c*1 L*1" and all(c.count("*") == 3 for c in corners)

    breaks = read_csv(tmp_path / "a" / "breaking_points.csv")
    assert [(b["sweep"], b["direction"]) for b in breaks] == [(name, "up") for name in ran]
    with np.load(tmp_path / "a" / "roa.npz") as data:
        success = data["roa-theta-theta_dot/lqr"]
        assert success.shape == (9, 9) and success[4, 4]  # the equilibrium is inside
        assert data["roa-theta-x/theta"].tolist() == ROA_GRIDS["roa-theta-x"].values(9)[0].tolist()
    areas = read_csv(tmp_path / "a" / "roa_area.csv")
    assert float(areas[0]["area"]) == pytest.approx(success.mean() * ROA_GRIDS["roa-theta-theta_dot"].extent,
                                                    rel=1e-5)
    md = (tmp_path / "a" / "breaking_points.md").read_text()
    assert "## stabilise" in md and "| sine-amplitude [m/s^2] | up |" in md
    pngs = sorted((tmp_path / "a" / "figures").glob("*.png"))
    assert {p.name for p in pngs} == {*(f"sweep_{name}.png" for name in ran),
                                      "roa-theta-theta_dot.png", "roa-theta-x.png"}
    for png in pngs:
        image = imread(png)
        assert image.ndim == 3 and image.std() > 0.01, png
    assert not (tmp_path / "b" / "figures").exists()
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name]


def _same_cells(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.array_equal(x.in_band, y.in_band)
        assert set(x.metrics) == set(y.metrics)
        for name in x.metrics:
            assert np.array_equal(x.metrics[name], y.metrics[name], equal_nan=True), name
        row_x, row_y = cell_row(x), cell_row(y)
        assert row_x.keys() == row_y.keys()
        assert all(row_x[k] == row_y[k] or (math.isnan(row_x[k]) and math.isnan(row_y[k])) for k in row_x), row_x


@pytest.mark.slow
def test_episode_summaries_give_the_full_record_numbers_exactly():
    # Cells where episodes fail at different steps (amplitude 16 and 48 on the
    # square task), an adaptive gain (final_K_hat), and the settling-band test.
    seeds = episode_seeds(4, SWEEP_SEED)
    settings = [{"disturbance": {"kind": "sine", "amplitude": a}} for a in (0.4, 16.0, 48.0)]
    asmc = build_policy("asmc-thesis", "square")
    summaries = run_cells(asmc, "square", settings, seeds)
    _same_cells(summaries, run_cells(asmc, "square", settings, seeds, record="rollouts"))
    assert 0 < sum(c.metrics["success"].sum() for c in summaries) < 12  # some failed, some did not
    assert np.isfinite(summaries[0].metrics["final_K_hat"]).all()


@pytest.mark.slow
def test_episode_summaries_on_initial_states_and_an_rl_policy():
    from smc_gym.checkpoints import pretrained

    states = ROA_GRIDS["roa-theta-theta_dot"].initial_states(3)
    seeds = range(SWEEP_SEED, SWEEP_SEED + len(states))
    for policy in (build_policy("lqr", "stabilise"), pretrained("stabilise")):
        a = run_cells(policy, "stabilise", [{"disturbance": "none"}], seeds, states)
        _same_cells(a, run_cells(policy, "stabilise", [{"disturbance": "none"}], seeds, states, record="rollouts"))
        assert a[0].in_band.any() and not a[0].in_band.all()


def test_run_cells_refuses_an_unknown_record():
    with pytest.raises(ValueError, match="record"):
        run_cells(build_policy("lqr", "stabilise"), "stabilise", [{}], episode_seeds(1, SWEEP_SEED),
                  record="everything")
