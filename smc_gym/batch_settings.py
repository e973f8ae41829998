"""Per-env settings of a vector env: envs that differ in plant, disturbance,
sensors and actuator, stepped together by one kernel.

A robustness sweep runs fastest as one batch: every level x seed in one
:class:`~smc_gym.vector_env.CartPoleVectorEnv` (one policy call per step for
the whole batch). Its envs may then differ in the fields of
:data:`PER_ENV_FIELDS`; everything else (task, reference, dt, substeps,
horizon, max force, model, initial-state box, render mode) is shared, as the
kernel's constants and the reference table are. This module checks a list of
configurations for that (:func:`check_batch_configs`) and holds the per-env
disturbances (:class:`DisturbanceGroups`): envs with equal disturbances form a
group, evaluated together as one batch of that disturbance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from .config import EnvConfig
from .disturbances import BatchRealisation, Disturbance, batch_of, same_batch
from .dynamics import stage_times

PER_ENV_FIELDS: tuple[str, ...] = ("params", "disturbance", "param_noise", "obs_noise", "action_delay",
                                   "actuator_limit")
"""The :class:`~smc_gym.config.EnvConfig` fields that may differ between the envs of one vector env."""


def check_batch_configs(configs: Any, n: int) -> tuple[EnvConfig, ...]:
    """``n`` configurations that differ at most in :data:`PER_ENV_FIELDS` (and
    share the gravity ``params.g``, a kernel constant), as a tuple.

    Raises:
        TypeError: not a sequence of :class:`~smc_gym.config.EnvConfig`.
        ValueError: not ``n`` of them, or two differ in a shared field (named).
    """
    if isinstance(configs, (str, bytes)) or not isinstance(configs, Sequence) \
            or not all(isinstance(c, EnvConfig) for c in configs):
        raise TypeError(f"configs must be a sequence of EnvConfig, got {type(configs).__name__}")
    if len(configs) != n:
        raise ValueError(f"configs must hold one EnvConfig per env ({n}), got {len(configs)}")
    first = configs[0]
    shared = [f.name for f in dataclasses.fields(EnvConfig) if f.name not in PER_ENV_FIELDS]
    for i, config in enumerate(configs):
        if config is first:
            continue
        for name in shared:
            if getattr(config, name) != getattr(first, name):
                raise ValueError(f"configs must share {name} (only {list(PER_ENV_FIELDS)} may differ between "
                                 f"envs); env 0 has {getattr(first, name)!r}, env {i} {getattr(config, name)!r}")
        if config.params.g != first.params.g:  # type: ignore[union-attr]
            raise ValueError(f"configs must share params.g; env 0 has {first.params.g!r}, "  # type: ignore[union-attr]
                             f"env {i} {config.params.g!r}")  # type: ignore[union-attr]
    return tuple(configs)


class DisturbanceGroups:
    """The disturbances of ``n`` envs, grouped by equal specification (the
    :class:`~smc_gym.disturbances.BoundedNoise` of one ``n_components`` together, whatever their bounds).

    Each group is one :class:`~smc_gym.disturbances.BatchRealisation` of its
    envs (:func:`~smc_gym.disturbances.batch_of`), so a group's numbers are those of the single env. Deterministic
    groups (``common_function``) are tabulated on the step grid; when every
    group is, the tables sit side by side in one table and env ``i`` reads
    column ``offset[i] + step`` (the kernel's ``disturbance_offset``).

    Args:
        disturbances: one specification per env.
        max_steps, dt, substeps: the shared clock.
        tabulate: build tables (episodes short enough).
    """

    def __init__(self, disturbances: Sequence[Disturbance], max_steps: int, dt: float, substeps: int,
                 tabulate: bool) -> None:
        self.n, self.dt, self.substeps = len(disturbances), dt, substeps
        # By equality, not hash (a user's disturbance may be unhashable); random noises of one shape
        # share a group whatever their bounds (one evaluation per step for all, disturbances.batch_of).
        specs: list[Disturbance] = []
        indices: list[list[int]] = []
        for i, d in enumerate(disturbances):
            for g, spec in enumerate(specs):
                if spec is d or spec == d or same_batch((spec, d)):
                    indices[g].append(i)
                    break
            else:
                specs.append(d)
                indices.append([i])
        self.members = [np.array(index, dtype=np.int64) for index in indices]
        self.batches: list[BatchRealisation] = [batch_of([disturbances[i] for i in index]) for index in indices]
        self.single = len(self.members) == 1
        self.group_of = np.empty(self.n, dtype=np.int64)  # env -> group
        self.local = np.empty(self.n, dtype=np.int64)  # env -> its index within the group
        for g, index in enumerate(self.members):
            self.group_of[index] = g
            self.local[index] = np.arange(len(index))
        grid = np.arange(max_steps + 1) * dt if tabulate else None  # t = k dt, as every clock computes it
        self.tables: list[np.ndarray | None] = []
        for d in specs:
            common = d.common_function()
            self.tables.append(np.array([common(t) for t in stage_times(grid, dt, substeps)])
                               if tabulate and common is not None else None)
        self.draws = any(b.draws for b in self.batches)
        self.offset = np.zeros(self.n, dtype=np.int64)
        self.table: np.ndarray | None = None  # (3 substeps, groups x (steps + 1)) when every group is tabulated
        if all(t is not None for t in self.tables):
            self.table = self.tables[0] if self.single else np.concatenate(self.tables, axis=1)  # type: ignore
            self.offset = self.group_of * (max_steps + 1)
        # The tabulated groups are read in one gather from their tables side by side, not group by group
        # (a sweep has a hundred sine groups): self.table itself where every group is tabulated, else
        # the tabulated groups' tables beside the groups that are evaluated (a random noise).
        tabulated = [g for g, t in enumerate(self.tables) if t is not None]
        self._tabulated_envs: np.ndarray | None = None
        if self.table is not None:
            self._tabulated_envs, self._tabulated_table, self._tabulated_offset = \
                np.arange(self.n), self.table, self.offset
        elif tabulated:
            self._tabulated_envs = np.concatenate([self.members[g] for g in tabulated])
            self._tabulated_table = np.concatenate([self.tables[g] for g in tabulated], axis=1)
            self._tabulated_offset = np.concatenate([np.full(len(self.members[g]), k * (max_steps + 1))
                                                     for k, g in enumerate(tabulated)])
        self._evaluated = [(self.members[g], self.batches[g]) for g, t in enumerate(self.tables) if t is None]

    def redraw(self, i: int, rng: np.random.Generator) -> None:
        """New realisation of env ``i``'s disturbance from its stream (as the single env's reset draws it)."""
        batch = self.batches[self.group_of[i]]
        if batch.draws:
            batch.redraw(int(self.local[i]), rng)

    def stage_values(self, steps: np.ndarray) -> np.ndarray:
        """``d`` at the stage times of the step starting at each env's step index: ``(3 substeps, n)``."""
        times = np.array(stage_times(steps * self.dt, self.dt, self.substeps))
        if self.single and self.tables[0] is None:
            return self.batches[0].at_times(times)
        values = np.empty((len(times), self.n))
        if self._tabulated_envs is not None:
            envs = self._tabulated_envs
            values[:, envs] = self._tabulated_table[:, self._tabulated_offset + steps[envs]]
        for index, batch in self._evaluated:
            values[:, index] = batch.at_times(times[:, index])
        return values

    def start_values(self, steps: np.ndarray) -> np.ndarray:
        """``d`` at each env's time ``steps * dt``: ``(n,)``."""
        if self.table is not None:
            return self.table[0].take(self.offset + steps)
        return self.stage_values(steps)[0]
