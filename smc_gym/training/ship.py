"""Train the shipped checkpoints: every (algorithm, task, seed) into ``smc_gym/pretrained/``.

Usage::

    python train/ship.py                          # all runs not yet done, two at a time
    python train/ship.py --algos sac --jobs 1     # only SAC, one at a time
    python train/ship.py --dry-run                # print the commands

Each run is one documented command, ``python train/train.py --algo A --task T
--seed K --out smc_gym/pretrained/A/T/seedK --no-progress --no-plot`` (one
torch thread), started as its own process; ``--jobs`` run side by side. The
code that runs is this file's checkout; the folders are written into
``--into`` (default: the same checkout), so a queue can run from a frozen copy
of the code while the checkout it fills is being edited. After
a run the queue checks it on the held-out seeds (``python
train/check_horizon.py FOLDER --write``: ``horizon_check.yaml``), writes
``timing.yaml`` (the command's wall time and how many runs shared the machine)
and removes the run's ``checkpoints/`` (never shipped). A run whose folder
already holds ``horizon_check.yaml`` is skipped, so the queue can be started
again after a stop; a folder that has ``model.zip`` but no check (a run
finished before this queue existed, e.g. the PPO seed-0 runs) is only checked.
A seed that fails the check is reported in the summary, never retrained with
another seed. Logs: ``--log-dir/<algo>-<task>-seed<k>.log`` and
``--log-dir/queue.log`` (one line per finished step).
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from smc_gym.extras import require

with require("rl", "smc_gym.training.ship"):
    import yaml

from smc_gym.checkpoints import MODEL_FILE, seed_folder
from smc_gym.io import atomic_write_text

# The folder holding this smc_gym package: the workers import the same code from there (on
# PYTHONPATH, with python -P so that the current folder, --into, does not come first).
PACKAGE_PARENT = Path(__file__).resolve().parents[2]
PRETRAINED = Path("smc_gym") / "pretrained"
TASK_ORDER = ("stabilise", "track", "square")
SEEDS = (0, 1, 2)
# The uncertain algorithm first; domain randomisation, the positions-only policy and the adversarial one last.
ALGO_ORDER = ("sac", "ppo", "ppo-dr", "ppo-pos", "ppo-rarl")


@dataclass(frozen=True)
class Job:
    algo: str
    task: str
    seed: int

    @property
    def folder(self) -> Path:
        return seed_folder(PRETRAINED, self.algo, self.task, self.seed)

    @property
    def name(self) -> str:
        return f"{self.algo}-{self.task}-seed{self.seed}"

    def train_command(self) -> list[str]:
        return ["python", "train/train.py", "--algo", self.algo, "--task", self.task, "--seed", str(self.seed),
                "--out", str(self.folder), "--no-progress", "--no-plot"]

    def check_command(self) -> list[str]:
        return ["python", "train/check_horizon.py", str(self.folder), "--write"]


def jobs(algos: tuple[str, ...]) -> list[Job]:
    """All shipped runs of ``algos``, in queue order (algorithm, then seed, then task)."""
    return [Job(a, t, s) for a in ALGO_ORDER if a in algos for s in SEEDS for t in TASK_ORDER]


class Log:
    """``queue.log``: one timestamped line per event, safe from several threads."""

    def __init__(self, path: Path) -> None:
        self.path, self.lock = path, threading.Lock()

    def __call__(self, message: str) -> None:
        line = f"{time.strftime('%Y-%m-%d %H:%M:%S')} {message}"
        with self.lock, self.path.open("a") as f:
            f.write(line + "\n")
        print(line, flush=True)


def run_job(job: Job, into: Path, log_dir: Path, log: Log, concurrent: int) -> str:
    """Train (unless already trained) and check one job; returns its summary line."""
    folder = into / job.folder
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(PACKAGE_PARENT)}
    with (log_dir / f"{job.name}.log").open("a") as out:
        if not (folder / MODEL_FILE).is_file():
            log(f"start {job.name}: {shlex.join(job.train_command())}")
            start = time.perf_counter()
            code = subprocess.run([sys.executable, "-P", "-m", "smc_gym.training.train", *job.train_command()[2:]],
                                  cwd=into, env=env, stdout=out, stderr=subprocess.STDOUT).returncode
            wall = time.perf_counter() - start
            if code != 0:
                log(f"FAILED {job.name}: train.py exit status {code} after {wall:.0f} s")
                return f"{job.name}: training failed (exit {code})"
            atomic_write_text(folder / "timing.yaml", "# Wall time of the training command, measured by "
                              "train/ship.py.\n" + yaml.safe_dump(
                                  {"command": shlex.join(job.train_command()), "command_wall_seconds": round(wall, 1),
                                   "runs_side_by_side": concurrent, "torch_threads": 1,
                                   # Other jobs on the machine stretch a run: the load when it ended.
                                   "load_average_1_5_15_min": [round(x, 2) for x in os.getloadavg()],
                                   "finished": time.strftime("%Y-%m-%d %H:%M:%S")}, sort_keys=False))
            log(f"trained {job.name} in {wall:.0f} s")
        code = subprocess.run([sys.executable, "-P", "-m", "smc_gym.training.check_horizon", *job.check_command()[2:]],
                              cwd=into, env=env, stdout=out, stderr=subprocess.STDOUT).returncode
    shutil.rmtree(folder / "checkpoints", ignore_errors=True)
    if code != 0:
        log(f"FAILED {job.name}: check_horizon.py exit status {code}")
        return f"{job.name}: check failed (exit {code})"
    check = yaml.safe_load((folder / "horizon_check.yaml").read_text())
    verdict = "passed" if check["passed"] else "FAILED the 95 % check"
    line = f"{job.name}: {check['reached_horizon']}/{check['episodes']} held-out seeds {check['seeds']} ({verdict})"
    log(f"checked {line}")
    return line


def main(argv: list[str] | None = None) -> int:
    """Command line; exit 2 with one line on bad arguments."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--algos", nargs="+", choices=ALGO_ORDER, default=list(ALGO_ORDER))
    p.add_argument("--jobs", type=int, default=2, help="runs side by side (default 2)")
    p.add_argument("--into", type=Path, default=Path("."), help="checkout that receives smc_gym/pretrained/... "
                   "(default: the current folder)")
    p.add_argument("--log-dir", type=Path, default=Path("runs") / "ship-logs")
    p.add_argument("--dry-run", action="store_true", help="print the commands and exit")
    args = p.parse_args(argv)
    if args.jobs < 1:
        print(f"ship.py: error: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    into = args.into.resolve()
    if not (into / PRETRAINED).is_dir():
        print(f"ship.py: error: --into {args.into}: no {PRETRAINED} folder there", file=sys.stderr)
        return 2
    todo = [j for j in jobs(tuple(args.algos)) if not (into / j.folder / "horizon_check.yaml").is_file()]
    if args.dry_run:
        for job in todo:
            print(shlex.join(job.train_command()) if not (into / job.folder / MODEL_FILE).is_file()
                  else f"(trained) {shlex.join(job.check_command())}")
        return 0
    try:
        args.log_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        print(f"ship.py: error: --log-dir {args.log_dir}: cannot create it ({e.strerror})", file=sys.stderr)
        return 2
    log = Log(args.log_dir / "queue.log")
    log(f"queue of {len(todo)} jobs, {args.jobs} at a time")
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        lines = list(pool.map(lambda j: run_job(j, into, args.log_dir, log, args.jobs), todo))
    log("summary:\n" + "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
