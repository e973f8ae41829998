"""The baseline evaluation as a library: which policies, the grid of task x
scenario x policy runs, and the report (``summary.csv``, ``summary.md``, PNG
figures; the tables themselves are drawn by :mod:`smc_gym.tables`). ``baselines/evaluate.py`` is its command line.

Every policy of a task runs on the same seeds in every scenario
(:mod:`smc_gym.evaluation`), so a row of the table differs from another only by
the policy (or the scenario), never by luck of the draw.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import chapter2, checkpoints
from .compute import compute_rows, write_compute_csv, write_compute_markdown
from .config import EnvConfig
from .controllers import BASELINES, DEFAULT_BASELINES
from .evaluation import DEFAULT_SEED, check_not_a_class, compare, env_kwargs_of, episode_seeds, make_env, run_batch
from .io import atomic_write_text
from .jobstore import JobStore
from .paired import Runs, check_reference, default_reference, paired_rows, paired_section, write_paired_csv
from .policy_spec import PolicySpec
from .recorders import Fanout, RecordRollouts
from .rollouts import Rollouts
from .runner import Job, run_jobs
from .scenarios import SCENARIOS
from .summaries import EpisodeSummaries
from .tables import (
    SEED_LABEL_KEYS,
    is_seed_row,
    metrics_row,
    overview_markdown,
    pooled_metrics_row,
    seed_label,
    summary_markdown,
    with_settled,
    write_summary_csv,
)
from .tasks import TASKS
from .validation import did_you_mean

# The trained algorithms, in table order.
RL_ALGORITHMS: tuple[str, ...] = checkpoints.ALGORITHMS
PPO = "ppo"

# The thesis's initial condition (III.3.1), used for the thesis's figures.
THESIS_INITIAL_STATE = (-0.5, 0.0, 0.5, 0.0)

# Metrics of the bar charts.
CHART_METRICS: tuple[str, ...] = ("success", "rmse_x", "rmse_theta", "max_abs_theta", "settled",
                                  "settling_time_settled", "control_energy", "chattering")

Factory = Callable[[Any], Any]


@dataclass(frozen=True)
class TrainedSeeds:
    """The checkpoints of one trained policy on one task, one per training seed.

    Attributes:
        algo: its label (:attr:`smc_gym.checkpoints.Checkpoint.label`): a shipped algorithm
            (``"ppo"``, ``"sac"``, ``"ppo-dr"``) or a user's folder's (``"ppo@models"``).
        folders: ``(training seed, checkpoint folder)`` pairs, seeds increasing.
        trust: load them with ``trust=True`` (:func:`smc_gym.checkpoints.load`: unpickling
            what the safe path cannot read; the commands' ``--trust-checkpoints``).
    """

    algo: str
    folders: tuple[tuple[int, str], ...]
    trust: bool = False

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(k for k, _ in self.folders)


PolicyEntry = Factory | TrainedSeeds


def find_checkpoints(task: str, models_dir: str | os.PathLike[str] | None = None,
                     shipped: bool = True) -> dict[str, TrainedSeeds]:
    """Every trained policy with checkpoints for ``task``: label -> :class:`TrainedSeeds`.

    The checkpoints shipped in the package (``shipped``), labelled by their algorithm in
    :data:`RL_ALGORITHMS` order, then those of a user's ``models_dir``, each folder name under
    its own label ``<name>@<models_dir>`` (:func:`smc_gym.checkpoints.find`): a user's
    checkpoint never takes a shipped label.
    """
    found = checkpoints.find(task, models_dir, shipped=shipped)
    return {label: TrainedSeeds(label, tuple((k, str(c.folder)) for k, c in seeds.items()))
            for label, seeds in found.items()}


def policy_names(tasks: Iterable[str], models_dir: str | os.PathLike[str] | None = None,
                 shipped: bool = True) -> list[str]:
    """The default policies: every default baseline (``DEFAULT_BASELINES``), then every shipped
    algorithm with checkpoints for some task, then every user's label (``ppo@models``) with
    checkpoints for some task."""
    trained: dict[str, None] = {}
    for task in tasks:
        trained.update(dict.fromkeys(find_checkpoints(task, models_dir, shipped)))
    shipped_names = [a for a in RL_ALGORITHMS if a in trained]
    return [*DEFAULT_BASELINES, *shipped_names, *sorted(a for a in trained if a not in RL_ALGORITHMS)]


def resolve_policy_names(requested: Sequence[str], tasks: Iterable[str],
                         models_dir: str | os.PathLike[str] | None = None, shipped: bool = True) -> list[str]:
    """The labels the names of ``--policies`` stand for (duplicates dropped, order kept): a
    baseline, a shipped algorithm, a user's label (``ppo@models``), or the bare
    name of a user's folder that no baseline or shipped algorithm has (``myppo`` ->
    ``myppo@models``, :func:`smc_gym.checkpoints.resolve_label`).

    Raises:
        ValueError: no name, or a name that is none of those (the message lists them).
    """
    if not requested:
        raise ValueError("--policies must name at least one policy")
    # The shipped algorithms even with shipped=False: asked for, they get "no PPO checkpoint ...".
    known = list(dict.fromkeys([*BASELINES, *RL_ALGORITHMS, *policy_names(tasks, models_dir, shipped)]))
    return list(dict.fromkeys(checkpoints.resolve_label(name, known) for name in requested))


def factories(names: Sequence[str], task: str, models_dir: str | os.PathLike[str] | None = None,
              require_trained: bool = False, shipped: bool = True) -> dict[str, PolicyEntry]:
    """label -> what runs it on ``task``: a factory ``env -> policy`` for a baseline, the
    :class:`TrainedSeeds` of a trained label (all its training seeds, :func:`find_checkpoints`).

    A trained label without checkpoints for ``task`` is left out, or, if ``require_trained``,
    ``FileNotFoundError`` is raised.

    Raises:
        ValueError: an unknown name (neither a baseline, a shipped algorithm nor a user's label).
    """
    trained = find_checkpoints(task, models_dir, shipped)
    for name in names:
        if name not in BASELINES and name not in RL_ALGORITHMS and checkpoints.split_label(name)[1] is None:
            raise ValueError(f"policy must be one of {(*BASELINES, *RL_ALGORITHMS)} or a user's label "
                             f"<name>{checkpoints.SOURCE_MARK}<folder>, got {name!r}"
                             f"{did_you_mean(name, (*BASELINES, *trained))}")
    out: dict[str, PolicyEntry] = {}
    for name in names:
        if name in BASELINES:
            out[name] = BASELINES[name]
        elif name in trained:
            out[name] = trained[name]
        elif require_trained:
            raise FileNotFoundError(_missing(name, task, models_dir, shipped))
    return out


def _missing(label: str, task: str, models_dir: str | os.PathLike[str] | None, shipped: bool) -> str:
    """Why a requested trained label has no checkpoint for ``task``."""
    name, root = checkpoints.split_label(label)
    if root is not None:
        return f"no checkpoint {label} for task {task!r}: {checkpoints.seed_folder(root, name, task, 0).parent}" \
               f"/seed<k>/{checkpoints.MODEL_FILE} does not exist"
    if shipped:
        return f"no {label.upper()} checkpoint for task {task!r} in the package (layout {checkpoints.LAYOUT})"
    yours = f"; yours is {checkpoints.user_label(label, models_dir)}" if models_dir is not None and \
        checkpoints.seed_folder(models_dir, label, task, 0).parent.is_dir() else ""
    return f"{label} is the package's checkpoint, which --no-shipped leaves out{yours}"


def policy_sources(labels: Iterable[str], specs: Mapping[str, PolicySpec] | None = None) -> str:
    """Where each policy of ``labels`` came from, as one Markdown sentence per kind: the
    baselines, the checkpoints shipped in the package, each user's folder, and each user's
    policy spec of ``specs`` (label -> :class:`~smc_gym.policy_spec.PolicySpec`: a checkpoint
    folder, a ``module:callable``, a labelled baseline)."""
    labels = list(dict.fromkeys(labels))
    specs = {label: spec for label, spec in (specs or {}).items() if label in labels}
    labels = [lab for lab in labels if lab not in specs]
    baselines = [lab for lab in labels if lab in BASELINES]
    shipped = [lab for lab in labels if lab in RL_ALGORITHMS]
    mine = [lab for lab in labels if checkpoints.split_label(lab)[1] is not None]
    parts = []
    if baselines:
        parts.append(f"{_codes(baselines)}: baseline controllers (`smc_gym.controllers.BASELINES`).")
    if shipped:
        parts.append(f"{_codes(shipped)}: the checkpoints shipped in the package "
                     "(`smc_gym/pretrained/<algo>/<task>/seed<k>/`).")
    for label in mine:
        name, root = checkpoints.split_label(label)
        parts.append(f"`{label}`: your checkpoints `{Path(root) / name}/<task>/seed<k>/` (not shipped).")
    parts += [spec.source() for spec in specs.values()]
    return " ".join(parts)


def _codes(labels: Sequence[str]) -> str:
    return ", ".join(f"`{lab}`" for lab in labels)


@dataclass
class GridResult:
    """The rows of the table and the records kept for the figures.

    Attributes:
        rows: one summary row per task x scenario x policy (in that nesting order).
        kept: ``(task, scenario) -> label -> Rollouts`` of the first episode, for the scenarios in
            ``keep_scenarios`` (the overlay figures).
        thesis: ``(task, label) -> Rollouts`` of one episode from the thesis's initial state.
        controllers: ``(task, label) -> policy`` of the thesis runs (for its parameters, e.g. ``c1``).
        episodes: ``(task, scenario) -> label -> runs``: each pooled row's per-episode metrics (with
            ``settling_time_settled``), one mapping per run (training seed, in order; one for a
            controller), for the paired comparisons (:mod:`smc_gym.paired`).
        compute: ``(task, label) -> samples``: each policy's per-call compute in microseconds per
            env-step, one array per job (a trained algorithm's row pools its seeds', and each seed
            has its own), for ``compute.csv`` (:mod:`smc_gym.compute`; measured, not reproducible).
    """

    rows: list[dict[str, Any]] = field(default_factory=list)
    kept: dict[tuple[str, str], dict[str, Rollouts]] = field(default_factory=dict)
    thesis: dict[tuple[str, str], Rollouts] = field(default_factory=dict)
    controllers: dict[tuple[str, str], Any] = field(default_factory=dict)
    episodes: dict[tuple[str, str], dict[str, Runs]] = field(default_factory=dict)
    compute: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)


# Which controller the single-rollout thesis figures show, in order of preference,
# and the fixed/adaptive pair of III.21-III.23.
THESIS_CONTROLLERS = ("asmc", "asmc-thesis", "smc", "smc-sign")
FIXED_GAIN = ("smc", "smc-sign")
ADAPTIVE_GAIN = ("asmc", "asmc-thesis")


@dataclass(frozen=True)
class GridProgress:
    """One finished job of :func:`run_grid`, as its ``progress`` callback gets it.

    Attributes:
        rows: the job's table rows as ``task/scenario/policy`` (none for a thesis run).
        work: the job's share of the grid's work, by the jobs' scheduling costs (the shares of
            every job sum to 1): what a progress bar can advance by, so that its estimate of the
            time left weighs a large cell as large.
    """

    rows: tuple[str, ...]
    work: float


def run_grid(policies: Mapping[str, Mapping[str, PolicyEntry]], scenarios: Sequence[str], n_episodes: int = 20,
             seed: int = DEFAULT_SEED, keep_scenarios: Sequence[str] = ("nominal",), thesis_runs: bool = True,
             progress: Callable[[GridProgress], None] | None = None, jobs: int | None = 1, backend: str = "local",
             address: str | None = None, store: JobStore | None = None,
             on_plan: Callable[[Sequence[Job]], None] | None = None) -> GridResult:
    """Run every task's policies in every scenario on the seeds ``seed ..``.

    The cells are independent jobs (:mod:`smc_gym.runner`): on
    ``backend="local"`` in ``jobs`` worker processes (1: here), on ``"ray"``
    as Ray tasks. A cell is a task in some of the scenarios (all of them
    unless it would pass :data:`MAX_CELL_ENV_STEPS`, :func:`scenario_groups`)
    and runs all its policies and scenarios in one
    :func:`~smc_gym.evaluation.run_batch`, each policy called once per step
    for all its scenarios and episodes; the thesis runs
    are jobs beside the cells. The factories must be picklable, as
    :func:`factories`' are. The result does not depend on the backend, the
    number of workers or how the scenarios are grouped (tested).

    Args:
        policies: task -> (label -> factory or :class:`TrainedSeeds`), as from :func:`factories`.
            A trained algorithm gives one row over all its training seeds (labelled with the
            algorithm), then one row per seed (:func:`smc_gym.tables.seed_label`).
        scenarios: scenario names.
        n_episodes: episodes (seeds) per task x scenario x policy (x training seed).
        seed: base seed.
        keep_scenarios: scenarios whose first episode is kept for the figures (the record
            without the policies' diagnostics; the thesis runs have theirs).
        thesis_runs: also run one episode from the thesis's initial state (nominal scenario)
            for the controllers the thesis's figures show.
        progress: called with the :class:`GridProgress` of each job as it finishes.
        jobs: ``local``: worker processes (``None``: the runner's default); ``ray``: at most
            this many cells at once.
        backend: ``"local"`` or ``"ray"``.
        address: ``ray`` only: the cluster to join (default ``RAY_ADDRESS``, else a Ray runtime
            started for the run).
        store: keeps each job's result as it finishes and reuses those it kept
            (:class:`smc_gym.jobstore.JobStore`, :func:`smc_gym.runner.run_jobs`): a run stopped
            midway resumes with the same result.
        on_plan: called with the grid's jobs before any runs (e.g. to say how many ``store`` keeps).

    Raises:
        smc_gym.runner.JobError: a cell failed (the message names it); nothing is returned.
    """
    _check_grid(scenarios, jobs)
    for task, named in policies.items():
        for label, entry in named.items():
            if not isinstance(entry, TrainedSeeds):
                check_not_a_class(entry, f"policies[{task!r}][{label!r}]")
    cells = [(task, group, labels) for task in policies
             for group, labels in cell_groups(policies[task], _max_steps(task), scenarios, n_episodes)]
    work = [_cell_job(task, group, {label: policies[task][label] for label in labels}, n_episodes, seed,
                      keep_scenarios) for task, group, labels in cells]
    controllers, thesis_work = _thesis_jobs(policies, seed) if thesis_runs else ({}, [])
    work += thesis_work
    chapter2_run = len(thesis_work) > len(controllers)

    total_cost = sum(job.cost for job in work)
    if on_plan is not None:
        on_plan(work)

    def report(k: int, out: Any) -> None:
        rows = tuple(f"{row['task']}/{row['scenario']}/{row['policy']}" for row in out[0]) if k < len(cells) else ()
        progress(GridProgress(rows, work[k].cost / total_cost))  # type: ignore[misc]

    outs = run_jobs(work, backend=backend, workers=jobs, address=address,
                    on_result=report if progress is not None else None, store=store)
    result = GridResult(controllers=controllers)
    for (task, _, _), (rows, kept, episodes, compute) in zip(cells, outs):
        result.rows.extend(rows)
        for label, samples in compute.items():
            result.compute.setdefault((task, label), []).extend(samples)
        for scenario, runs in kept.items():
            result.kept.setdefault((task, scenario), {}).update(runs)
        for scenario, runs in episodes.items():
            result.episodes.setdefault((task, scenario), {}).update(runs)
    # A task's policies may be split over jobs, each with every scenario (consecutive policies per
    # job, jobs in order): a stable sort by task and scenario restores the tables' nesting order.
    order = {(task, scenario): k for k, (task, scenario) in enumerate(
        (task, scenario) for task in policies for scenario in scenarios)}
    result.rows.sort(key=lambda row: order[(row["task"], row["scenario"])])
    result.thesis.update(zip(controllers, outs[len(cells):len(cells) + len(controllers)]))
    if chapter2_run:
        result.thesis.update({(chapter2.TASK, label): r for label, r in outs[-1].items()})
    return result


def _cell_job(task: str, group: Sequence[str], named: Mapping[str, PolicyEntry], n_episodes: int, seed: int,
              keep_scenarios: Sequence[str]) -> Job:
    """The job of one cell of :func:`run_grid`: a task in the scenarios ``group``."""
    return Job(_run_cell, (task, group, dict(named), n_episodes, seed, tuple(s for s in group if s in keep_scenarios)),
               label=(f"task={task} scenario{'s' * (len(group) > 1)}={','.join(group)} "
                      f"policies={','.join(named)} seeds={seed}..{seed + n_episodes - 1}"),
               cost=_cell_cost(_max_steps(task), _n_rollouts(named), len(group) * n_episodes),
               inputs=tuple(folder for entry in named.values() if isinstance(entry, TrainedSeeds)
                            for _, folder in entry.folders)
               + tuple(path for entry in named.values() for path in getattr(entry, "inputs", ())))


MAX_CELL_ENV_STEPS = 8_000_000
"""At most this many env-steps (envs x steps per episode) in one job of :func:`run_grid`
(:func:`cell_groups`): a larger grid (more policies, scenarios or episodes) splits into
jobs the workers share, instead of one that the others wait for. (Memory does not bound it:
the metrics are accumulated per env while the episodes run,
:class:`~smc_gym.summaries.EpisodeSummaries`.) The default evaluation's square task
(31 runs x 4 scenarios x 20 episodes x 6000 steps = 14.9 million) runs as two jobs."""

POLICY_CALL_ENV_STEPS = 150
"""How many env-steps cost about as much as one policy call: the weight of a job's policy calls
in its scheduling cost (:func:`_cell_cost`), a rough ratio for the square task's cell (15 policies
x 80 envs). It orders the jobs and weighs the progress bar's steps (:class:`GridProgress`); no
number of the results depends on it."""


def cell_groups(named: Mapping[str, PolicyEntry], max_steps: int, scenarios: Sequence[str],
                n_episodes: int) -> list[tuple[tuple[str, ...], tuple[str, ...]]]:
    """A task's jobs for :func:`run_grid`: ``(scenarios, policy labels)`` each, at most
    :data:`MAX_CELL_ENV_STEPS` env-steps per job where a split allows it.

    A large task splits its policies first, consecutive ones together and as even in work as
    the labels allow, each group in every scenario: a policy then runs in one job and is called
    once per step for all its scenarios' episodes (a call's fixed cost, paid once per step, is
    most of a small batch's). Only a group that is still too large, a single policy whose class
    declares a ``step_cost`` (the nonlinear MPC's solve per env) say, splits its scenarios too
    (:func:`scenario_groups`), so that workers or a Ray cluster share them."""
    labels = list(named)
    work = [_n_rollouts({label: named[label]}, weighted=True) * n_episodes * max_steps * len(scenarios)
            for label in labels]
    n_groups = min(len(labels), max(1, -(-sum(work) // MAX_CELL_ENV_STEPS)))
    groups: list[list[str]] = [[] for _ in range(n_groups)]
    done, total = 0, sum(work)
    for label, w in zip(labels, work):
        # The group whose share of the work the label's middle falls in: consecutive, even groups.
        g = min(n_groups - 1, int((done + w / 2) * n_groups // max(1, total)))
        groups[g].append(label)
        done += w
    return [(tuple(part), tuple(group)) for group in groups if group
            for part in scenario_groups({label: named[label] for label in group}, max_steps, scenarios,
                                        n_episodes)]


def scenario_groups(named: Mapping[str, PolicyEntry], max_steps: int, scenarios: Sequence[str],
                    n_episodes: int) -> list[tuple[str, ...]]:
    """Scenarios of one job's policies as jobs, consecutive ones together: as many as fit into
    :data:`MAX_CELL_ENV_STEPS` env-steps per job. All of a task's scenarios in one job call each
    policy once per step for all of them, rather than once per scenario. A policy whose class
    declares ``step_cost`` (env-steps' worth of work per env-step of its own: the nonlinear MPC's
    solve per env) counts that many times, so that its scenarios run as separate jobs."""
    per_scenario = _n_rollouts(named, weighted=True) * n_episodes * max_steps
    size = max(1, min(len(scenarios), MAX_CELL_ENV_STEPS // max(1, per_scenario)))
    n_jobs = -(-len(scenarios) // size)
    size = -(-len(scenarios) // n_jobs)  # as even as the count allows: 4 scenarios in 2 jobs, not 3 + 1
    return [tuple(scenarios[k:k + size]) for k in range(0, len(scenarios), size)]


def _max_steps(task: str) -> int:
    return EnvConfig(task=task).max_steps


def _cell_cost(max_steps: int, n_policies: int, envs_per_policy: int) -> float:
    """A job's relative running time: per step, each policy's call and its envs' steps."""
    return float(max_steps * n_policies * (POLICY_CALL_ENV_STEPS + envs_per_policy))


def _thesis_jobs(policies: Mapping[str, Mapping[str, PolicyEntry]], seed: int
                 ) -> tuple[dict[tuple[str, str], Any], list[Job]]:
    """The single-episode runs of the thesis's figures as jobs (the cheapest, so they run last and fill
    the workers' gaps), and the controllers they run, kept for the figures' parameters: one job per
    controller, then, if chapter II's task is in ``policies``, one job of its runs (its own controllers)."""
    controllers: dict[tuple[str, str], Any] = {}
    work = []
    for task, named in policies.items():
        env = make_env(task)
        for label in thesis_labels(task, named):
            controllers[(task, label)] = named[label](env)  # type: ignore[operator]
            work.append(Job(_thesis_run, (controllers[(task, label)], task, label, seed),
                            label=f"thesis run task={task} policy={label}", cost=TASKS[task].horizon / 2))
    if chapter2.TASK in policies:
        work.append(Job(chapter2.thesis_runs, (seed,), label=f"thesis runs task={chapter2.TASK}",
                        cost=TASKS[chapter2.TASK].horizon))
    return controllers, work


def _thesis_run(policy: Any, task: str, label: str, seed: int) -> Rollouts:
    """One episode of ``task`` from the thesis's initial state (nominal scenario), for its figures."""
    return compare({label: policy}, task, "nominal", 1, seed, initial_state=THESIS_INITIAL_STATE)[label]


def _n_rollouts(named: Mapping[str, PolicyEntry], weighted: bool = False) -> int:
    """The rollouts of ``named`` (a trained algorithm's seeds each); ``weighted``: each counted
    :func:`_step_cost` times."""
    return sum(len(e.folders) if isinstance(e, TrainedSeeds) else _step_cost(e) if weighted else 1
               for e in named.values())


def _step_cost(entry: Any) -> int:
    """The ``step_cost`` that a policy (or the class of a factory ``Class.from_env``) declares, else 1."""
    owner = getattr(entry, "__self__", entry)
    cost = getattr(owner, "step_cost", 1)
    return int(cost) if isinstance(cost, (int, float)) and cost >= 1 else 1


def _check_grid(scenarios: Sequence[str], jobs: Any) -> None:
    for s in scenarios:
        if s not in SCENARIOS:
            raise ValueError(f"scenarios must be names of {tuple(SCENARIOS)}, got {s!r}")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs must be None or an integer >= 1, got {jobs!r}")


def _run_cell(task: str, scenarios: Sequence[str], named: Mapping[str, PolicyEntry], n_episodes: int, seed: int,
              keep: Sequence[str]) -> tuple[list[dict[str, Any]], dict[str, dict[str, Rollouts]],
                                            dict[str, dict[str, Runs]], dict[str, list[np.ndarray]]]:
    """One task in some scenarios: the summary row(s) of each scenario and policy, for the
    scenarios in ``keep`` each policy's first episode (label -> record, without the policies' diagnostics),
    each scenario's per-episode metrics (scenario -> label -> runs, :attr:`GridResult.episodes`), and
    each table label's and training seed's compute samples (:attr:`GridResult.compute`).

    Every policy, training seed and scenario runs in one :func:`~smc_gym.evaluation.run_batch`,
    which keeps the episodes' metrics (:class:`~smc_gym.summaries.EpisodeSummaries`) and the
    full record of the kept episodes only.
    """
    env = make_env(task)
    runnable: dict[str, Any] = {}  # run label -> policy, in row order
    for label, entry in named.items():
        if isinstance(entry, TrainedSeeds):
            runnable.update({seed_label(label, k): checkpoints.load(folder, trust=entry.trust)
                             for k, folder in entry.folders})
        else:
            runnable[label] = entry(env)
    if len(runnable) != _n_rollouts(named):
        raise ValueError(f"policy labels and per-seed labels must differ, got {list(named)}")
    seeds = episode_seeds(n_episodes, seed)
    kept_scenarios = [c for c, scenario in enumerate(scenarios) if scenario in keep]
    # Each run's first episode in the kept scenarios, run after run (the batch's env order).
    kept_envs = [(g * len(scenarios) + c) * len(seeds) for g in range(len(runnable)) for c in kept_scenarios]
    summaries = EpisodeSummaries()
    # The overlay figures read the kept episodes' states and forces, not the policies' diagnostics:
    # without them each sliding-mode law runs its compiled predict.
    kept = RecordRollouts(task=task, diagnostics=False, envs=kept_envs)
    with _one_thread(torch_too=any(isinstance(e, TrainedSeeds) or getattr(e, "uses_torch", False)
                                   for e in named.values())):
        batch = run_batch(runnable, [EnvConfig(**env_kwargs_of(task, s)) for s in scenarios], seeds,
                          recorder=Fanout(summaries, kept) if kept_envs else summaries)
    episodes = summaries.result()

    def metrics(run: str, c: int) -> dict[str, Any]:
        envs = batch.envs(run, c)
        return episodes.block(envs.start, envs.stop).metrics

    def first_episode(run: str, c: int) -> Rollouts:
        row = batch.labels.index(run) * len(kept_scenarios) + kept_scenarios.index(c)
        return kept.part(row, row + 1)

    kept_runs = {scenarios[c]: {label: _first_run(first_episode(_first_label(label, entry), c), label, scenarios[c])
                                for label, entry in named.items()} for c in kept_scenarios}
    return (_cell_rows(task, scenarios, named, seeds[0], metrics), kept_runs, _cell_episodes(scenarios, named, metrics),
            _cell_compute(named, batch.compute_us))


def _cell_compute(named: Mapping[str, PolicyEntry], compute_us: Mapping[str, np.ndarray]
                  ) -> dict[str, list[np.ndarray]]:
    """label -> the cell's compute samples: a baseline's, a trained algorithm's (every seed's), then
    each training seed's under its own label (``ppo/seed1``)."""
    out: dict[str, list[np.ndarray]] = {}
    for label, entry in named.items():
        runs = [seed_label(label, k) for k in entry.seeds] if isinstance(entry, TrainedSeeds) else [label]
        out[label] = [compute_us[run] for run in runs]
    for label, entry in named.items():
        if isinstance(entry, TrainedSeeds):
            out.update({seed_label(label, k): [compute_us[seed_label(label, k)]] for k in entry.seeds})
    return out


def _cell_episodes(scenarios: Sequence[str], named: Mapping[str, PolicyEntry],
                   metrics: Callable[[str, int], dict[str, Any]]) -> dict[str, dict[str, Runs]]:
    """Each scenario's per-episode metrics of a cell (copies: the job's batch is not kept alive)."""

    def run(label: str, c: int) -> dict[str, Any]:
        return with_settled({m: np.array(v) for m, v in metrics(label, c).items()})

    return {scenario: {label: tuple(run(seed_label(label, k), c) for k in entry.seeds)
                       if isinstance(entry, TrainedSeeds) else (run(label, c),)
                       for label, entry in named.items()} for c, scenario in enumerate(scenarios)}


def _first_label(label: str, entry: PolicyEntry) -> str:
    """The run label of a table row's first run: the policy's, or its first training seed's."""
    return seed_label(label, entry.seeds[0]) if isinstance(entry, TrainedSeeds) else label


def _first_run(r: Rollouts, label: str, scenario: str) -> Rollouts:
    r.policy, r.scenario = label, scenario
    return r


def _cell_rows(task: str, scenarios: Sequence[str], named: Mapping[str, PolicyEntry], first_seed: int,
               metrics: Callable[[str, int], dict[str, Any]]) -> list[dict[str, Any]]:
    """The table rows of a cell, scenario after scenario, from ``metrics(run label, scenario index)``:
    one per baseline, and per trained algorithm a pooled row then one per training seed."""
    labels = {"task": task, "seed": first_seed}
    rows: list[dict[str, Any]] = []
    for c, scenario in enumerate(scenarios):
        for label, entry in named.items():
            if isinstance(entry, TrainedSeeds):
                per_seed = [metrics(seed_label(label, k), c) for k in entry.seeds]
                rows.append(pooled_metrics_row(per_seed, entry.seeds, policy=label, scenario=scenario, **labels))
                rows.extend(metrics_row(values, policy=seed_label(label, k), scenario=scenario,
                                        training_seeds=str(k), **labels) for k, values in zip(entry.seeds, per_seed))
            else:
                rows.append(metrics_row(metrics(label, c), policy=label, scenario=scenario, **labels))
    return rows


@contextlib.contextmanager
def _one_thread(torch_too: bool) -> Iterator[None]:
    """One thread for the env kernel and (``torch_too``, where trained policies run) for torch while
    a cell runs, wherever it runs: the cells are the parallelism, as in the runner's worker
    processes, and a fixed torch thread count keeps the numbers independent of the machine. A cell
    of a task's scenarios has batches large enough for the kernel's threads (1200 envs); run here
    (``jobs=1``) beside torch's threads, the kernel's would compete with them for the same cores."""
    import numba

    kernel_threads = numba.get_num_threads()
    numba.set_num_threads(1)
    torch = None
    if torch_too:
        import torch

        torch_threads = torch.get_num_threads()
        torch.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(kernel_threads)
        if torch is not None:
            torch.set_num_threads(torch_threads)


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
                     functools.partial(plotting.plot_fixed_vs_adaptive, fixed[0], adaptive[0])))
    for (task, scenario), runs in result.kept.items():
        jobs.append((f"overlay_{task}_{scenario}.png", functools.partial(plotting.plot_overlay, runs)))
    pooled = [row for row in result.rows if not is_seed_row(row)]
    for task in dict.fromkeys(row["task"] for row in pooled):
        task_rows = [row for row in pooled if row["task"] == task]  # what the chart of the task reads
        jobs.append((f"metrics_{task}.png",
                     functools.partial(plotting.plot_metric_bars, task_rows, CHART_METRICS, task=task)))
    return jobs


