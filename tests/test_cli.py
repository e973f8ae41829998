"""The ``smc-gym`` command (smc_gym/cli.py): its entry point, its commands' flags (the same as the
repository scripts', which are thin wrappers on the same modules), bad commands, and one real run."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from smc_gym import cli

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("torch", "stable_baselines3", "matplotlib", "ray", "numba")

# command -> (the repository script that runs the same module, a flag only that command has)
SCRIPTS = {
    "evaluate": ("baselines/evaluate.py", "--scenarios"),
    "robustness": ("baselines/robustness.py", "--sweeps"),
    "train": ("train/train.py", "--resume"),
    "benchmark": ("benchmarks/run.py", "--profile"),
    "animate": ("baselines/animate.py", "--panel-width"),
    "report": ("baselines/report.py", "--from-evaluation"),
    "check-horizon": ("train/check_horizon.py", "--write"),
    "learning-curve": ("train/learning_curve.py", "--root"),
}


def _flags(help_text: str) -> set[str]:
    return set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", help_text))


def test_the_console_script_entry_resolves_to_cli_main():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"smc-gym": "smc_gym.cli:main"}
    entry = importlib.metadata.EntryPoint(name="smc-gym", value=scripts["smc-gym"], group="console_scripts")
    assert entry.load() is cli.main


def test_help_lists_every_command_and_loads_no_heavy_module():
    code = ("import sys; from smc_gym.cli import main; rc = main(['--help']); "
            f"print([m for m in {HEAVY!r} if m in sys.modules]); sys.exit(rc)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    *text, heavy = result.stdout.strip().splitlines()
    assert heavy == "[]", "smc-gym --help must not import the commands' dependencies"
    listed = [line.split()[0] for line in text if line.startswith("  ") and not line.lstrip().startswith("-")]
    assert listed == list(SCRIPTS) == list(cli.COMMANDS)
    for command, (script, _) in SCRIPTS.items():
        assert f"python {script}" in "\n".join(text), command


@pytest.mark.slow
@pytest.mark.parametrize("command", list(SCRIPTS))
def test_each_command_help_shows_the_scripts_own_flags(command, capsys, tmp_path):
    script, own_flag = SCRIPTS[command]
    with pytest.raises(SystemExit) as exit_info:
        cli.main([command, "--help"])
    assert exit_info.value.code == 0
    ours = _flags(capsys.readouterr().out)
    assert own_flag in ours and "--help" in ours
    # The documented script, started by path from another folder, has exactly the same flags.
    result = subprocess.run([sys.executable, str(ROOT / script), "--help"], capture_output=True, text=True,
                            timeout=120, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert _flags(result.stdout) == ours


@pytest.mark.parametrize("argv, message", [
    (["frobnicate"], "smc-gym: error: unknown command 'frobnicate' (choose from evaluate, robustness, train,"),
    ([], "smc-gym: error: a command is required (one of evaluate, robustness, train,"),
])
def test_a_bad_or_missing_command_exits_2_with_a_message(argv, message):
    result = subprocess.run([sys.executable, "-m", "smc_gym.cli", *argv], capture_output=True, text=True,
                            timeout=60, cwd=ROOT)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith(message), result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


def test_a_commands_bad_flag_exits_2_naming_it(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["evaluate", "--episodes", "0"])
    assert exit_info.value.code == 2
    assert "--episodes must be >= 1, got 0" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["evaluate", "--tasks", "trak"], "unknown --tasks value 'trak' (did you mean 'track'?)"),
    (["evaluate", "--policies", "smc,mypo"], "unknown --policies value 'mypo'"),
    (["evaluate", "--policies", "smc,lqr", "--reference", "asmc"],
     "unknown --reference value 'asmc' (did you mean 'smc'?); allowed: smc, lqr"),
    (["robustness", "--tasks", "balance"], "--tasks: 'balance' is not swept: it is chapter II's pendulum-only task"),
    (["robustness", "--jobs", "0"], "--jobs must be >= 1"),
    (["animate", "--fps", "0"], "--fps must be a positive number"),
    (["benchmark", "--rounds", "0"], "--rounds must be >= 1"),
    (["check-horizon", "/nonexistent/folder"], "lacks model.zip"),
    (["learning-curve"], "give a FOLDER or --task"),
    (["train", "--algo", "ppo"], "the following arguments are required: --task"),
])
def test_every_commands_error_names_the_command_as_typed(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no models/ here
    try:
        code = cli.main(argv)
    except SystemExit as exit_info:
        code = exit_info.code
    assert code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith(f"smc-gym {argv[0]}: error: ") and message in last, last
    assert ".py" not in last.split(":")[0]


def test_evaluate_writes_its_csv_with_the_returns_of_the_episodes_played_by_hand(tmp_path, monkeypatch):
    """`smc-gym evaluate ... --out tmp` from a fresh folder writes tmp/summary.csv there; its LQR return is the
    mean of the two seeded episodes (reset seeds 1000, 1001) stepped here through the plain env."""
    from smc_gym.controllers import BASELINES
    from smc_gym.evaluation import make_env
    from smc_gym.tables import read_summary_csv

    monkeypatch.chdir(tmp_path)
    code = cli.main(["evaluate", "--tasks", "stabilise", "--policies", "lqr", "--scenarios", "none",
                     "--episodes", "2", "--no-figures", "--out", "tmp", "--jobs", "1"])
    assert code == 0
    (row,) = read_summary_csv(tmp_path / "tmp" / "summary.csv")
    assert (row["policy"], row["task"], row["scenario"], row["episodes"], row["seed"]) == (
        "lqr", "stabilise", "none", 2, 1000)
    returns = []
    for seed in (1000, 1001):
        env = make_env("stabilise", "none")
        policy = BASELINES["lqr"](env)
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.predict(obs)[0])
            total, done = total + reward, terminated or truncated
        returns.append(total)
    assert row["return_mean"] == pytest.approx(np.mean(returns), rel=1e-6)
