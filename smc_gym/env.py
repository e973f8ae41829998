"""The cart-pendulum Gymnasium environment: plant + disturbance + task.

Physics, conventions and the seed streams: ``docs/physics.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec

from .actuator import delayed_force, saturated_force
from .config import EnvConfig, check_state, check_step_size, make_config
from .disturbances import Disturbance, NoDisturbance, Realisation
from .dynamics import CartPoleParams, Plant, stage_times
from .references import ReferenceFn
from .tasks import NO_FAILURE, Task
from .validation import as_action_array, check_finite_actions, check_finite_returns

# Streams spawned from a reset seed, in this order: changing how one of them
# is used never shifts the others (a new disturbance kind keeps the seed's
# initial states, say). SeedSequence.spawn(k)'s first children do not depend
# on k, so a stream added last (the observation noise) leaves the others' numbers as they are.
STREAM_INITIAL_STATE, STREAM_PARAMS, STREAM_DISTURBANCE, STREAM_OBS_NOISE = range(4)
N_STREAMS = 4

# Finite observation bounds, beyond what a non-terminated episode reaches with
# the default plant and force (|theta| <= pi/2, |x - x_d| <= 10 m): the bounds
# document the scale; only the terminating observation of an extreme plant may
# leave them. (Infinite bounds would make Gymnasium's and SB3's checkers warn.)
OBSERVATION_HIGH = np.array([math.pi, 100.0, 20.0, 100.0], dtype=np.float32)
# The cart-error bound of a task whose cart is free (balance): 100 s at the
# observation's 100 m/s bound on the cart's speed.
FREE_CART_ERROR_BOUND = 1.0e4


def observation_space(config: EnvConfig) -> spaces.Box:
    """The observation box of an env configured by ``config``: the columns
    ``observe`` keeps of the full observation's box."""
    high = observation_high(config.task)[list(config.observed_columns)]  # type: ignore[arg-type]
    return spaces.Box(-high, high, high.shape, np.float32)


def check_same_observe(new: EnvConfig, old: EnvConfig) -> None:
    """A running env's ``observe`` is fixed (its observation space is): ``ValueError`` if ``new`` changes it."""
    if new.observe != old.observe:
        raise ValueError(f"config.observe must stay {old.observe!r} (it fixes the observation space; make a new "
                         f"env to observe otherwise), got {new.observe!r}")


def observation_high(task: Task) -> np.ndarray:
    """The observation box's upper bounds for ``task``: :data:`OBSERVATION_HIGH`,
    with the cart error's bound twice the task's failure distance (or
    :data:`FREE_CART_ERROR_BOUND` where the cart may go anywhere)."""
    high = OBSERVATION_HIGH.copy()
    limit = task.max_position_error
    high[2] = 2.0 * limit if math.isfinite(limit) else FREE_CART_ERROR_BOUND
    return high


