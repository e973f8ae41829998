"""Comparisons that keep the episodes' metrics, not their records:
:func:`compare_metrics` runs :func:`smc_gym.evaluation.compare_scenarios`'
episodes (every policy and scenario of a task in one vector env, each policy
called once per step for all of them) and keeps of each episode its metrics,
accumulated while it runs (:class:`smc_gym.summaries.EpisodeSummaries`, ~150
bytes per env instead of the full record's ~100 per env-step and more with
diagnostics), and the full record of a few episodes only (the figures' first
episodes). The baseline evaluation (:mod:`smc_gym.report`) runs a task's cell
with it.

It sits above :mod:`smc_gym.evaluation` (its loop and layout) and
:mod:`smc_gym.summaries` (the compact recorder).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .evaluation import (
    _ENV_FIELDS,
    DEFAULT_SEED,
    PolicyOrFactory,
    RecordRollouts,
    _build_policies,
    _rollout_groups,
    _rows,
    _scenario_configs,
    _scenario_venv,
    episode_seeds,
)
from .rollouts import Rollouts
from .scenarios import Scenario
from .summaries import EpisodeSummaries


@dataclass
class ScenarioMetrics:
    """What :func:`compare_metrics` returns.

    Attributes:
        task: the task.
        seeds: the reset seeds of every scenario and policy.
        metrics: scenario name -> label -> metric name -> ``(n_episodes,)``: the values of
            :func:`smc_gym.metrics.episode_metrics` on the full record.
        kept: scenario name -> label -> :class:`Rollouts` of the episodes ``keep`` named
            (diagnostics included), for the scenarios it named.
    """

    task: str
    seeds: list[int]
    metrics: dict[str, dict[str, dict[str, np.ndarray]]]
    kept: dict[str, dict[str, Rollouts]]


def compare_metrics(policies: Mapping[str, PolicyOrFactory], task: str, scenarios: Sequence[str | Scenario],
                    n_episodes: int = 20, seed: int = DEFAULT_SEED, *, env_kwargs: Mapping[str, Any] | None = None,
                    keep: Mapping[str, Sequence[int]] | None = None, diagnostics: bool = True) -> ScenarioMetrics:
    """:func:`compare_scenarios`' runs, keeping of each episode only its
    metrics, and the full record (with diagnostics) only of the episodes
    ``keep`` names: scenario name -> episode indices (``0 .. n_episodes - 1``).
    The metrics are accumulated while the episodes run
    (:class:`smc_gym.summaries.EpisodeSummaries`) instead of taken from the
    full record, and are the same numbers (tested), as are the kept records.
    Arguments and errors as :func:`compare_scenarios`'s, and ``diagnostics``:
    whether the kept records hold the policies' diagnostics
    (``predict_with_diagnostics``); without them a sliding-mode law takes its
    compiled ``predict`` at every step, which is most of its cost.

    Raises:
        ValueError: ``keep`` names a scenario not in ``scenarios`` or an episode out of range.
    """
    seeds = episode_seeds(n_episodes, seed)
    chosen, configs = _scenario_configs(task, scenarios, env_kwargs)
    kept_rows = _kept_rows(keep or {}, [s.name for s in chosen], len(seeds))  # rows of a policy's block
    built = _build_policies(policies, configs[0])
    n_block, n_groups = len(chosen) * len(seeds), len(built)
    summaries = EpisodeSummaries()
    kept_envs = _KeptEnvs(RecordRollouts(task), [g * n_block + j for g in range(n_groups) for j in kept_rows])
    acts = [_BlockActs(kept_rows, diagnostics) for _ in built]
    venv = _scenario_venv(configs, n_groups, len(seeds))
    try:
        env_side = _Fanout([summaries, kept_envs] if kept_rows else [summaries])
        _rollout_groups(list(built.values()), venv, seeds * len(chosen) * n_groups, env_side, acts, None, True)
    finally:
        venv.close()
    # Each block's act recorder holds its envs' final policy states (the metrics' final adaptive gain):
    # the summaries get them all in one act call over every env, what they keep from the loop's calls.
    finals = [a.last if a.last is not None else np.full(n_block, math.nan) for a in acts]
    summaries.act(0, slice(None), np.zeros((n_groups * n_block, 1)),
                  None if all(a.last is None for a in acts) else np.concatenate(finals), None)
    episodes = summaries.result().metrics
    n = len(seeds)
    metrics = {scenario.name: {label: {name: values[g * n_block + s * n:g * n_block + (s + 1) * n]
                                       for name, values in episodes.items()}
                               for g, label in enumerate(built)}
               for s, scenario in enumerate(chosen)}
    kept = {} if not kept_rows else _kept_records(kept_envs.inner.result(), acts, list(built), kept_rows,
                                                  [s.name for s in chosen], n, task)
    return ScenarioMetrics(task=task, seeds=seeds, metrics=metrics, kept=kept)


def _kept_records(env_side: Rollouts, acts: Sequence[_BlockActs], labels: Sequence[str], kept_rows: Sequence[int],
                  names: Sequence[str], n_episodes: int, task: str) -> dict[str, dict[str, Rollouts]]:
    """scenario -> label -> the kept episodes' records: each policy's act record with its envs' rows
    of the env's side (``env_side`` holds ``len(kept_rows)`` rows per policy, in policy order)."""
    k = len(kept_rows)
    out: dict[str, dict[str, Rollouts]] = {}
    scenario_of = [row // n_episodes for row in kept_rows]  # ascending: the rows are scenario-major
    for g, (label, act) in enumerate(zip(labels, acts)):
        r = act.record
        for name in _ENV_FIELDS:
            setattr(r, name, getattr(env_side, name)[g * k:(g + 1) * k])
        _clear_past_end(r)
        for s in dict.fromkeys(scenario_of):
            first, count = scenario_of.index(s), scenario_of.count(s)
            part = r.block(first, first + count)
            part.policy, part.task, part.scenario = label, task, names[s]
            out.setdefault(names[s], {})[label] = part
    return out


def _kept_rows(keep: Mapping[str, Sequence[int]], names: Sequence[str], n_episodes: int) -> list[int]:
    """The rows of a policy's block (scenario-major, as the layout) of the episodes ``keep`` names."""
    if not isinstance(keep, Mapping):
        raise TypeError(f"keep must be a mapping scenario name -> episode indices, got {keep!r}")
    rows = []
    for s, name in enumerate(names):
        for i in sorted(set(keep.get(name, ()))):
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n_episodes:
                raise ValueError(f"keep[{name!r}] must hold episode indices 0..{n_episodes - 1}, got {i!r}")
            rows.append(s * n_episodes + int(i))
    unknown = set(keep) - set(names)
    if unknown:
        raise ValueError(f"keep names scenarios {sorted(unknown)} that are not run; scenarios: {list(names)}")
    return rows


class _Fanout:
    """The env's side of the loop (begin, reset, step, end) handed to several recorders."""

    def __init__(self, recorders: Sequence[Any]) -> None:
        self.recorders = list(recorders)

    def begin(self, *args: Any) -> None:
        for r in self.recorders:
            r.begin(*args)

    def reset(self, *args: Any) -> None:
        for r in self.recorders:
            r.reset(*args)

    def step(self, *args: Any) -> None:
        for r in self.recorders:
            r.step(*args)

    def end(self, *args: Any) -> None:
        for r in self.recorders:
            r.end(*args)


_INFO_RECORDED = ("state", "reference", "force", "disturbance")  # the info entries RecordRollouts reads


class _KeptEnvs:
    """The env's side of a full record (``inner``, a :class:`RecordRollouts`) of the envs ``index`` only.

    It records every kept env at every step, also one whose episode has ended
    (cheaper than following which are running); :func:`_clear_past_end` blanks
    those samples afterwards, as :class:`RecordRollouts` leaves them.
    """

    def __init__(self, inner: RecordRollouts, index: Sequence[int]) -> None:
        self.inner, self.index = inner, np.asarray(index, dtype=np.int64)

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int], policy: str) -> None:
        self.n = n
        self.local = np.full(n, -1, dtype=np.int64)  # env -> its row in the record, -1: not kept
        self.local[self.index] = np.arange(self.index.size)
        self.inner.begin(self.index.size, steps, dt, [seeds[i] for i in self.index.tolist()], policy)

    def _info(self, info: Mapping[str, Any]) -> dict[str, np.ndarray]:
        return {key: _rows(info[key], self.n)[self.index] for key in _INFO_RECORDED if key in info}

    def reset(self, obs: np.ndarray, info: Mapping[str, Any], params: Sequence[Any]) -> None:
        self.inner.reset(obs[self.index], self._info(info), [params[i] for i in self.index.tolist()])

    def step(self, k: int, rows: np.ndarray | slice, obs: np.ndarray, reward: np.ndarray,
             info: Mapping[str, Any]) -> None:
        self.inner.step(k, slice(None), obs[self.index], reward[self.index], self._info(info))

    def end(self, ended: np.ndarray, k: int, terminated: np.ndarray, failures: Sequence[str]) -> None:
        local = self.local[ended]
        mine = np.flatnonzero(local >= 0)
        if mine.size:
            self.inner.end(local[mine], k, terminated[mine], [failures[j] for j in mine.tolist()])


