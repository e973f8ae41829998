"""What the rollout loop hands each step's arrays to: the :class:`Recorder`
protocol, the full record (:class:`RecordRollouts`), and :class:`Fanout`,
several recorders at once. The running summaries
(:class:`smc_gym.summaries.EpisodeSummaries`) are the other shipped recorder.

The loop (:func:`smc_gym.evaluation.rollout`, :func:`smc_gym.evaluation.run_batch`)
runs ``N`` envs, driven by one or more policies, each on its *block* of
consecutive envs. A recorder sees every env: the env's side of a step for all
of them at once, the policy's side once per block.

This module sits below the loop and above the record (:mod:`smc_gym.rollouts`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .rollouts import CUSTOM, Rollouts

Rows = np.ndarray | slice
"""Envs of a call: an index array, or ``slice(None)`` for all of them."""


@runtime_checkable
class Recorder(Protocol):
    """What :func:`smc_gym.evaluation.rollout` calls, in this order:

    * ``begin(n, steps, dt, seeds)`` once: ``n`` envs of at most ``steps`` control
      steps of ``dt`` s, env ``i`` reset with seed ``seeds[i]``; then the loop reads
      ``wants_diagnostics`` (whether to call ``predict_with_diagnostics`` where a
      policy has it);
    * ``reset(obs, info, params)``: the ``(n, 4)`` first observations, the reset
      info and each env's true plant (:class:`~smc_gym.dynamics.CartPoleParams`);
    * per step ``k = 0, 1, ...``:

      - for each policy's block of envs, ``act(k, block, rows, action,
        policy_state, diagnostics)``: ``block`` is the slice of envs the policy
        drives, ``rows`` those of the block's envs that still run (block
        indices, or ``slice(None)``); ``action`` is ``(len(block), 1)`` (0 for an
        ended env), ``policy_state`` what the policy returned (an ended env keeps
        its last), ``diagnostics`` a dict of per-env values or ``None``;
      - ``step(k, rows, obs, reward, info)``: the step's results for all ``n``
        envs, ``rows`` the envs that ran it (env indices, or ``slice(None)``);
      - ``end(ended, k, terminated, failures)`` when some episodes ended at this
        step: their env indices, whether each failed, and the failure names
        (``""`` for none).

    * ``result()``: what the loop returns.

    An env whose episode ended is never stepped again: its later samples are
    the recorder's to leave empty.
    """

    wants_diagnostics: bool

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int]) -> None: ...

    def reset(self, obs: np.ndarray, info: Mapping[str, Any], params: Sequence[Any]) -> None: ...

    def act(self, k: int, block: slice, rows: Rows, action: np.ndarray, policy_state: Any,
            diagnostics: Mapping[str, Any] | None) -> None: ...

    def step(self, k: int, rows: Rows, obs: np.ndarray, reward: np.ndarray, info: Mapping[str, Any]) -> None: ...

    def end(self, ended: np.ndarray, k: int, terminated: np.ndarray, failures: Sequence[str]) -> None: ...

    def result(self) -> Any: ...


def info_rows(value: Any, n: int) -> np.ndarray:
    """An info entry of ``n`` envs as float64 rows (``SyncVectorEnv`` stacks a
    tuple-valued entry as an object array; a native vector env's is an array already)."""
    array = np.asarray(value)
    if array.dtype == object:
        array = np.array(array.tolist(), dtype=np.float64)
    return array.reshape(n, -1) if array.ndim > 1 else array


RECORDED_INFO = ("state", "reference", "force", "disturbance")
"""The info entries :class:`RecordRollouts` reads."""


@dataclass
class _BlockRows:
    """Where a policy's block of envs goes in a record: its rows, which of the block's envs they
    are, and the record's columns cut to those rows (views, made once)."""

    rows: slice
    local: Any
    views: dict[str, np.ndarray] = field(default_factory=dict)


class RecordRollouts:
    """Everything, into a :class:`~smc_gym.rollouts.Rollouts`: of every env, or
    of the envs ``envs`` only.

    Args:
        policy, task, scenario: the labels of the record.
        diagnostics: record the policies' diagnostics (``predict_with_diagnostics``).
        envs: the envs to keep (increasing env indices); ``None``: all. A subset
            is written at every step, also past an episode's end, and blanked
            there by :meth:`result` (cheaper than following which envs run).
    """

    def __init__(self, policy: str = "policy", task: str = CUSTOM, scenario: str = CUSTOM, *,
                 diagnostics: bool = True, envs: Sequence[int] | None = None) -> None:
        self.policy, self.task, self.scenario = policy, task, scenario
        self.wants_diagnostics = bool(diagnostics)
        self.envs = None if envs is None else np.asarray(envs, dtype=np.int64)
        if self.envs is not None and (self.envs.ndim != 1 or np.any(np.diff(self.envs) <= 0)):
            raise ValueError(f"envs must be increasing env indices, got {envs!r}")

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int]) -> None:
        if self.envs is not None and self.envs.size and not 0 <= self.envs[0] <= self.envs[-1] < n:
            raise ValueError(f"envs must be env indices 0..{n - 1}, got {self.envs.tolist()}")
        kept = n if self.envs is None else self.envs.size
        chosen = list(seeds) if self.envs is None else [seeds[i] for i in self.envs.tolist()]
        self.n = n
        self.r = Rollouts.empty(kept, steps, dt, chosen, self.policy, self.task, self.scenario)
        self._blocks: dict[tuple[int, int], _BlockRows] = {}  # a policy's block of envs -> its record rows
        self._diagnosed: dict[str, list[slice]] = {}  # diagnostic -> the record rows that have it
        self._stateful: list[slice] = []  # the record rows with a per-env policy state
        self._cleared = False
        self._observed = self.r.observation  # where observations go (set again at reset)

    def _select(self, value: Any) -> np.ndarray:
        return value if self.envs is None else np.asarray(value)[self.envs]

    def reset(self, obs: np.ndarray, info: Mapping[str, Any], params: Sequence[Any]) -> None:
        r, n = self.r, self.n
        # An observe="positions" env's [theta, x - x_d] go to columns 0 and 2 (a view); the velocities it
        # does not observe stay NaN.
        self._observed = r.observation if np.shape(obs)[-1] == r.observation.shape[-1] else r.observation[..., 0:3:2]
        self._observed[:, 0] = self._select(obs)
        r.state[:, 0] = self._select(info_rows(info["state"], n))
        r.reference[:, 0] = self._select(info_rows(info["reference"], n))
        chosen = params if self.envs is None else [params[i] for i in self.envs.tolist()]
        r.params[:] = [(p.m_p, p.m_c, p.L) for p in chosen]

    def _block(self, block: slice) -> _BlockRows:
        """The record rows of a policy's block and which of its envs they are (block indices: a slice
        where they are consecutive, an int for one env, so that a write is a view's or a scalar's)."""
        key = (block.start, block.stop)
        part = self._blocks.get(key)
        if part is None:
            if self.envs is None:
                part = _BlockRows(block, slice(None))
            else:
                first, last = np.searchsorted(self.envs, [block.start, block.stop])
                local: Any = self.envs[first:last] - block.start
                if local.size == 1:
                    local = int(local[0])
                elif local.size and local[-1] - local[0] == local.size - 1:
                    local = slice(int(local[0]), int(local[-1]) + 1)
                part = _BlockRows(slice(int(first), int(last)), local)
            part.views["action"] = self.r.action[part.rows]
            self._blocks[key] = part
        return part

    def act(self, k: int, block: slice, rows: Rows, action: np.ndarray, policy_state: Any,
            diagnostics: Mapping[str, Any] | None) -> None:
        part = self._block(block)
        if part.rows.start == part.rows.stop:
            return
        n = block.stop - block.start
        if self.envs is not None:
            rows = slice(None)  # a subset is written whether its envs run or not
        pick = part.local if isinstance(rows, slice) else rows
        for key, value in (diagnostics or {}).items():
            view = part.views.get(f"diagnostic {key}")
            if view is None:
                view = part.views[f"diagnostic {key}"] = self._column(key, part.rows)
            if type(value) is not np.ndarray or value.shape != (n,):
                value = np.asarray(value, dtype=np.float64).reshape(n)
            view[rows, k] = value[pick]  # the assignment casts to float64, as asarray would
        part.views["action"][rows, k] = action[pick, 0]
        if isinstance(policy_state, np.ndarray) and policy_state.shape == (n,):
            view = part.views.get("policy state")
            if view is None:
                view = part.views["policy state"] = self._column(None, part.rows)
            view[rows, k] = policy_state[pick]

    def _column(self, diagnostic: str | None, rows: slice) -> np.ndarray:
        """The rows ``rows`` of a diagnostic's column (``None``: the policy state's), made on first use."""
        r = self.r
        if diagnostic is None:
            if r.policy_state is None:
                r.policy_state = np.full(r.action.shape, math.nan)
            self._stateful.append(rows)
            return r.policy_state[rows]
        if diagnostic not in r.diagnostics:
            r.diagnostics[diagnostic] = np.full(r.action.shape, math.nan)
        self._diagnosed.setdefault(diagnostic, []).append(rows)
        return r.diagnostics[diagnostic][rows]

    def step(self, k: int, rows: Rows, obs: np.ndarray, reward: np.ndarray, info: Mapping[str, Any]) -> None:
        r, n = self.r, self.n
        if self.envs is not None:
            rows, pick = slice(None), self.envs
        else:
            pick = rows
        self._observed[rows, k + 1] = obs[pick]
        r.state[rows, k + 1] = info_rows(info["state"], n)[pick]
        r.reference[rows, k + 1] = info_rows(info["reference"], n)[pick]
        r.force[rows, k] = info_rows(info["force"], n)[pick]
        r.reward[rows, k] = reward[pick]
        r.disturbance[rows, k] = info_rows(info["disturbance"], n)[pick]

    def end(self, ended: np.ndarray, k: int, terminated: np.ndarray, failures: Sequence[str]) -> None:
        if self.envs is not None:
            at = np.searchsorted(self.envs, ended)
            mine = np.flatnonzero((at < self.envs.size) & (self.envs[np.minimum(at, self.envs.size - 1)] == ended))
            ended, terminated, failures = at[mine], terminated[mine], [failures[j] for j in mine.tolist()]
        self.r.length[ended] = k + 1
        self.r.terminated[ended] = terminated
        self.r.failure[ended] = failures

    def result(self) -> Rollouts:
        """The record of every kept env (diagnostics: every key some policy gave, NaN where
        another did not; :meth:`part` keeps a block's own)."""
        if self.envs is not None and not self._cleared:
            _clear_past_end(self.r)
            self._cleared = True
        return self.r

    def part(self, start: int, stop: int) -> Rollouts:
        """Rows ``start .. stop - 1`` of the record (views), with the diagnostics and
        policy state of the policies that drove them only."""
        r = self.result().block(start, stop)
        r.diagnostics = {key: value for key, value in r.diagnostics.items()
                         if _overlaps(self._diagnosed[key], start, stop)}
        if not _overlaps(self._stateful, start, stop):
            r.policy_state = None
        return r


