"""Where each controller breaks: every robustness sweep of
``smc_gym.robustness`` for every baseline and every shipped RL checkpoint,
on the same seeded rollouts.

    python baselines/robustness.py                         # everything, 50 episodes per cell
    python baselines/robustness.py --quick                 # a few levels and episodes (minutes)
    python baselines/robustness.py --sweeps sine-amplitude,roa --tasks square,stabilise --policies smc,lqr
    python baselines/robustness.py --sweeps worst-disturbance,worst-plant --tasks square   # the searched worst cases

Writes under ``--out`` (default ``results/robustness/``): ``robustness.csv``
(one row per sweep, task, policy, level), ``breaking_points.csv`` and
``breaking_points.md`` (sweep x policy per task), ``roa.npz`` and
``roa_area.csv`` (the region-of-attraction grids per policy), and figures
(success against level per sweep, region-of-attraction maps). The worst-case
searches, run when ``--sweeps`` names them (``smc_gym.commands.worstcase``), add
``worst_case.csv``, their rows of ``breaking_points.csv`` / ``.md`` and their
figures. Policies: the
baselines and the RL checkpoints (``smc_gym.checkpoints.find``): those shipped in
the package (``--no-shipped``: none), each ``<algo>/<task>/seed<k>/model.zip``
named ``<algo>-seed<k>``, and beside them those of the user's folder
(``--models``, default ``models/`` of the current folder if it exists), each
``<name>/<task>/seed<k>/model.zip`` named ``<name>-seed<k>@<folder>``
(``ppo-seed0@models``): a user's checkpoint never takes a shipped name, as in
``baselines/evaluate.py``. ``--policies`` takes these names, an algorithm's
label for all its seeds (``ppo``, ``ppo@models``), a bare name only the
user's folder has (``myppo``), and any other policy spec (``smc_gym.policy_spec``:
a checkpoint folder ``[<algo>:]path``, ``module:callable``,
``path/to/file.py:callable``, each as ``<label>=<spec>`` to name its rows), which
travels to the workers as its text and is imported there. The run prints where each policy came from
first, and warns about what it found under the user's folder and does not use.

Each (task, policy), with all its sweeps, each block of region-of-attraction rows and each
(search, task, policy, bound) is a job
(``smc_gym.runner``), run on local worker processes (``--backend local``,
``--jobs`` of them) or on Ray (``--backend ray``, ``--address``); the files do
not depend on where they ran.

Checkpoints load without running code from their folders
(``smc_gym.checkpoints.load``); one that only unpickling reads (a
``vecnormalize.pkl``, a custom policy class) needs ``--trust-checkpoints``.

Each job's result is kept under ``<out>/.jobs/robustness/`` as it finishes
(``smc_gym.jobstore``): ``--resume`` continues a run that stopped midway (Ctrl-C,
a killed process, a lost Ray head node), running only the jobs it had not
finished, and writes the files a run that never stopped would have written.
Without it a run starts afresh.

Exit status 2 on a bad argument, a missing path, a policy spec that cannot be
loaded (one line: the spec, why, the forms), or a checkpoint that is
damaged or refused without ``--trust-checkpoints`` (one line naming its file,
before any work); 1 if a job fails (the message names its cell; no file is
written, earlier results stay); 130 on Ctrl-C (one line; no file is
half-written). Messages start with the command as typed (``smc-gym
robustness`` or ``robustness.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym import checkpoints
from smc_gym.commands import worstcase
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
    warn,
    warn_unused,
    without_resume,
)
from smc_gym.controllers import BASELINES, SWEPT_BASELINES
from smc_gym.evaluation import episode_seeds
from smc_gym.extras import require
from smc_gym.io import atomic_write, atomic_write_text
from smc_gym.io import write_csv as io_write_csv
from smc_gym.jobstore import JobStore, write_npz
from smc_gym.policy_spec import FORMS, PolicySpec, spec_inputs, split_requested, taken_labels
from smc_gym.policy_spec import check as check_spec
from smc_gym.report import policy_sources, validate_names
from smc_gym.robustness import (
    ALL_TASKS,
    CELL_COLUMNS,
    DEFAULT_EPISODES,
    QUICK_EPISODES,
    ROA,
    ROA_GRIDS,
    STATE_AXES,
    SURVIVAL_RATE,
    SWEEP_NAMES,
    SWEEP_SEED,
    SWEEPS,
    UNSWEPT_TASKS,
    breaking_point,
    curves,
    roa_area,
    roa_job,
    sweeps_job,
)
from smc_gym.runner import Job, JobError, add_backend_flags, check_backend_flags, local_workers, run_jobs
from smc_gym.tasks import TASKS
from smc_gym.worstcase import WORST_SWEEPS, worst_case_job

# Region-of-attraction episodes per job: whole grid rows, about this many episodes (a 41 x 41
# grid in two jobs; measured: 0.29 ms of CPU per episode at 24 rows, 0.43 ms at 6).
ROA_EPISODES_PER_JOB = 1024

ROW_COLUMNS = ("sweep", "task", "policy", "level", "detail", *CELL_COLUMNS)
BREAK_COLUMNS = ("sweep", "task", "policy", "direction", "breaking_point", "success", "success_lo", "success_hi",
                 "first_failure", "in_range")
ROA_COLUMNS = ("grid", "task", "policy", "points", "fraction", "area", "area_unit", "extent")


def _list(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


SCRIPT = "baselines/robustness.py"
WORST = f"the worst-case searches run when named: {','.join(WORST_SWEEPS)}"


def parse_args(argv: list[str] | None, prog: str = "robustness.py") -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--sweeps", type=_list, default=list(SWEEP_NAMES),
                        help=f"comma-separated sweeps (default: every grid: {','.join(SWEEP_NAMES)}); {WORST}")
    parser.add_argument("--tasks", type=_list, default=list(ALL_TASKS),
                        help=f"comma-separated tasks (default: all: {','.join(ALL_TASKS)})")
    parser.add_argument("--policies", type=_list, default=None,
                        help=f"comma-separated policy specs: {FORMS}; also the checkpoints' names (ppo-seed1, "
                             "ppo-seed0@models); an algorithm's label runs all its seeds (ppo, ppo@models, or the "
                             "bare name of your folder's myppo) (default: every baseline and checkpoint)")
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"episodes (seeds) per cell (default: {DEFAULT_EPISODES}; {QUICK_EPISODES} with --quick)")
    parser.add_argument("--seed", type=int, default=SWEEP_SEED,
                        help=f"base reset seed; episodes use seed, seed+1, ... (default: {SWEEP_SEED}, disjoint "
                             "from baselines/evaluate.py's 1000..1019)")
    parser.add_argument("--out", type=Path, default=Path("results") / "robustness",
                        help="output folder (default: results/robustness)")
    parser.add_argument("--models", type=Path, default=None,
                        help=f"folder of your RL checkpoints {checkpoints.LAYOUT}, run beside the shipped ones "
                        "and named <name>-seed<k>@<folder> (default: models/ in the current folder, if present)")
    parser.add_argument("--no-shipped", action="store_true",
                        help="leave out the checkpoints shipped in the package (only --models' ones)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="local: worker processes (default: min(2, CPUs)); ray: at most this many jobs at "
                             "once (default: all); results do not depend on it")
    parser.add_argument("--trust-checkpoints", action="store_true", help=checkpoints.TRUST_HELP)
    add_backend_flags(parser, "jobs")
    parser.add_argument("--quick", action="store_true",
                        help="a few levels per sweep, few episodes, a coarse region-of-attraction grid")
    parser.add_argument("--no-figures", action="store_true", help="write the tables only")
    add_resume_flag(parser, "robustness")
    worstcase.add_flags(parser)
    args = parser.parse_args(argv)
    try:
        args.sweeps = validate_names("--sweeps", args.sweeps, (*SWEEP_NAMES, *WORST_SWEEPS))
        worstcase.check_flags(args)
        _refuse_unswept(args.tasks)
        args.tasks = validate_names("--tasks", args.tasks, ALL_TASKS)
        if args.episodes is not None and args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        check_backend_flags(args.backend, args.address, args.jobs)
        if args.jobs is None and args.backend == "local":
            args.jobs = min(2, os.cpu_count() or 1)
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
        args.models_given = args.models is not None
        if args.models is not None and not args.models.is_dir():
            raise ValueError(f"--models: {args.models} is not a folder (it must hold {checkpoints.LAYOUT})")
        if args.models is None and checkpoints.USER_MODELS.is_dir():
            args.models = checkpoints.USER_MODELS
        args.policies, args.specs = _split_specs(args)
        existing = next(p for p in (args.out.absolute(), *args.out.absolute().parents) if p.exists())
        if existing == args.out.absolute() and not existing.is_dir():
            raise ValueError(f"--out: {args.out} exists and is not a folder")
        if not existing.is_dir() or not os.access(existing, os.W_OK):
            raise ValueError(f"--out: {args.out} cannot be created ({existing} is not a writable folder)")
    except ValueError as problem:
        parser.exit(2, f"{prog}: error: {problem}\n")
    args.episodes = args.episodes or (QUICK_EPISODES if args.quick else DEFAULT_EPISODES)
    return args


def _split_specs(args: argparse.Namespace) -> tuple[list[str] | None, dict[str, PolicySpec]]:
    """``--policies`` as the names to resolve and the user's specs (folders, ``module:callable``) by label,
    whose labels must not be the names of the checkpoints found."""
    if args.policies is None:
        return None, {}
    taken = [c.name for task in TASKS for c in checkpoints.search_order(
        checkpoints.find(task, args.models, shipped=not args.no_shipped))]
    return split_requested(args.policies, taken_labels([*taken, *map(checkpoints.algorithm_of, taken)]))


def _refuse_unswept(tasks: Sequence[str]) -> None:
    """``ValueError`` with the reason for a task that the study does not sweep (``balance``)."""
    for task in tasks:
        if task in UNSWEPT_TASKS:
            raise ValueError(f"--tasks: {task!r} is not swept: {UNSWEPT_TASKS[task]}; the swept tasks: "
                             f"{', '.join(ALL_TASKS)}")


def resolve_policies(requested: Sequence[str] | None, tasks: Sequence[str], models: Path | None,
                     say: Callable[[str], None], shipped: bool = True) -> dict[str, dict[str, str | None]]:
    """task -> (policy name -> checkpoint folder, ``None`` for a baseline).

    The checkpoints: the shipped ones (``shipped``), then those under the user's ``models``
    beside them, each under its own name (:attr:`smc_gym.checkpoints.Checkpoint.name`:
    ``ppo-seed1``, ``ppo-seed0@models``), in :func:`smc_gym.checkpoints.search_order`. A
    requested name is a baseline, a checkpoint's name, an algorithm's label (``ppo``,
    ``ppo@models``: all its seeds), or a bare name that only the user's folder has (``myppo``,
    ``myppo-seed0``: :func:`smc_gym.checkpoints.resolve_label`).

    Raises:
        ValueError: a requested name that is none of those for any task.
    """
    found: dict[str, dict[str, Path]] = {}
    for task in tasks:
        seeds = checkpoints.find(task, models, shipped=shipped)
        found[task] = {c.name: c.folder for c in checkpoints.search_order(seeds)}
    names_found = list(dict.fromkeys(n for f in found.values() for n in f))
    algorithms = list(dict.fromkeys(checkpoints.algorithm_of(n) for n in names_found))
    known = list(dict.fromkeys([*BASELINES, *algorithms, *names_found]))
    if requested is None:
        names = [*SWEPT_BASELINES, *names_found]
    else:
        if not requested:
            raise ValueError("--policies must name at least one policy")
        names = []
        for name in requested:
            label = checkpoints.resolve_label(name, known)
            names += [n for n in names_found if checkpoints.algorithm_of(n) == label] if label in algorithms \
                else [label]
        names = list(dict.fromkeys(names))
    out: dict[str, dict[str, str | None]] = {}
    for task in tasks:
        out[task] = {}
        for name in names:
            if name in BASELINES:
                out[task][name] = None
            elif name not in found[task]:
                say(f"policy {name!r}: no checkpoint for task {task!r}, left out there")
            else:
                out[task][name] = str(found[task][name])
    return out


# ------------------------------------------------------------------- plan


def sweep_levels(name: str, quick: bool) -> tuple[float, ...]:
    sweep = SWEEPS[name]
    return sweep.quick_levels if quick else sweep.levels


def plan_jobs(args: argparse.Namespace, policies: Mapping[str, Mapping[str, str | None]],
              say: Callable[[str], None]) -> list[Job]:
    """The jobs: one per (task, policy) with every sweep of that task, then the
    region-of-attraction row blocks. A job's cost (episode steps) only orders the run, the
    costliest first, so that the workers finish together; :func:`output_order` puts the rows
    in the tables' order."""
    seeds = episode_seeds(args.episodes, args.seed)
    seed_range = f"seeds={seeds[0]}..{seeds[-1]}"
    jobs: list[Job] = []
    swept = [name for name in args.sweeps if name != ROA and name not in WORST_SWEEPS]
    for task in args.tasks:
        names = [name for name in swept if task in SWEEPS[name].tasks]
        if not names:
            continue
        sweeps = tuple((name, sweep_levels(name, args.quick)) for name in names)
        cells = sum(len(levels) * (8 if SWEEPS[name].corners else 1) for name, levels in sweeps)
        ranges = ",".join(f"{name}[{levels[0]:g}..{levels[-1]:g}]" for name, levels in sweeps)
        for policy, checkpoint in policies[task].items():
            # Every sweep of a (task, policy) in one job: large batches, one policy call per step for
            # all of them, and the configurations they share (the nominal plant) run once.
            jobs.append(Job(sweeps_job, (task, policy, sweeps, seeds, folder_of(checkpoint)), trusted(args, checkpoint),
                            label=f"task={task} policy={policy} sweeps={ranges} {seed_range}",
                            cost=TASKS[task].horizon * len(seeds) * cells, inputs=_inputs(checkpoint)))
    jobs += search_jobs(args, policies, seeds)
    if ROA in args.sweeps:
        for grid in ROA_GRIDS.values():
            if grid.task not in args.tasks:
                say(f"{grid.name} skipped: it runs on the {grid.task} task, not in --tasks")
                continue
            points = grid.quick_points if args.quick else grid.points
            rows = max(1, ROA_EPISODES_PER_JOB // points)
            for policy, checkpoint in policies[grid.task].items():
                for first in range(0, points, rows):
                    n_rows = min(rows, points - first)
                    first_seed = args.seed + first * points
                    jobs.append(Job(roa_job, (grid.name, policy, points, first, n_rows, args.seed,
                                              folder_of(checkpoint)),
                                    trusted(args, checkpoint),
                                    label=(f"sweep={grid.name} task={grid.task} policy={policy} rows={first}.."
                                           f"{first + n_rows - 1} of {points} "
                                           f"seeds={first_seed}..{first_seed + n_rows * points - 1}"),
                                    cost=TASKS[grid.task].horizon * n_rows * points, inputs=_inputs(checkpoint)))
    return jobs


def search_jobs(args: argparse.Namespace, policies: Mapping[str, Mapping[str, str | None]],
                seeds: tuple[int, ...]) -> list[Job]:
    """One job per worst-case search, task, policy and bound (:func:`smc_gym.worstcase.worst_case_job`)."""
    budget, fresh, search_seed = worstcase.job_arguments(args, seeds)
    family_files = worstcase.family_inputs(args.family)
    jobs = []
    for space, levels in worstcase.searches(args):
        for task in args.tasks:
            for policy, checkpoint in policies[task].items():
                for level in levels:
                    label = (f"sweep={space} task={task} policy={policy} level={level:g} "
                             f"population={budget.population} generations={budget.generations} "
                             f"seeds={seeds[0]}..{seeds[-1]} fresh={fresh[0]}..{fresh[-1]} search-seed={search_seed}")
                    jobs.append(Job(worst_case_job, (space, task, policy, float(level), budget, seeds, fresh,
                                                     search_seed, folder_of(checkpoint)),
                                    {**trusted(args, checkpoint), "family": args.family}, label=label,
                                    cost=worstcase.cost(task, budget, len(seeds), len(fresh)),
                                    inputs=_inputs(checkpoint) + family_files))
    return jobs


def trusted(args: argparse.Namespace, checkpoint: str | PolicySpec | None) -> dict[str, Any]:
    """A job's keyword arguments: ``trust=True`` with ``--trust-checkpoints`` for a checkpoint, a user's
    spec's portable text (``spec``, imported in the worker), else none (so that a job's arguments do
    not change unless the flag or a spec is given)."""
    spec = {"spec": checkpoint.body} if isinstance(checkpoint, PolicySpec) else {}
    loads = checkpoint is not None and (not spec or checkpoint.kind == "folder")  # type: ignore[union-attr]
    return {**({"trust": True} if args.trust_checkpoints and loads else {}), **spec}


def folder_of(checkpoint: str | PolicySpec | None) -> str | None:
    """A job's checkpoint argument: the folder of a found checkpoint (a spec travels as ``spec``)."""
    return checkpoint if isinstance(checkpoint, str) else None


def with_specs(policies: dict[str, dict[str, Any]], specs: Mapping[str, PolicySpec], trust: bool
               ) -> dict[str, dict[str, Any]]:
    """``policies`` with the user's specs on every task, each loaded once at the door (one line if not)."""
    for task, named in policies.items():
        for label, spec in specs.items():
            check_spec(spec, task, trust)
            named[label] = spec
    return policies


def _inputs(checkpoint: str | PolicySpec | None) -> tuple[str, ...]:
    """What a job reads besides its arguments: its checkpoint folder, or a user's spec's folder or module file."""
    if isinstance(checkpoint, PolicySpec):
        return spec_inputs(checkpoint)
    return () if checkpoint is None else (checkpoint,)


# -------------------------------------------------------------- assemble


def output_order(rows: Sequence[Mapping[str, Any]], args: argparse.Namespace,
                 policies: Mapping[str, Mapping[str, str | None]]) -> list[Mapping[str, Any]]:
    """The cell rows by sweep (in ``--sweeps`` order), then task, then policy, each sweep's
    levels in increasing order: the tables' order, whichever job ran a row."""
    rank = {name: k for k, name in enumerate(args.sweeps)}
    tasks = {task: k for k, task in enumerate(args.tasks)}
    order = {task: {p: k for k, p in enumerate(names)} for task, names in policies.items()}
    return sorted(rows, key=lambda r: (rank[r["sweep"]], tasks[r["task"]], order[r["task"]][r["policy"]], r["level"]))


def breaking_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (sweep, task, policy, direction) from the cell rows."""
    out = []
    for (sweep, task, policy), cells in curves(rows).items():
        levels = [c["level"] for c in cells]
        # Every run's levels (full or quick) include the nominal one.
        for bp in breaking_point(levels, [c["successes"] for c in cells], [c["episodes"] for c in cells],
                                 SWEEPS[sweep].harder, SWEEPS[sweep].nominal):
            out.append(bp.row(sweep, task, policy))
    return out


def roa_grids(jobs: Sequence[Job], results: Sequence[Any]) -> dict[tuple[str, str], np.ndarray]:
    """(grid, policy) -> the full success grid, from the row-chunk jobs."""
    parts: dict[tuple[str, str], list[tuple[int, np.ndarray]]] = {}
    for job, result in zip(jobs, results):
        if job.fn is roa_job:
            grid, policy, _, first = job.args[:4]
            parts.setdefault((grid, policy), []).append((first, result))
    return {key: np.concatenate([r for _, r in sorted(chunks, key=lambda c: c[0])]) for key, chunks in parts.items()}


def roa_rows(grids: Mapping[tuple[str, str], np.ndarray]) -> list[dict[str, Any]]:
    out = []
    for (name, policy), success in grids.items():
        grid = ROA_GRIDS[name]
        out.append({"grid": name, "task": grid.task, "policy": policy, "points": success.shape[0],
                    "fraction": float(success.mean()), "area": roa_area(success, grid), "area_unit": grid.area_unit,
                    "extent": grid.extent})
    return out


# ----------------------------------------------------------------- write


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> Path:
    """A robustness table as CSV (:func:`smc_gym.io.write_csv`; floats with 6 significant digits)."""
    return io_write_csv(path, columns, rows, _text)


def _side(bp: Mapping[str, Any]) -> str:
    level = bp["breaking_point"]
    if level is None:
        return f"fails at {bp['first_failure']:.3g}"
    text = f"{level:.3g}"
    if not bp["in_range"]:
        text = ("<= " if bp["direction"] == "down" else ">= ") + text
    if bp["success"] < 1.0:
        text += f" ({bp['success']:.2f})"
    return text


def _unit_and_harder(sweep: str) -> tuple[str, str]:
    if sweep in SWEEPS:
        return SWEEPS[sweep].unit, SWEEPS[sweep].harder
    return worstcase.UNITS[sweep.split(":")[0]], "up"


def breaking_markdown(breaks: Sequence[Mapping[str, Any]], roa: Sequence[Mapping[str, Any]], preamble: str) -> str:
    """Per task: a sweep x policy table of breaking points, then the region-of-attraction areas."""
    buf = io.StringIO()
    buf.write(preamble)
    for task in dict.fromkeys([*(b["task"] for b in breaks), *(r["task"] for r in roa)]):
        buf.write(f"## {task}\n\n")
        rows = [b for b in breaks if b["task"] == task]
        policies = list(dict.fromkeys(b["policy"] for b in rows))
        if rows:
            buf.write("| sweep | harder | " + " | ".join(policies) + " |\n|---|---|" + "---:|" * len(policies) + "\n")
            for sweep in dict.fromkeys(b["sweep"] for b in rows):
                cells = []
                for policy in policies:
                    sides = [b for b in rows if b["sweep"] == sweep and b["policy"] == policy]
                    texts = list(dict.fromkeys(_side(b) for b in sides))  # "fails at 1" once, not both ways
                    cells.append(" .. ".join(texts))
                unit, harder = _unit_and_harder(sweep)
                buf.write(f"| {sweep}{f' [{unit}]' if unit else ''} | {harder} | " + " | ".join(cells) + " |\n")
            buf.write("\n")
        areas = [r for r in roa if r["task"] == task]
        if areas:
            names = list(dict.fromkeys(r["policy"] for r in areas))
            buf.write("Region of attraction, area (fraction of the grid):\n\n| grid | unit | " + " | ".join(names)
                      + " |\n|---|---|" + "---:|" * len(names) + "\n")
            for grid in dict.fromkeys(r["grid"] for r in areas):
                by = {r["policy"]: r for r in areas if r["grid"] == grid}
                cells = [f"{by[p]['area']:.3g} ({100 * by[p]['fraction']:.0f} %)" if p in by else "" for p in names]
                buf.write(f"| {grid} | {ROA_GRIDS[grid].area_unit} | " + " | ".join(cells) + " |\n")
            buf.write("\n")
    return buf.getvalue()


def preamble(args: argparse.Namespace, command: str, policies: Sequence[str] = ()) -> str:
    specs = getattr(args, "specs", {})
    sources = policy_sources((p if p in specs else checkpoints.algorithm_of(p) for p in policies), specs)
    return (f"# Robustness: breaking points\n\nRegenerate: `{command}`\n\n"
            + (f"Policies: {sources} A checkpoint's name ends in its training seed "
               "(`ppo-seed1`, `ppo-seed1@models`).\n\n" if sources else "") +
            f"Every cell: {args.episodes} episodes on reset seeds {args.seed}..{args.seed + args.episodes - 1}, "
            "the same for every policy and level. A level is survived if its success rate (episodes reaching "
            f"the horizon) is at least {SURVIVAL_RATE}. Breaking point: walking from the easy end of the sweep "
            "(from the nominal level both ways for a two-sided sweep, shown `down .. up`), the last level "
            "before the first failed one; `>= v` / `<= v`: survived up to the end of the range; `fails at v`: "
            "the first level of the walk already failed; a rate below 1 in parentheses. Wilson 95 % intervals: "
            "`breaking_points.csv`; every cell: `robustness.csv`.\n\n")


def write_roa_npz(path: Path, grids: Mapping[tuple[str, str], np.ndarray]) -> Path:
    """The grids and their axes, compressed; the same grids give the same bytes (no time stamp inside)."""
    arrays: dict[str, np.ndarray] = {}
    for (name, policy), success in grids.items():
        first, second = ROA_GRIDS[name].values(success.shape[0])
        arrays[f"{name}/{ROA_GRIDS[name].axes[0]}"] = first
        arrays[f"{name}/{ROA_GRIDS[name].axes[1]}"] = second
        arrays[f"{name}/{policy}"] = success
    return atomic_write(path, lambda f: write_npz(f, arrays), binary=True)


# --------------------------------------------------------------- figures


# matplotlib's tab10, then tab20's lighter shades: the first ten families keep the default cycle's
# colours, and up to twenty controllers and RL algorithms stay apart.
FAMILY_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                  "#bcbd22", "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94",
                  "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5")


def policy_styles(policies: Sequence[str]) -> dict[str, dict[str, str]]:
    """One colour per controller or RL algorithm, one line style per training
    seed: the default run's 25 policies (15 families) stay apart."""
    families = list(dict.fromkeys(checkpoints.algorithm_of(p) for p in policies))
    seen: dict[str, int] = {}
    styles = {}
    for policy in policies:
        family = checkpoints.algorithm_of(policy)
        k = seen[family] = seen.get(family, -1) + 1
        styles[policy] = {"color": FAMILY_COLOURS[families.index(family) % len(FAMILY_COLOURS)],
                          "linestyle": ("-", "--", ":", "-.")[k % 4]}
    return styles


def sweep_figure(name: str, rows: Sequence[Mapping[str, Any]]) -> Any:
    """Success rate against level, one panel per task, every policy on each
    panel with its Wilson interval as a band."""
    with require("study", "smc-gym robustness's figures"):
        import matplotlib.pyplot as plt

    sweep = SWEEPS[name]
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    styles = policy_styles(list(dict.fromkeys(r["policy"] for r in rows)))
    n_policies = len(styles)
    legend_columns = 1 + (n_policies - 1) // 18  # a column holds 18 entries beside a 3.8-inch panel
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks) + 1.5 * legend_columns, 3.8), squeeze=False,
                             sharey=True)
    for ax, task in zip(axes[0], tasks):
        for policy in dict.fromkeys(r["policy"] for r in rows if r["task"] == task):
            cells = sorted((r for r in rows if r["task"] == task and r["policy"] == policy), key=lambda r: r["level"])
            x = [c["level"] for c in cells]
            ax.plot(x, [c["success"] for c in cells], marker="o", ms=3, label=policy, **styles[policy])
            ax.fill_between(x, [c["success_lo"] for c in cells], [c["success_hi"] for c in cells],
                            color=styles[policy]["color"], alpha=0.12, lw=0)
        ax.axhline(SURVIVAL_RATE, color="grey", lw=0.8, ls=":")
        ax.axvline(sweep.nominal, color="grey", lw=0.8, ls="--")
        if sweep.log_scale:
            ax.set_xscale("log")
        ax.set_title(task)
        ax.set_xlabel(f"{name} [{sweep.unit}]" if sweep.unit else name)
        ax.set_ylim(-0.03, 1.03)
    axes[0][0].set_ylabel("success rate (Wilson 95 %)")
    # Beside the panels, not over the curves.
    axes[0][-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), ncol=legend_columns)
    fig.suptitle(f"{name}: {sweep.description}", fontsize=10)
    fig.tight_layout()
    return fig


