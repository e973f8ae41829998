"""Baseline evaluation: every controller on the same seeded episodes of every
task and scenario; the table, ``summary.csv``, ``paired.csv`` (every policy
against ``--reference``, default ``asmc``, episode by episode:
``smc_gym.paired``), ``summary.md`` and the figures.

    python baselines/evaluate.py                       # everything, 20 seeds, into results/
    python baselines/evaluate.py --tasks square --policies smc,asmc --episodes 5 --out /tmp/r

Policies: the baselines of ``smc_gym.controllers.BASELINES``, the trained
algorithms shipped in the package (``ppo``, ``sac``, ``ppo-dr``:
``smc_gym/pretrained/<algo>/<task>/seed<k>/``) and every checkpoint of the
user's folder (``--models``, default ``models/`` of the current folder if it
exists; same layout, any folder name), each with every training seed it has for
a task. A user's checkpoints appear beside the shipped ones under their own
label, ``<name>@<folder>`` (``ppo@models``, ``myppo@models``:
``smc_gym.checkpoints``): never under a shipped name. ``--policies myppo``
takes the user's ``myppo`` where no baseline or shipped algorithm has that
name. ``--policies`` also takes any other policy spec (``smc_gym.policy_spec``): a
checkpoint folder of any SB3 or sb3-contrib algorithm, ``[<algo>:]path/to/folder``,
a factory ``module:callable`` or ``path/to/file.py:callable``, each optionally
labelled ``<label>=<spec>`` (``mypd=mypkg.control:make_pd``); they run after the
named policies, under their labels. By default every policy is included on each task where it has
checkpoints. A trained policy's row pools all its seeds, with 95 % intervals,
and its per-seed rows follow (``smc_gym.tables``). The run prints where each
policy came from first, and warns about what it found under the user's folder
and does not use.

Each task runs as one job, all its scenarios and policies in one vector env
(``smc_gym.report.run_grid``; its scenarios split over several jobs where one
record would be too large), on local worker processes (``--backend local``,
``--jobs`` of them) or on Ray (``--backend ray``, ``--address``); the files do
not depend on where they ran.

It prints one overview (the RMSE of ``x - x_d`` per policy and task in the
nominal scenario, with the success rate where below 100 %), names the files
that hold everything else, and the two figures to open first
(``smc_gym.report.first_figures``).

Checkpoints load without running code from their folders
(``smc_gym.checkpoints.load``); one that only unpickling reads (a
``vecnormalize.pkl``, a custom policy class) needs ``--trust-checkpoints``.

Each job's result is kept under ``<out>/.jobs/evaluate/`` as it finishes
(``smc_gym.jobstore``): ``--resume`` continues a run that stopped midway (Ctrl-C,
a killed process, a lost Ray head node), running only the jobs it had not
finished, and writes the files a run that never stopped would have written.
Without it a run starts afresh.

Exit status 2, before any work, on a bad argument, a policy spec that cannot be
loaded (one line: the spec, why, the forms), a ``--models`` folder that
does not exist, an ``--out`` folder that cannot be written, a requested
checkpoint that is missing, or a checkpoint that is damaged or refused without
``--trust-checkpoints`` (one line naming its file); 1 if a cell fails (the
message names it; no file is written, earlier results stay); 130 on Ctrl-C
(one line; no file is half-written). Messages start with the command as typed
(``smc-gym evaluate`` or ``evaluate.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym import checkpoints
from smc_gym.checkpoints import SHIPPED_ROOT
from smc_gym.commands.common import (
    add_resume_flag,
    close_store,
    entry_point,
    error,
    invocation,
    keeping,
    kept_note,
    open_store,
    resume_line,
    warn_unused,
    without_resume,
)
from smc_gym.compute import compute_rows, compute_text
from smc_gym.controllers import BASELINES
from smc_gym.evaluation import DEFAULT_SEED
from smc_gym.extras import require
from smc_gym.io import prepare_output_dir
from smc_gym.paired import DEFAULT_REFERENCE, default_reference
from smc_gym.policy_spec import FORMS, split_requested, taken_labels
from smc_gym.policy_spec import check as check_spec
from smc_gym.policy_spec import resolve as resolve_spec
from smc_gym.report import (
    ALL_SCENARIOS,
    ALL_TASKS,
    GridProgress,
    TrainedSeeds,
    factories,
    figure_jobs,
    first_figures,
    n_runs,
    policy_names,
    policy_sources,
    resolve_policy_names,
    run_grid,
    validate_names,
    write_report,
)
from smc_gym.runner import JobError, add_backend_flags, local_workers
from smc_gym.tables import is_seed_row, overview_text

# Relative to the current folder: the repository root, where the README's commands run.
DEFAULT_MODELS = Path("models")
SCRIPT = "baselines/evaluate.py"


def _list(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


def _parser(prog: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=prog,
        description="Compare the baseline controllers and the trained agents (over their training seeds) on "
                    "identical seeded rollouts.")
    parser.add_argument("--tasks", type=_list, default=list(ALL_TASKS),
                        help=f"comma-separated tasks (default: all: {','.join(ALL_TASKS)})")
    parser.add_argument("--policies", type=_list, default=None,
                        help=f"comma-separated policy specs: {FORMS} (e.g. mypd=mypkg.control:make_pd, "
                             "mysac=sac:runs/mysac); a bare <name> of your models folder where no other policy "
                             "has it; a trained label runs all its training seeds (default: every baseline, plus "
                             "every trained policy on each task where it has checkpoints)")
    parser.add_argument("--scenarios", type=_list, default=list(ALL_SCENARIOS),
                        help=f"comma-separated scenarios (default: all: {','.join(ALL_SCENARIOS)})")
    parser.add_argument("--episodes", type=int, default=20, help="episodes (seeds) per run (default: 20)")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED,
                        help=f"base reset seed; episodes use seed, seed+1, ... (default: {DEFAULT_SEED})")
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results)")
    parser.add_argument("--models", type=Path, default=None,
                        help="folder of your checkpoints <name>/<task>/seed<k>/model.zip, which must exist; "
                             "each <name> runs beside the shipped agents, labelled <name>@<folder> "
                             "(default: models/ in the current folder, if present)")
    parser.add_argument("--trust-checkpoints", action="store_true", help=checkpoints.TRUST_HELP)
    parser.add_argument("--no-shipped", action="store_true",
                        help="leave out the checkpoints shipped in the package (only --models' ones)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="local: worker processes (default: min(2, CPUs)); ray: at most this many jobs at "
                             "once (default: all); results do not depend on it")
    add_backend_flags(parser, "jobs")
    parser.add_argument("--no-figures", action="store_true", help="write the tables only")
    parser.add_argument("--reference", default=None,
                        help="the policy every other is compared with episode by episode in paired.csv, one of "
                             f"the run's policies (default: {DEFAULT_REFERENCE} if it runs, else the first policy)")
    add_resume_flag(parser, "evaluate")
    return parser


def parse_args(argv: list[str] | None, prog: str = "evaluate.py") -> argparse.Namespace:
    parser = _parser(prog)
    args = parser.parse_args(argv)
    try:
        args.tasks = validate_names("--tasks", args.tasks, ALL_TASKS)
        args.scenarios = validate_names("--scenarios", args.scenarios, ALL_SCENARIOS)
        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        if args.jobs is not None and args.jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
        if args.jobs is None and args.backend == "local":
            args.jobs = min(2, os.cpu_count() or 1)
        if args.address is not None and args.backend != "ray":
            raise ValueError(f"--address needs --backend ray, got --backend {args.backend}")
        if args.address is not None and not args.address.strip():
            raise ValueError("--address must name a cluster (auto or host:port), got an empty string")
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
        args.models_given = args.models is not None
        if args.models is None:
            args.models = DEFAULT_MODELS
        elif not args.models.is_dir():
            raise ValueError(f"--models {args.models} is not a folder (it must hold <name>/<task>/seed<k>/model.zip)")
        args.specs = {}
        if args.policies is not None:  # the user's specs (folders, module:callable) apart from the names
            found = policy_names(args.tasks, _user_folder(args), not args.no_shipped)
            names, args.specs = split_requested(args.policies, taken_labels(found))
            args.policies = [*(resolve_policy_names(names, args.tasks, _user_folder(args), not args.no_shipped)
                               if names or not args.specs else []), *args.specs]
    except ValueError as problem:
        parser.exit(2, f"{prog}: error: {problem}\n")
    return args


def _policies(args: argparse.Namespace, prog: str) -> dict[str, Any] | int:
    """task -> its policies (:func:`smc_gym.report.factories`), or the exit status 2 after a one-line
    error: an unknown policy, a requested checkpoint is missing, or ``--out`` cannot be written
    (checked before any work)."""
    shipped = not args.no_shipped
    models = _user_folder(args)
    try:
        requested = args.policies is not None
        names = [n for n in args.policies if n not in args.specs] if requested else \
            policy_names(args.tasks, models, shipped)
        require = requested and any(name not in BASELINES for name in names)
        policies = {task: factories(names, task, models, require_trained=require, shipped=shipped)
                    for task in args.tasks}
        policies = {task: checked(named, args.trust_checkpoints) for task, named in policies.items()}
        for task, named in policies.items():  # each user's spec loaded once at the door: one line if not
            for label, spec in args.specs.items():
                check_spec(spec, task, args.trust_checkpoints)
                named[label] = resolve_spec(spec, args.trust_checkpoints)
        if args.reference is not None:  # one of the run's labels (a bare name of a user's folder too)
            args.reference = checkpoints.resolve_label(
                args.reference, list(dict.fromkeys(lab for named in policies.values() for lab in named)), "--reference")
        prepare_output_dir(args.out, "--out")
    except (FileNotFoundError, ValueError) as problem:
        error(prog, str(problem))
        return 2
    return policies


def _user_folder(args: argparse.Namespace) -> Path | None:
    """The user's folder of checkpoints: ``--models``, or ``models/`` where it exists."""
    return args.models if args.models.is_dir() else None


