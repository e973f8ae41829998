"""The benchmark command runs (quick mode) and prints every row; speeds are not asserted."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numba
import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "run.py"

ROWS = [
    "single env vs CartPole-v1",
    "vector 1 envs vs CartPoleVectorEnv", "vector 1 envs vs SyncVectorEnv(ours)",
    "vector 16 envs vs CartPoleVectorEnv",
    "vector 64 envs vs CartPoleVectorEnv", "vector 64 envs vs SyncVectorEnv(ours)",
    "vector 1024 envs vs CartPoleVectorEnv", "vector 1024 envs vs SyncVectorEnv(ours)",
    "vector 1024 envs one thread vs CartPoleVectorEnv",
    "vector 4096 envs vs CartPoleVectorEnv", "vector 4096 envs one thread vs CartPoleVectorEnv",
    f"numba {numba.config.NUMBA_NUM_THREADS} threads vs one thread, libm loop",
    "kernel first run vs cached run",
    "ASMC predict 1 envs vs native env step",
    "ASMC predict 1024 envs vs native env step",
    "ASMC compiled law 80 envs vs numpy law", "ASMC compiled law 1000 envs vs numpy law",
    "STA compiled law 1000 envs vs numpy law", "NTSMC compiled law 1000 envs vs numpy law",
    "ASMC-Levant predict 1000 envs vs ASMC", "LQG predict 1000 envs vs LQR",
    "LMPC predict 1000 envs vs LQR predict", "LMPC predict 1000 envs vs 100 us budget",
    "NMPC predict 4 envs vs LMPC predict",
    "evaluation harness vector vs lockstep backend",
    "robustness sweep one batch vs one run per level",
    "robustness sweep summaries vs full record",
    "PPO predict 700 obs direct vs SB3 predict",
    "worst-case search vs bare vector env",
    "PPO 16 envs native vs DummyVecEnv",
    "PPO 16 envs native vs PPO on Pendulum-v1",
    "PPO 16 envs rollouts native vs DummyVecEnv",
]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)


def test_quick_run_prints_every_row_with_a_ratio(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    result = _run("--quick", "--profile", "--out", str(out))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    for label in ROWS:
        matching = [line for line in lines if line.startswith(label + " ")]
        assert len(matching) == 1, label
        ratio = re.search(r"\s(\d+\.\d+(?:e[-+]\d+)?)x", matching[0])
        assert ratio is not None and float(ratio.group(1)) > 0, matching[0]
    assert "Model name" not in result.stdout and "cores" in lines[0]  # the machine line
    assert "not judged" in result.stdout and "MISSED" not in result.stdout  # quick runs judge no target
    profile = [line for line in lines if line.startswith("profile: ")]
    assert any("kernel" in line and "glue" in line for line in profile)
    assert sum("PPO 16 envs" in line and "update" in line for line in profile) == 2
    payload = json.loads(out.read_text())
    assert [row["label"] for row in payload["rows"]] == ROWS
    targets = {row["label"]: row["target"] for row in payload["rows"] if row["target"] is not None}
    assert targets == {"single env vs CartPole-v1": 1.0, "vector 1024 envs vs CartPoleVectorEnv": 1.0,
                       "vector 4096 envs vs CartPoleVectorEnv": 1.0, "vector 1024 envs vs SyncVectorEnv(ours)": 20.0,
                       "PPO 16 envs rollouts native vs DummyVecEnv": 1.5,
                       "LMPC predict 1000 envs vs 100 us budget": 1.0}
    rates = {row["label"]: row["rate_target"] for row in payload["rows"] if row["rate_target"] is not None}
    assert rates == {"worst-case search vs bare vector env": 1e6}
    assert payload["profile"] == profile
    assert not list(tmp_path.glob("*.tmp"))  # written atomically, no temp file left


def test_bad_arguments_exit_2_with_a_reason(tmp_path: Path) -> None:
    result = _run("--rounds", "0")
    assert result.returncode == 2 and "--rounds" in result.stderr
    result = _run("--out", str(tmp_path / "missing" / "x.json"))
    assert result.returncode == 2 and "does not exist" in result.stderr
    result = _run("--no-such-flag")
    assert result.returncode == 2


def test_only_runs_the_benchmarks_it_names() -> None:
    result = _run("--quick", "--only", "worst-case search")
    assert result.returncode == 0, result.stderr
    rows = [line for line in result.stdout.splitlines() if " env-steps/s " in line or " episodes/s " in line]
    assert [line.split("  ")[0] for line in rows] == ["worst-case search vs bare vector env"]
    refused = _run("--only", "worst-case search,nope")
    assert refused.returncode == 2 and "--only must name benchmarks of" in refused.stderr and "'nope'" in refused.stderr
