"""Resumable long runs, end to end: a real ``smc-gym evaluate`` / ``smc-gym robustness`` process is
killed (SIGKILL, or Ctrl-C's SIGINT to its process group) once some of its jobs have finished, then
run again with ``--resume``. The resumed run says how many jobs it reuses and how many remain, runs
only those (the kept results' files are not rewritten), and writes files byte-identical to a run that
was never stopped: on the local backend and on Ray (the session's runtime, ``ray_runtime``, joined
through RAY_ADDRESS), and across the two.

Every run of a comparison runs in its own folder with the same relative ``--out``, so that even the
"Regenerate:" line of the Markdown files is the same.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smc_gym.compute import read_compute_csv

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
OUT = "res"
RESUMING = re.compile(r"^Resuming from (\S+): (\d+) of (\d+) jobs kept \(reused\), (\d+) to run$", re.M)

# Three tasks' cells and two thesis runs, one after the other (--jobs 1): 5 jobs of about a second.
EVALUATE = ["evaluate", "--tasks", "stabilise,track,square", "--policies", "smc,lqr,sac", "--scenarios",
            "none,nominal", "--episodes", "4", "--no-figures", "--jobs", "1", "--out", OUT]
# One sweep's two policies and the region of attraction's four blocks: 6 jobs, with the figures.
ROBUSTNESS = ["robustness", "--quick", "--sweeps", "sine-amplitude,roa", "--tasks", "stabilise", "--policies",
              "smc,lqr", "--episodes", "4", "--out", OUT]


def command(args: list[str], cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.run([sys.executable, "-m", "smc_gym.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def store_of(cwd: Path, name: str) -> Path:
    return cwd / OUT / ".jobs" / name


def entries(store: Path) -> dict[str, tuple[int, int]]:
    """The kept results: file name -> (inode, modification time), what a rewrite would change."""
    if not store.is_dir():
        return {}
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in store.glob("*.npz") if not p.name.startswith(".")}


def stop_midway(args: list[str], cwd: Path, sig: int, env: dict | None = None) -> tuple[int, str]:
    """Start the command in its own process group, wait until it has kept a first finished job, send
    ``sig`` to the whole group (the workers too, as a terminal's Ctrl-C does); its status and stderr."""
    cwd.mkdir(parents=True, exist_ok=True)
    log = cwd / "stderr.txt"
    with open(log, "w") as stderr:
        # SIGINT's default action restored in the child: a shell's background job (`cmd &`) starts with
        # SIGINT ignored, which the command would inherit and never see the signal.
        proc = subprocess.Popen([sys.executable, "-m", "smc_gym.cli", *args], cwd=cwd, env=env,
                                stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    store = store_of(cwd, args[0])
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and not entries(store):
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be stopped: " + log.read_text()
    os.killpg(proc.pid, sig)
    proc.wait(timeout=120)
    return proc.returncode, log.read_text()


def outputs(cwd: Path) -> dict[str, bytes]:
    """Every file the run wrote under --out (the job store aside): relative path -> bytes. compute.csv
    (the policies' measured compute per step, smc_gym/compute.py) is outside the byte-identical
    contract (and compute.md, its table): a timing is not a function of the seeds; it is checked to exist,
    with its rows."""
    root = cwd / OUT
    files = {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*"))
             if p.is_file() and ".jobs" not in p.relative_to(root).parts}
    if "compute.csv" in files:
        rows = read_compute_csv(files.pop("compute.csv"))
        assert rows and all(row["calls"] > 0 and row["compute_us_median"] > 0 for row in rows), rows
        assert "| policy |" in files.pop("compute.md").read_text()
    return {name: p.read_bytes() for name, p in files.items()}


def resume_and_check(args: list[str], full: Path, stopped: Path, env: dict | None = None) -> None:
    """Resume the stopped run: its line names the kept jobs and the rest, the kept files are not
    rewritten, the store ends with the uninterrupted run's keys, and every output is byte-identical."""
    total = entries(store_of(full, args[0]))
    kept = entries(store_of(stopped, args[0]))
    assert 1 <= len(kept) < len(total), (len(kept), len(total))  # stopped midway, not before or after
    result = command([*args, "--resume"], stopped, env)
    assert result.returncode == 0, result.stderr
    (line,) = RESUMING.findall(result.stdout)
    assert line == (f"{OUT}/.jobs/{args[0]}", str(len(kept)), str(len(total)), str(len(total) - len(kept)))
    after = entries(store_of(stopped, args[0]))
    assert {name: after[name] for name in kept} == kept  # reused, not run and written again
    assert set(after) == set(total)  # the same keys as the uninterrupted run's, in another folder and process
    expected = outputs(full)
    assert len(expected) >= 2 and outputs(stopped) == expected


def test_an_evaluation_killed_midway_resumes_to_the_same_files(tmp_path):
    full = command(EVALUATE, tmp_path / "full")
    assert full.returncode == 0, full.stderr
    assert "Resuming" not in full.stdout
    status, _ = stop_midway(EVALUATE, tmp_path / "killed", signal.SIGKILL)
    assert status == -signal.SIGKILL
    resume_and_check(EVALUATE, tmp_path / "full", tmp_path / "killed")


def test_a_robustness_run_stopped_by_ctrl_c_resumes_to_the_same_files_and_other_flags_reuse_nothing(tmp_path):
    """Two local workers; the figures and roa.npz are compared byte for byte too. A run with another
    --seed reuses nothing; a run without --resume reuses nothing and writes the same files."""
    args = [*ROBUSTNESS, "--jobs", "2"]
    assert command(args, tmp_path / "full").returncode == 0
    status, err = stop_midway(args, tmp_path / "stopped", signal.SIGINT)
    assert status == 130, err
    kept = len(entries(store_of(tmp_path / "stopped", "robustness")))
    assert err.strip().splitlines()[-1].endswith(
        f"; {kept} finished jobs kept in {OUT}/.jobs/robustness: the same command with --resume continues"), err
    resume_and_check(args, tmp_path / "full", tmp_path / "stopped")

    expected = outputs(tmp_path / "full")
    total = len(entries(store_of(tmp_path / "full", "robustness")))
    other = command([*args, "--seed", "6000", "--resume", "--no-figures"], tmp_path / "stopped")
    assert RESUMING.findall(other.stdout) == [(f"{OUT}/.jobs/robustness", "0", str(total), str(total))]
    fresh = command(args, tmp_path / "full")
    assert f"starting afresh: the {total} job results kept in {OUT}/.jobs/robustness are not reused" in fresh.stdout
    assert "Resuming" not in fresh.stdout and outputs(tmp_path / "full") == expected


def test_a_ray_run_whose_driver_is_killed_resumes_on_ray_or_locally_to_the_same_files(tmp_path, ray_runtime):
    """The driver (the head's process that keeps the results) killed outright, as a lost head node
    would lose it; the cluster's workers are Ray's. Resumed on Ray: byte-identical to an uninterrupted
    Ray run. Resumed on the local backend from the same kept results: the same tables."""
    env = dict(os.environ, RAY_ADDRESS=ray_runtime.get_runtime_context().gcs_address)
    args = [*ROBUSTNESS, "--backend", "ray", "--no-figures"]
    assert command(args, tmp_path / "full", env).returncode == 0
    status, _ = stop_midway(args, tmp_path / "killed", signal.SIGKILL, env)
    assert status == -signal.SIGKILL
    shutil.copytree(tmp_path / "killed", tmp_path / "local")
    resume_and_check(args, tmp_path / "full", tmp_path / "killed", env)

    kept = len(entries(store_of(tmp_path / "local", "robustness")))
    total = len(entries(store_of(tmp_path / "full", "robustness")))
    result = command([*ROBUSTNESS, "--backend", "local", "--jobs", "1", "--no-figures", "--resume"], tmp_path / "local")
    assert result.returncode == 0, result.stderr
    assert RESUMING.findall(result.stdout) == [(f"{OUT}/.jobs/robustness", str(kept), str(total), str(total - kept))]
    for table in ("robustness.csv", "breaking_points.csv", "roa_area.csv", "roa.npz"):
        assert (tmp_path / "local" / OUT / table).read_bytes() == (tmp_path / "full" / OUT / table).read_bytes()
