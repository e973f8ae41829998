"""The ``smc-gym`` command: one entry point, a subcommand per job.

    smc-gym --help                      # the commands
    smc-gym evaluate --help             # a command's own flags (those of python baselines/evaluate.py)
    smc-gym evaluate --tasks stabilise --policies lqr --scenarios none --episodes 2 --no-figures --out tmp
    smc-gym train --algo sac --task square --seed 0

Each command is the ``main(argv)`` of a module of the package, the same code
the repository's scripts (``baselines/*.py``, ``train/*.py``,
``benchmarks/run.py``) run, so a command takes the same flags, has the same
defaults (output folders relative to the current folder) and exits with the
same status (130 after Ctrl-C, with one line). Its messages start with the
command as typed (``smc-gym evaluate: error: ...``). Only the chosen command's
module is imported: ``smc-gym --help`` loads neither torch nor matplotlib.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

PROG = "smc-gym"

# command -> (module with main(argv) -> int, one-line summary, the repository script it equals)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "evaluate": ("smc_gym.commands.evaluate", "every controller on the same seeded episodes of every task and "
                 "scenario: summary.csv, summary.md, figures", "baselines/evaluate.py"),
    "robustness": ("smc_gym.commands.robustness", "success rates over swept disturbance amplitudes and plant "
                   "mismatch", "baselines/robustness.py"),
    "train": ("smc_gym.training.train", "train an SB3 agent (--algo ppo|sac|ppo-dr) on one task",
              "train/train.py"),
    "benchmark": ("smc_gym.commands.benchmark", "throughput ratios against peers measured in the same run",
                  "benchmarks/run.py"),
    "animate": ("smc_gym.commands.animate", "side-by-side GIF of controllers on one seeded episode",
                "baselines/animate.py"),
    "report": ("smc_gym.commands.report", "one self-contained HTML file: results, paired differences, breaking "
               "points, sweeps, region of attraction, an animation", "baselines/report.py"),
    "check-horizon": ("smc_gym.training.check_horizon", "held-out horizon check of a checkpoint folder",
                      "train/check_horizon.py"),
    "learning-curve": ("smc_gym.training.learning_curve", "learning-curve figures with the baselines on the same "
                       "episodes", "train/learning_curve.py"),
}


def usage() -> str:
    """The text of ``smc-gym --help``."""
    width = max(map(len, COMMANDS))
    lines = [f"usage: {PROG} <command> [flags]   ({PROG} <command> --help: the command's flags)", "",
             "Cart-pendulum environments, sliding-mode controllers and RL agents: the project's jobs.", "",
             "commands:"]
    lines += [f"  {name:<{width}}  {summary} (= python {script})" for name, (_, summary, script) in COMMANDS.items()]
    lines += ["", "options:", "  -h, --help     show this message and exit", "  --version      show the version"]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``smc-gym <command> [flags]``; returns the command's exit status (2 on a bad command line)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print(usage(), file=sys.stderr)
        print(f"{PROG}: error: a command is required (one of {', '.join(COMMANDS)})", file=sys.stderr)
        return 2
    command, rest = argv[0], argv[1:]
    if command in ("-h", "--help"):
        print(usage())
        return 0
    if command == "--version":
        from smc_gym import __version__

        print(f"{PROG} {__version__}")
        return 0
    if command not in COMMANDS:
        print(f"{PROG}: error: unknown command {command!r} (choose from {', '.join(COMMANDS)})", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[command][0])
    # The command as typed names its messages (smc-gym evaluate: error: ...), not the script's file.
    return module.main(rest, prog=f"{PROG} {command}")


if __name__ == "__main__":
    sys.exit(main())