def episode_streams(seed: int | None) -> list[np.random.Generator]:
    """The independent random streams of one seed: initial state, parameter
    draw, disturbance realisation, observation noise (indexed by the
    ``STREAM_*`` constants)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(N_STREAMS)]


def check_params(name: str, value: Any, base: CartPoleParams) -> CartPoleParams:
    """A true plant from ``value``: a :class:`~smc_gym.dynamics.CartPoleParams`,
    or a mapping of some of its fields (``{"m_p": 0.2}``) changed on ``base``."""
    if isinstance(value, CartPoleParams):
        return value
    if isinstance(value, Mapping):
        fields = {f.name for f in dataclasses.fields(CartPoleParams)}
        unknown = set(value) - fields
        if unknown:
            raise ValueError(f"{name} has unknown fields {sorted(unknown)}; allowed: {sorted(fields)}")
        return dataclasses.replace(base, **value)
    raise TypeError(f"{name} must be a CartPoleParams or a mapping of its fields (m_p, m_c, L, g), "
                    f"got {type(value).__name__} {value!r}")


def checked_plant(name: str, params: CartPoleParams, config: EnvConfig, param_noise: float) -> CartPoleParams:
    """``params`` if RK4 can integrate it at ``config``'s step (see
    :func:`smc_gym.config.check_step_size`); ``ValueError`` naming ``name`` otherwise."""
    try:
        check_step_size(config.dt, config.substeps, params, param_noise)
    except ValueError as exc:
        raise ValueError(f"{name} {params!r} is too fast for this env's step: {exc}") from None
    return params


class ConfiguredEnv:
    """The configuration's values as read-only attributes of an env (the
    single and the vector env alike); ``config`` holds them all."""

    config: EnvConfig
    _spec: EnvSpec | None = None

    @property
    def task(self) -> Task:
        return self.config.task  # type: ignore[return-value]

    @property
    def reference(self) -> ReferenceFn:
        return self.config.reference  # type: ignore[return-value]

    @property
    def disturbance(self) -> Disturbance:
        return self.config.disturbance  # type: ignore[return-value]

    @property
    def disturbance_bound(self) -> float:
        """m/s^2, the bound ``D`` with ``|d(t)| <= D`` that the disturbance
        declares (``inf`` for a plain callable): design knowledge a controller
        may use, as it may use ``nominal_params`` (a sliding-mode gain is
        designed against it)."""
        return float(self.disturbance.bound)

    @property
    def observe(self) -> str:
        """What the observation holds: ``"state"`` (the four errors) or ``"positions"`` (``[theta, x - x_d]``)."""
        return self.config.observe

    @property
    def dt(self) -> float:
        """Control period, s."""
        return self.config.dt

    @property
    def substeps(self) -> int:
        return self.config.substeps

    @property
    def max_force(self) -> float:
        """N, the force at action 1."""
        return self.config.max_force

    @property
    def model(self) -> str:
        return self.config.model

    @property
    def nominal_params(self) -> CartPoleParams:
        """The nominal plant (all a controller may know)."""
        return self.config.params  # type: ignore[return-value]

    @property
    def param_noise(self) -> float:
        return self.config.param_noise

    @property
    def initial_state_low(self) -> tuple[float, float, float, float]:
        return self.config.initial_state_low  # type: ignore[return-value]

    @property
    def initial_state_high(self) -> tuple[float, float, float, float]:
        return self.config.initial_state_high  # type: ignore[return-value]

    @property
    def horizon(self) -> float:
        """Episode length, s."""
        return self.config.horizon  # type: ignore[return-value]

    @property
    def max_steps(self) -> int:
        """Steps per episode, ``ceil(horizon / dt)``."""
        return self.config.max_steps

    @property
    def spec(self) -> EnvSpec | None:
        """The env's Gymnasium spec (set by ``gym.make``), with ``max_episode_steps``
        the env's own truncation step, :attr:`max_steps`, for whatever ``dt``
        and ``horizon`` it was made with (the registry's is ``None``, so no
        ``TimeLimit`` can disagree with the env's own truncation)."""
        spec = self._spec
        if spec is None or spec.max_episode_steps == self.max_steps:
            return spec
        return dataclasses.replace(spec, max_episode_steps=self.max_steps)

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        self._spec = value


# info["failure"] values, made once (an np.int64 per step costs more than the lookup).
_FAILURE_CODES = tuple(np.int64(code) for code in range(4))
_float64 = np.float64

# kernel.single_step, loaded at the first step (numba is imported then, not by import smc_gym).
_compiled_step: Any = None


def _load_compiled_step() -> Any:
    global _compiled_step
    from .kernel import single_step

    _compiled_step = single_step
    return single_step


class CartPoleEnv(ConfiguredEnv, gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    A cart on a frictionless track carries a pole (a uniform rod) on a free
    pivot; a horizontal force on the cart must keep the pole upright while the
    cart follows a reference, under a bounded disturbance added to both
    accelerations. This is the plant of the thesis "Sliding Mode Control with
    Adaptive Gain for Nonlinear MIMO Systems", chapter III, equation (III.13)
    with the sign correction derived in ``docs/physics.md``
    (``model="lagrangian"``, default).

    Sign convention (the thesis's): ``theta`` is measured from upright and is
    **positive when the pole leans towards -x**; ``u > 0`` pushes the cart
    towards +x. Physics runs in float64 with classical RK4 and a zero-order
    hold on the force; the disturbance is evaluated at the RK4 stage times
    (``docs/physics.md``). The step runs :func:`smc_gym.kernel.single_step`:
    :func:`smc_gym.dynamics.advance`, the failure check and the reward,
    compiled by numba (imported at the first step).

    Four registered tasks share this class:

    | id                         | reference ``x_d(t)``                     | horizon |
    |----------------------------|------------------------------------------|---------|
    | ``SmcCartPole-stabilise-v0`` | ``0``                                  | 20 s    |
    | ``SmcCartPole-track-v0``     | ramp ``t`` (``reference=`` changes it) | 30 s    |
    | ``SmcCartPole-square-v0``    | ``-2`` for ``20 <= t <= 40``, else ``+2`` | 60 s |
    | ``SmcCartPole-balance-v0``   | ``0``; the cart is free (never "lost", not rewarded) | 20 s |

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the force is ``u = max_force * a`` N. Actions
    outside the box are **clipped** to it (``info["force"]`` is the force
    actually applied). A NaN or infinite action, or one whose shape is not
    ``(1,)``, raises ``ValueError``.

    The actuator (``docs/physics.md``, "Actuator and sensors"): with
    ``actuator_limit=F`` the applied force is ``clip(max_force * a, -F, F)``
    (the action keeps its meaning, the actuator weakens); with
    ``action_delay=k`` the force applied at step ``n`` is the one commanded at
    step ``n - k``, 0 N during an episode's first ``k`` steps (a reset clears
    the forces in flight). The reward's control term uses the commanded ``a``.

    ## Observation Space

    ``Box(-high, high, (4,), float32)``, the tracking errors:

    | Num | Observation           | Unit  | ``high`` |
    |-----|-----------------------|-------|----------|
    | 0   | ``theta``             | rad   | pi       |
    | 1   | ``theta_dot``         | rad/s | 100      |
    | 2   | ``x - x_d``           | m     | 20 (balance, whose cart is free: 1e4) |
    | 3   | ``x_dot - x_dot_d``   | m/s   | 100      |

    A non-terminated episode of the default plant and force stays well inside
    (``|theta| <= pi/2``, ``|x - x_d| <= 10``); only the terminating observation
    of an extreme plant can leave the box. An observation is finite unless the
    episode has diverged (failure 3 below).

    The true float64 state ``[theta, theta_dot, x, x_dot]`` is in ``info["state"]``.

    ``observe="positions"``: only what a cart-pole's sensors measure, the pole
    angle and the cart's error, ``Box(-high, high, (2,), float32)`` with the
    rows 0 and 2 above: ``[theta, x - x_d]``. The velocities are not observed;
    a policy estimates them (from a history of observations, or an observer).
    These two numbers are bit for bit columns 0 and 2 of the ``"state"``
    observation of the same seed, with or without ``obs_noise`` (the noise
    draws are the same), in the single env, the vector env and the SB3
    ``VecEnv`` alike. A running env's ``observe`` is fixed: ``set_config``
    with another raises ``ValueError``. The full-state controllers
    (``LQR.from_env``, the sliding-mode laws) refuse such an env.

    ``obs_noise`` adds Gaussian sensor noise to the observation (never to
    ``info["state"]``): ``obs + std * z``, ``z`` standard normal, computed in
    float64 and rounded to float32 once, drawn from the reset seed's fourth
    stream. ``obs_noise=s`` gives ``std = s * (0.01 rad, 0.05 rad/s, 0.01 m,
    0.05 m/s)`` (:data:`smc_gym.config.OBS_NOISE_SCALE`: about a cheap encoder
    or IMU angle, rates differentiated from such samples at 100 Hz or a
    gyro, a cart encoder or camera); four numbers are the standard deviations
    themselves. ``obs_noise=0`` (default) leaves the observation untouched.

    ## Rewards

    Per step, smooth and in ``[0, 1]``:
    ``r = (1 + cos theta)/2 * 1/(1 + ((x - x_d)/position_scale)^2) * (1 - control_weight a^2)``,
    highest (1) upright on the reference with no force, and ``0`` on the
    terminating step, so surviving always pays more than falling
    (see :mod:`smc_gym.tasks`). ``position_scale = 1`` m and
    ``control_weight = 0.1`` on stabilise, track and square; on balance the
    cart and the action are not rewarded (``position_scale = inf``,
    ``control_weight = 0``): ``r = (1 + cos theta)/2``.

    ## Starting State

    Drawn uniformly from the task's box: ``theta ~ U(-0.5, 0.5)``,
    ``theta_dot ~ U(-0.2, 0.2)``, ``x ~ U(-1, 1)``, ``x_dot ~ U(-0.2, 0.2)``
    on stabilise, track and square; ``theta, theta_dot ~ U(-0.5, 0.5)`` with
    the cart at rest at 0 on balance (``initial_state_low``/``initial_state_high``
    change it), or set exactly by
    ``reset(options={"state": [theta, theta_dot, x, x_dot]})``.

    A reset seed spawns four independent streams: initial state, parameter
    draw, disturbance realisation, observation noise. The same seed gives the
    same episode for any policy; changing the disturbance, the parameter noise
    or the observation noise leaves the seed's initial state (and the other
    streams) unchanged.

    ## Episode End

    * Termination, ``info["failure"]`` gives its code: ``|theta| > pi/2``
      (1, "fallen"), ``|x - x_d| > 10`` m (2, "lost"; never on balance, whose
      cart is free), a state that is not finite or beyond float32's range
      (``|v| > 3.4e38``, which the float32 observation cannot hold: 3,
      "diverged"); 0 while the episode goes on. ``smc_gym.FAILURE_NAMES[code]``
      is the name (``None`` for 0).
    * Truncation: at the task's horizon (``ceil(horizon / dt)`` steps), handled
      inside the env, so ``dt`` and ``horizon`` may change freely. The env's
      configuration is the one truth: the registry holds no
      ``max_episode_steps`` (so ``gym.make`` adds no ``TimeLimit`` that could
      disagree with a changed ``dt``), and ``env.spec.max_episode_steps`` is
      the env's own truncation step (2000 for stabilise and balance, 3000 for
      track, 6000 for square at the default ``dt``; 1000 for stabilise at
      ``dt=0.02``), which ``TimeAwareObservation`` reads.
      ``gym.make(id, max_episode_steps=N)`` adds Gymnasium's ``TimeLimit`` at
      ``N`` steps, ``gym.make_vec(id, num_envs=n, max_episode_steps=N)``
      truncates the vector env at ``N``; an ``N`` beyond the horizon does not
      lengthen episodes (``horizon=`` does).

    ``info`` at every step (and at reset), numpy numbers and float arrays only
    (the same keys always, so vector clients such as torchrl type them once):
    ``"time"`` (s, of the returned state), ``"state"`` (true float64 state,
    ``(4,)``), ``"reference"`` (float64 ``[x_d, x_dot_d]``, ``(2,)``),
    ``"disturbance"`` (``d`` at the step's start, m/s^2), ``"force"`` (N
    actually applied; 0 at reset), ``"failure"`` (int64 code above). The name
    is not in the info (a string is a value that array clients cannot type):
    ``smc_gym.FAILURE_NAMES`` maps the codes, and the harness's ``Rollouts``
    record the names.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import smc_gym
    >>> env = gym.make("SmcCartPole-track-v0", reference="square", disturbance="noise")
    >>> obs, info = env.reset(seed=0)
    ```

    | Parameter            | Default        | Description |
    |----------------------|----------------|-------------|
    | ``task``             | ``"stabilise"``| ``"stabilise"``, ``"track"``, ``"square"``, ``"balance"`` or a :class:`~smc_gym.tasks.Task` |
    | ``reference``        | the task's     | ``"constant"``, ``"ramp"``, ``"square"`` or a callable ``t -> (x_d, x_dot_d, x_ddot_d)`` |
    | ``disturbance``      | ``"sine"``     | ``"none"``, ``"sine"`` (``0.4 sin t``), ``"noise"`` (``BoundedNoise()``, ``|d| <= 0.4``), a dict ``{"kind": "sine", "amplitude": 2.0, "frequency": 3.0}`` / ``{"kind": "noise", "bound": 2.0, "bandwidth": 5.0}`` (the fields of ``Sine`` / ``BoundedNoise``, as data), a :class:`~smc_gym.disturbances.Disturbance` or a callable ``d(t)`` |
    | ``dt``               | ``0.01``       | control period, s, ``>= 1e-6`` |
    | ``substeps``         | ``1``          | RK4 steps per control period |
    | ``max_force``        | ``50.0``       | N, force at ``a = 1`` |
    | ``model``            | ``"lagrangian"`` | ``"lagrangian"`` or ``"thesis"`` ((III.13) literally) |
    | ``params``           | thesis values  | true plant, a :class:`~smc_gym.dynamics.CartPoleParams` |
    | ``param_noise``      | ``0.0``        | ``r`` in ``[0, 1)``: ``m_p``, ``m_c``, ``L`` scaled by independent ``U(1-r, 1+r)`` at each reset |
    | ``initial_state_low``, ``initial_state_high`` | the box above | initial-state box (within float32's range) |
    | ``horizon``          | the task's     | episode length, s; at most ``1e9`` steps (``ceil(horizon / dt)``) |
    | ``render_mode``      | ``None``       | ``"rgb_array"`` or ``"human"`` |
    | ``obs_noise``        | ``0.0``        | Gaussian sensor noise: a scale in ``[0, 2e7]`` of ``(0.01 rad, 0.05 rad/s, 0.01 m, 0.05 m/s)``, or four standard deviations in ``[0, 1e6]`` |
    | ``action_delay``     | ``0``          | integer ``k`` in ``[0, 10000]``: control periods between command and applied force |
    | ``actuator_limit``   | ``None``       | N, ``> 0``: saturation of the applied force (``None``: ``max_force``) |
    | ``observe``          | ``"state"``    | ``"state"`` (the four errors) or ``"positions"`` (``[theta, x - x_d]``, the measured outputs) |

    The keywords are the fields of :class:`smc_gym.config.EnvConfig`, which
    checks them (``TypeError`` for a wrong type, ``ValueError`` for a wrong
    value, naming the argument); ``CartPoleEnv(config=EnvConfig(...))`` takes
    a ready one, and ``env.unwrapped.config`` is the env's. ``step()`` before
    the first ``reset()`` raises ``RuntimeError``.

    ``env.unwrapped.nominal_params`` holds the nominal parameters and
    ``env.unwrapped.disturbance_bound`` the disturbance's declared bound ``D``
    (m/s^2, ``|d(t)| <= D``): design knowledge a controller may use (a
    sliding-mode gain is designed against it). ``env.unwrapped.params`` is the
    current episode's true plant.

    ``dt`` and ``substeps`` must leave the RK4 step ``dt / substeps`` within
    RK4's stability limit for the plant's fastest mode (``docs/physics.md``,
    "Step size bound"; 0.71 s for the default plant): a longer step raises
    ``ValueError`` naming ``dt`` and the bound. A user's disturbance or
    reference callable that returns NaN or inf raises ``ValueError`` naming it
    and the time, at the step that evaluates it.

    ## Parameter API (robustness studies, RRLS style)

    * ``env.unwrapped.get_params()``: the current episode's true plant, a
      :class:`~smc_gym.dynamics.CartPoleParams`.
    * ``env.unwrapped.set_params(p)`` (a ``CartPoleParams``, a dict of some of
      its fields, or ``set_params(m_p=0.2)``): the true plant from the next
      reset on, until set again; with ``param_noise`` each episode's plant is
      drawn around it. ``nominal_params`` does not change.
    * ``reset(options={"params": p})``: the true plant of that episode only,
      exactly ``p`` (no noise); the next episodes return to the set plant.

    The seeds' draws are made whatever is set, so episodes are bit for bit
    today's when the API is not used, and a seed's initial state is the same
    under any plant. Under SB3, ``SmcSB3VecEnv.env_method("set_params", p,
    indices=...)``; on the native vector env, ``call("set_params", p)`` (or a
    list of one plant per env) and ``set_attr("params", ...)`` (see
    :class:`~smc_gym.vector_env.CartPoleVectorEnv`).

    ``copy.deepcopy(env)`` and ``pickle`` copy a running env (any built-in
    disturbance; a user's callable if it pickles): the copy continues bit for
    bit as the original would.

    ## Rendering

    ``render_mode="rgb_array"``: a 400 x 600 x 3 uint8 frame (cart, pole true to
    the sign convention, the reference ``x_d`` in green, the time); the camera
    follows the reference. ``"human"`` shows the same frames in a pygame window
    at ``metadata["render_fps"]`` (pygame: ``pip install "smc-gym[render]"``;
    without it the first render raises ``gymnasium.error.DependencyNotInstalled``).

    ## Version History

    * v0: the initial version. At their defaults, ``obs_noise``,
      ``action_delay``, ``actuator_limit``, ``observe`` and a disturbance given as data
      leave every episode of a seed bit for bit the same as without them.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any) -> None:
        self.config = make_config(config, kwargs, type(self).__name__)
        self.render_mode = self.config.render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = observation_space(self.config)

        self.params: CartPoleParams = self.nominal_params
        self._true_params: CartPoleParams = self.nominal_params  # set_params: the plant of the next episodes
        self._plant_params: CartPoleParams | None = None  # the params of _plant, see _plant_tuple
        self._plant: tuple[float, ...] = ()
        self._streams: list[np.random.Generator] | None = None  # None: never reset
        self._d: Realisation = NoDisturbance().realise(np.random.default_rng(0))
        self._state: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._step = 0
        self._viewer: Any = None
        self._read_config()

    # ------------------------------------------------------------------ episode

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None or self._streams is None:
            # A seedless first reset still takes its streams from Gymnasium's
            # np_random, so env.reset() after env.np_random is seeded is reproducible.
            root = seed if seed is not None else int(self.np_random.integers(2**63))
            self._streams = episode_streams(root)
        options = {} if options is None else options
        unknown = set(options) - {"state", "params"}
        if unknown:
            raise ValueError(f"options has unknown keys {sorted(unknown)}; allowed: ['params', 'state']")
        episode_params = self._checked_params('options["params"]', options["params"], 0.0) \
            if "params" in options else None

        # Each stream is drawn from at every reset, whatever the options, so an
        # override of one part of an episode never shifts the next episodes.
        low, span, factor_low, factor_span = self._draw_boxes
        # Generator.uniform(low, high)'s own arithmetic, low + (high - low) * random(),
        # without its per-call conversion of the bounds (7 us of a 17 us reset).
        drawn = low + span * self._streams[STREAM_INITIAL_STATE].random(4)
        r = self.param_noise
        factors = factor_low + factor_span * self._streams[STREAM_PARAMS].random(3)
        base = self._true_params
        self.params = base.scaled(*(float(f) for f in factors)) if r > 0 else base
        if episode_params is not None:
            self.params = episode_params
        self._d = self.disturbance.realise(self._streams[STREAM_DISTURBANCE])

        state = check_state('options["state"]', options["state"]) if "state" in options else drawn
        self._state = tuple(float(v) for v in state)  # type: ignore[assignment]
        self._step = 0
        self._delay_line[:] = 0.0
        x_d, x_dot_d, _ = self.reference(0.0)
        d = self._d(0.0)
        check_finite_returns("disturbance", (d,), (0.0,))
        check_finite_returns("reference", (x_d, x_dot_d), (0.0, 0.0))
        info = self._info(0.0, x_d, x_dot_d, d, 0.0, NO_FAILURE)
        if self.render_mode == "human":
            self.render()
        return self._observation(x_d, x_dot_d), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._streams is None:
            raise RuntimeError("reset() must be called before step() (this env was never reset)")
        # An array of shape (1,) as the action space gives it is read as it is (0.2 us of a ~6 us step).
        a = float(action[0] if type(action) is np.ndarray and action.shape == (1,)
                  else as_action_array(action, (1,), "action")[0])
        if not math.isfinite(a):
            check_finite_actions(np.array([a]), name="action")
        a = 1.0 if a > 1.0 else (-1.0 if a < -1.0 else a)
        config = self.config
        force = self._applied_force(a) if self._actuated else config.max_force * a
        dt, substeps = config.dt, config.substeps
        t0 = self._step * dt
        # stage_times(t0, dt, 1) written out for the common single RK4 step (0.2 us of a ~6 us step).
        times = (t0, t0 + 0.5 * dt, t0 + dt) if substeps == 1 else stage_times(t0, dt, substeps)
        disturbances = tuple(map(self._d, times))
        t = (self._step + 1) * dt
        x_d, x_dot_d, _ = self.reference(t)
        if not math.isfinite(sum(disturbances) + x_d + x_dot_d):  # NaN and inf survive a sum: one test a step
            check_finite_returns("disturbance", disturbances, times)
            check_finite_returns("reference", (x_d, x_dot_d), (t, t))
        step = _compiled_step or _load_compiled_step()
        self._state, failure, reward = step(self._state, force, disturbances, dt, substeps, self._plant_tuple(),
                                            x_d, x_dot_d, a, self._task_limits)
        self._step += 1
        terminated = failure != NO_FAILURE
        truncated = not terminated and self._step >= config.max_steps
        if self.render_mode == "human":
            self.render()
        return (self._observation(x_d, x_dot_d), reward, terminated, truncated,
                self._info(t, x_d, x_dot_d, disturbances[0], force, failure))

    def _plant_tuple(self) -> tuple[float, ...]:
        # The Plant of self.params as the compiled step takes it (a plain tuple),
        # made again only when the plant changes (a reset with param_noise, or params set by hand).
        if self.params is not self._plant_params:
            p = self._plant_params = self.params
            self._plant = tuple(Plant.of(p, self.config.centrifugal_sign))
        return self._plant

    def _observation(self, x_d: float, x_dot_d: float) -> np.ndarray:
        theta, theta_dot, x, x_dot = self._state
        if self._noisy:
            # One draw per observation, from the seed's fourth stream; the
            # float64 sum is rounded to float32 once, as in the kernel.
            n = self._obs_noise_std * self._streams[STREAM_OBS_NOISE].standard_normal(4)  # type: ignore[index]
            if self._positions:  # all four draws, so the stream (and these two numbers) match observe="state"
                return np.array((theta + n[0], (x - x_d) + n[2]), dtype=np.float32)
            return np.array((theta + n[0], theta_dot + n[1], (x - x_d) + n[2], (x_dot - x_dot_d) + n[3]),
                            dtype=np.float32)
        if self._positions:
            return np.array((theta, x - x_d), dtype=np.float32)
        return np.array((theta, theta_dot, x - x_d, x_dot - x_dot_d), dtype=np.float32)

    # ------------------------------------------------- actuator and sensors

    def set_config(self, config: EnvConfig) -> None:
        """Use ``config`` from now on (as the vector env's ``set_config``): the
        episode under way goes on with its state, clock and plant; the sensors,
        actuator and task limits are the new ones from the next step, the
        initial-state box and parameter noise from the next reset."""
        if not isinstance(config, EnvConfig):
            raise TypeError(f"config must be an EnvConfig, got {type(config).__name__} {config!r}")
        check_same_observe(config, self.config)
        self.config = config
        self._read_config()

    def _read_config(self) -> None:
        # What reset() and step() take from self.config, worked out once: the
        # sensors and the actuator, the draw boxes and the task's limits.
        config = self.config
        self._obs_noise_std = np.array(config.obs_noise_std, dtype=np.float64)
        self._noisy = bool(np.any(self._obs_noise_std > 0))
        self._positions = config.observe == "positions"
        self._delay = config.action_delay
        self._delay_line = np.zeros((1, max(1, self._delay)))
        self._force_limit = config.force_limit
        # Without saturation or delay the force is max_force * a: skipping the
        # actuator's two calls is 5 % of a step.
        self._actuated = self._delay > 0 or math.isfinite(self._force_limit)
        low = np.array(config.initial_state_low, dtype=np.float64)
        r = config.param_noise
        self._draw_boxes = (low, np.array(config.initial_state_high, dtype=np.float64) - low, 1.0 - r,
                            (1.0 + r) - (1.0 - r))
        self._task_limits = tuple(config.task_limits)  # a plain tuple, as the compiled step takes it

    def _applied_force(self, a: float) -> float:
        """The force of the clipped action ``a`` after saturation and delay (:mod:`smc_gym.actuator`)."""
        force = saturated_force(a, self.config.max_force, self._force_limit)
        return float(delayed_force(self._delay_line, 0, self._delay, self._step, force))

    def _info(self, t: float, x_d: float, x_dot_d: float, d: float, force: float,
              failure: int) -> dict[str, Any]:
        # numpy numbers and float arrays only, the same keys at every step:
        # clients that type infos (torchrl's info reader asks every value for
        # its dtype, Gymnasium's vector envs stack them) type each key once.
        # (np.array of Python floats is float64 without the dtype keyword, which costs ~0.5 us a call;
        # float() because a user's reference may return ints.)
        return {"time": _float64(t), "state": np.array(self._state),
                "reference": np.array((float(x_d), float(x_dot_d))),
                "disturbance": _float64(d), "force": _float64(force), "failure": _FAILURE_CODES[failure]}

    # ------------------------------------------------------------ parameters

    def get_params(self) -> CartPoleParams:
        """The true plant of the current episode (``nominal_params`` scaled by
        ``param_noise``'s draw, or as :meth:`set_params` / ``options["params"]`` set it)."""
        return self.params

    def set_params(self, params: CartPoleParams | Mapping[str, float] | None = None, **fields: float) -> None:
        """Set the true plant from the next reset on, until set again: a
        :class:`~smc_gym.dynamics.CartPoleParams`, or some of its fields as a
        mapping or keywords (``set_params(m_p=0.2)``) changed on the plant set
        so far. With ``param_noise`` the episodes' plants are drawn around it,
        as they are around ``nominal_params`` otherwise. ``nominal_params`` (what a
        controller may know) is unchanged; the seeds' draws are too."""
        if params is not None and fields:
            raise TypeError("set_params takes a CartPoleParams or mapping, or field keywords, not both")
        self._true_params = self._checked_params("params", fields if params is None else params,
                                                 self.param_noise)

    def _checked_params(self, name: str, value: Any, param_noise: float) -> CartPoleParams:
        return checked_plant(name, check_params(name, value, self._true_params), self.config, param_noise)

    def __getstate__(self) -> dict[str, Any]:
        # A copy (copy.deepcopy, pickle) continues the episode bit for bit; a
        # render window is not copied (the copy opens its own when it renders).
        return {**self.__dict__, "_viewer": None}

    def disturbance_at(self, t: float) -> float:
        """This episode's disturbance realisation ``d(t)`` (m/s^2) at time ``t`` (s)."""
        return self._d(t)

    @property
    def time(self) -> float:
        """Episode time of the current state, s."""
        return self._step * self.dt

    @property
    def state(self) -> np.ndarray:
        """The true state ``[theta, theta_dot, x, x_dot]`` (float64 copy)."""
        return np.array(self._state, dtype=np.float64)

    # ---------------------------------------------------------------- rendering

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human' "
                            "to gym.make")
            return None
        from .rendering import draw_frame

        t = self.time
        x_d = self.reference(t)[0]
        frame = draw_frame(self._state, x_d, t, self.params.L)
        if self.render_mode == "rgb_array":
            return frame
        if self._viewer is None:
            from .rendering import Viewer

            self._viewer = Viewer()
        self._viewer.show(frame, 1.0 / self.metadata["render_fps"])
        return None

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