def _single(plotting: Any, key: str, r: Rollouts, c1: float, c2: float) -> Callable[[], Any]:
    # Partials of module functions, not closures: a figure job pickles into a worker process.
    if key == "phase":
        return functools.partial(plotting.plot_phase, r, 0, c1=c1, c2=c2)
    maker = {"states": plotting.plot_states, "errors": plotting.plot_errors, "surfaces": plotting.plot_surfaces,
             "control": plotting.plot_control, "theta_z": plotting.plot_theta_z, "gain": plotting.plot_gain}[key]
    return functools.partial(maker, r, 0)


def first_figures(paths: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """The two figures to open first among the written ``paths``: every policy on one episode
    (``overlay_<task>_nominal.png``) and the metrics per policy in every scenario
    (``metrics_<task>.png``), of the square wave (the hardest task: a jump of 4 m every 10 s)
    where it ran, else of the first task of :data:`~smc_gym.tasks.TASKS` that has them."""
    figures = {Path(p).name: Path(p) for p in paths}
    order = ["square", *(task for task in TASKS if task != "square")]
    chosen = []
    for name in ("overlay_{}_nominal.png", "metrics_{}.png"):
        found = next((figures[name.format(task)] for task in order if name.format(task) in figures), None)
        if found is not None:
            chosen.append(found)
    return chosen


def report_preamble(n_episodes: int, seed: int, command: str, labels: Iterable[str] = (),
                    specs: Mapping[str, PolicySpec] | None = None) -> str:
    """The Markdown text above the table of ``summary.md``; ``labels``: the policies of the
    table, whose sources (:func:`policy_sources`, with the user's ``specs``) it names."""
    sources = policy_sources(labels, specs)
    return (f"# Baseline evaluation\n\nRegenerate: `{command}`\n\n"
            + (f"Policies: {sources}\n\n" if sources else "") +
            f"Each row: one policy on one task and scenario, over {n_episodes} episodes "
            f"(reset seeds {seed}..{seed + n_episodes - 1}, the same for every policy). "
            "A trained algorithm (ppo, sac, ppo-dr) has one row over all its training seeds (`training seeds`: "
            "which; every aggregate over all (training seed, episode) pairs) and one row per seed "
            "(`ppo/seed1`). Cells are the mean over the episodes, with the mean of the worst 10 % of episodes in "
            "parentheses (worst = highest, except for success, settled and return: lowest). In brackets: the "
            "95 % interval of the mean, a stratified bootstrap over episodes within each training seed (one "
            "stratum for a controller that is not trained; resampling seed 0, 2000 resamples), for success the "
            "Wilson interval of the pooled count. The intervals hold the training seeds fixed: they say how "
            "precisely these episodes measure these checkpoints, not how another training run would do, and "
            "each is for one row alone: two policies are compared episode by episode in the paired "
            "differences below (`paired.csv`), not by whether their intervals overlap. "
            "`summary.csv` also has the interquartile mean "
            "(IQM) with its interval and, per metric, "
            "`<metric>_n`: the episodes where it is defined, over which its interval is computed. "
            "Settling time of an episode: the latest, over the reference segments, of the time from a "
            "segment's start until |x - x_d| <= 0.05 m and |theta| <= 0.02 rad hold for the rest of it (at "
            "least its last 2 s); `settled`: the fraction of episodes where every segment settled; "
            "`settling*`: the mean settling time of those episodes (`summary.csv`'s `settling_time_mean` is "
            "`inf` as soon as one episode never settles). Energy: integral of u^2 dt. Chattering: total variation "
            "of the force per second. `-`: does not apply. All metrics: `summary.csv` (columns: "
            "`smc_gym/tables.py`); formulas: `smc_gym/metrics.py`. Each policy's compute per control step "
            "(microseconds of `predict` per env-step, median and 99th percentile over its calls, batched as the "
            "evaluation runs it): `compute.md` and `compute.csv` (`smc_gym/compute.py`), a measurement of this "
            "machine that this file leaves out so that its bytes depend only on the seeds.\n\n")


def write_report(result: GridResult, out_dir: str | os.PathLike[str], n_episodes: int, seed: int, command: str,
                 figures: bool = True, progress: Callable[[str], None] | None = None,
                 jobs: int | None = 1, reference: str | None = None,
                 specs: Mapping[str, PolicySpec] | None = None) -> list[Path]:
    """Write ``summary.csv``, ``paired.csv``, ``summary.md``, ``compute.csv`` and ``compute.md`` (where ``result`` has
    compute samples: each policy's per-step compute, :mod:`smc_gym.compute`) and (``figures``) the
    PNGs under ``out_dir/figures``, each atomically. Returns the written paths.

    ``jobs``: worker processes drawing the figures (1: here, one after the other;
    ``None``: the runner's default); the files do not depend on it. ``reference``: the policy the
    others are compared with, episode by episode (:mod:`smc_gym.paired`; ``None``:
    :func:`smc_gym.paired.default_reference` of the table's policies). ``specs``: the user's policy
    specs by label, for where ``summary.md`` says each policy came from (:func:`policy_sources`).

    Raises:
        ValueError: ``reference`` is not one of the table's policies (before any file is written).
    """
    out = Path(out_dir)
    labels = _row_policies(result.rows)
    reference = (default_reference(labels) if labels else "") if reference is None else \
        check_reference(reference, labels)
    paired = paired_rows(result.episodes, reference) if reference else []
    paths = [write_summary_csv(result.rows, out / "summary.csv"), write_paired_csv(paired, out / "paired.csv"),
             atomic_write_text(out / "summary.md",
                               report_preamble(n_episodes, seed, command, labels, specs)
                               + "## Overview\n\n" + overview_markdown(result.rows)
                               + "\n" + paired_section(paired, reference)
                               + "\n## All runs\n\n" + summary_markdown(result.rows, keys=SEED_LABEL_KEYS))]
    if result.compute:
        compute = compute_rows(result.compute)
        paths += [write_compute_csv(compute, out / "compute.csv"), write_compute_markdown(compute, out / "compute.md")]
    if not figures:
        return paths
    drawings = figure_jobs(result)
    if jobs == 1:  # here, one after the other (an error is the plotting's own)
        for name, make in drawings:
            paths.append(_save_figure(make, out / "figures" / name))
            if progress is not None:
                progress(name)
        return paths
    work = [Job(_save_figure, (make, out / "figures" / name), label=f"figure {name}",
                cost=2.0 if name.startswith("metrics_") else 1.0)  # the bar charts take about twice as long
            for name, make in drawings]
    paths.extend(run_jobs(work, workers=jobs, on_result=None if progress is None else
                          lambda k, _: progress(drawings[k][0])))  # type: ignore[misc]
    return paths


def _row_policies(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The policies of the pooled rows, in table order."""
    return list(dict.fromkeys(row["policy"] for row in rows if not is_seed_row(row)))


def _save_figure(make: Callable[[], Any], path: Path) -> Path:
    """Draw one figure and write it (a job: the figures are drawn in worker processes)."""
    from .plotting import save_figure

    return save_figure(make(), path)


def validate_names(kind: str, values: Sequence[str], allowed: Sequence[str]) -> list[str]:
    """``values`` if each is in ``allowed`` (duplicates dropped, order kept), else ``ValueError``."""
    if not values:
        raise ValueError(f"{kind} must name at least one of {', '.join(allowed)}")
    for v in values:
        if v not in allowed:
            raise ValueError(f"unknown {kind} value {v!r}{did_you_mean(v, allowed)}; allowed: {', '.join(allowed)}")
    return list(dict.fromkeys(values))


ALL_TASKS: tuple[str, ...] = tuple(TASKS)
ALL_SCENARIOS: tuple[str, ...] = tuple(SCENARIOS)


def n_runs(policies: Mapping[str, Mapping[str, PolicyEntry]], scenarios: Sequence[str]) -> int:
    """How many table rows :func:`run_grid` makes: one per task x scenario x baseline, and per
    trained algorithm one pooled row plus one per training seed."""
    return sum(len(e.folders) + 1 if isinstance(e, TrainedSeeds) else 1
               for named in policies.values() for e in named.values()) * len(scenarios)


__all__ = [
    "ADAPTIVE_GAIN", "ALL_SCENARIOS", "ALL_TASKS", "CHART_METRICS", "FIXED_GAIN", "MAX_CELL_ENV_STEPS", "PPO",
    "RL_ALGORITHMS", "THESIS_CONTROLLERS", "THESIS_INITIAL_STATE", "Factory", "GridProgress", "GridResult",
    "PolicyEntry", "TrainedSeeds", "cell_groups", "factories", "figure_jobs", "find_checkpoints", "first_figures",
    "n_runs", "policy_names", "policy_sources", "report_preamble", "resolve_policy_names", "run_grid",
    "scenario_groups", "thesis_labels", "validate_names", "write_report",
]
