"""baselines/robustness.py on the execution layer (smc_gym.runner): the files do not depend on the
backend or the worker count, a job that raises exits 1 naming its cell and writes nothing, and
the backend flags are checked like evaluate.py's.

Ray runs for real, on the session's runtime (``ray_runtime``, in conftest.py), which the script,
called in this process, uses. A Ray worker killed mid-job is retried by the runner, which every
script shares (tests/test_runner.py).
"""

import csv
import importlib

import numpy as np
import pytest

from smc_gym.robustness import SWEEP_SEED, SWEEPS

# One sweep and the region of attraction, one task, two policies, two episodes: a few seconds.
SMALL = ["--quick", "--sweeps", "sine-amplitude,roa", "--tasks", "stabilise", "--policies", "smc,lqr",
         "--episodes", "2", "--no-figures"]
TABLES = ("robustness.csv", "breaking_points.csv", "roa_area.csv")


def load_script():
    return importlib.import_module("smc_gym.commands.robustness")


def test_the_files_do_not_depend_on_the_backend_or_the_workers(tmp_path, ray_runtime, capsys):
    script = load_script()
    runs = {"local1": ["--backend", "local", "--jobs", "1"], "local2": ["--backend", "local", "--jobs", "2"],
            "ray": ["--backend", "ray"]}
    (tmp_path / "no-models").mkdir()
    for name, extra in runs.items():
        assert script.main([*SMALL, *extra, "--models", str(tmp_path / "no-models"),
                            "--out", str(tmp_path / name)]) == 0, name
    capsys.readouterr()
    first = tmp_path / "local1"
    rows = (first / "robustness.csv").read_text().splitlines()
    # Both policies at every quick level of the sweep: the runs below compare real rows.
    assert len(rows) == 1 + 2 * len(SWEEPS["sine-amplitude"].quick_levels)

    def tables_of(folder):  # breaking_points.md below its "Regenerate: <command>" line, which names the flags
        return (folder / "breaking_points.md").read_text().split("\n", 3)[3]

    with np.load(first / "roa.npz") as data:
        expected = {key: data[key] for key in data.files}
    assert {"roa-theta-theta_dot/smc", "roa-theta-x/lqr"} <= set(expected)
    for name in runs:
        for table in TABLES:
            assert (tmp_path / name / table).read_bytes() == (first / table).read_bytes(), (name, table)
        assert tables_of(tmp_path / name) == tables_of(first), name
        with np.load(tmp_path / name / "roa.npz") as data:  # the zip's timestamps differ, the arrays may not
            assert set(data.files) == set(expected), name
            assert all(np.array_equal(data[key], expected[key]) for key in expected), name