def _overlaps(spans: Sequence[slice], start: int, stop: int) -> bool:
    return any(s.start < stop and start < s.stop for s in spans)


def _clear_past_end(r: Rollouts) -> None:
    """NaN in every sample of ``r`` past its episode's end, as a record of every env leaves them."""
    per_step = [r.action, r.force, r.reward, r.disturbance, *r.diagnostics.values()]
    if r.policy_state is not None:
        per_step.append(r.policy_state)
    for i, m in enumerate(r.length.tolist()):
        for array in (r.state, r.observation, r.reference):
            array[i, m + 1:] = math.nan
        for array in per_step:
            array[i, m:] = math.nan


class Fanout:
    """Several recorders fed by one loop; its result is the tuple of theirs.

    It wants the diagnostics if one of them does (the others get them too and
    may ignore them)."""

    def __init__(self, *recorders: Recorder) -> None:
        if not recorders:
            raise ValueError("Fanout needs at least one recorder, got none")
        self.recorders = recorders
        self.wants_diagnostics = any(r.wants_diagnostics for r in recorders)

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int]) -> None:
        for r in self.recorders:
            r.begin(n, steps, dt, seeds)
        self.wants_diagnostics = any(r.wants_diagnostics for r in self.recorders)

    def reset(self, obs: np.ndarray, info: Mapping[str, Any], params: Sequence[Any]) -> None:
        for r in self.recorders:
            r.reset(obs, info, params)

    def act(self, k: int, block: slice, rows: Rows, action: np.ndarray, policy_state: Any,
            diagnostics: Mapping[str, Any] | None) -> None:
        for r in self.recorders:
            r.act(k, block, rows, action, policy_state, diagnostics)

    def step(self, k: int, rows: Rows, obs: np.ndarray, reward: np.ndarray, info: Mapping[str, Any]) -> None:
        for r in self.recorders:
            r.step(k, rows, obs, reward, info)

    def end(self, ended: np.ndarray, k: int, terminated: np.ndarray, failures: Sequence[str]) -> None:
        for r in self.recorders:
            r.end(ended, k, terminated, failures)

    def result(self) -> tuple[Any, ...]:
        return tuple(r.result() for r in self.recorders)


__all__ = ["RECORDED_INFO", "Fanout", "RecordRollouts", "Recorder", "Rows", "info_rows"]
