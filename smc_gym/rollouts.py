"""The record of a set of episodes (:class:`Rollouts`) and its ``.npz`` file.

This module sits below the recorder that fills it (:mod:`smc_gym.recorders`),
the run API (:mod:`smc_gym.evaluation`) and the metrics (:mod:`smc_gym.metrics`):
they import it, it imports none of them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .io import atomic_write

CUSTOM = "custom"
"""The task and scenario label of a record whose caller named neither."""


@dataclass
class Rollouts:
    """Recorded episodes of one policy on one task and scenario.

    ``n`` episodes, ``T`` = the task's number of control steps. State-like
    arrays have ``T + 1`` rows per episode (row ``k`` at time ``t_k = k dt``,
    row 0 the initial state); step-like arrays have ``T`` rows (row ``k`` the
    step from ``t_k`` to ``t_{k+1}``). An episode of ``length[i] = n_steps``
    steps has valid state rows ``0..n_steps`` and step rows ``0..n_steps-1``;
    later rows are NaN (an env that terminated stays done).

    Attributes:
        policy: the policy's label.
        task: the task's name (``"custom"`` when the caller named none).
        scenario: the scenario's label: a name of :data:`smc_gym.scenarios.SCENARIOS`
            or the name of the user's :class:`~smc_gym.scenarios.Scenario`.
        dt: control period, s.
        seeds: ``(n,)`` reset seeds.
        time: ``(T + 1,)`` sample times, s.
        state: ``(n, T + 1, 4)`` true state ``[theta, theta_dot, x, x_dot]`` (rad, rad/s, m, m/s).
        observation: ``(n, T + 1, 4)`` observation ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``
            (of an ``observe="positions"`` env: columns 0 and 2, the velocities NaN).
        reference: ``(n, T + 1, 2)`` ``(x_d, x_dot_d)`` (m, m/s).
        action: ``(n, T)`` the action the policy returned (before the env's clipping to [-1, 1]).
        force: ``(n, T)`` force applied, N.
        reward: ``(n, T)`` reward of the step.
        disturbance: ``(n, T)`` ``d(t_k)`` at the step's start, m/s^2.
        length: ``(n,)`` steps taken.
        terminated: ``(n,)`` True if the episode ended by a failure.
        failure: ``(n,)`` failure name, ``""`` if none.
        params: ``(n, 3)`` the true plant's ``(m_p, m_c, L)`` (kg, kg, m).
        diagnostics: name -> ``(n, T)``, the controller's diagnostics at each step's observation.
        policy_state: ``(n, T)`` the policy's per-env scalar state after each step (the
            adaptive gain ``K_hat``), or ``None`` for a stateless policy.
    """

    policy: str
    task: str
    scenario: str
    dt: float
    seeds: np.ndarray
    time: np.ndarray
    state: np.ndarray
    observation: np.ndarray
    reference: np.ndarray
    action: np.ndarray
    force: np.ndarray
    reward: np.ndarray
    disturbance: np.ndarray
    length: np.ndarray
    terminated: np.ndarray
    failure: np.ndarray
    params: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    policy_state: np.ndarray | None = None

    ARRAYS = ("seeds", "time", "state", "observation", "reference", "action", "force", "reward",
              "disturbance", "length", "terminated", "failure", "params")
    """The names of the fixed array fields (saved, selected and concatenated alike)."""

    @classmethod
    def empty(cls, n_episodes: int, n_steps: int, dt: float, seeds: Sequence[int], policy: str = "policy",
              task: str = CUSTOM, scenario: str = CUSTOM) -> Rollouts:
        """A record of ``n_episodes`` episodes of up to ``n_steps`` steps with
        every sample NaN (``length`` 0, nothing terminated), to be filled."""
        n, nan = int(n_episodes), math.nan
        return cls(
            policy=policy, task=task, scenario=scenario, dt=float(dt), seeds=np.asarray(seeds, dtype=np.int64),
            time=np.arange(n_steps + 1) * dt,
            state=np.full((n, n_steps + 1, 4), nan),
            observation=np.full((n, n_steps + 1, 4), nan, dtype=np.float32),
            reference=np.full((n, n_steps + 1, 2), nan), action=np.full((n, n_steps), nan),
            force=np.full((n, n_steps), nan), reward=np.full((n, n_steps), nan),
            disturbance=np.full((n, n_steps), nan), length=np.zeros(n, dtype=np.int64),
            terminated=np.zeros(n, dtype=bool), failure=np.full(n, "", dtype="<U16"), params=np.full((n, 3), nan),
        )

    @property
    def n_episodes(self) -> int:
        return int(len(self.seeds))

    @property
    def error(self) -> np.ndarray:
        """``(n, T + 1)`` cart error ``x - x_d``, m."""
        return self.state[..., 2] - self.reference[..., 0]

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save to a compressed ``.npz`` file, atomically (reload with :meth:`load`)."""
        arrays: dict[str, np.ndarray] = {name: getattr(self, name) for name in self.ARRAYS}
        arrays["meta"] = np.array([self.policy, self.task, self.scenario])
        arrays["dt"] = np.array(self.dt)
        for key, value in self.diagnostics.items():
            arrays[f"diag_{key}"] = value
        if self.policy_state is not None:
            arrays["policy_state"] = self.policy_state
        return atomic_write(path, lambda f: np.savez_compressed(f, **arrays), binary=True)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Rollouts:
        """Load a file written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            policy, task, scenario = (str(s) for s in data["meta"])
            kwargs = {name: data[name] for name in cls.ARRAYS}
            diagnostics = {k[len("diag_"):]: data[k] for k in data.files if k.startswith("diag_")}
            policy_state = data["policy_state"] if "policy_state" in data.files else None
            return cls(policy=policy, task=task, scenario=scenario, dt=float(data["dt"]),
                       diagnostics=diagnostics, policy_state=policy_state, **kwargs)

    def select(self, indices: Sequence[int]) -> Rollouts:
        """A record of the chosen episodes only (copies)."""
        idx = np.asarray(indices, dtype=np.int64)
        kwargs = {name: getattr(self, name)[idx].copy() for name in self.ARRAYS if name != "time"}
        return Rollouts(policy=self.policy, task=self.task, scenario=self.scenario, dt=self.dt, time=self.time.copy(),
                        diagnostics={k: v[idx].copy() for k, v in self.diagnostics.items()},
                        policy_state=None if self.policy_state is None else self.policy_state[idx].copy(), **kwargs)

    def block(self, start: int, stop: int) -> Rollouts:
        """The consecutive episodes ``start .. stop - 1`` as views into this record (no copy: a
        write to one shows in the other; :meth:`select` copies)."""
        n = self.n_episodes
        if not 0 <= start <= stop <= n:
            raise ValueError(f"block must satisfy 0 <= start <= stop <= {n}, got start={start}, stop={stop}")
        part = slice(start, stop)
        kwargs = {name: getattr(self, name)[part] for name in self.ARRAYS if name != "time"}
        return Rollouts(policy=self.policy, task=self.task, scenario=self.scenario, dt=self.dt, time=self.time,
                        diagnostics={k: v[part] for k, v in self.diagnostics.items()},
                        policy_state=None if self.policy_state is None else self.policy_state[part], **kwargs)

    @classmethod
    def concatenate(cls, parts: Sequence[Rollouts]) -> Rollouts:
        """Episodes of several records of the same policy, task and scenario, in order."""
        if not parts:
            raise ValueError("parts must hold at least one Rollouts, got none")
        first = parts[0]
        kwargs = {name: np.concatenate([getattr(p, name) for p in parts]) for name in cls.ARRAYS if name != "time"}
        keys = set(first.diagnostics)
        if any(set(p.diagnostics) != keys for p in parts):
            raise ValueError("parts have different diagnostics keys")
        diagnostics = {k: np.concatenate([p.diagnostics[k] for p in parts]) for k in first.diagnostics}
        states = [p.policy_state for p in parts]
        policy_state = None if any(s is None for s in states) else np.concatenate(states)  # type: ignore[arg-type]
        return cls(policy=first.policy, task=first.task, scenario=first.scenario, dt=first.dt, time=first.time,
                   diagnostics=diagnostics, policy_state=policy_state, **kwargs)


__all__ = ["CUSTOM", "Rollouts"]
