"""The actuator between a policy's action and the plant: saturation and delay.

Plain float arithmetic, written once: the single env calls these functions
as they are, the vector env's kernel (:mod:`smc_gym.kernel`) compiles them
(numba, no ``fastmath``), so both apply the very same force.

* **Saturation** (``actuator_limit``): the commanded force ``max_force * a``
  (``a`` already clipped to ``[-1, 1]``) is clipped to ``[-limit, limit]`` N;
  the action keeps its meaning while the actuator weakens.
* **Delay** (``action_delay = k`` control periods): the force applied at step
  ``n`` is the one commanded at step ``n - k``, zero during an episode's first
  ``k`` steps. A delay line of ``k`` slots per env holds the forces in flight:
  at step ``n`` slot ``n mod k`` holds the force commanded at step ``n - k``,
  which is read out and replaced by the new command.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def saturated_force(action: float, max_force: float, limit: float) -> float:
    """The force ``max_force * action`` clipped to ``[-limit, limit]`` N (``limit = inf``: none)."""
    force = max_force * action
    return min(max(force, -limit), limit)


def delayed_force(line: np.ndarray, row: int, delay: int, step: int, force: float) -> float:
    """The force to apply at episode step ``step`` when ``force`` is commanded
    now, through ``delay`` periods of the delay line ``line[row, :delay]``
    (zeros at the episode's start; updated in place)."""
    if delay == 0:
        return force
    slot = step % delay
    applied = line[row, slot]
    line[row, slot] = force
    return applied


class ActuatorAndSensors(NamedTuple):
    """The per-env arrays of the kernel beyond the plant (all ``(n, ...)``).

    Attributes:
        force_limit: float64 ``(n,)``, saturation of the applied force, N (``inf``: none).
        delay: int64 ``(n,)``, the action delay in periods (:func:`smc_gym.actuator.delayed_force`).
        delay_line: float64 ``(n, max(1, max delay))``, the forces in flight (updated in place).
        noise: float64 ``(n, 4)``, the observation noise of this step, added to the
            float64 observation before its float32 rounding where ``noisy``.
        noisy: bool ``(n,)``, envs whose observation is noisy.
        disturbance_offset: int64 ``(n,)``, added to the step index to find an env's
            column of a disturbance table (envs of different disturbances share one table).
    """

    force_limit: np.ndarray
    delay: np.ndarray
    delay_line: np.ndarray
    noise: np.ndarray
    noisy: np.ndarray
    disturbance_offset: np.ndarray

    @classmethod
    def none(cls, n: int) -> ActuatorAndSensors:
        return cls(np.full(n, np.inf), np.zeros(n, np.int64), np.zeros((n, 1)), np.zeros((n, 4)),
                   np.zeros(n, np.bool_), np.zeros(n, np.int64))
