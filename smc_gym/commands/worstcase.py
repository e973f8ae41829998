"""The worst-case searches of ``baselines/robustness.py --sweeps worst-disturbance,worst-plant``:
their flags, jobs, tables and figures (the library: :mod:`smc_gym.worstcase`).

Each (search, task, policy, bound) is one job (:func:`smc_gym.worstcase.worst_case_job`), run on
the backend of the other sweeps' jobs and kept for ``--resume`` like them. The outputs:

* ``worst_case.csv``: one row per job (:data:`WORST_COLUMNS`);
* rows of ``breaking_points.csv`` / ``.md`` (the other sweeps' rows are unchanged): the adversarial
  breaking point (``worst-disturbance``, ``worst-plant``) and, on the same fresh episodes and bounds,
  the grid's (``worst-disturbance:sine``, the sine ``D sin t``; ``worst-plant:corners``, the worst
  of the box's 8 corners);
* figures: ``worst_disturbance_<task>.png`` (each policy's worst signal at each bound against
  ``D sin t``) and ``worst_breaking_points.png`` (adversarial against grid breaking points).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym.extras import require
from smc_gym.robustness import SURVIVAL_RATE, breaking_point, curves
from smc_gym.tasks import TASKS
from smc_gym.worstcase import (
    FAMILIES,
    FRESH_SEED_OFFSET,
    WORST_DISTURBANCE,
    WORST_PLANT,
    WORST_SWEEPS,
    Budget,
    resolve_family,
    signal,
)

DEFAULT_POPULATION = 12
DEFAULT_GENERATIONS = 5
QUICK_POPULATION = 4
QUICK_GENERATIONS = 1
DEFAULT_FRESH_EPISODES = 100
DEFAULT_LEVELS: dict[str, tuple[float, ...]] = {WORST_DISTURBANCE: (0.4, 4.0), WORST_PLANT: (0.2, 0.4)}
"""The bounds searched by default: the thesis's ``D = 0.4`` and 4 m/s^2 (below every sliding-mode
law's sine breaking point on the square task, above LQR's); boxes 0.2 and 0.4 (around the worst
corner's breaking points)."""

# What the comparison rows of breaking_points.csv are called, and which columns of a worst-case row they read.
REFERENCE: dict[str, tuple[str, str]] = {WORST_DISTURBANCE: (f"{WORST_DISTURBANCE}:sine", "grid_"),
                                         WORST_PLANT: (f"{WORST_PLANT}:corners", "anchor_")}
UNITS: dict[str, str] = {WORST_DISTURBANCE: "m/s^2", WORST_PLANT: ""}

WORST_COLUMNS = ("sweep", "task", "policy", "level", "family", "worst", "params", "found_by",
                 "search_successes", "search_success", "search_return",
                 "episodes", "successes", "success", "success_lo", "success_hi",
                 "grid_search_success", "grid_episodes", "grid_successes", "grid_success", "grid_success_lo",
                 "grid_success_hi", "anchor", "anchor_search_success", "anchor_episodes", "anchor_successes",
                 "anchor_success", "anchor_success_lo", "anchor_success_hi",
                 "candidates", "search_episodes", "env_steps", "population", "generations", "seed")


def _levels(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None
    return values


def add_flags(parser: argparse.ArgumentParser) -> None:
    """The searches' flags (budgets with their defaults)."""
    group = parser.add_argument_group("worst-case search (--sweeps worst-disturbance,worst-plant)")
    group.add_argument("--population", type=int, default=None,
                       help=f"CMA-ES candidates per generation (default: {DEFAULT_POPULATION}; "
                            f"{QUICK_POPULATION} with --quick)")
    group.add_argument("--generations", type=int, default=None,
                       help=f"CMA-ES generations after the anchors (default: {DEFAULT_GENERATIONS}; "
                            f"{QUICK_GENERATIONS} with --quick)")
    group.add_argument("--disturbance-bounds", type=_levels, default=DEFAULT_LEVELS[WORST_DISTURBANCE],
                       help="bounds D (m/s^2) searched by worst-disturbance (default: "
                            f"{','.join(f'{v:g}' for v in DEFAULT_LEVELS[WORST_DISTURBANCE])})")
    group.add_argument("--plant-boxes", type=_levels, default=DEFAULT_LEVELS[WORST_PLANT],
                       help="relative boxes r searched by worst-plant (default: "
                            f"{','.join(f'{v:g}' for v in DEFAULT_LEVELS[WORST_PLANT])})")
    group.add_argument("--family", default="sines",
                       help=f"the disturbance family of worst-disturbance: {', '.join(FAMILIES)}, or a user's "
                            "module:attr or path/to/file.py:attr naming a DisturbanceFamily, its class or a "
                            "factory of one (docs/robustness.md) (default: sines)")
    group.add_argument("--search-seed", type=int, default=0, help="CMA-ES's seed (default: 0)")
    group.add_argument("--fresh-episodes", type=int, default=None,
                       help="episodes of the re-measurement on fresh seeds (seed + "
                            f"{FRESH_SEED_OFFSET}, ...) (default: {DEFAULT_FRESH_EPISODES}; --episodes with --quick)")


def check_flags(args: argparse.Namespace) -> None:
    """``ValueError`` naming a bad search flag; fills the defaults that depend on ``--quick``."""
    for name in ("population", "generations", "fresh_episodes"):
        value = getattr(args, name)
        low = 2 if name == "population" else (0 if name == "generations" else 1)
        if value is not None and value < low:
            raise ValueError(f"--{name.replace('_', '-')} must be >= {low}, got {value}")
    for flag, levels, high in (("--disturbance-bounds", args.disturbance_bounds, math.inf),
                               ("--plant-boxes", args.plant_boxes, 1.0)):
        if not levels or any(not (0.0 <= v < high) for v in levels) or list(levels) != sorted(set(levels)):
            raise ValueError(f"{flag} must be increasing distinct numbers in [0, {high:g}), got "
                             f"{','.join(f'{v:g}' for v in levels) or repr('')}")
    if args.family not in FAMILIES and ":" not in args.family:
        raise ValueError(f"--family must be one of {', '.join(FAMILIES)}, module:attr or path/to/file.py:attr, "
                         f"got {args.family!r}")
    if ":" in args.family:
        args.family = family_text(args.family)
        try:  # at the door: a family that cannot load stops the run before any job
            resolve_family(args.family)
        except (ValueError, TypeError) as problem:
            raise ValueError(f"--family: {problem}") from None
    if args.search_seed < 0:
        raise ValueError(f"--search-seed must be >= 0, got {args.search_seed}")
    args.population = args.population or (QUICK_POPULATION if args.quick else DEFAULT_POPULATION)
    if args.generations is None:
        args.generations = QUICK_GENERATIONS if args.quick else DEFAULT_GENERATIONS


def family_text(text: str) -> str:
    """A ``path/to/file.py:attr`` with the file's absolute path (a worker may run in another folder)."""
    where, _, attr = text.rpartition(":")
    return f"{Path(where).resolve()}:{attr}" if where.endswith(".py") else text


def family_inputs(text: str) -> tuple[str, ...]:
    """The file a user's family is read from (a kept job is reused only while its bytes are unchanged)."""
    if text in FAMILIES:
        return ()
    where = text.rpartition(":")[0]
    if where.endswith(".py"):
        return (where,)
    path = getattr(sys.modules.get(where) or importlib.import_module(where), "__file__", None)
    return (path,) if path else ()


def searches(args: argparse.Namespace) -> list[tuple[str, tuple[float, ...]]]:
    """``(search, bounds)`` of the worst-case sweeps in ``--sweeps``."""
    levels = {WORST_DISTURBANCE: tuple(args.disturbance_bounds), WORST_PLANT: tuple(args.plant_boxes)}
    return [(name, levels[name]) for name in args.sweeps if name in WORST_SWEEPS]


def job_arguments(args: argparse.Namespace, seeds: tuple[int, ...]) -> tuple[Budget, tuple[int, ...], int]:
    """The budget, the fresh seeds and the search seed every search job of the run shares."""
    fresh = args.fresh_episodes or (args.episodes if args.quick else DEFAULT_FRESH_EPISODES)
    first = seeds[0] + FRESH_SEED_OFFSET
    return Budget(args.population, args.generations), tuple(range(first, first + fresh)), args.search_seed


def cost(task: str, budget: Budget, episodes: int, fresh: int) -> float:
    """A search job's episode seconds at most (for the schedule only)."""
    candidates = 8 + budget.population * budget.generations
    return TASKS[task].horizon * (episodes * (candidates + 1) + 3 * fresh)


# --------------------------------------------------------------- tables


def breaking_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (search, task, policy): the adversarial breaking point (the fresh rates of the worst cases
    found, walked up the bounds) and the grid's on the same fresh episodes (:data:`REFERENCE`)."""
    out = []
    for (sweep, task, policy), cells in curves(rows).items():
        reference, prefix = REFERENCE[sweep]
        for name, pre in ((sweep, ""), (reference, prefix)):
            measured = [c for c in cells if c[f"{pre}episodes"] > 0]
            if not measured:
                continue
            (bp,) = breaking_point([c["level"] for c in measured], [c[f"{pre}successes"] for c in measured],
                                   [c[f"{pre}episodes"] for c in measured], "up")
            out.append(bp.row(name, task, policy))
    return out


def csv_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """A job's row for ``worst_case.csv`` (the parameters space-separated)."""
    return {**row, "params": " ".join(f"{v:.6g}" for v in row["params"])}


def order(rows: Sequence[Mapping[str, Any]], sweeps: Sequence[str], tasks: Sequence[str],
          policies: Mapping[str, Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The rows by search (``--sweeps`` order), task, policy and bound."""
    rank = {name: k for k, name in enumerate(sweeps)}
    task_rank = {task: k for k, task in enumerate(tasks)}
    policy_rank = {task: {p: k for k, p in enumerate(names)} for task, names in policies.items()}
    return sorted(rows, key=lambda r: (rank[r["sweep"]], task_rank[r["task"]], policy_rank[r["task"]][r["policy"]],
                                       r["level"]))


# -------------------------------------------------------------- figures


def signal_figure(task: str, rows: Sequence[Mapping[str, Any]]) -> Any:
    """One panel per policy (rows) and bound (columns): the worst disturbance found against ``D sin t``
    over the task's horizon, titled with both fresh success rates."""
    with require("study", "smc-gym robustness's figures"):
        import matplotlib.pyplot as plt

    policies = list(dict.fromkeys(r["policy"] for r in rows))
    levels = sorted({r["level"] for r in rows})
    times = np.linspace(0.0, TASKS[task].horizon, 1201)
    height = 1.7 * len(policies) + 0.6
    fig, axes = plt.subplots(len(policies), len(levels), figsize=(4.2 * len(levels), height), squeeze=False,
                             sharex=True)
    by = {(r["policy"], r["level"]): r for r in rows}
    for i, policy in enumerate(policies):
        for j, level in enumerate(levels):
            ax = axes[i][j]
            row = by.get((policy, level))
            if row is None:
                ax.axis("off")
                continue
            ax.plot(times, level * np.sin(times), color="grey", lw=0.8, ls="--", label=f"{level:g} sin t")
            ax.plot(times, signal(row["params"], level, row["family"], times), color="C3", lw=1.0,
                    label="worst found")
            ax.set_ylim(-1.15 * level - 1e-9, 1.15 * level + 1e-9)
            ax.set_title(f"{policy}, D = {level:g}: {row['success']:.2f} (sine {row['grid_success']:.2f})",
                         fontsize=8)
            ax.tick_params(labelsize=7)
        axes[i][0].set_ylabel("d [m/s^2]", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]", fontsize=8)
    axes[0][-1].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{task}: the worst disturbance found (success on fresh seeds) against the sine of the same bound",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.4 / height))  # room for the title above the first row
    return fig


def _bp_value(row: Mapping[str, Any] | None, first_level: float) -> tuple[float, str]:
    """Where a breaking point sits on the axis, and its marker: ``o`` a level, ``^`` beyond the range,
    ``x`` the first level already failed (drawn at it)."""
    if row is None:
        return math.nan, "o"
    if row["breaking_point"] is None:
        return first_level, "x"
    return float(row["breaking_point"]), "o" if row["in_range"] else "^"


def breaking_figure(breaks: Sequence[Mapping[str, Any]], first_levels: Mapping[tuple[str, str], float]) -> Any:
    """Per search (rows) and task (columns): each policy's adversarial and grid breaking points side by side."""
    with require("study", "smc-gym robustness's figures"):
        import matplotlib.pyplot as plt

    sweeps = [s for s in WORST_SWEEPS if any(b["sweep"] == s for b in breaks)]
    tasks = list(dict.fromkeys(b["task"] for b in breaks if b["sweep"] in sweeps))
    fig, axes = plt.subplots(len(sweeps), len(tasks), figsize=(6 * len(tasks), 3.6 * len(sweeps)), squeeze=False)
    for i, sweep in enumerate(sweeps):
        reference = REFERENCE[sweep][0]
        for j, task in enumerate(tasks):
            ax = axes[i][j]
            policies = list(dict.fromkeys(b["policy"] for b in breaks if b["task"] == task and b["sweep"] == sweep))
            find = {(b["sweep"], b["policy"]): b for b in breaks if b["task"] == task}
            y = np.arange(len(policies))
            for offset, name, colour, label in ((-0.15, reference, "grey", reference.split(":")[1]),
                                                (0.15, sweep, "C3", "searched")):
                for k, policy in enumerate(policies):
                    value, marker = _bp_value(find.get((name, policy)), first_levels[(sweep, task)])
                    ax.plot([value], [y[k] + offset], marker=marker, color=colour, ms=6, ls="none",
                            label=label if k == 0 else None)
            ax.set_yticks(y, policies, fontsize=7)
            ax.invert_yaxis()
            unit = f" [{UNITS[sweep]}]" if UNITS[sweep] else ""
            ax.set_xlabel(f"breaking point, {'D' if sweep == WORST_DISTURBANCE else 'box r'}{unit}", fontsize=8)
            ax.set_title(f"{sweep} on {task}", fontsize=9)
            ax.grid(axis="x", lw=0.4, alpha=0.5)
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside: the points reach both ends
    fig.suptitle(f"Breaking points (success >= {SURVIVAL_RATE} on fresh seeds)\no: a bound, ^: beyond the bounds "
                 "searched, x: the first bound already fails", fontsize=9)
    fig.tight_layout()
    return fig


def figure_jobs(out: Path, rows: Sequence[Mapping[str, Any]], breaks: Sequence[Mapping[str, Any]]
                ) -> list[tuple[str, Any, str]]:
    """``(kind, data, path)`` of every worst-case figure (drawn by :func:`draw`)."""
    figures = []
    disturbances = [r for r in rows if r["sweep"] == WORST_DISTURBANCE]
    for task in dict.fromkeys(r["task"] for r in disturbances):
        figures.append(("signal", (task, [r for r in disturbances if r["task"] == task]),
                        str(out / "figures" / f"worst_disturbance_{task}.png")))
    ours = [b for b in breaks if b["sweep"].split(":")[0] in WORST_SWEEPS]
    if ours:
        first = {}
        for r in rows:
            key = (r["sweep"], r["task"])
            first[key] = min(first.get(key, math.inf), r["level"])
        figures.append(("breaking", (ours, first), str(out / "figures" / "worst_breaking_points.png")))
    return figures


def draw(kind: str, data: Any) -> Any:
    """The figure of a :func:`figure_jobs` entry."""
    return signal_figure(*data) if kind == "signal" else breaking_figure(*data)