def roa_figure(name: str, grids: Mapping[str, np.ndarray]) -> Any:
    """The region of attraction of each policy, one panel per policy."""
    with require("study", "smc-gym robustness's figures"):
        import matplotlib.pyplot as plt

    grid = ROA_GRIDS[name]
    n = len(grids)
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows), squeeze=False)
    units = [STATE_AXES[a][1] for a in grid.axes]
    for ax, (policy, success) in zip(axes.ravel(), grids.items()):
        # Each cell centred on its grid point: the extent reaches half a step past the end points.
        half = [(hi - lo) / (2 * (success.shape[0] - 1)) for lo, hi in zip(grid.low, grid.high)]
        extent = (grid.low[1] - half[1], grid.high[1] + half[1], grid.low[0] - half[0], grid.high[0] + half[0])
        ax.imshow(success, origin="lower", extent=extent, aspect="auto", cmap="Greens", vmin=0, vmax=1,
                  interpolation="nearest")
        ax.set_title(f"{policy}: {roa_area(success, grid):.3g} {grid.area_unit}", fontsize=9)
        ax.set_xlabel(f"{grid.axes[1]} [{units[1]}]")
        ax.set_ylabel(f"{grid.axes[0]} [{units[0]}]")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(f"{name}: success and inside the settling band at {TASKS[grid.task].horizon:g} s (green)")
    fig.tight_layout()
    return fig


