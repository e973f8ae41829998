"""The env's configuration: the ``gym.make`` keywords, validated once.

:class:`EnvConfig` is the one list of the keywords that
:class:`~smc_gym.env.CartPoleEnv`, :class:`~smc_gym.vector_env.CartPoleVectorEnv`
and :class:`~smc_gym.sb3_vec_env.SmcSB3VecEnv` take: each builds one from its
keywords (``EnvConfig(**kwargs)``) or is handed one (``config=``). A new
keyword is a new field here, with its check in :meth:`EnvConfig.__post_init__`.
A new physical constant is a field of the plant instead
(:class:`~smc_gym.dynamics.CartPoleParams` and
:class:`~smc_gym.dynamics.Plant`; ``docs/adding-a-constant.md``).

What the compiled step reads of a configuration comes from here, named:
:attr:`EnvConfig.plant` (the nominal :class:`~smc_gym.dynamics.Plant`),
:attr:`EnvConfig.task_limits` (:class:`TaskLimits`) and
:meth:`EnvConfig.step_settings` (:class:`StepSettings`).

The fields hold the validated, normalised values: ``task`` a
:class:`~smc_gym.tasks.Task`, ``reference`` a callable, ``disturbance`` a
:class:`~smc_gym.disturbances.Disturbance`, the boxes tuples of floats, and
``reference``, ``initial_state_*`` and ``horizon`` filled from the task when
not given, so that two configurations are equal exactly when they make the
same episodes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .disturbances import Disturbance, make_disturbance
from .dynamics import CENTRIFUGAL_SIGN, CartPoleParams, Plant
from .references import ReferenceFn, make_reference
from .tasks import STATE_LIMIT, TASKS, Task
from .validation import check_number, did_you_mean, is_number, lookup

RENDER_MODES: tuple[str, ...] = ("human", "rgb_array")

Box = tuple[float, float, float, float]

# RK4's stability region meets the imaginary axis at |h lambda| = 2 sqrt(2):
# beyond it RK4 amplifies an undamped oscillation at every step (docs/physics.md,
# "Step size bound").
RK4_IMAGINARY_AXIS_LIMIT = 2.0 * math.sqrt(2.0)
# At dt = 0.01 s, 1000 substeps are h = 1e-5 s, where RK4's truncation error is
# already below float64 rounding: more substeps only add rounding and time.
MAX_SUBSTEPS = 1000
# A control period below a microsecond (a 1 MHz loop) is no cart-pole's; it also keeps
# 1 / dt (render_fps) and the step count of an episode in range.
MIN_DT = 1e-6
# Steps per episode, ceil(horizon / dt): an episode's clock is an int64 step index, and the
# vector env tabulates shorter episodes' signals; 1e9 steps are 115 days at dt = 0.01 s.
MAX_EPISODE_STEPS = 10**9
# Periods of action delay: each env keeps a delay line this long (80 kB at the bound).
MAX_ACTION_DELAY = 10_000
# The observation is float32: a state component beyond its range cannot be observed, and
# counts as diverged (smc_gym.tasks.failure_code); a sensor noise's standard deviation is at
# most MAX_OBS_NOISE_STD, so the noisy observation of a state within range stays finite.
FLOAT32_MAX = STATE_LIMIT
MAX_OBS_NOISE_STD = 1e6


def swing_frequency(params: CartPoleParams, param_noise: float = 0.0) -> float:
    """rad/s, the fastest mode of the linearised plant over the parameters that
    ``param_noise`` can draw around ``params``: the pole's small swing about the
    hanging position, ``omega^2 = m_t g / (L D0)`` with ``D0 = (4/3) m_t - m_p``
    (the same magnitude as the unstable pole ``sqrt(m_t g / (L D0))`` upright).
    ``omega^2 = g / (L (4/3 - m_p / m_t))`` grows as ``L`` shrinks and ``m_p / m_t``
    grows, so the worst corner is ``L (1 - r)``, ``m_p (1 + r)``, ``m_c (1 - r)``."""
    r = param_noise
    m_p, m_c = params.m_p * (1.0 + r), params.m_c * (1.0 - r)
    return math.sqrt(params.g / (params.L * (1.0 - r) * (4.0 / 3.0 - m_p / (m_p + m_c))))


def check_step_size(dt: float, substeps: int, params: CartPoleParams, param_noise: float = 0.0) -> None:
    """``ValueError`` naming ``dt`` if the RK4 step ``dt / substeps`` is beyond
    RK4's stability limit ``h omega <= 2 sqrt(2)`` for the plant's fastest mode
    (:func:`swing_frequency`): there the integrator, not the physics, makes the
    swinging pole's energy grow without bound."""
    omega = swing_frequency(params, param_noise)
    h_max = RK4_IMAGINARY_AXIS_LIMIT / omega
    if dt / substeps > h_max:
        raise ValueError(
            f"dt must be at most {h_max * substeps:.6g} s with substeps={substeps} (the RK4 step dt / substeps "
            f"<= 2 sqrt(2) / omega = {h_max:.6g} s, RK4's stability limit for the plant's fastest mode omega = "
            f"{omega:.6g} rad/s, param_noise={param_noise:g} included), got dt={dt!r}; raise substeps or lower dt")