def _used_folders(policies: dict[str, Any]) -> list[str]:
    return [folder for named in policies.values() for entry in named.values()
            if isinstance(entry, TrainedSeeds) for _, folder in entry.folders]


def run_header(policies: dict[str, Any], specs: dict[str, Any] | None = None) -> str:
    """What the run prints first: every policy and where it came from (the user's ``specs`` too),
    and a user's checkpoints' folders (those the run loads)."""
    labels = list(dict.fromkeys(label for named in policies.values() for label in named))
    lines = [f"Policies: {policy_sources(labels, specs).replace('`', '')}"]
    mine = {}
    for named in policies.values():
        for label, entry in named.items():
            if isinstance(entry, TrainedSeeds) and not all(Path(f).is_relative_to(SHIPPED_ROOT)
                                                           for _, f in entry.folders):
                mine.setdefault(label, []).extend(f for _, f in entry.folders)
    lines += [f"  {label}: {', '.join(folders)}" for label, folders in mine.items()]
    return "\n".join(lines)
def checked(named: dict[str, Any], trust: bool) -> dict[str, Any]:
    """``named`` with each trained entry's folders checked (:func:`smc_gym.checkpoints.check`: a
    refused or damaged checkpoint raises before any work) and loaded with ``trust``."""
    out = {}
    for label, entry in named.items():
        if isinstance(entry, TrainedSeeds):
            for _, folder in entry.folders:
                checkpoints.check(folder, trust=trust)
            entry = dataclasses.replace(entry, trust=trust)
        out[label] = entry
    return out


