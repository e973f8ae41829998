"""Episodes' metrics without their records: :class:`EpisodeSummaries`, the
recorder (:class:`smc_gym.recorders.Recorder`) of the robustness sweeps
(:func:`smc_gym.robustness.run_cells`) and of the baseline evaluation
(:func:`smc_gym.report.run_grid`).

It keeps per env a few running sums instead of the episode's samples:
~150 bytes per env however long the episode, where a record of the metrics'
six channels is ~50 bytes per env-step (300 kB per env over the square
task's 6000 steps). The numbers are :func:`smc_gym.metrics.episode_metrics`' of the full record,
bit for bit (tested): :mod:`smc_gym.summary_kernel` does their arithmetic in
the same order, sample by sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .metrics import SEGMENT_JUMP_TOL, SETTLE_ANGLE, SETTLE_DWELL, SETTLE_POSITION, empty_metrics
from .recorders import info_rows


@dataclass(frozen=True)
class CellEpisodes:
    """The per-episode results of a batch of episodes (a robustness cell).

    Attributes:
        metrics: the harness's per-episode metrics, name -> ``(n,)``.
        in_band: ``(n,)`` True where the episode succeeded and its final state
            is inside the settling band (the region-of-attraction criterion).
        steps: ``(n,)`` int, the steps each episode ran (the env-steps it cost), or ``None``.
    """

    metrics: dict[str, np.ndarray]
    in_band: np.ndarray
    steps: np.ndarray | None = None

    def block(self, start: int, stop: int) -> CellEpisodes:
        """The episodes ``start .. stop - 1`` (views)."""
        part = slice(start, stop)
        return CellEpisodes(metrics={name: values[part] for name, values in self.metrics.items()},
                            in_band=self.in_band[part], steps=None if self.steps is None else self.steps[part])


class EpisodeSummaries:
    """A recorder (:class:`smc_gym.recorders.Recorder`) that keeps of each
    episode only what its metrics need, accumulated while it runs: the
    metrics' sums, the largest angle, the first and last samples, the policy's
    last per-env scalar state (the adaptive gain), the settling state of the
    current reference segment, the episode's length and termination.

    :meth:`result` gives :func:`smc_gym.metrics.episode_metrics`' numbers and
    the settling-band test of each episode's final state. An env that never
    ended (a loop cut short) has the metrics of the steps it ran.
    """

    wants_diagnostics = False

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int]) -> None:
        from . import summary_kernel

        self._kernel = summary_kernel
        self.n, self.dt = n, dt
        self._everyone = np.arange(n)
        self._acc, self._counts = summary_kernel.new_accumulators(n)
        self.last_policy_state: np.ndarray | None = None
        self.terminated = np.zeros(n, dtype=bool)
        self._ended = np.zeros(n, dtype=bool)

    def _add(self, rows: np.ndarray | slice, info: Mapping[str, Any], reward: Any) -> None:
        index = self._everyone if isinstance(rows, slice) else np.asarray(rows, dtype=np.int64)
        with_step, as_rows = reward is not None, info_rows
        force = np.ascontiguousarray(as_rows(info["force"], self.n), dtype=np.float64) if with_step else _NO_VALUES
        reward = np.ascontiguousarray(reward, dtype=np.float64).reshape(self.n) if with_step else _NO_VALUES
        self._kernel.add_samples(index, np.ascontiguousarray(as_rows(info["state"], self.n), dtype=np.float64),
                                 np.ascontiguousarray(as_rows(info["reference"], self.n), dtype=np.float64),
                                 force, reward, with_step, self.dt, 0.5 * self.dt, SEGMENT_JUMP_TOL,
                                 SETTLE_POSITION, SETTLE_ANGLE, _DWELL_LIMIT, self._acc, self._counts)

    def reset(self, obs: np.ndarray, info: Mapping[str, Any], params: Sequence[Any]) -> None:
        self._add(self._everyone, info, None)

    def act(self, k: int, block: slice, rows: np.ndarray | slice, action: np.ndarray, policy_state: Any,
            diagnostics: Mapping[str, Any] | None) -> None:
        if isinstance(policy_state, np.ndarray) and policy_state.shape == (block.stop - block.start,):
            if self.last_policy_state is None:
                self.last_policy_state = np.full(self.n, math.nan)
            # Running envs only: an ended one keeps its last.
            self.last_policy_state[block][rows] = policy_state[rows]

    def step(self, k: int, rows: np.ndarray | slice, obs: np.ndarray, reward: np.ndarray,
             info: Mapping[str, Any]) -> None:
        self._add(rows, info, reward)

    def end(self, ended: np.ndarray, k: int, terminated: np.ndarray, failures: Sequence[str]) -> None:
        ended = np.asarray(ended, dtype=np.int64)
        self.terminated[ended] = terminated
        self._ended[ended] = True
        self._kernel.close_episodes(ended, self.dt, _DWELL_LIMIT, self._acc, self._counts)

    def result(self) -> CellEpisodes:
        """The episodes' metrics (:func:`smc_gym.metrics.episode_metrics`'s) and their settling-band test."""
        k = self._kernel
        still_running = np.flatnonzero(~self._ended)
        acc, counts = self._acc.copy(), self._counts.copy()
        k.close_episodes(still_running, self.dt, _DWELL_LIMIT, acc, counts)
        samples, steps, dt = counts[:, k.SAMPLES], counts[:, k.STEPS], self.dt
        out = empty_metrics(self.n)
        out["success"][:] = np.where(self.terminated, 0.0, 1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            # The formulas of smc_gym.metrics, on the sums (sqrt of the mean of the squares, ...).
            out["rmse_x"][:] = np.sqrt(acc[:, k.SUM_E2] / samples)
            out["rmse_theta"][:] = np.sqrt(acc[:, k.SUM_THETA2] / samples)
            out["iae_x"][:] = np.where(samples >= 2, dt * (acc[:, k.SUM_ABS_E]
                                                           - 0.5 * (acc[:, k.ABS_E0] + np.abs(acc[:, k.LAST_E]))), 0.0)
            out["control_energy"][:] = dt * acc[:, k.SUM_U2]
            out["chattering"][:] = np.where(steps > 0, acc[:, k.SUM_DU] / (steps * dt), math.nan)
        out["max_abs_theta"][:] = acc[:, k.MAX_ABS_THETA]
        out["settling_time"][:] = acc[:, k.SETTLING]
        out["settled"][:] = np.where(counts[:, k.UNSETTLED] == 0, 1.0, 0.0)
        out["return"][:] = acc[:, k.SUM_REWARD]
        if self.last_policy_state is not None:
            out["final_K_hat"][:] = np.where(steps > 0, self.last_policy_state, math.nan)
        in_band = (~self.terminated & (np.abs(acc[:, k.LAST_E]) <= SETTLE_POSITION)
                   & (np.abs(acc[:, k.LAST_THETA]) <= SETTLE_ANGLE))
        return CellEpisodes(metrics=out, in_band=in_band, steps=steps.astype(np.int64))


_NO_VALUES = np.zeros(0)  # the force and reward of a reset (no step): never read
_DWELL_LIMIT = SETTLE_DWELL - 1e-9  # settling_times' test of a final stretch in the band: min_dwell - 1e-9