def check_state(name: str, value: Any) -> Box:
    """Four finite numbers ``[theta, theta_dot, x, x_dot]`` within float32's range
    (:data:`FLOAT32_MAX`, as the observation is float32) as a tuple of floats (an
    initial-state bound or a state); ``ValueError`` naming ``name`` otherwise."""
    try:
        box = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        box = np.empty(0)
    if box.shape != (4,) or not np.all(np.abs(box) <= FLOAT32_MAX):  # NaN too
        raise ValueError(f"{name} must be four finite numbers [theta, theta_dot, x, x_dot] within float32's "
                         f"range (|v| <= {FLOAT32_MAX:.6g}), got {value!r}")
    return tuple(float(v) for v in box)  # type: ignore[return-value]


def check_episode_steps(horizon: float, dt: float) -> None:
    """``ValueError`` naming ``horizon`` if an episode would have more than
    :data:`MAX_EPISODE_STEPS` steps (``ceil(horizon / dt)``)."""
    if horizon / dt > MAX_EPISODE_STEPS:
        raise ValueError(f"horizon must be at most {MAX_EPISODE_STEPS * dt:.6g} s at dt={dt!r} (ceil(horizon / dt) "
                         f"<= {MAX_EPISODE_STEPS:.0e} steps per episode), got horizon={horizon!r}")


class TaskLimits(NamedTuple):
    """What the step's failure check and reward read of a
    :class:`~smc_gym.tasks.Task` (:func:`smc_gym.tasks.failure_code`,
    :func:`smc_gym.tasks.step_reward`)."""

    max_angle: float
    max_position_error: float
    position_scale: float
    control_weight: float


class StepSettings(NamedTuple):
    """The clock and the actuator's scale of a batch's step: the control period
    ``dt`` (s) in ``substeps`` RK4 steps, the force at action 1 (N), and the
    steps after which an episode is truncated."""

    dt: float
    substeps: int
    max_force: float
    max_steps: int


