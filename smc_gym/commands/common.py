"""What every command shares: the name its messages start with, its warnings, and Ctrl-C.

A command's ``main(argv=None, prog=None)`` is decorated with :func:`entry_point`:

* ``prog`` is the command as the user typed it, the first word of every message:
  ``smc-gym evaluate`` when :mod:`smc_gym.cli` runs it, the script's name
  (``evaluate.py``) when the repository's script does;
* Ctrl-C (``KeyboardInterrupt``) ends it with one line and exit status
  :data:`INTERRUPTED` (130, the shell's ``128 + SIGINT``) instead of a
  traceback. The commands write every file atomically (:mod:`smc_gym.io`), so
  an interrupted run leaves no half-written file: a file is the earlier run's
  or this run's, whole.
"""

from __future__ import annotations

import functools
import os
import shlex
import sys
from collections.abc import Callable, Collection, Iterable, Sequence

from smc_gym import checkpoints
from smc_gym.tasks import TASKS

INTERRUPTED = 130
"""The exit status of a command stopped by Ctrl-C (``128 + SIGINT``, as a shell reports it)."""

Main = Callable[..., int]


def entry_point(script: str) -> Callable[[Main], Main]:
    """Decorate ``main(argv, prog) -> status`` into the entry point ``main(argv=None, prog=None)``:
    ``prog`` defaults to ``script``; Ctrl-C prints one line naming ``prog`` and returns :data:`INTERRUPTED`."""

    def decorate(main: Main) -> Main:
        @functools.wraps(main)
        def run(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
            prog = prog or script
            try:
                return main(None if argv is None else list(argv), prog)
            except KeyboardInterrupt:
                interrupted(prog)
                return INTERRUPTED

        return run

    return decorate


def interrupted(prog: str) -> None:
    """The one line of a command stopped by Ctrl-C."""
    print(f"\n{prog}: interrupted (Ctrl-C); no file is half-written (each is written whole or not at all)",
          file=sys.stderr)


def warn(prog: str, message: str) -> None:
    """One warning line on stderr, naming the command."""
    print(f"{prog}: warning: {message}", file=sys.stderr)


def error(prog: str, message: str) -> None:
    """One error line on stderr, naming the command."""
    print(f"{prog}: error: {message}", file=sys.stderr)


def invocation(prog: str, script: str, argv: Sequence[str]) -> str:
    """The command line that reruns a run, for a "Regenerate:" line: ``prog`` if it is the
    ``smc-gym`` command, else ``python <script>``, then ``argv``."""
    head = prog if prog.startswith("smc-gym") else f"python {script}"
    return " ".join([head, *([shlex.join(argv)] if argv else [])])


def warn_unused(prog: str, root: str | os.PathLike[str] | None, used: Iterable[str | os.PathLike[str]],
                tasks: Collection[str], task_reason: str = "not in --tasks") -> None:
    """Warn about what is under the user's folder ``root`` and not used by the run: what is not a
    checkpoint of the layout (:func:`smc_gym.checkpoints.unused`), and each user's label's
    checkpoints of a task (all :data:`~smc_gym.tasks.TASKS`) whose folders are not in ``used``:
    because the task is not among the run's ``tasks`` (``task_reason`` says why), or because
    ``--policies`` left them out."""
    if root is None:
        return
    for item in checkpoints.unused(root):
        warn(prog, f"{item.path} not used: {item.reason}")
    ran = {os.path.abspath(p) for p in used}
    for task in TASKS:
        for label, seeds in checkpoints.find(task, root, shipped=False).items():
            left = [c for c in seeds.values() if os.path.abspath(c.folder) not in ran]
            if not left:
                continue
            why = f"{task} is {task_reason}" if task not in tasks else "--policies leaves it out"
            folders = ", ".join(str(c.folder) for c in left)
            warn(prog, f"{label} on {task} ({folders}) not used: {why}")