def figure_job(kind: str, name: str, data: Any, path: str) -> str:
    """Draw and write one figure: ``kind`` ``"sweep"`` (``data``: the cell rows of sweep ``name``),
    ``"roa"`` (``data``: policy -> success grid of grid ``name``) or a worst-case search's
    (:func:`smc_gym.commands.worstcase.figure_jobs`). A job of :mod:`smc_gym.runner`."""
    with require("study", "smc-gym robustness's figures"):
        import matplotlib.pyplot as plt

    from smc_gym.plotting import save_figure

    if kind == "sweep":
        fig = sweep_figure(name, data)
    else:
        fig = roa_figure(name, data) if kind == "roa" else worstcase.draw(kind, data)
    try:
        return str(save_figure(fig, path))
    finally:
        plt.close(fig)


def write_figures(out: Path, rows: Sequence[Mapping[str, Any]], grids: Mapping[tuple[str, str], np.ndarray],
                  workers: int = 1, searched: Sequence[Mapping[str, Any]] = (),
                  breaks: Sequence[Mapping[str, Any]] = ()) -> list[Path]:
    """Every sweep's, region-of-attraction and worst-case search's figure under ``out/figures``, on
    ``workers`` local processes (always here, never on Ray's: the files belong on this machine)."""
    jobs = [Job(figure_job, ("sweep", name, [r for r in rows if r["sweep"] == name],
                             str(out / "figures" / f"sweep_{name}.png")), label=f"figure sweep_{name}")
            for name in dict.fromkeys(r["sweep"] for r in rows)]
    jobs += [Job(figure_job, ("roa", name, {p: s for (g, p), s in grids.items() if g == name},
                              str(out / "figures" / f"{name}.png")), label=f"figure {name}")
             for name in dict.fromkeys(g for g, _ in grids)]
    jobs += [Job(figure_job, (kind, kind, data, path), label=f"figure {Path(path).stem}")
             for kind, data, path in worstcase.figure_jobs(out, searched, breaks)]
    return [Path(p) for p in run_jobs(jobs, backend="local", workers=min(workers, max(1, len(jobs))))]


