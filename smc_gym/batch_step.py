"""A batch's step, named and defined: the inputs and outputs of one control
period of ``n`` envs, and :func:`reference_step`, the definition.

:func:`reference_step` steps the envs one by one with the single env's Python
functions (:func:`smc_gym.actuator.saturated_force` and
:func:`~smc_gym.actuator.delayed_force`, :func:`smc_gym.dynamics.advance`,
:func:`smc_gym.tasks.failure_code`, :func:`smc_gym.tasks.step_reward`): it is
what a batch's step means. :func:`smc_gym.kernel.step_envs` is its
optimisation (blocked, sorted by angle, threaded, compiled), which takes the
same inputs and gives the same bits (``tests/test_kernel.py`` steps random
batches through both). To change what a step computes, change the functions
this loop calls; the kernel compiles those very functions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .actuator import ActuatorAndSensors, delayed_force, saturated_force
from .config import StepSettings, TaskLimits
from .dynamics import Plant, advance
from .tasks import failure_code, observable, step_reward
from .validation import check_finite_actions


class BatchState(NamedTuple):
    """What each of ``n`` envs carries from one step to the next.

    Attributes:
        state: float64 ``(n, 4)``, each env's ``[theta, theta_dot, x, x_dot]``.
        steps: int64 ``(n,)``, each env's step index (its time is ``steps * dt``).
        pole_trig: float64 ``(n, 3)``, each env's pole angle with its sine and
            cosine, which its next step's first RK4 stage needs (and the
            reward the cosine of): the kernel writes the new state's there and
            reads them at the next step where they are the angle of ``state``
            (a state written elsewhere, e.g. by a reset, gets its own), so the
            caller keeps this array between steps and never has to clear it.
    """

    state: np.ndarray
    steps: np.ndarray
    pole_trig: np.ndarray


class Restarts(NamedTuple):
    """The initial states of the envs' next episodes, drawn ahead
    (:class:`smc_gym.episode_draws.EpisodeDraws`).

    Attributes:
        initial: float64 ``(n, k, 4)``, each env's next ``k`` initial states.
        cursor: int64 ``(n,)``, each env's next one; a restarted env's cursor
            is advanced in place.
    """

    initial: np.ndarray
    cursor: np.ndarray


class Signals(NamedTuple):
    """What a step reads that does not depend on the state.

    Attributes:
        disturbance: float64 ``(3 substeps, columns)``, ``d`` at the stage
            times (:func:`smc_gym.dynamics.stage_times`) of a step: column
            ``offset[i] + steps[i]`` if ``disturbance_by_step`` (a table on
            the step grid; ``offset`` is
            :attr:`~smc_gym.actuator.ActuatorAndSensors.disturbance_offset`),
            else column ``i`` (this step's values, one per env).
        disturbance_by_step: see ``disturbance``.
        reference: float64 ``(2, columns)``, ``(x_d, x_dot_d)`` at an env's time
            after the step: column = the new step index if ``reference_by_step``,
            else ``i``.
        reference_by_step: see ``reference``.
    """

    disturbance: np.ndarray
    disturbance_by_step: bool
    reference: np.ndarray
    reference_by_step: bool


class StepResult(NamedTuple):
    """A step's new arrays, one row per env.

    Attributes:
        state: float64 ``(n, 4)``, the new states. steps: int64, the new step indices.
        obs: float32 ``(n, 4)``, the observations. reward: float64.
        terminated, truncated: bool. failure: int64, the failure codes
            (``smc_gym.tasks.FAILURE_NAMES``).
        force: the applied forces, N. d_start: the disturbance at the step's start.
        reference: ``(n, 2)``, ``(x_d, x_dot_d)`` at the new time. time: the new time, s.
    """

    state: np.ndarray
    steps: np.ndarray
    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    failure: np.ndarray
    force: np.ndarray
    d_start: np.ndarray
    reference: np.ndarray
    time: np.ndarray

    @classmethod
    def empty(cls, n: int) -> StepResult:
        return cls(np.empty((n, 4)), np.empty(n, np.int64), np.empty((n, 4), np.float32), np.empty(n),
                   np.empty(n, np.bool_), np.empty(n, np.bool_), np.empty(n, np.int64), np.empty(n), np.empty(n),
                   np.empty((n, 2)), np.empty(n))


def reference_step(envs: BatchState, actions: np.ndarray, restarted: np.ndarray, restarts: Restarts,
                   signals: Signals, plants: np.ndarray, settings: StepSettings, limits: TaskLimits,
                   sensors: ActuatorAndSensors | None = None, held: np.ndarray | None = None) -> StepResult:
    """One control period of ``n`` envs, env by env: the definition of
    :func:`smc_gym.kernel.step_envs`, which takes the same arguments (see
    there) and gives the same bits. ``envs.pole_trig`` is neither read nor
    written (the kept sines and cosines are the kernel's optimisation)."""
    n = envs.state.shape[0]
    sensors = ActuatorAndSensors.none(n) if sensors is None else sensors
    # Before anything is written; a restarted env's action is not read (Gymnasium's NEXT_STEP ignores it).
    check_finite_actions(actions, restarted if held is None else restarted | held)
    out = StepResult.empty(n)
    for i in range(n):
        if held is not None and held[i]:  # stays where it is, quiet: no step, no reward, no termination
            out.state[i], out.steps[i], out.time[i] = envs.state[i], envs.steps[i], envs.steps[i] * settings.dt
            out.obs[i], out.reward[i], out.terminated[i], out.truncated[i], out.failure[i] = 0.0, 0.0, False, False, 0
            out.force[i], out.d_start[i], out.reference[i] = 0.0, 0.0, 0.0
        else:
            _step_env(i, envs, float(actions[i, 0]), bool(restarted[i]), restarts, signals, plants, settings,
                      limits, sensors, out)
    return out


def _step_env(i: int, envs: BatchState, action: float, restarted: bool, restarts: Restarts, signals: Signals,
              plants: np.ndarray, settings: StepSettings, limits: TaskLimits, sensors: ActuatorAndSensors,
              out: StepResult) -> None:
    """Env ``i``'s step (or new episode, if ``restarted``) into row ``i`` of ``out``."""
    offset = int(sensors.disturbance_offset[i])
    if restarted:  # a new episode at time 0 from the next draw ahead, no force in flight
        cursor = int(restarts.cursor[i])
        restarts.cursor[i] = cursor + 1
        state, step, a, force = tuple(float(v) for v in restarts.initial[i, cursor]), 0, 0.0, 0.0
        sensors.delay_line[i] = 0.0
        d_start = float(signals.disturbance[0, offset if signals.disturbance_by_step else i])
    else:
        step = int(envs.steps[i])
        disturbances = tuple(float(d) for d in signals.disturbance[:, offset + step if signals.disturbance_by_step
                                                                    else i])
        a = min(max(action, -1.0), 1.0)
        force = delayed_force(sensors.delay_line, i, int(sensors.delay[i]), step,
                              saturated_force(a, settings.max_force, float(sensors.force_limit[i])))
        plant = Plant(*(float(v) for v in plants[:, i]))
        state = advance(tuple(float(v) for v in envs.state[i]), force, disturbances, settings.dt, settings.substeps,
                        plant)
        step, d_start = step + 1, disturbances[0]
    theta, theta_dot, x, x_dot = state
    column = step if signals.reference_by_step else i
    x_d, x_dot_d = float(signals.reference[0, column]), float(signals.reference[1, column])
    error = x - x_d
    code = 0 if restarted else failure_code(theta, error, observable(*state), limits.max_angle,
                                            limits.max_position_error)
    reward = 0.0 if code or restarted else step_reward(theta, error, a, limits.position_scale,
                                                       limits.control_weight)
    obs = (theta, theta_dot, error, x_dot - x_dot_d)
    if sensors.noisy[i]:  # the float64 sum, rounded to float32 once
        obs = tuple(o + float(e) for o, e in zip(obs, sensors.noise[i]))
    out.state[i], out.steps[i], out.time[i], out.obs[i] = state, step, step * settings.dt, obs
    out.reward[i], out.failure[i], out.terminated[i] = reward, code, code != 0
    out.truncated[i] = code == 0 and step >= settings.max_steps
    out.force[i], out.d_start[i], out.reference[i] = force, d_start, (x_d, x_dot_d)
