"""The baseline evaluation as a library: which policies, the grid of task x
scenario x policy runs, and the report (``summary.csv``, ``summary.md``, PNG
figures; the tables themselves are drawn by :mod:`smc_gym.tables`). ``baselines/evaluate.py`` is its command line.

Every policy of a task runs on the same seeds in every scenario
(:mod:`smc_gym.evaluation`), so a row of the table differs from another only by
the policy (or the scenario), never by luck of the draw.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from . import chapter2
from .controllers import BASELINES, load_ppo
from .evaluation import DEFAULT_SEED, make_env, run_rollouts
from .io import atomic_write_text
from .rollouts import Rollouts
from .scenarios import SCENARIOS
from .tables import overview_markdown, summary_markdown, summary_row, write_summary_csv
from .tasks import TASKS

PPO = "ppo"
MODEL_FILE = "model.zip"

# The thesis's initial condition (III.3.1), used for the thesis's figures.
THESIS_INITIAL_STATE = (-0.5, 0.0, 0.5, 0.0)

# Metrics of the bar charts.
CHART_METRICS: tuple[str, ...] = ("success", "rmse_x", "rmse_theta", "max_abs_theta", "settled",
                                  "settling_time_settled", "control_energy", "chattering")

Factory = Callable[[Any], Any]


def checkpoint(models_dir: str | os.PathLike[str], task: str) -> Path | None:
    """``models_dir/<task>/model.zip`` if it exists, else ``None``."""
    path = Path(models_dir) / task / MODEL_FILE
    return path if path.is_file() else None


def policy_names(models_dir: str | os.PathLike[str], tasks: Iterable[str]) -> list[str]:
    """The default policies: every baseline, plus ``"ppo"`` if some task has a checkpoint."""
    names = list(BASELINES)
    if any(checkpoint(models_dir, t) is not None for t in tasks):
        names.append(PPO)
    return names


def factories(names: Sequence[str], task: str, models_dir: str | os.PathLike[str],
              require_ppo: bool = False) -> dict[str, Factory]:
    """label -> factory ``env -> policy`` of the named policies on ``task``.

    ``"ppo"`` loads ``models_dir/<task>/model.zip`` with
    :func:`smc_gym.controllers.load_ppo`; without that checkpoint it is left
    out, or, if ``require_ppo``, ``FileNotFoundError`` is raised.

    Raises:
        ValueError: an unknown name.
    """
    out: dict[str, Factory] = {}
    for name in names:
        if name in BASELINES:
            out[name] = BASELINES[name]
        elif name == PPO:
            path = checkpoint(models_dir, task)
            if path is None:
                if require_ppo:
                    raise FileNotFoundError(f"no PPO checkpoint for task {task!r}: "
                                            f"{Path(models_dir) / task / MODEL_FILE} is missing")
                continue
            out[name] = partial(_ppo_factory, path.parent)
        else:
            raise ValueError(f"policy must be one of {(*BASELINES, PPO)}, got {name!r}")
    return out


def _ppo_factory(folder: Path, env: Any) -> Any:
    # A module-level function (through functools.partial) so that worker processes can unpickle it.
    return load_ppo(folder)


@dataclass
class GridResult:
    """The rows of the table and the records kept for the figures.

    Attributes:
        rows: one summary row per task x scenario x policy (in that nesting order).
        kept: ``(task, scenario) -> label -> Rollouts`` of the first episode, for the scenarios in
            ``keep_scenarios`` (the overlay figures).
        thesis: ``(task, label) -> Rollouts`` of one episode from the thesis's initial state.
        controllers: ``(task, label) -> policy`` of the thesis runs (for its parameters, e.g. ``c1``).
    """

    rows: list[dict[str, Any]] = field(default_factory=list)
    kept: dict[tuple[str, str], dict[str, Rollouts]] = field(default_factory=dict)
    thesis: dict[tuple[str, str], Rollouts] = field(default_factory=dict)
    controllers: dict[tuple[str, str], Any] = field(default_factory=dict)


# Which controller the single-rollout thesis figures show, in order of preference,
# and the fixed/adaptive pair of III.21-III.23.
THESIS_CONTROLLERS = ("asmc", "asmc-thesis", "smc", "smc-sign")
FIXED_GAIN = ("smc", "smc-sign")
ADAPTIVE_GAIN = ("asmc", "asmc-thesis")


def run_grid(policies: Mapping[str, Mapping[str, Factory]], scenarios: Sequence[str], n_episodes: int = 20,
             seed: int = DEFAULT_SEED, keep_scenarios: Sequence[str] = ("nominal",), thesis_runs: bool = True,
             progress: Callable[[str], None] | None = None, jobs: int = 1) -> GridResult:
    """Run every task's policies in every scenario on the seeds ``seed ..``.

    The task x scenario cells are independent; with ``jobs > 1`` they run in
    that many worker processes (the factories must then be picklable, as
    :func:`factories`' are). The result does not depend on ``jobs``.

    Args:
        policies: task -> (label -> factory), as from :func:`factories`.
        scenarios: scenario names.
        n_episodes: episodes (seeds) per task x scenario x policy.
        seed: base seed.
        keep_scenarios: scenarios whose first episode is kept (with diagnostics) for the figures.
        thesis_runs: also run one episode from the thesis's initial state (nominal scenario)
            for the controllers the thesis's figures show.
        progress: called with a short description after each policy's run.
        jobs: worker processes (1: run here).
    """
    _check_grid(scenarios, jobs)
    cells = [(task, scenario) for task in policies for scenario in scenarios]
    # The longest cells first, so that the workers finish together.
    order = sorted(range(len(cells)), key=lambda k: -TASKS[cells[k][0]].horizon * len(policies[cells[k][0]]))
    done: dict[int, tuple[list[dict[str, Any]], dict[str, Rollouts]]] = {}

    def collect(k: int, out: tuple[list[dict[str, Any]], dict[str, Rollouts]]) -> None:
        done[k] = out
        if progress is not None:
            for row in out[0]:
                progress(f"{row['task']}/{row['scenario']}/{row['policy']}")

    args = [(cells[k][0], cells[k][1], dict(policies[cells[k][0]]), n_episodes, seed, cells[k][1] in keep_scenarios)
            for k in range(len(cells))]
    if jobs == 1 or len(cells) == 1:
        for k in order:
            collect(k, _run_cell(*args[k]))
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=min(jobs, len(cells))) as pool:
            futures = {pool.submit(_run_cell, *args[k]): k for k in order}
            for future in as_completed(futures):
                collect(futures[future], future.result())
    result = GridResult()
    for k, (task, scenario) in enumerate(cells):
        rows, kept = done[k]
        result.rows.extend(rows)
        if kept:
            result.kept[(task, scenario)] = kept
    for task, named in policies.items():
        env = make_env(task)
        labels = thesis_labels(task, named) if thesis_runs else []
        built = {label: named[label](env) for label in labels}
        result.controllers.update({(task, label): p for label, p in built.items()})
        for label, policy in built.items():
            result.thesis[(task, label)] = run_rollouts(policy, task, "nominal", 1, seed, label=label,
                                                        initial_state=THESIS_INITIAL_STATE)
    if thesis_runs and chapter2.TASK in policies:  # chapter II's case: its own controllers, state and disturbance
        result.thesis.update({(chapter2.TASK, label): r for label, r in chapter2.thesis_runs(seed).items()})
    return result


def _check_grid(scenarios: Sequence[str], jobs: Any) -> None:
    for s in scenarios:
        if s not in SCENARIOS:
            raise ValueError(f"scenarios must be names of {tuple(SCENARIOS)}, got {s!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")


def _run_cell(task: str, scenario: str, named: Mapping[str, Factory], n_episodes: int, seed: int,
              keep: bool) -> tuple[list[dict[str, Any]], dict[str, Rollouts]]:
    """One task x scenario: the summary row of each policy and, if ``keep``, its first episode."""
    env = make_env(task)
    rows, kept = [], {}
    for label, factory in named.items():
        r = run_rollouts(factory(env), task, scenario, n_episodes, seed, label=label, record_diagnostics=keep)
        rows.append(summary_row(r))
        if keep:
            kept[label] = r.select([0])
    return rows, kept


def thesis_labels(task: str, available: Iterable[str]) -> list[str]:
    """The controllers whose thesis-initial-state run the figures of ``task`` need."""
    have = list(available)
    out: list[str] = []
    if task in ("stabilise", "track"):
        first = next((c for c in THESIS_CONTROLLERS if c in have), None)
        if first is not None:
            out.append(first)
    if task == "square":
        fixed = next((c for c in FIXED_GAIN if c in have), None)
        adaptive = next((c for c in ADAPTIVE_GAIN if c in have), None)
        if fixed and adaptive:
            out += [fixed, adaptive]
    return out


def figure_jobs(result: GridResult) -> list[tuple[str, Callable[[], Any]]]:
    """``(file name, make figure)`` for every figure of the report (made lazily,
    so matplotlib loads only when figures are drawn)."""
    from . import plotting

    jobs: list[tuple[str, Callable[[], Any]]] = []
    for (task, label), r in result.thesis.items():
        if task in plotting.THESIS_FIGURES:
            policy = result.controllers[(task, label)]
            c1, c2 = getattr(policy, "c1", 5.0), getattr(policy, "c2", 0.5)
            for key in plotting.THESIS_FIGURES[task]:
                jobs.append((f"thesis_{task}_{key}.png", _single(plotting, key, r, c1, c2)))
    jobs += chapter2.figure_jobs(result.thesis)
    fixed = [r for (task, label), r in result.thesis.items() if task == "square" and label in FIXED_GAIN]
    adaptive = [r for (task, label), r in result.thesis.items() if task == "square" and label in ADAPTIVE_GAIN]
    if fixed and adaptive:
        jobs.append(("thesis_square_fixed_vs_adaptive.png",
                     lambda: plotting.plot_fixed_vs_adaptive(fixed[0], adaptive[0])))
    for (task, scenario), runs in result.kept.items():
        jobs.append((f"overlay_{task}_{scenario}.png", lambda runs=runs: plotting.plot_overlay(runs)))
    for task in dict.fromkeys(row["task"] for row in result.rows):
        jobs.append((f"metrics_{task}.png",
                     lambda task=task: plotting.plot_metric_bars(result.rows, CHART_METRICS, task=task)))
    return jobs


def _single(plotting: Any, key: str, r: Rollouts, c1: float, c2: float) -> Callable[[], Any]:
    if key == "phase":
        return lambda: plotting.plot_phase(r, 0, c1=c1, c2=c2)
    maker = {"states": plotting.plot_states, "errors": plotting.plot_errors, "surfaces": plotting.plot_surfaces,
             "control": plotting.plot_control, "theta_z": plotting.plot_theta_z, "gain": plotting.plot_gain}[key]
    return lambda: maker(r, 0)


def report_preamble(n_episodes: int, seed: int, command: str) -> str:
    """The Markdown text above the table of ``summary.md``."""
    return (f"# Baseline evaluation\n\nRegenerate: `{command}`\n\n"
            f"Each row: one policy on one task and scenario, over {n_episodes} episodes "
            f"(reset seeds {seed}..{seed + n_episodes - 1}, the same for every policy). "
            "Cells are the mean over the episodes, with the mean of the worst 10 % of episodes in parentheses "
            "(worst = highest, except for success, settled and return: lowest). "
            "Settling time of an episode: the latest, over the reference segments, of the time from a "
            "segment's start until |x - x_d| <= 0.05 m and |theta| <= 0.02 rad hold for the rest of it (at "
            "least its last 2 s); `settled`: the fraction of episodes where every segment settled; "
            "`settling*`: the mean settling time of those episodes (`summary.csv`'s `settling_time_mean` is "
            "`inf` as soon as one episode never settles). Energy: integral of u^2 dt. Chattering: total variation "
            "of the force per second. `-`: does not apply. All metrics: `summary.csv`; formulas: "
            "`smc_gym/metrics.py`.\n\n")


def write_report(result: GridResult, out_dir: str | os.PathLike[str], n_episodes: int, seed: int, command: str,
                 figures: bool = True, progress: Callable[[str], None] | None = None) -> list[Path]:
    """Write ``summary.csv``, ``summary.md`` and (``figures``) the PNGs under
    ``out_dir/figures``, each atomically. Returns the written paths."""
    out = Path(out_dir)
    paths = [write_summary_csv(result.rows, out / "summary.csv"),
             atomic_write_text(out / "summary.md", report_preamble(n_episodes, seed, command)
                               + "## Overview\n\n" + overview_markdown(result.rows)
                               + "\n## All runs\n\n" + summary_markdown(result.rows))]
    if figures:
        from .plotting import save_figure

        for name, make in figure_jobs(result):
            paths.append(save_figure(make(), out / "figures" / name))
            if progress is not None:
                progress(name)
    return paths


def validate_names(kind: str, values: Sequence[str], allowed: Sequence[str]) -> list[str]:
    """``values`` if each is in ``allowed`` (duplicates dropped, order kept), else ``ValueError``."""
    if not values:
        raise ValueError(f"{kind} must name at least one of {', '.join(allowed)}")
    for v in values:
        if v not in allowed:
            raise ValueError(f"unknown {kind} value {v!r}; allowed: {', '.join(allowed)}")
    return list(dict.fromkeys(values))


ALL_TASKS: tuple[str, ...] = tuple(TASKS)
ALL_SCENARIOS: tuple[str, ...] = tuple(SCENARIOS)


def n_runs(policies: Mapping[str, Mapping[str, Factory]], scenarios: Sequence[str]) -> int:
    """How many task x scenario x policy runs :func:`run_grid` makes."""
    return sum(len(named) for named in policies.values()) * len(scenarios)


__all__ = [
    "ADAPTIVE_GAIN", "ALL_SCENARIOS", "ALL_TASKS", "CHART_METRICS", "FIXED_GAIN", "MODEL_FILE", "PPO",
    "THESIS_CONTROLLERS", "THESIS_INITIAL_STATE", "Factory", "GridResult", "checkpoint", "factories", "figure_jobs",
    "n_runs", "policy_names", "report_preamble", "run_grid", "thesis_labels", "validate_names", "write_report",
]