@dataclass(frozen=True)
class EnvConfig:
    """The configuration of a cart-pendulum env (units and meaning in
    :class:`~smc_gym.env.CartPoleEnv`'s docstring, section Arguments).

    Raises (at construction):
        TypeError: an argument of the wrong type, or an unknown keyword.
        ValueError: an argument of the right type but a bad value.

    Each message names the argument, the value and what is allowed.
    """

    task: Task | str = "stabilise"
    reference: ReferenceFn | str | None = None
    disturbance: Disturbance | str | Callable[[float], float] | None = "sine"
    dt: float = 0.01
    substeps: int = 1
    max_force: float = 50.0
    model: str = "lagrangian"
    params: CartPoleParams | None = None
    param_noise: float = 0.0
    initial_state_low: Sequence[float] | None = None
    initial_state_high: Sequence[float] | None = None
    horizon: float | None = None
    render_mode: str | None = None
    # Sensors and actuator (kept at the end: older positional uses stay valid).
    obs_noise: float | Sequence[float] = 0.0
    action_delay: int = 0
    actuator_limit: float | None = None
    observe: str = "state"

    def __post_init__(self) -> None:
        task = self.task if isinstance(self.task, Task) else lookup("task", self.task, TASKS, "a Task")
        params = CartPoleParams() if self.params is None else self.params
        if not isinstance(params, CartPoleParams):
            raise TypeError(f"params must be a CartPoleParams or None, got {type(params).__name__} {params!r}")
        low = check_state("initial_state_low", task.initial_low if self.initial_state_low is None
                          else self.initial_state_low)
        high = check_state("initial_state_high", task.initial_high if self.initial_state_high is None
                           else self.initial_state_high)
        if any(lo > hi for lo, hi in zip(low, high)):
            raise ValueError(f"initial_state_low must be <= initial_state_high component-wise, got {low} and {high}")
        lookup("model", self.model, CENTRIFUGAL_SIGN)
        lookup("observe", self.observe, OBSERVED_COLUMNS)
        if self.render_mode is not None:
            lookup("render_mode", self.render_mode, dict.fromkeys(RENDER_MODES), "None")
        values = {
            "task": task,
            "reference": task.reference if self.reference is None else make_reference(self.reference),
            "disturbance": make_disturbance(self.disturbance),
            "dt": check_number("dt", self.dt, low=MIN_DT),
            "substeps": check_number("substeps", self.substeps, low=1, high=MAX_SUBSTEPS, integer=True),
            "max_force": check_number("max_force", self.max_force, low=0.0, low_open=True),
            "params": params,
            "param_noise": check_number("param_noise", self.param_noise, low=0.0, high=1.0, high_open=True),
            "initial_state_low": low,
            "initial_state_high": high,
            "horizon": task.horizon if self.horizon is None
            else check_number("horizon", self.horizon, low=0.0, low_open=True),
            **sensor_and_actuator_values(self.obs_noise, self.action_delay, self.actuator_limit),
            "observe": self.observe,
        }
        check_step_size(values["dt"], values["substeps"], params, values["param_noise"])
        check_episode_steps(values["horizon"], values["dt"])
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def max_steps(self) -> int:
        """Steps per episode: ``ceil(horizon / dt)`` (at least 1); the 1e-9 keeps
        a horizon that is a whole number of periods from gaining a step to rounding."""
        return max(1, math.ceil(self.horizon / self.dt - 1e-9))  # type: ignore[operator]

    @property
    def centrifugal_sign(self) -> float:
        """The sign of the cart equation's ``theta_dot^2`` term for ``model``."""
        return CENTRIFUGAL_SIGN[self.model]

    @property
    def plant(self) -> Plant:
        """The nominal plant as the equations read it."""
        return Plant.of(self.params, self.centrifugal_sign)

    @property
    def task_limits(self) -> TaskLimits:
        """The task's failure limits and reward constants, as floats."""
        task = self.task
        return TaskLimits(float(task.max_angle), float(task.max_position_error),  # type: ignore[union-attr]
                          float(task.position_scale), float(task.control_weight))  # type: ignore[union-attr]

    def step_settings(self, max_steps: int | None = None) -> StepSettings:
        """The step's clock and force scale; episodes truncated at ``max_steps``
        (default :attr:`max_steps`)."""
        return StepSettings(self.dt, self.substeps, self.max_force,
                            self.max_steps if max_steps is None else max_steps)

    def kwargs(self) -> dict[str, Any]:
        """The keywords that rebuild this configuration (``EnvConfig(**c.kwargs()) == c``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, **changes: Any) -> EnvConfig:
        """A copy with some keywords changed (validated like a new one)."""
        return dataclasses.replace(self, **changes)

    @property
    def obs_noise_std(self) -> Box:
        """The observation noise's standard deviations ``(rad, rad/s, m, m/s)``."""
        return self.obs_noise  # type: ignore[return-value]

    @property
    def observed_columns(self) -> tuple[int, ...]:
        """The columns of the full observation that ``observe`` keeps."""
        return OBSERVED_COLUMNS[self.observe]

    @property
    def force_limit(self) -> float:
        """The saturation of the applied force, N (``inf`` without ``actuator_limit``)."""
        return math.inf if self.actuator_limit is None else self.actuator_limit


