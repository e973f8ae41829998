"""End-to-end runs of the command-line scripts.

baselines/evaluate.py: a tiny configuration writes one CSV row per policy x
task x scenario, the Markdown table and PNGs that load as images; bad flags and
a missing checkpoint, a missing models folder and an unwritable output folder
exit 2 with a one-line message before any work; a write interrupted
midway leaves no partial file under the final name; the CSV is byte-identical
for local with 1 and 2 workers and Ray, and across runs; a failing cell exits 1
naming it and leaves the earlier results.
"""

import csv
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from smc_gym.controllers import DEFAULT_BASELINES

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
EVALUATE = REPO / "baselines" / "evaluate.py"


def run_evaluate(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, str(EVALUATE), *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300, env=env)


def load_evaluate():
    return importlib.import_module("smc_gym.commands.evaluate")


def test_evaluate_end_to_end(tmp_path):
    from matplotlib.image import imread

    out = tmp_path / "res"
    (tmp_path / "no-models").mkdir()  # a models folder without checkpoints: no ppo rows
    result = run_evaluate("--tasks", "stabilise,square", "--policies", "smc,asmc,lqr", "--scenarios",
                          "nominal,mismatch", "--episodes", "2", "--seed", "1000", "--out", str(out),
                          "--models", str(tmp_path / "no-models"), "--jobs", "1")
    assert result.returncode == 0, result.stderr
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    keys = sorted((r["policy"], r["task"], r["scenario"]) for r in rows)
    assert keys == sorted((p, t, s) for p in ("smc", "asmc", "lqr") for t in ("stabilise", "square")
                          for s in ("nominal", "mismatch"))
    assert {r["episodes"] for r in rows} == {"2"} and {r["seed"] for r in rows} == {"1000"}
    assert all(0.0 <= float(r["success_mean"]) <= 1.0 for r in rows)
    full = (out / "summary.md").read_text().split("## All runs")[1]
    assert full.count("\n| ") == 1 + len(rows)  # header + one line per row
    with open(out / "paired.csv", newline="") as f:
        paired = list(csv.DictReader(f))
    assert {(r["task"], r["scenario"], r["policy"], r["reference"]) for r in paired} == {
        (t, s, p, "asmc") for p in ("smc", "lqr") for t in ("stabilise", "square") for s in ("nominal", "mismatch")}
    assert "paired differences against asmc" in result.stdout
    pngs = sorted((out / "figures").glob("*.png"))
    names = {p.name for p in pngs}
    assert {"thesis_stabilise_states.png", "thesis_stabilise_phase.png", "thesis_square_fixed_vs_adaptive.png",
            "overlay_square_nominal.png", "metrics_stabilise.png", "metrics_square.png"} <= names
    for png in pngs:
        image = imread(png)
        assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100 and image.std() > 0.01, png
    # two overviews, a row per policy each (cart error, compute per step), not every table
    assert "elapsed" in result.stdout and "Compute per control step" in result.stdout
    assert len(result.stdout.splitlines()) < 30
    figures = out / "figures"
    assert f"Open first: {figures / 'overlay_square_nominal.png'} and {figures / 'metrics_square.png'}" in result.stdout
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]