# ------------------------------------------------------------------ main


@entry_point("robustness.py")
def main(argv: list[str] | None, prog: str) -> int:
    start = time.perf_counter()
    args = parse_args(argv, prog)

    def say(message: str) -> None:
        warn(prog, message)

    try:
        policies = resolve_policies(args.policies, args.tasks, args.models, say, shipped=not args.no_shipped) \
            if args.policies or not args.specs else {task: {} for task in args.tasks}  # specs only
        policies = with_specs(policies, args.specs, args.trust_checkpoints)
        for folder in dict.fromkeys(f for named in policies.values() for f in named.values() if isinstance(f, str)):
            checkpoints.check(folder, trust=args.trust_checkpoints)  # at the door, not in a worker
    except ValueError as problem:
        error(prog, str(problem))
        return 2
    print(run_header(policies, args.specs), flush=True)
    used = [folder for named in policies.values() for folder in named.values() if isinstance(folder, str)]
    warn_unused(prog, args.models, used, args.tasks, task_reason="not in --tasks (or not swept)")
    jobs = plan_jobs(args, policies, say)
    if not jobs:
        warn(prog, "nothing to run (every requested sweep is skipped)")
        return 0

    store = open_store(args.out, "robustness", args.resume, prog)
    if args.resume:
        print(resume_line(store, jobs), flush=True)
    # One pool of local workers for the sweeps and the figures (started once).
    local = args.backend == "local" and args.jobs > 1
    with keeping(store), local_workers(args.jobs) if local else contextlib.nullcontext():
        return run_and_write(args, jobs, policies, start, argv, prog, store)