class _BlockActs:
    """The act side of one policy's block in :func:`compare_metrics`: the last
    policy state of each env while it runs (what the metrics read, as
    :class:`smc_gym.summaries.EpisodeSummaries` keeps it) and, in ``record``,
    the act fields (action, policy state, diagnostics) of the block rows
    ``kept`` at every step (blanked past each episode's end afterwards), as
    :class:`RecordRollouts` would record them. It runs at every step of every
    policy, so a single kept row (the evaluation's case) is written by scalar
    indexing, cheaper than picking rows by an index array."""

    def __init__(self, kept: Sequence[int], diagnostics: bool = True) -> None:
        self.kept = np.asarray(kept, dtype=np.int64)
        self.one = int(self.kept[0]) if self.kept.size == 1 else None
        self.wants_diagnostics = bool(self.kept.size) and diagnostics
        self.last: np.ndarray | None = None

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int], policy: str) -> None:
        self.n = n
        self.record = Rollouts.empty(self.kept.size, steps, dt, [seeds[i] for i in self.kept.tolist()], policy)

    def _write(self, column: np.ndarray, k: int, values: np.ndarray) -> None:
        if self.one is not None:
            column[0, k] = values[self.one]
        else:
            column[:, k] = values[self.kept]

    def act(self, k: int, rows: np.ndarray | slice, action: np.ndarray, policy_state: Any,
            diagnostics: Mapping[str, Any] | None) -> None:
        n = self.n
        per_env = isinstance(policy_state, np.ndarray) and policy_state.shape == (n,)
        if per_env:
            if self.last is None:
                self.last = np.full(n, math.nan)
            self.last[rows] = policy_state[rows]  # running envs only: an ended one keeps its last
        if not self.kept.size:
            return
        r = self.record
        for key, value in (diagnostics or {}).items():
            column = r.diagnostics.get(key)
            if column is None:
                column = r.diagnostics[key] = np.full(r.action.shape, math.nan)
            if type(value) is not np.ndarray or value.shape != (n,):
                value = np.asarray(value, dtype=np.float64).reshape(n)
            self._write(column, k, value)
        self._write(r.action, k, action[:, 0])
        if per_env:
            if r.policy_state is None:
                r.policy_state = np.full(r.action.shape, math.nan)
            self._write(r.policy_state, k, policy_state)


def _clear_past_end(r: Rollouts) -> None:
    """NaN in every sample of ``r`` past its episode's end, as :class:`RecordRollouts` leaves them."""
    per_step = [r.action, r.force, r.reward, r.disturbance, *r.diagnostics.values()]
    if r.policy_state is not None:
        per_step.append(r.policy_state)
    for i, m in enumerate(r.length.tolist()):
        for array in (r.state, r.observation, r.reference):
            array[i, m + 1:] = math.nan
        for array in per_step:
            array[i, m:] = math.nan


__all__ = ["ScenarioMetrics", "compare_metrics"]