OBSERVED_COLUMNS: dict[str, tuple[int, ...]] = {"state": (0, 1, 2, 3), "positions": (0, 2)}
"""The values of ``observe``: the columns of the full observation
``[theta, theta_dot, x - x_d, x_dot - x_dot_d]`` the env returns (``"positions"``:
the measured outputs, the pole angle and the cart's error)."""


OBS_NOISE_SCALE: Box = (0.01, 0.05, 0.01, 0.05)
"""The standard deviations of ``obs_noise=1``: 0.01 rad (0.6 deg, a cheap
encoder's or IMU's angle error), 0.05 rad/s and 0.05 m/s (a rate differentiated
from such samples at 100 Hz, or a gyro), 0.01 m (a cart encoder or a camera).
A scalar ``obs_noise=s`` scales all four."""


def sensor_and_actuator_values(obs_noise: Any, action_delay: Any, actuator_limit: Any) -> dict[str, Any]:
    """The validated ``obs_noise`` (four standard deviations), ``action_delay``
    (periods) and ``actuator_limit`` (N or ``None``) of :class:`EnvConfig`."""
    if is_number(obs_noise):
        scale = check_number("obs_noise", obs_noise, low=0.0, high=MAX_OBS_NOISE_STD / max(OBS_NOISE_SCALE))
        stds = tuple(scale * s for s in OBS_NOISE_SCALE)
    elif isinstance(obs_noise, (str, bytes)) or not isinstance(obs_noise, (Sequence, np.ndarray)):
        raise TypeError(f"obs_noise must be a number >= 0 (a scale of {OBS_NOISE_SCALE}) or four standard "
                        f"deviations, got {type(obs_noise).__name__} {obs_noise!r}")
    else:
        if len(obs_noise) != 4:
            raise ValueError(f"obs_noise must be a number >= 0 or four standard deviations "
                             f"[theta, theta_dot, x, x_dot], got {obs_noise!r}")
        stds = tuple(check_number(f"obs_noise[{i}]", v, low=0.0, high=MAX_OBS_NOISE_STD)
                     for i, v in enumerate(obs_noise))
    limit = None if actuator_limit is None else \
        check_number("actuator_limit", actuator_limit, low=0.0, low_open=True)
    return {"obs_noise": stds,
            "action_delay": check_number("action_delay", action_delay, low=0, high=MAX_ACTION_DELAY, integer=True),
            "actuator_limit": limit}


KEYWORDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(EnvConfig))
"""The env keywords (``gym.make(id, **kwargs)``, ``CartPoleEnv(**kwargs)``): :class:`EnvConfig`'s fields."""


def check_keywords(kwargs: Mapping[str, Any], owner: str) -> None:
    """``TypeError`` for a keyword that no env takes, as ``owner`` (the class or argument the
    user called) reports it, with the nearest valid keyword for a typo
    (``disturbence`` -> ``disturbance``) and every keyword it takes."""
    for key in kwargs:
        if key not in KEYWORDS:
            raise TypeError(f"{owner} got an unexpected keyword argument {key!r}{did_you_mean(key, KEYWORDS)}; "
                            f"the env's keywords: {', '.join(KEYWORDS)}")


def make_config(config: EnvConfig | None, kwargs: dict[str, Any], owner: str = "CartPoleEnv") -> EnvConfig:
    """The configuration of an env built with ``config=`` and/or keywords: the
    keywords alone, or ``config`` with the keywords changed.

    Raises:
        TypeError: an unknown keyword (:func:`check_keywords`, naming ``owner``), or a
            ``config`` that is not an :class:`EnvConfig`; TypeError/ValueError of a bad value.
    """
    check_keywords(kwargs, owner)
    if config is None:
        return EnvConfig(**kwargs)
    if not isinstance(config, EnvConfig):
        raise TypeError(f"config must be an EnvConfig or None, got {type(config).__name__} {config!r}")
    return config.replace(**kwargs) if kwargs else config