def run_header(policies: Mapping[str, Mapping[str, Any]], specs: Mapping[str, PolicySpec] | None = None) -> str:
    """What the run prints first: every policy and where it came from (the user's ``specs`` too),
    and the folders of a user's checkpoints."""
    names = list(dict.fromkeys(name for named in policies.values() for name in named))
    sources = policy_sources((n if n in (specs or {}) else checkpoints.algorithm_of(n) for n in names), specs)
    lines = [f"Policies: {sources.replace('`', '')}"]
    for task, named in policies.items():
        lines += [f"  {name} on {task}: {folder}" for name, folder in named.items()
                  if isinstance(folder, str) and checkpoints.split_label(name)[1] is not None]
    return "\n".join(lines)


def _rerun_argv(args: argparse.Namespace, given: list[str], policies: Mapping[str, Mapping[str, str | None]]
                ) -> list[str]:
    """The flags that rerun this run: as given, with ``--models`` named where the default
    ``models/`` folder was found and used (elsewhere it would not be)."""
    mine = any(checkpoints.split_label(name)[1] is not None for named in policies.values() for name in named)
    return [*given, "--models", str(args.models)] if mine and not args.models_given else list(given)


def run_and_write(args: argparse.Namespace, jobs: Sequence[Job], policies: Mapping[str, Mapping[str, str | None]],
                  start: float, argv: list[str] | None, prog: str = "robustness.py", store: JobStore | None = None
                  ) -> int:
    """Run the jobs, then write the tables and figures; the exit status. ``store`` keeps the jobs'
    results as they finish and gives those it kept (:func:`smc_gym.commands.common.open_store`)."""
    with require("study", "smc-gym robustness's progress bar"):
        from tqdm import tqdm

    with tqdm(total=len(jobs), desc="robustness", unit="job", file=sys.stderr) as bar:
        def step(k: int, _: Any) -> None:
            bar.set_postfix_str("/".join(str(a) for a in jobs[k].args[:2]), refresh=False)
            bar.update()

        try:
            results = run_jobs(jobs, backend=args.backend, workers=args.jobs, address=args.address, on_result=step,
                               store=store)
        except JobError as problem:  # nothing is written: the files of an earlier run stay as they were
            bar.close()
            note = "" if store is None else kept_note(store)
            error(prog, f"{problem}{f' ({note})' if note else ''}")
            return 1
    rows = output_order([row for job, r in zip(jobs, results) if job.fn is sweeps_job for row in r], args, policies)
    searched = worstcase.order([row for job, r in zip(jobs, results) if job.fn is worst_case_job for row in (r,)],
                               args.sweeps, args.tasks, policies)
    breaks = breaking_rows(rows) + worstcase.breaking_rows(searched)
    grids = roa_grids(jobs, results)
    areas = roa_rows(grids)
    command = invocation(prog, SCRIPT, _rerun_argv(args, without_resume(sys.argv[1:] if argv is None else argv),
                                                   policies))
    out = args.out
    ran = list(dict.fromkeys(r["policy"] for r in [*rows, *areas]))
    paths = [write_csv(out / "robustness.csv", ROW_COLUMNS, rows),
             write_csv(out / "breaking_points.csv", BREAK_COLUMNS, breaks),
             atomic_write_text(out / "breaking_points.md",
                               breaking_markdown(breaks, areas, preamble(args, command, ran)))]
    if grids:
        paths += [write_csv(out / "roa_area.csv", ROA_COLUMNS, areas), write_roa_npz(out / "roa.npz", grids)]
    if searched:
        paths.append(write_csv(out / "worst_case.csv", worstcase.WORST_COLUMNS,
                               [worstcase.csv_row(r) for r in searched]))
    if not args.no_figures:
        paths += write_figures(out, rows, grids, workers=args.jobs if args.backend == "local" else 1,
                               searched=searched, breaks=breaks)
    if store is not None:
        close_store(store, jobs)
    print(breaking_markdown(breaks, areas, ""), end="")
    done = f"{len(rows)} cells" + (f", {len(searched)} searches" if searched else "")
    print(f"wrote {len(paths)} files under {out}; {done}, elapsed {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