def _overview(args: argparse.Namespace, result: Any, paths: list[Path]) -> str:
    """What the run prints: one table (a policy per line, a task per column), where the rest is,
    and the two figures to open first."""
    scenario = "nominal" if "nominal" in args.scenarios else args.scenarios[0]
    rows = [row for row in result.rows if not is_seed_row(row)]
    lines = [f"RMSE of x - x_d [m] in the {scenario} scenario, mean over {args.episodes} episodes (and the training "
             "seeds, for a trained policy); success rate in parentheses where below 100 %:", "",
             overview_text(rows, scenario).rstrip("\n"), "",
             f"Every metric, scenario and training seed, with 95 % intervals: {args.out / 'summary.csv'}, "
             f"{args.out / 'summary.md'}; paired differences against {_reference(args, rows)}: "
             f"{args.out / 'paired.csv'}"]
    if result.compute:
        lines += ["", "Compute per control step [us per env-step], median / 99th percentile over the calls of predict "
                  "(batched as run here; measured on this machine, not reproducible):", "",
                  compute_text(compute_rows(result.compute)).rstrip("\n"), "",
                  f"The same in {args.out / 'compute.md'}, {args.out / 'compute.csv'}"]
    figures = [p for p in paths if p.suffix == ".png"]
    first = first_figures(figures)
    if first:
        lines.append(f"Open first: {' and '.join(str(p) for p in first)} (of {len(figures)} figures under "
                     f"{args.out / 'figures'})")
    return "\n".join(lines)


def _reference(args: argparse.Namespace, rows: list[dict[str, Any]]) -> str:
    return args.reference or default_reference(list(dict.fromkeys(row["policy"] for row in rows)))


