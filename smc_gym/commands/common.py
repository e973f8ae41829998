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

The long commands (evaluate, robustness) keep each finished job's result under
``<out>/.jobs/<command>/`` (:mod:`smc_gym.jobstore`) and take ``--resume``
(:func:`add_resume_flag`, :func:`open_store`): a run stopped midway (Ctrl-C, a
killed process, a lost Ray head node) continues where it stopped, and writes the
same files as a run that never stopped.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import shlex
import sys
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from pathlib import Path

from smc_gym import checkpoints
from smc_gym.jobstore import JobStore
from smc_gym.runner import Job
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
            except KeyboardInterrupt as stop:
                interrupted(prog, str(stop.args[0]) if stop.args else "")
                return INTERRUPTED

        return run

    return decorate


def interrupted(prog: str, note: str = "") -> None:
    """The one line of a command stopped by Ctrl-C, ending in ``note`` (what it kept) if given."""
    print(f"\n{prog}: interrupted (Ctrl-C); no file is half-written (each is written whole or not at all)"
          + (f"; {note}" if note else ""), file=sys.stderr)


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


# --- resuming a long run --------------------------------------------------------------------------

STORE_FOLDER = ".jobs"
"""The folder under ``--out`` where a command keeps its finished jobs' results, one subfolder per command."""

RESUME = "--resume"


def add_resume_flag(parser: argparse.ArgumentParser, command: str) -> None:
    """Add ``--resume`` to ``command``'s parser (``"evaluate"``: its results are kept in ``<out>/.jobs/evaluate``)."""
    parser.add_argument(
        RESUME, action="store_true",
        help=f"continue a run into the same --out that stopped midway (Ctrl-C, a killed process, a lost Ray head "
             f"node): reuse the jobs it finished, run only the rest, and write files byte-identical to a run that "
             f"never stopped. Every run keeps each finished job's result in <out>/{STORE_FOLDER}/{command}/ under "
             "a key of all that decides it (the job's arguments, its checkpoints' files, the package's version "
             "and source); a job whose key differs (other flags, a retrained checkpoint, another version) is "
             f"never reused. Either backend resumes either's run. Without {RESUME}, a run starts afresh: it "
             "reuses nothing, and drops what an earlier run kept once it has written its files")


def open_store(out: str | os.PathLike[str], command: str, resume: bool, prog: str) -> JobStore:
    """The store of ``command``'s jobs under ``out`` (``<out>/.jobs/<command>``). Not ``resume``: a run
    that starts afresh, reusing nothing (one line says so when there was something to reuse); what is
    kept stays until this run has written its files (:func:`close_store`), so that a fresh run started
    by mistake and stopped at once loses nothing (a result it replaces is the same result)."""
    store = JobStore(Path(out) / STORE_FOLDER / command, reuse=resume)
    kept = len(store.keys())
    if not resume and kept:
        print(f"{prog}: starting afresh: the {kept} job results kept in {store.folder} are not reused ({RESUME} "
              "reuses them); they are dropped once this run has written its files", flush=True)
    return store


def resume_line(store: JobStore, jobs: Sequence[Job]) -> str:
    """The line a resumed run prints first: how many of its jobs ``store`` keeps and how many remain."""
    kept = len(store.kept(jobs))
    return f"Resuming from {store.folder}: {kept} of {len(jobs)} jobs kept (reused), {len(jobs) - kept} to run"


def close_store(store: JobStore, jobs: Sequence[Job]) -> None:
    """After a run has written its files: keep the results of its ``jobs`` only (a later ``--resume``
    of the same run reuses them all), none of another configuration's."""
    store.clear(keep={store.key(job) for job in jobs})


@contextlib.contextmanager
def keeping(store: JobStore) -> Iterator[None]:
    """Ctrl-C inside the block: the command's one line also says how many finished jobs are kept and
    that ``--resume`` continues."""
    try:
        yield
    except KeyboardInterrupt:
        raise KeyboardInterrupt(kept_note(store)) from None


def kept_note(store: JobStore) -> str:
    """How many finished jobs ``store`` keeps and that ``--resume`` continues from them ("" if none)."""
    kept = len(store.keys())
    return f"{kept} finished jobs kept in {store.folder}: the same command with {RESUME} continues" if kept else ""


def without_resume(argv: Sequence[str]) -> list[str]:
    """The flags of a run without ``--resume``: the command that regenerates its files (a resumed run's
    files are those of the run it continues, and name the same command)."""
    return [arg for arg in argv if not (len(arg) > 3 and RESUME.startswith(arg))]  # argparse takes --res too