@pytest.mark.parametrize("args, message", [
    (["--backend", "dask"], "argument --backend: invalid choice: 'dask'"),
    (["--address", "auto"], "--address needs --backend ray, got --backend local"),
    (["--backend", "local", "--address", "10.0.0.1:6379"], "--address needs --backend ray"),
    (["--backend", "ray", "--address", ""], "--address must name a cluster"),
    (["--backend", "ray", "--jobs", "0"], "--jobs must be >= 1, got 0"),
])
def test_bad_backend_flags_exit_2_naming_the_flag(args, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        load_script().parse_args(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "robustness.py: error:" in err


def test_jobs_default_to_two_local_workers_and_to_the_whole_ray_runtime():
    script = load_script()
    local = script.parse_args([])
    assert (local.backend, local.address) == ("local", None) and local.jobs >= 1
    ray = script.parse_args(["--backend", "ray", "--address", "auto"])
    assert (ray.backend, ray.address, ray.jobs) == ("ray", "auto", None)


@pytest.mark.parametrize("backend", [["--backend", "local", "--jobs", "1"], ["--backend", "ray"]])
def test_a_job_that_raises_exits_1_naming_its_cell_and_writes_nothing(backend, tmp_path, broken_checkpoint, ray_runtime,
                                                                      capsys):
    out = tmp_path / "res"
    out.mkdir()
    (out / "robustness.csv").write_text("earlier,results\n")
    models = broken_checkpoint("ppo")
    code = load_script().main(["--quick", "--sweeps", "sine-amplitude", "--tasks", "stabilise", "--policies",
                               f"smc,ppo-seed0@{models}", "--episodes", "2", "--models", str(models),
                               "--out", str(out), *backend])
    assert code == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    levels = SWEEPS["sine-amplitude"].quick_levels
    cell = (f"task=stabilise policy=ppo-seed0@{models} sweeps=sine-amplitude[{levels[0]:g}..{levels[-1]:g}] "
            f"seeds={SWEEP_SEED}..{SWEEP_SEED + 1}")
    assert last.startswith(f"robustness.py: error: job [{cell}] failed: "), last
    # No table; only the results of the jobs that finished, which --resume reuses once the checkpoint is fixed.
    assert sorted(p.name for p in out.iterdir() if p.name != ".jobs") == ["robustness.csv"]
    assert (out / "robustness.csv").read_text() == "earlier,results\n"


def test_figure_styles_keep_the_default_runs_policies_apart() -> None:
    # One colour per controller or algorithm, a line style per seed: no two policies look alike, and no
    # two families share a colour (the default run: 10 baselines, 5 algorithms of 3 seeds).
    from smc_gym.commands.robustness import policy_styles
    from smc_gym.controllers import SWEPT_BASELINES

    algorithms = ("ppo", "ppo-dr", "ppo-pos", "ppo-rarl", "sac")
    policies = [*SWEPT_BASELINES, *(f"{algo}-seed{k}" for algo in algorithms for k in range(3))]
    styles = policy_styles(policies)
    assert len({(s["color"], s["linestyle"]) for s in styles.values()}) == len(policies) == 25
    assert len({styles[f"sac-seed{k}"]["color"] for k in range(3)}) == 1
    family_colours = [styles[p]["color"] for p in [*SWEPT_BASELINES, *(f"{a}-seed0" for a in algorithms)]]
    assert len(set(family_colours)) == len(family_colours) == 15


# The worst-case searches, quick: one task, one policy, the quick budget, two episodes.
SEARCHES = ["--quick", "--sweeps", "worst-disturbance,worst-plant", "--tasks", "stabilise", "--policies", "smc",
            "--episodes", "2", "--no-figures"]


def test_the_searches_files_do_not_depend_on_the_backend_or_the_workers(tmp_path, ray_runtime, capsys):
    script = load_script()
    runs = {"local1": ["--jobs", "1"], "local2": ["--jobs", "2"], "ray": ["--backend", "ray"]}
    (tmp_path / "no-models").mkdir()
    for name, extra in runs.items():
        assert script.main([*SEARCHES, *extra, "--models", str(tmp_path / "no-models"),
                            "--out", str(tmp_path / name)]) == 0, name
    capsys.readouterr()
    first = tmp_path / "local1"
    rows = (first / "worst_case.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 + 2  # two bounds per search
    breaks = (first / "breaking_points.csv").read_text().splitlines()
    assert {line.split(",")[0] for line in breaks[1:]} == {
        "worst-disturbance", "worst-disturbance:sine", "worst-plant", "worst-plant:corners"}
    for name in runs:
        for table in ("worst_case.csv", "breaking_points.csv"):
            assert (tmp_path / name / table).read_bytes() == (first / table).read_bytes(), (name, table)


@pytest.mark.parametrize("args, message", [
    (["--population", "1"], "--population must be >= 2, got 1"),
    (["--generations", "-1"], "--generations must be >= 0, got -1"),
    (["--fresh-episodes", "0"], "--fresh-episodes must be >= 1, got 0"),
    (["--disturbance-bounds", "4,2"], "--disturbance-bounds must be increasing distinct numbers"),
    (["--disturbance-bounds", "-1"], "--disturbance-bounds must be increasing distinct numbers in [0, inf)"),
    (["--disturbance-bounds", "a,b"], "argument --disturbance-bounds: must be comma-separated numbers"),
    (["--plant-boxes", "0.5,1.0"], "--plant-boxes must be increasing distinct numbers in [0, 1)"),
    (["--family", "wavelets"], "--family must be one of sines, steps, module:attr or path/to/file.py:attr, "
                               "got 'wavelets'"),
    (["--search-seed", "-3"], "--search-seed must be >= 0, got -3"),
    (["--sweeps", "worst-disturbanc"], "unknown --sweeps value 'worst-disturbanc'"),
])
def test_bad_search_flags_exit_2_in_one_line_naming_the_flag(args, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        load_script().parse_args(["--sweeps", "worst-disturbance", *args])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and "robustness.py: error:" in err[-1]


def test_the_searches_take_their_documented_budgets():
    args = load_script().parse_args(["--sweeps", "worst-plant"])
    assert (args.population, args.generations, args.disturbance_bounds, args.plant_boxes) == (12, 5, (0.4, 4.0),
                                                                                              (0.2, 0.4))
    quick = load_script().parse_args(["--sweeps", "worst-plant", "--quick"])
    assert (quick.population, quick.generations) == (4, 1)
    assert "worst-plant" not in load_script().parse_args([]).sweeps  # the default run is the grids'


def test_a_users_family_and_policy_run_through_the_command_with_the_figures(tmp_path, capsys):
    """A chirp family and a PD law, each from a file of the user's, beside a shipped checkpoint."""
    from test_policy_spec import PD_MODULE
    from test_worstcase import CHIRP_MODULE

    (tmp_path / "chirp.py").write_text(CHIRP_MODULE)
    (tmp_path / "mypd.py").write_text(PD_MODULE)
    out = tmp_path / "out"
    assert load_script().main(["--quick", "--sweeps", "worst-disturbance", "--tasks", "stabilise", "--episodes", "2",
                               "--policies", f"smc,ppo-seed0,mypd={tmp_path / 'mypd.py'}:make_pd",
                               "--family", f"{tmp_path / 'chirp.py'}:Chirp", "--disturbance-bounds", "0.4",
                               "--out", str(out)]) == 0
    capsys.readouterr()
    with open(out / "worst_case.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["policy"] for r in rows] == ["smc", "ppo-seed0", "mypd"]
    assert {r["family"] for r in rows} == {f"{(tmp_path / 'chirp.py').resolve()}:Chirp"}
    assert all(r["candidates"] == str(1 + 4) for r in rows)  # the chirp's one anchor, one quick generation of 4
    for name in ("worst_disturbance_stabilise.png", "worst_breaking_points.png"):
        assert (out / "figures" / name).stat().st_size > 10_000, name


def test_a_family_that_cannot_load_exits_2_before_any_job(tmp_path, capsys):
    (tmp_path / "broken.py").write_text("raise RuntimeError('no such signal')\n")
    with pytest.raises(SystemExit) as exit_info:
        load_script().parse_args(["--sweeps", "worst-disturbance", "--family", f"{tmp_path / 'broken.py'}:Chirp"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--family: family" in err and "raised RuntimeError: no such signal" in err
