"""The physics of ``n`` envs stepped together: their states, plants,
disturbances, references, actuators and sensors, and the compiled step.

:class:`BatchPhysics` is what :class:`smc_gym.vector_env.CartPoleVectorEnv`
stands on: the env owns the spaces, seeding, autoreset and infos; this class
owns the arrays the kernel steps and prepares its inputs. A step is
:func:`smc_gym.kernel.step_envs` (the optimisation of the definition,
:func:`smc_gym.batch_step.reference_step`) on inputs that are, where they can
be, made once per configuration:

* the disturbance at the RK4 stage times and the reference are tabulated on
  the step grid for episodes of fewer than :data:`TABLE_STEPS` steps (when
  the disturbance is one function of time per group of envs), else evaluated
  at each step (:class:`~smc_gym.batch_settings.DisturbanceGroups`);
* each env's plant is a column of :attr:`BatchPlants.columns
  <smc_gym.batch_plants.BatchPlants.columns>`, rewritten only when an episode
  draws or is given a new one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .actuator import ActuatorAndSensors
from .batch_plants import BatchPlants
from .batch_settings import DisturbanceGroups
from .batch_step import Restarts, Signals, StepResult
from .config import EnvConfig
from .disturbances import BoundedNoise, NoDisturbance, PiecewiseConstant, Sine, SumOfSines
from .dynamics import stage_times
from .env import STREAM_DISTURBANCE
from .episode_draws import EpisodeDraws
from .references import Constant, Ramp, Square, reference_batch
from .validation import check_finite_returns

# The disturbance (when it is one function of time for every env of a group)
# and the reference are tabulated on the step grid for episodes of fewer than
# this many steps (memory: 8 bytes per value, 3 substeps + 2 values a step);
# the kernel then reads them by step index. Longer episodes evaluate them at
# each step.
TABLE_STEPS = 1 << 18

# The built-in disturbances and references return finite numbers; a user's
# may not, so theirs are checked (once in a table, else at every step).
BUILT_IN_DISTURBANCES = (NoDisturbance, Sine, BoundedNoise, SumOfSines, PiecewiseConstant)
BUILT_IN_REFERENCES = (Constant, Ramp, Square)


class BatchPhysics:
    """The arrays of ``n`` envs and their compiled step.

    Attributes:
        state: float64 ``(n, 4)``, each env's true state (a new array at each step).
        steps: int64 ``(n,)``, each env's step index in its episode.
        plants: each env's true plant (:class:`~smc_gym.batch_plants.BatchPlants`).
        sensors: each env's actuator limit, delay line and sensor noise
            (:class:`~smc_gym.actuator.ActuatorAndSensors`).
        step_kernel: the compiled step, :func:`smc_gym.kernel.step_envs`
            (an attribute, so that a profiler may wrap it).
    """

    def __init__(self, n: int) -> None:
        from . import kernel  # numba is imported here, not by import smc_gym

        self.n = n
        self.step_kernel = kernel.step_envs
        self._new_scratch = kernel.new_scratch
        self.state = np.zeros((n, 4))
        self.steps = np.zeros(n, dtype=np.int64)
        self.pole_trig = np.zeros((n, 3))  # the kernel's: each env's angle with its sine and cosine

    def configure(self, configs: Sequence[EnvConfig], max_steps: int, draws: EpisodeDraws) -> None:
        """Use ``configs`` (one per env, checked to share what must be shared)
        from now on, with episodes truncated at ``max_steps``; the episodes
        under way keep their state and clock."""
        config, n = configs[0], self.n
        self.dt, self.substeps, self.reference = config.dt, config.substeps, config.reference
        self.plants = BatchPlants([c.params for c in configs], config.centrifugal_sign,  # type: ignore[misc]
                                  getattr(self, "plants", None))
        # The kernel's inputs that stay the same, as plain tuples where step_envs reads no
        # field of them (numba dispatches a plain tuple faster than a named one).
        self.settings, self.limits = config.step_settings(max_steps), tuple(config.task_limits)
        self._scratch = self._new_scratch(config.substeps)
        tabulate = config.max_steps < TABLE_STEPS
        self.dist = DisturbanceGroups([c.disturbance for c in configs], config.max_steps, config.dt,  # type: ignore
                                      config.substeps, tabulate)
        # t = k dt, as every clock computes it (an untabulated episode's grid would only take memory)
        grid = np.arange(config.max_steps + 1) * config.dt if tabulate else None
        self.ref_table = np.array(reference_batch(config.reference, grid)[:2]) if tabulate else None
        delays = np.array([c.action_delay for c in configs], dtype=np.int64)
        self.sensors = ActuatorAndSensors(
            force_limit=np.array([c.force_limit for c in configs]), delay=delays,
            delay_line=np.zeros((n, max(1, int(delays.max())))), noise=draws.zero_noise, noisy=draws.noisy,
            disturbance_offset=self.dist.offset)
        self._restarts = tuple(Restarts(*draws.ahead_states))
        self._sensors = tuple(self.sensors)
        self._check_disturbance = not all(isinstance(c.disturbance, BUILT_IN_DISTURBANCES) for c in configs)
        self._check_reference = not isinstance(config.reference, BUILT_IN_REFERENCES)
        if self._check_disturbance and grid is not None:
            stage_grid = np.array(stage_times(grid, config.dt, config.substeps))
            for table in self.dist.tables:
                if table is not None:
                    check_finite_returns("disturbance", table, stage_grid)
        if self.ref_table is not None and self._check_reference:
            check_finite_returns("reference", self.ref_table, np.broadcast_to(grid, self.ref_table.shape))
        self._signals = tuple(Signals(self.dist.table, True, self.ref_table, True)) \
            if self.dist.table is not None and self.ref_table is not None else None  # the same at every step

    def restarts_need_python(self, draws: EpisodeDraws) -> bool:
        """Whether a new episode needs more than the kernel's restart (the next
        initial state drawn ahead): a plant drawn or set per episode, a
        disturbance drawn per episode or not tabulated, or draws ahead that
        may have run out."""
        return draws.restarts_left < 1 or draws.any_param_noise or self.plants.drawn_per_episode \
            or self.dist.draws or self.dist.table is None

    def start_episodes(self, index: np.ndarray, factors: np.ndarray | None, draws: EpisodeDraws) -> None:
        """The envs ``index``' plants (``factors``: their parameter draws),
        disturbances, delay lines and clocks for a new episode."""
        self.plants.start_episodes(index, factors)
        if self.dist.draws:
            for i in index.tolist():
                self.dist.redraw(i, draws.stream(i, STREAM_DISTURBANCE))
        self.sensors.delay_line[index] = 0.0
        self.steps[index] = 0

    def write_states(self, index: np.ndarray, states: np.ndarray, draws: EpisodeDraws
                     ) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """Write ``states`` into the envs ``index``, whose episodes have just
        started (time 0); their observations ``(k, 4)`` and the rows of their
        infos' values (:data:`smc_gym.vector_env.INFO_KEYS`). Only their rows:
        an autoreset restarts one or two envs of a batch at a time."""
        self.state = self.state.copy()  # the last one was handed out in an info
        self.state[index] = states
        k = len(index)
        t = np.zeros(k)
        if self.ref_table is not None:  # the reference at t = 0, tabulated (and checked) once
            reference = np.empty((k, 2))
            reference[:] = self.ref_table[:, 0]
        else:
            reference = np.stack(reference_batch(self.reference, t)[:2], axis=1)
            if self._check_reference:
                check_finite_returns("reference", reference, np.zeros((k, 2)))
        with np.errstate(over="ignore"):  # a huge user state overflows float32 to inf, as in the kernel
            errors = np.array(states, dtype=np.float64)
            errors[:, 2:] -= reference
            if draws.any_noisy:  # the float64 sum rounded to float32 once, as in the kernel
                noisy = draws.noisy[index]
                errors[noisy] += draws.noise(index)[index[noisy]]
            obs = errors.astype(np.float32)
        d_start = self.dist.start_values(self.steps)[index]
        if self._check_disturbance:
            check_finite_returns("disturbance", d_start, t)
        return obs, (t, self.state[index], reference, d_start, np.zeros(k), np.zeros(k, np.int64))

    def step(self, actions: np.ndarray, restarted: np.ndarray, draws: EpisodeDraws,
             held: np.ndarray | None) -> StepResult:
        """One control period of every env (``restarted``: those whose new
        episode starts now; ``held``: those that stay put, or ``None``)."""
        sensors = self.sensors._replace(noise=draws.noise(None)) if draws.any_noisy else self._sensors
        envs = (self.state, self.steps, self.pole_trig)  # a BatchState, as the plain tuple the kernel takes
        out = self.step_kernel(envs, actions, restarted, self._restarts, self._signals or self._step_signals(restarted),
                               self.plants.columns, self.settings, self.limits, sensors, held, self._scratch)
        self.state, self.steps = out.state, out.steps
        return out

    def _step_signals(self, restarted: np.ndarray) -> Signals:
        """The disturbance at the stage times and the reference of this step,
        from the tables (by step index) or evaluated (by env)."""
        if self.dist.table is not None:
            disturbance, disturbance_by_step = self.dist.table, True
        else:
            disturbance, disturbance_by_step = self.dist.stage_values(self.steps), False
            if self._check_disturbance:
                check_finite_returns("disturbance", disturbance,
                                     np.array(stage_times(self.steps * self.dt, self.dt, self.substeps)))
        if self.ref_table is not None:
            return Signals(disturbance, disturbance_by_step, self.ref_table, True)
        t = np.where(restarted, 0, self.steps + 1) * self.dt  # each env's time after this step
        x_d, x_dot_d, _ = reference_batch(self.reference, t)
        reference = np.array((x_d, x_dot_d))
        if self._check_reference:
            check_finite_returns("reference", reference, np.broadcast_to(t, reference.shape))
        return Signals(disturbance, disturbance_by_step, reference, False)