def _grid_bar(total_rows: int) -> Any:
    """The rollouts' progress bar: it advances by each finished job's share of the work (its
    scheduling cost), not by rows, so its first estimate of the time left is the first job's time
    scaled by the work left; its text counts the rows done."""
    with require("study", "smc-gym evaluate's progress bar"):
        from tqdm import tqdm

    bar = tqdm(total=1000, desc="rollouts", file=sys.stderr,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}{postfix}]")
    done = {"work": 0.0, "rows": 0}

    def step(finished: GridProgress) -> None:
        done["work"] += finished.work
        done["rows"] += len(finished.rows)
        last = f", last {finished.rows[-1]}" if finished.rows else ""
        bar.set_postfix_str(f"{done['rows']}/{total_rows} rows{last}", refresh=False)
        bar.update(min(1000, round(1000 * done["work"])) - bar.n)

    return bar, step


def _run(args: argparse.Namespace, policies: dict[str, Any], argv: list[str] | None, prog: str, store: Any
         ) -> tuple[Any, list[Path], float, float] | int:
    """The grid, then the files: ``(result, paths, rollouts' seconds, files' seconds)``, or the exit status.
    ``store`` keeps the grid's jobs as they finish and, after ``--resume``, gives those it kept."""
    with require("study", "smc-gym evaluate's progress bar"):
        from tqdm import tqdm

    started = time.perf_counter()
    bar, step = _grid_bar(n_runs(policies, args.scenarios))
    planned: list[Any] = []

    def plan(work: Any) -> None:
        planned.extend(work)
        if args.resume:
            tqdm.write(resume_line(store, work), file=sys.stdout)

    with bar:
        try:
            result = run_grid(policies, args.scenarios, args.episodes, args.seed, progress=step, jobs=args.jobs,
                              backend=args.backend, address=args.address, store=store, on_plan=plan)
        except (JobError, FileNotFoundError) as problem:  # a cell failed or a checkpoint vanished: nothing written
            bar.close()
            note = kept_note(store)
            error(prog, f"{problem}{f' ({note})' if note else ''}")
            missing = isinstance(problem, FileNotFoundError) or isinstance(problem.__cause__, FileNotFoundError)
            return 2 if missing else 1
    rolled_out = time.perf_counter()
    given = without_resume(sys.argv[1:] if argv is None else argv)
    command = invocation(prog, SCRIPT, _rerun_argv(args, given, policies))
    n_figures = 0 if args.no_figures else len(figure_jobs(result))
    with tqdm(total=n_figures, desc="figures", unit="fig", file=sys.stderr, disable=args.no_figures) as figures:
        paths = write_report(result, args.out, args.episodes, args.seed, command, figures=not args.no_figures,
                             progress=lambda _: figures.update(), jobs=args.jobs if args.backend == "local" else 1,
                             reference=args.reference, specs=args.specs)
    close_store(store, planned)
    return result, paths, rolled_out - started, time.perf_counter() - rolled_out


def _rerun_argv(args: argparse.Namespace, given: list[str], policies: dict[str, Any]) -> list[str]:
    """The flags that rerun this run: as given, with ``--models`` named where the default
    ``models/`` folder was found and used (elsewhere it would not be)."""
    used_default = not args.models_given and any(not Path(f).is_relative_to(SHIPPED_ROOT)
                                                 for f in _used_folders(policies))
    return [*given, "--models", str(args.models)] if used_default else list(given)


@entry_point("evaluate.py")
def main(argv: list[str] | None, prog: str) -> int:
    start, imported = time.perf_counter(), time.process_time()  # this process's CPU so far: its imports
    args = parse_args(argv, prog)
    policies = _policies(args, prog)
    if isinstance(policies, int):
        return policies
    print(run_header(policies, args.specs), flush=True)
    warn_unused(prog, _user_folder(args), _used_folders(policies), args.tasks)
    # One pool of local workers for the rollouts and the figures: the figures find the workers
    # started, with their modules imported.
    store = open_store(args.out, "evaluate", args.resume, prog)
    workers = local_workers(args.jobs) if args.backend == "local" and args.jobs > 1 else contextlib.nullcontext()
    with keeping(store), workers:
        ran = _run(args, policies, argv, prog, store)
    if isinstance(ran, int):
        return ran
    result, paths, rollouts, files = ran
    print(_overview(args, result, paths))
    episodes = int(np.sum([row["episodes"] for row in result.rows if not is_seed_row(row)]))
    print(f"{len(result.rows)} rows, {episodes} episodes; elapsed {time.perf_counter() - start:.1f} s "
          f"(backend {args.backend}): imports {imported:.1f} s of CPU before, rollouts (with the workers' start) "
          f"{rollouts:.1f} s, tables and figures {files:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