@pytest.mark.parametrize("args, message", [
    (["--tasks", "swing-up"], "unknown --tasks value 'swing-up'; allowed: stabilise, track, square, balance"),
    (["--scenarios", "nominal,windy"], "unknown --scenarios value 'windy'"),
    (["--policies", "smc,mpc"], "unknown --policies value 'mpc'"),
    (["--episodes", "0"], "--episodes must be >= 1, got 0"),
    (["--seed", "-3"], "--seed must be >= 0, got -3"),
    (["--episodes", "two"], "invalid int value: 'two'"),
    (["--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["--policies", "smc,td3"], "unknown --policies value 'td3'"),
    (["--backend", "dask"], "argument --backend: invalid choice: 'dask'"),
    (["--address", "auto"], "--address needs --backend ray, got --backend local"),
    (["--backend", "local", "--address", "10.0.0.1:6379"], "--address needs --backend ray"),
    (["--backend", "ray", "--address", ""], "--address must name a cluster"),
    (["--jobs", "0"], "--jobs must be >= 1, got 0"),
])
def test_bad_flags_exit_2_with_a_message(args, message, capsys):
    evaluate = load_evaluate()
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err.strip().splitlines()[-1]


def test_missing_checkpoint_exits_2_in_a_subprocess(tmp_path):
    result = run_evaluate("--tasks", "track", "--policies", "smc,ppo", "--models", str(tmp_path),
                          "--no-shipped", "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "ppo is the package's checkpoint, which --no-shipped leaves out" in lines[0], \
        result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, message", [
    (["--out", "/proc/nope"], "--out /proc/nope cannot be written to"),
    (["--models", "/nonexistent"], "--models /nonexistent is not a folder"),
])
def test_bad_paths_exit_2_before_any_work(tmp_path, args, message):
    """Checked at the start: the run would take minutes before failing (or, for --models, silently drop PPO)."""
    result = run_evaluate(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert "rollouts" not in result.stderr and result.stdout == ""  # no progress bar: no work started
    assert not (tmp_path / "results").exists()


def test_an_output_path_that_is_a_file_exits_2(tmp_path):
    (tmp_path / "taken").write_text("a file")
    result = run_evaluate("--out", str(tmp_path / "taken"), "--tasks", "stabilise", "--episodes", "1")
    assert result.returncode == 2 and "is a file, not a folder" in result.stderr.strip().splitlines()[-1]


TINY = ["--tasks", "stabilise", "--policies", "smc", "--scenarios", "none", "--episodes", "1", "--jobs", "1"]


def test_interrupted_csv_write_leaves_the_old_file(tmp_path, monkeypatch):
    import smc_gym.io
    from smc_gym.tables import summary_columns

    out = tmp_path / "res"
    out.mkdir()
    (out / "summary.csv").write_text("old,complete\n")
    calls = {"n": 0}
    real_writer = smc_gym.io.csv.writer

    class FailingWriter:
        """summary.csv's writer, interrupted at its first row, its header already in the temporary file."""

        def __init__(self, f, **kwargs):
            self.writer, self.summary = real_writer(f, **kwargs), None

        def writerow(self, row):
            if self.summary is None:  # the header tells the file
                self.summary = list(row) == list(summary_columns())
            if self.summary:
                calls["n"] += 1
                if calls["n"] == 2:
                    raise KeyboardInterrupt("interrupted midway")
            return self.writer.writerow(row)

    monkeypatch.setattr(smc_gym.io.csv, "writer", FailingWriter)
    # Ctrl-C midway through the write: the command's one line and status 130, the old file whole.
    assert load_evaluate().main([*TINY, "--out", str(out), "--models", str(tmp_path), "--no-figures"]) == 130
    assert calls["n"] == 2
    assert (out / "summary.csv").read_text() == "old,complete\n"
    # Beside it, only the finished jobs' results that --resume reuses (tests/test_resume.py).
    assert sorted(p.name for p in out.iterdir()) == [".jobs", "summary.csv"]


def test_interrupted_png_write_leaves_no_file(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    out = tmp_path / "res"
    original = Figure.savefig

    def failing_savefig(self, f, *args, **kwargs):
        original(self, f, *args, **kwargs)  # the whole image is in the temporary file ...
        raise OSError("disk full")  # ... then the write fails before the rename

    monkeypatch.setattr(Figure, "savefig", failing_savefig)
    with pytest.raises(OSError, match="disk full"):
        load_evaluate().main([*TINY, "--out", str(out), "--models", str(tmp_path)])
    assert (out / "summary.csv").is_file()  # written before the figures
    assert list((out / "figures").iterdir()) == []


def test_evaluate_loads_a_ppo_checkpoint(tmp_path, capsys):
    """An (untrained) SB3 PPO saved as models/ppo/<task>/seed0/model.zip is found and evaluated as
    'ppo@<models>' (never as the shipped 'ppo') on that task only; its actions are the model's own
    (checked on the recorded first observation)."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from smc_gym.evaluation import compare, make_env
    from smc_gym.tables import read_summary_csv

    models = tmp_path / "models"
    (models / "ppo" / "track" / "seed0").mkdir(parents=True)
    model = PPO("MlpPolicy", make_env("track"), n_steps=64, batch_size=64, seed=0, device="cpu")
    model.save(models / "ppo" / "track" / "seed0" / "model.zip")
    out = tmp_path / "res"
    code = load_evaluate().main(["--tasks", "stabilise,track", "--scenarios", "none", "--episodes", "1",
                                 "--models", str(models), "--no-shipped", "--out", str(out), "--no-figures",
                                 "--jobs", "1"])
    assert code == 0
    rows = read_summary_csv(out / "summary.csv")
    keys = [(r["task"], r["policy"]) for r in rows]
    mine = f"ppo@{models}"
    assert ("track", mine) in keys and ("stabilise", mine) not in keys and ("track", "ppo") not in keys
    assert len(keys) == 2 * len(DEFAULT_BASELINES) + 2  # the baselines, and the pooled row plus its one seed's row
    assert [r["policy"] for r in rows if r["policy"].startswith("ppo")] == [mine, f"ppo/seed0@{models}"]
    assert [r["training_seeds"] for r in rows if r["policy"].startswith("ppo")] == ["0", "0"]

    from smc_gym.checkpoints import load

    policy = load(models / "ppo" / "track" / "seed0")
    r = compare({"ppo": policy}, "track", "none", 1, env_kwargs={"horizon": 0.1})["ppo"]
    expected, _ = model.predict(r.observation[0, 0], deterministic=True)
    assert r.action[0, 0] == pytest.approx(float(np.clip(expected[0], -1, 1)), abs=1e-6)


SMALL = ["--tasks", "stabilise", "--policies", "smc,sac", "--scenarios", "none,nominal", "--episodes", "2",
         "--no-figures"]


def _ray_env(ray_runtime):
    import os

    env = dict(os.environ)
    env["RAY_ADDRESS"] = ray_runtime.get_runtime_context().gcs_address
    return env


def test_the_csv_does_not_depend_on_the_backend_or_the_workers(tmp_path, ray_runtime):
    """local with 1 worker, local with 2 and Ray (the session's runtime, joined through
    RAY_ADDRESS): byte-identical summary.csv (three processes, so also across runs), with sac
    pooled over its seeds."""
    runs = {"local1": ["--jobs", "1"], "local2": ["--jobs", "2"], "ray": ["--backend", "ray"]}
    for name, extra in runs.items():
        env = _ray_env(ray_runtime) if name == "ray" else None
        result = run_evaluate(*SMALL, *extra, "--out", str(tmp_path / name), env=env)
        assert result.returncode == 0, result.stderr
        assert f"(backend {'ray' if name == 'ray' else 'local'})" in result.stdout
    first = (tmp_path / "local1" / "summary.csv").read_bytes()

    def tables(name):  # summary.md below its "Regenerate: <command>" line, which names the flags
        return (tmp_path / name / "summary.md").read_text().split("\n", 3)[3]

    for name in runs:
        assert (tmp_path / name / "summary.csv").read_bytes() == first, name
        assert tables(name) == tables("local1"), name
    with open(tmp_path / "local1" / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    sac = [r for r in rows if r["policy"] == "sac"]
    n_seeds = len(sac[0]["training_seeds"].split(","))
    assert len(sac) == 2 and {r["episodes"] for r in sac} == {str(2 * n_seeds)}
    assert {r["policy"] for r in rows} >= {"smc", "sac", "sac/seed0"}
    assert len(rows) == 2 * (1 + 1 + n_seeds)
    for r in rows:  # every interval holds its value
        assert float(r["rmse_x_mean_low"]) <= float(r["rmse_x_mean"]) <= float(r["rmse_x_mean_high"])
        assert float(r["success_mean_low"]) <= float(r["success_mean"]) <= float(r["success_mean_high"])


def test_a_failing_cell_exits_1_naming_it_and_keeps_earlier_results(tmp_path, broken_checkpoint):
    out = tmp_path / "res"
    out.mkdir()
    (out / "summary.csv").write_text("earlier,results\n")
    models = broken_checkpoint("sac")
    result = run_evaluate("--tasks", "stabilise", "--policies", f"smc,sac@{models}", "--scenarios", "none",
                          "--episodes", "1", "--models", str(models), "--out", str(out), "--jobs", "1")
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith(f"evaluate.py: error: job [task=stabilise scenario=none policies=smc,sac@{models} "
                           "seeds=1000..1000]")
    assert (out / "summary.csv").read_text() == "earlier,results\n" and sorted(p.name for p in out.iterdir()) == [
        "summary.csv"]


def test_a_users_checkpoints_in_models_run_beside_the_shipped_ones_under_their_own_labels(tmp_path):
    """The default output of `smc-gym train`, models/ppo/track/seed0, in the current folder: the run
    keeps every shipped PPO seed as `ppo`, adds the user's as `ppo@models` (here a copy of the shipped
    seed 1, so its numbers are that seed's), runs a folder of any name (`myppo@models`), names
    their folders in its header and `--models models` in its Regenerate line, and warns about a
    folder that is no checkpoint."""
    import shutil

    from smc_gym.checkpoints import SHIPPED_ROOT

    models = tmp_path / "models"
    shutil.copytree(SHIPPED_ROOT / "ppo" / "track" / "seed1", models / "ppo" / "track" / "seed0")
    shutil.copytree(SHIPPED_ROOT / "ppo" / "track" / "seed2", models / "myppo" / "track" / "seed4")
    (models / "ppo" / "track" / "seed7").mkdir()  # a training that has not finished
    result = run_evaluate("--tasks", "track", "--policies", "lqr,ppo,ppo@models,myppo", "--scenarios", "none",
                          "--episodes", "2", "--no-figures", "--jobs", "1", "--out", "res", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    with open(tmp_path / "res" / "summary.csv", newline="") as f:
        rows = {r["policy"]: r for r in csv.DictReader(f)}
    assert list(rows) == ["lqr", "ppo", "ppo/seed0", "ppo/seed1", "ppo/seed2", "ppo@models", "ppo/seed0@models",
                          "myppo@models", "myppo/seed4@models"]
    assert rows["ppo"]["training_seeds"] == "0,1,2" and rows["ppo@models"]["training_seeds"] == "0"
    assert rows["ppo/seed0@models"]["rmse_x_mean"] == rows["ppo/seed1"]["rmse_x_mean"]  # the same network
    assert rows["ppo/seed0@models"]["rmse_x_mean"] != rows["ppo/seed0"]["rmse_x_mean"]  # not the shipped seed 0
    assert rows["myppo/seed4@models"]["rmse_x_mean"] == rows["ppo/seed2"]["rmse_x_mean"]
    md = (tmp_path / "res" / "summary.md").read_text()
    assert "--out res --models models`" in md.split("\n")[2]  # the Regenerate line names the folder used
    assert "`ppo@models`: your checkpoints `models/ppo/<task>/seed<k>/` (not shipped)" in md
    assert f"ppo@models: {Path('models') / 'ppo' / 'track' / 'seed0'}" in result.stdout
    assert f"{Path('models') / 'ppo' / 'track' / 'seed7'} not used: holds no model.zip" in result.stderr


@pytest.mark.parametrize("command", [
    ["evaluate", "--tasks", "square", "--episodes", "20", "--no-figures", "--jobs", "2"],
    ["robustness", "--sweeps", "sine-amplitude,delay", "--tasks", "square", "--no-figures", "--jobs", "2"],
])
def test_ctrl_c_ends_a_command_with_one_line_and_status_130_leaving_earlier_outputs(command, tmp_path):
    """SIGINT to the command's whole process group, as a terminal's Ctrl-C sends it (the workers
    too), once the rollouts run: one line, no traceback, status 130, the earlier file as it was,
    nothing half-written beside it, and no process of the run left."""
    import os
    import signal
    import time

    out = tmp_path / "out"
    out.mkdir()
    earlier = out / ("summary.csv" if command[0] == "evaluate" else "robustness.csv")
    earlier.write_text("earlier,results\n")
    log = tmp_path / "stderr.txt"
    with open(log, "w") as stderr:
        # SIGINT's default action restored in the child: a shell's background job (`cmd &`) starts with
        # SIGINT ignored, which the command would inherit and never see the signal.
        proc = subprocess.Popen([sys.executable, "-m", "smc_gym.cli", *command, "--out", str(out)], cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    kept = out / ".jobs" / command[0]
    # Until a first job's result is kept: the workers have started (a worker still importing torch
    # when the signal comes prints the import's traceback) and run jobs, and more jobs remain.
    while time.monotonic() < deadline and proc.poll() is None and not list(kept.glob("*.npz")):
        time.sleep(0.1)
    assert proc.poll() is None, "the run ended before it could be interrupted: " + log.read_text()
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=120)
    err = log.read_text()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1].startswith(f"smc-gym {command[0]}: interrupted (Ctrl-C)"), err
    assert err.count("interrupted (Ctrl-C)") == 1
    # Beside it, only the finished jobs' results (whole files) that --resume reuses (tests/test_resume.py).
    assert earlier.read_text() == "earlier,results\n" and [p.name for p in out.iterdir() if p.name != ".jobs"] == [
        earlier.name]
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]
    with pytest.raises(ProcessLookupError):  # every worker of the run has ended
        for _ in range(40):
            os.killpg(proc.pid, 0)
            time.sleep(0.25)
