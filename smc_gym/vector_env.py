"""The cart-pendulum for ``n`` envs at once: a native ``gymnasium.vector.VectorEnv``.

``gym.make_vec("SmcCartPole-track-v0", num_envs=64)`` builds it (it is each
id's ``vector_entry_point``). The class is glue -- spaces, seeding, resets,
autoreset, infos -- over :func:`smc_gym.kernel.step_envs`, which advances all
envs in one compiled pass with the single env's own functions (physics:
``docs/physics.md``). Env ``i`` of a vector env reset with ``seed`` gives bit
for bit the episodes of ``gym.make(id)`` reset with ``seed + i`` (what
:class:`gymnasium.vector.SyncVectorEnv` would give), for every disturbance and
parameter noise; ``tests/test_vector_env.py`` checks it with ``np.array_equal``.

The infos are those of ``SyncVectorEnv`` of the single env (float and int64
arrays, ``info["reference"]`` float ``(n, 2)``); the one difference is that
the ``_key`` masks are all ``True`` for every key present (every env reports
every key; these all-``True`` masks are one read-only array shared by all steps).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .actuator import ActuatorAndSensors
from .batch_settings import DisturbanceGroups, check_batch_configs
from .config import EnvConfig, check_state, make_config
from .disturbances import BoundedNoise, NoDisturbance, Sine
from .dynamics import CartPoleParams, stage_times
from .env import (
    STREAM_DISTURBANCE,
    STREAM_INITIAL_STATE,
    STREAM_OBS_NOISE,
    STREAM_PARAMS,
    CartPoleEnv,
    ConfiguredEnv,
    check_params,
    checked_plant,
    episode_streams,
    observation_high,
)
from .references import Constant, Ramp, Square, reference_batch
from .validation import check_number, is_integer

# The disturbance (when it is one function of time for every env) and the
# reference are tabulated on the step grid for episodes of at most this many
# steps (memory: 8 bytes per value, 3 substeps + 2 values a step); the kernel
# then reads them by step index. Longer episodes evaluate them at each step.
TABLE_STEPS = 1 << 18

# Episodes' initial states and parameter factors are drawn up to this many
# episodes ahead per env, in one call per stream: the same numbers, in the
# same order, as the single env's one call per reset, and an autoreset of k
# envs becomes a few array operations instead of 2 k generator calls (a
# generator call costs ~1 us: with random actions at 1024 envs about ten
# episodes end per step, which would cost ~20 us of a ~60 us step, see the
# "vector 1024" row of benchmarks/run.py). Fewer ahead for very many envs (at
# most DRAWS_BUFFER floats per stream).
DRAWS_AHEAD = 128
DRAWS_BUFFER = 1 << 22

BUILT_IN_DISTURBANCES = (NoDisturbance, Sine, BoundedNoise)
BUILT_IN_REFERENCES = (Constant, Ramp, Square)

# What call()/get_attr() return one per env (the others are shared by all envs).
PER_ENV_ATTRIBUTES = frozenset({"get_params", "params", "state", "time"})

INFO_KEYS: tuple[str, ...] = ("time", "state", "reference", "disturbance", "force", "failure")


class EpisodeDraws:
    """Each env's random streams (:func:`smc_gym.env.episode_streams`) and the
    initial states and plant factors of its next episodes, drawn ahead."""

    def __init__(self, n: int, low: Sequence[float], high: Sequence[float], param_noise: float | np.ndarray,
                 previous: EpisodeDraws | None = None, obs_noise_std: np.ndarray | None = None) -> None:
        self.streams: list[list[np.random.Generator] | None] = [None] * n if previous is None else previous.streams
        self.low, self.high = np.asarray(low), np.asarray(high)
        self.param_noise = np.broadcast_to(np.asarray(param_noise, dtype=np.float64), (n,))  # per env
        self.any_param_noise = bool(np.any(self.param_noise > 0))
        self.ahead = max(1, min(DRAWS_AHEAD, DRAWS_BUFFER // (4 * n)))
        self._states = np.zeros((n, self.ahead, 4))
        self._factors = np.ones((n, self.ahead, 3))
        self._cursor = np.full(n, self.ahead, dtype=np.int64)  # nothing drawn ahead yet
        # A lower bound on the draws ahead left to any env: the kernel may start
        # that many more episodes in each env (one per step at most) before
        # prepare() must refill. 0: unknown, prepare() first.
        self.restarts_left = 0
        self._init_noise(n, obs_noise_std, previous)

    def seeded(self, i: int) -> bool:
        return self.streams[i] is not None

    def seed(self, i: int, root: int) -> None:
        """New streams for env ``i`` from the seed ``root``."""
        self.streams[i] = episode_streams(root)
        self._cursor[i] = self.ahead  # the draws ahead belong to the old streams
        self.restarts_left = 0
        self._noise_cursor[i] = self.ahead

    def stream(self, i: int, which: int) -> np.random.Generator:
        return self.streams[i][which]  # type: ignore[index]

    def next(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The next episode's initial states ``(k, 4)`` of the envs ``index``
        and their plant factors ``(k, 3)`` (``None`` without parameter noise)."""
        cursor = self._cursor[index]
        exhausted = cursor >= self.ahead
        if exhausted.any():
            for i in index[exhausted].tolist():
                self._refill(i)
            cursor = self._cursor[index]
        self._cursor[index] = cursor + 1
        self.restarts_left = 0
        factors = self._factors[index, cursor] if self.any_param_noise else None
        return self._states[index, cursor], factors

    @property
    def ahead_states(self) -> tuple[np.ndarray, np.ndarray]:
        """``(states, cursor)``: the initial states drawn ahead ``(n, ahead, 4)``
        and each env's next one, for the kernel's restarts (which advance the
        cursor; :meth:`prepare` first if :attr:`restarts_left` is 0)."""
        return self._states, self._cursor

    def prepare(self, index: np.ndarray) -> np.ndarray | None:
        """Refill every env whose draws ahead ran out (the next numbers of its
        streams, as its next reset would draw them), so that each has the next
        episode's draws at its cursor; the plant factors there of the envs
        ``index`` (``None`` without parameter noise)."""
        for i in np.flatnonzero(self._cursor >= self.ahead).tolist():
            if self.seeded(i):
                self._refill(i)
        self.restarts_left = int(self.ahead - self._cursor.max())
        return self._factors[index, self._cursor[index]] if self.any_param_noise else None

    def _refill(self, i: int) -> None:
        # One call per stream for the episodes ahead: the same numbers in the
        # same order as the single env's one call per reset.
        self._states[i] = self.stream(i, STREAM_INITIAL_STATE).uniform(self.low, self.high, (self.ahead, 4))
        r = float(self.param_noise[i])
        if r > 0:
            self._factors[i] = self.stream(i, STREAM_PARAMS).uniform(1.0 - r, 1.0 + r, (self.ahead, 3))
        self._cursor[i] = 0

    # The observation noise: one standard normal 4-vector per observation of
    # a noisy env, drawn ahead from its fourth stream in blocks (numpy's
    # standard_normal((k, 4)) gives the numbers of k calls standard_normal(4)).

    def _init_noise(self, n: int, std: np.ndarray | None, previous: EpisodeDraws | None) -> None:
        self.noise_std = np.zeros((n, 4)) if std is None else std
        self.noisy = np.any(self.noise_std > 0, axis=1)
        self.any_noisy = bool(self.noisy.any())
        if previous is not None and previous._noise.shape == (n, self.ahead, 4):
            # The same streams go on: keep the normals drawn ahead from them.
            self._noise, self._noise_cursor = previous._noise, previous._noise_cursor
        else:  # nothing drawn from the noise streams yet: a buffer once some env is noisy
            self._noise = np.zeros((n, self.ahead, 4)) if self.any_noisy else np.zeros((n, 1, 4))
            self._noise_cursor = np.full(n, self.ahead, dtype=np.int64)
        self.zero_noise = np.zeros((n, 4))

    def noise(self, index: np.ndarray | None) -> np.ndarray:
        """The scaled observation noise ``(n, 4)`` of one observation of the
        noisy envs among ``index`` (``None``: all), zero in the other rows."""
        if not self.any_noisy:
            return self.zero_noise
        chosen = np.flatnonzero(self.noisy) if index is None else index[self.noisy[index]]
        cursor = self._noise_cursor[chosen]
        exhausted = cursor >= self.ahead
        if exhausted.any():
            for i in chosen[exhausted].tolist():
                self._noise[i] = self.stream(i, STREAM_OBS_NOISE).standard_normal((self.ahead, 4))
                self._noise_cursor[i] = 0
            cursor = self._noise_cursor[chosen]
        self._noise_cursor[chosen] = cursor + 1
        noise = np.zeros((len(self.noisy), 4))
        noise[chosen] = self.noise_std[chosen] * self._noise[chosen, cursor]
        return noise

def check_finite_array(name: str, values: np.ndarray, times: np.ndarray) -> None:
    """``ValueError`` naming the callable ``name`` and the first time (s) at
    which one of its ``values`` (``times`` of the same shape) is not finite."""
    bad = ~np.isfinite(values)
    if bad.any():
        first = np.argwhere(bad)[0]
        raise ValueError(f"{name} returned {float(values[tuple(first)])!r} at t={float(times[tuple(first)]):.6g} s; "
                         f"it must return finite numbers")


def check_seeds(seed: Any, n: int) -> list[int | None]:
    """Each env's reset seed from ``reset(seed=...)`` (see :meth:`CartPoleVectorEnv.reset`)."""
    if seed is None:
        return [None] * n
    if is_integer(seed):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, Sequence) and len(seed) == n and all(s is None or is_integer(s) for s in seed):
        return [None if s is None else int(s) for s in seed]
    raise ValueError(f"seed must be None, an int or a list of {n} ints or None, got {seed!r}")


def check_reset_mask(mask: Any, n: int) -> np.ndarray | None:
    """The indices of the envs of ``options["reset_mask"]`` (``None``: all)."""
    if mask is None:
        return None
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
        raise ValueError(f'options["reset_mask"] must be a boolean numpy array of shape ({n},) with at '
                         f"least one True, got {mask!r}")
    return np.flatnonzero(mask)


def check_states(value: Any, index: np.ndarray, n: int) -> np.ndarray:
    """The initial states ``(len(index), 4)`` of ``options["state"]``: one
    state ``(4,)`` for every reset env, or one per env ``(n, 4)``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.shape == (4,):
        return np.tile(np.asarray(check_state('options["state"]', arr)), (len(index), 1))
    if arr.shape == (n, 4) and np.all(np.isfinite(arr)):
        return arr[index]
    raise ValueError(f'options["state"] must be four finite numbers [theta, theta_dot, x, x_dot] or a finite '
                     f"array of shape ({n}, 4), got {value!r}")


def check_actions(actions: Any, n: int) -> np.ndarray:
    """``(n, 1)`` float actions: as given if float32/float64 and C-contiguous,
    else converted to float64. The kernel refuses NaN and inf (before it
    changes anything) and clips to ``[-1, 1]``."""
    if type(actions) is not np.ndarray or actions.shape != (n, 1) \
            or actions.dtype not in (np.float32, np.float64) or not actions.flags.c_contiguous:
        try:
            arr = np.ascontiguousarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be a finite number array of shape ({n}, 1), got {actions!r}") from None
        if arr.shape != (n, 1):
            raise ValueError(f"actions must have shape ({n}, 1), got shape {arr.shape}: {actions!r}")
        actions = arr
    return actions


def check_finite_actions(actions: np.ndarray, held: np.ndarray) -> None:
    """``ValueError`` naming the first env not ``held`` whose action is NaN or
    infinite (the kernel's own check, for when Python changes envs before it runs)."""
    if not np.isfinite(actions).all():
        bad_envs = np.flatnonzero(~np.isfinite(actions[:, 0]) & ~held)
        if not bad_envs.size:
            return
        bad = int(bad_envs[0])
        raise ValueError(f"actions must be finite, got {float(actions[bad, 0])!r} for env {bad}")


def build_infos(values: tuple[np.ndarray, ...], index: np.ndarray | None, everyone: np.ndarray) -> dict[str, Any]:
    """The infos dict of the :data:`INFO_KEYS` ``values``: every env's
    (``index`` ``None``, or every env in order; masks ``everyone``) or the
    rows of the envs ``index`` alone (each ``(len(index), ...)``; the other
    envs' entries zero or ``None``, masked out)."""
    n = len(everyone)
    infos: dict[str, Any] = {}
    if index is None or len(index) == n:
        for key, value in zip(INFO_KEYS, values):
            infos[key] = value
            infos["_" + key] = everyone
        return infos
    mask = np.zeros(n, dtype=np.bool_)
    mask[index] = True
    for key, value in zip(INFO_KEYS, values):
        only = np.empty(n, dtype=object) if value.dtype == object else np.zeros((n,) + value.shape[1:], value.dtype)
        only[index] = value
        infos[key] = only
        infos["_" + key] = mask.copy()
    return infos


def single_env_config(env: CartPoleEnv) -> dict[str, Any]:
    """The keywords that rebuild ``env``'s configuration, without its render
    mode: ``env.config.kwargs()`` (kept for callers written before
    :class:`~smc_gym.config.EnvConfig`; ``env.unwrapped.config`` is the object)."""
    return env.config.replace(render_mode=None).kwargs()


class PerEnvPlants:
    """The parameter API of :class:`CartPoleVectorEnv`: each env's true plant
    (``_m_p``, ``_m_c``, ``_L``, ``_m_t``), set now or from the next reset on,
    and Gymnasium's vector ``call``/``get_attr``/``set_attr`` over it."""

    num_envs: int
    config: EnvConfig
    nominal_params: CartPoleParams
    param_noise: float
    params: tuple[CartPoleParams, ...]
    _all_envs: np.ndarray
    _m_p: np.ndarray
    _m_c: np.ndarray
    _m_t: np.ndarray
    _L: np.ndarray
    _nominal: tuple[CartPoleParams, ...]  # each env's configured plant
    _nominal_arrays: tuple[np.ndarray, np.ndarray, np.ndarray]  # their m_p, m_c, L
    _true_plants: np.ndarray | None
    _custom_plants: bool

    def _set_plants(self, index: np.ndarray, m_p: Any, m_c: Any, L: Any) -> None:
        self._m_p[index] = m_p
        self._m_c[index] = m_c
        self._m_t[index] = m_p + m_c
        self._L[index] = L

    def get_params(self) -> tuple[CartPoleParams, ...]:
        """The current episodes' true plants, one per env (:attr:`params`)."""
        return self.params

    def set_params(self, params: Any, indices: Sequence[int] | None = None) -> None:
        """Set the true plant of the envs ``indices`` (all by default) from
        their next reset on, as :meth:`smc_gym.env.CartPoleEnv.set_params`
        does for one env: ``params`` a :class:`~smc_gym.dynamics.CartPoleParams`
        or a mapping of its fields for every one of them, or a list of those, one
        per index. ``g`` is shared by the envs: it must stay ``nominal_params.g``."""
        index = self._all_envs if indices is None else np.asarray(
            [check_number("indices", i, low=0, high=self.num_envs - 1, integer=True) for i in indices],
            dtype=np.int64)
        plants = self._checked_plants("params", params, index, self.param_noise)
        if self._true_plants is None:  # from the configurations' plants (one per env)
            self._true_plants = np.array(self._nominal_arrays)
        self._true_plants[:, index] = plants
        self._custom_plants = True

    def _checked_plants(self, name: str, value: Any, index: np.ndarray, param_noise: float) -> np.ndarray:
        """``(3, len(index))`` m_p, m_c, L of one plant for every env of ``index``
        or a list of them, one per env (see :meth:`set_params`)."""
        values = list(value) if isinstance(value, (list, tuple)) else [value] * len(index)
        if len(values) != len(index):
            raise ValueError(f"{name} must be one plant or a list of {len(index)} (one per env), "
                             f"got {len(values)}: {value!r}")
        plants = []
        for i, v in zip(index.tolist(), values):
            base = CartPoleParams(*(float(a) for a in self._true_plants[:, i]), g=self.nominal_params.g) \
                if self._true_plants is not None else self._nominal[i]
            plant = checked_plant(name, check_params(name, v, base), self.config, param_noise)
            if plant.g != self.nominal_params.g:
                raise ValueError(f"{name}: the envs of a vector env share g = {self.nominal_params.g}; got "
                                 f"g={plant.g} (make the env with params=CartPoleParams(g=...))")
            plants.append((plant.m_p, plant.m_c, plant.L))
        return np.array(plants, dtype=np.float64).T.reshape(3, len(index))

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Gymnasium's vector ``call``: the method ``name`` called (or the
        attribute read) once for all envs; per-env values (``get_params``,
        ``params``, ``state``, ``time``) come one per env, others repeated."""
        value = getattr(self, name)
        result = value(*args, **kwargs) if callable(value) else value
        if name in PER_ENV_ATTRIBUTES:
            return tuple(result)
        return (result,) * self.num_envs

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Gymnasium's vector ``get_attr``: :meth:`call` without arguments."""
        return self.call(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Gymnasium's vector ``set_attr``: ``"params"`` (one plant, or a list of
        one per env) sets the current episodes' true plants now, as setting
        ``params`` on single envs does (:meth:`set_params` sets the next
        episodes'); a keyword of :class:`~smc_gym.config.EnvConfig` (one
        value, or a list of equal values: the envs share one configuration)
        changes the configuration for the episodes to come."""
        if name == "params":
            self._set_plants(self._all_envs, *self._checked_plants("params", values, self._all_envs, 0.0))
            self._custom_plants = True
            return
        if name not in self.config.kwargs():
            raise ValueError(f"set_attr sets 'params' or a keyword of EnvConfig {sorted(self.config.kwargs())}, "
                             f"got {name!r}")
        if isinstance(values, (list, tuple)):
            if len(values) != self.num_envs or any(v != values[0] for v in values):
                raise ValueError(f"set_attr({name!r}, ...): the envs share one configuration; give one value "
                                 f"or a list of {self.num_envs} equal ones, got {values!r}")
            values = values[0]
        self.set_config(self.config.replace(**{name: values}))


class CartPoleVectorEnv(PerEnvPlants, ConfiguredEnv, VectorEnv):
    """``num_envs`` cart-pendulum envs stepped together by one compiled kernel.

    The same env as :class:`smc_gym.env.CartPoleEnv` (whose docstring is the
    reference for the plant, observation, action, reward and episode end),
    batched: observations are float32 ``(num_envs, 4)``, actions
    ``(num_envs, 1)`` in ``[-1, 1]`` (clipped; NaN/inf or a wrong shape raise
    ``ValueError``), rewards float64 ``(num_envs,)``.

    ## Autoreset

    Gymnasium's ``NEXT_STEP`` mode (``metadata["autoreset_mode"]``): the step
    after an env terminates or is truncated resets it, ignores its action and
    returns its reset observation with reward 0 and ``terminated = truncated =
    False``. ``autoreset_mode="SameStep"`` resets an env within the step that
    ends it (the ended episode's observation and info go to
    ``info["final_obs"]`` and ``info["final_info"]``, as Gymnasium's
    ``SAME_STEP``); ``"Disabled"`` never resets by itself (reset ended envs
    with ``reset(options={"reset_mask": mask})``).

    ## Seeding

    ``reset(seed=s)`` seeds env ``i`` with ``s + i``; a list gives each env its
    own seed (``None`` for "keep going"). Each env has the single env's three
    streams (initial state, parameters, disturbance) from
    :func:`smc_gym.env.episode_streams`, so the vector env draws per env what
    ``CartPoleEnv.reset(seed=s + i)`` and its later seedless resets draw.
    ``options={"state": s}`` sets every reset env's state (``s`` of shape
    ``(4,)`` or ``(num_envs, 4)``); ``options={"reset_mask": mask}`` resets
    only the envs where the boolean ``(num_envs,)`` mask is ``True``.

    ## Infos

    A dict of arrays, each with a boolean ``_key`` mask: ``"time"`` (s,
    ``(n,)``), ``"state"`` (float64 ``(n, 4)``), ``"reference"`` (``(n, 2)``,
    ``[x_d, x_dot_d]``), ``"disturbance"`` (m/s^2 at the step's start),
    ``"force"`` (N applied; 0 on a reset), ``"failure"`` (int64 ``(n,)``, the
    failure code: 0 none, 1 fallen, 2 lost, 3 diverged, named by
    ``smc_gym.FAILURE_NAMES``).

    ## Time limits and ``gym.make_vec``

    ``gym.make_vec(id, num_envs=n, autoreset_mode="SameStep")``: the autoreset
    mode is a plain keyword (Gymnasium refuses ``vector_kwargs=`` for a vector
    entry point). ``max_episode_steps=N`` truncates every env at ``N`` steps
    (or at the horizon if that is sooner); ``spec.max_episode_steps`` and
    ``max_steps`` are that step.

    ## Parameters per env

    ``call("set_params", p)`` sets the true plant of every env from its next
    reset on (``p`` one plant, or a list of ``num_envs``; ``set_params(p,
    indices=[...])`` for some envs), ``call("get_params")`` /
    ``get_attr("params")`` give each env's current plant,
    ``set_attr("params", p)`` (one, or a list per env) sets the current
    episodes' plants now, as setting ``params`` on single envs does, and
    ``reset(options={"params": p})`` sets the reset envs' plants for that
    episode. The envs share ``g`` (the kernel's constant): a plant with
    another ``g`` raises ``ValueError``.

    ## Arguments

    ``num_envs`` (``>= 1``), ``autoreset_mode`` (``"NextStep"``, default;
    ``"SameStep"``; ``"Disabled"``; or an :class:`~gymnasium.vector.AutoresetMode`),
    ``max_episode_steps`` (``None``/``-1``: the horizon's steps; else ``>= 1``),
    ``config`` (an :class:`~smc_gym.config.EnvConfig`) and/or every keyword of
    :class:`smc_gym.env.CartPoleEnv` with its meaning, default and validation,
    except that ``render_mode`` may only be ``None`` or ``"rgb_array"`` (a
    tuple of frames, one per env).

    ``CartPoleVectorEnv.like(env, n)`` builds ``n`` envs configured as a given
    single env. ``CartPoleVectorEnv.from_configs([c_0, c_1, ...])`` builds one
    env per configuration, envs that may differ in plant, disturbance,
    parameter noise, observation noise, action delay and actuator limit
    (:data:`smc_gym.batch_settings.PER_ENV_FIELDS`; everything else shared):
    env ``i`` gives the episodes of ``CartPoleEnv(config=c_i)`` bit for bit
    (``set_configs`` changes them later; ``configs`` holds them, ``config``
    is env 0's). ``nominal_params`` holds the nominal parameters (all a
    controller may know); ``params`` the current episodes' true ones, one per
    env; ``state`` and ``time`` the envs' true states and clocks.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, config: EnvConfig | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 max_episode_steps: int | None = None, **kwargs: Any) -> None:
        from . import kernel  # numba is imported here, not by import smc_gym

        self._kernel, self._new_scratch = kernel.step_envs, kernel.new_scratch
        self.num_envs = n = check_number("num_envs", num_envs, low=1, integer=True)
        # gym.make_vec(..., max_episode_steps=N) passes N here; -1 is Gymnasium's "no TimeLimit".
        self._step_limit = None if max_episode_steps is None or max_episode_steps == -1 \
            else check_number("max_episode_steps", max_episode_steps, low=1, integer=True)
        self._true_plants: np.ndarray | None = None  # set_params: (3, n) m_p, m_c, L of the next episodes
        self._custom_plants = False  # True once a plant was set: params reads the per-env arrays
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                             f"got {autoreset_mode!r}") from None
        first_config = make_config(config, kwargs)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        high = observation_high(first_config.task)  # type: ignore[arg-type]
        self.single_observation_space = spaces.Box(-high, high, (4,), np.float32)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)

        self._state = np.zeros((n, 4))
        self._pole_trig = np.zeros((n, 3))  # the kernel's: each env's angle with its sine and cosine
        self._steps = np.zeros(n, dtype=np.int64)
        self._obs = np.zeros((n, 4), dtype=np.float32)
        self._needs_reset = np.ones(n, dtype=np.bool_)  # never reset yet
        self._ready = False
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._any_ended = False
        self._held = np.zeros(n, dtype=np.bool_)  # hold(): envs not stepped until released or reset
        self._any_held = False
        self._held_autoreset = np.zeros(n, dtype=np.bool_)  # whether a held env's autoreset was pending
        self._all_envs = np.arange(n)
        # Read-only masks shared by all steps: every env reports every info key;
        # no env restarts in a step after none ended.
        self._everyone = np.ones(n, dtype=np.bool_)
        self._nobody = np.zeros(n, dtype=np.bool_)
        self._everyone.flags.writeable = self._nobody.flags.writeable = False
        self.set_config(first_config)

    def set_config(self, config: EnvConfig) -> None:
        """Use ``config`` from now on (episodes under way go on with their state,
        clock and plant; new episodes draw from the new configuration)."""
        if not isinstance(config, EnvConfig):
            raise TypeError(f"config must be an EnvConfig, got {type(config).__name__} {config!r}")
        self.set_configs((config,) * self.num_envs)

    def set_configs(self, configs: Sequence[EnvConfig]) -> None:
        """Give env ``i`` the configuration ``configs[i]`` from now on (as
        :meth:`set_config`); they may differ only in
        :data:`smc_gym.batch_settings.PER_ENV_FIELDS` (plant, disturbance,
        parameter noise, observation noise, action delay, actuator limit).
        ``config`` is then env 0's configuration, ``configs`` all of them."""
        configs = check_batch_configs(configs, self.num_envs)
        config = configs[0]
        if config.render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {config.render_mode!r}")
        n, task, plant = self.num_envs, config.task, config.params
        self.config, self.configs = config, configs
        self.render_mode = config.render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / config.dt)),
                         "autoreset_mode": self.autoreset_mode}
        self._nominal = tuple(c.params for c in configs)
        self._nominal_arrays = tuple(np.array([getattr(p, name) for p in self._nominal])
                                     for name in ("m_p", "m_c", "L"))
        self._draws = EpisodeDraws(n, config.initial_state_low, config.initial_state_high,
                                   np.array([c.param_noise for c in configs]), getattr(self, "_draws", None),
                                   np.array([c.obs_noise_std for c in configs], dtype=np.float64))
        self._m_p, self._m_c, self._L = (a.copy() for a in self._nominal_arrays)
        self._m_t = self._m_p + self._m_c
        self._constants = (plant.g, config.centrifugal_sign, config.dt, config.substeps, config.max_force,
                           self.max_steps, float(task.position_scale), float(task.control_weight),  # type: ignore
                           float(task.max_angle), float(task.max_position_error))  # type: ignore[union-attr]
        self._scratch = self._new_scratch(config.substeps)  # the kernel's working memory
        tabulate = config.max_steps < TABLE_STEPS
        self._dist = DisturbanceGroups([c.disturbance for c in configs], config.max_steps, config.dt,  # type: ignore
                                       config.substeps, tabulate)
        self._restarts_need_python = self._draws.any_param_noise or self._dist.draws or self._dist.table is None
        grid = np.arange(config.max_steps + 1) * config.dt  # t = k dt, as every clock computes it
        self._ref_table = np.array(reference_batch(config.reference, grid)[:2]) if tabulate else None
        delays = np.array([c.action_delay for c in configs], dtype=np.int64)
        self._actuator = ActuatorAndSensors(
            force_limit=np.array([c.force_limit for c in configs]), delay=delays,
            delay_line=np.zeros((n, max(1, int(delays.max())))), noise=self._draws.zero_noise,
            noisy=self._draws.noisy, disturbance_offset=self._dist.offset)
        # A user's disturbance or reference may return NaN: checked once in the
        # tables, else at each step where it is evaluated (the built-ins are finite).
        self._check_disturbance = not all(isinstance(c.disturbance, BUILT_IN_DISTURBANCES) for c in configs)
        self._check_reference = not isinstance(config.reference, BUILT_IN_REFERENCES)
        if self._check_disturbance:
            stage_grid = np.array(stage_times(grid, config.dt, config.substeps))
            for table in self._dist.tables:
                if table is not None:
                    check_finite_array("disturbance", table, stage_grid)
        if self._ref_table is not None and self._check_reference:
            check_finite_array("reference", self._ref_table, np.broadcast_to(grid, self._ref_table.shape))

    @classmethod
    def from_configs(cls, configs: Sequence[EnvConfig],
                     autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP) -> CartPoleVectorEnv:
        """One env per configuration, stepped together: env ``i`` gives the
        episodes of ``CartPoleEnv(config=configs[i])`` (bit for bit). The
        configurations may differ in the true plant ``params``, the
        ``disturbance`` (kind, amplitude, frequency, bound), ``param_noise``,
        ``obs_noise``, ``action_delay`` and ``actuator_limit``, and must share
        everything else (task, reference, dt, substeps, horizon, max force,
        model, initial-state box, render mode).

        Raises:
            TypeError: not a non-empty sequence of :class:`~smc_gym.config.EnvConfig`.
            ValueError: configurations that differ in a shared field (the message names it).
        """
        if isinstance(configs, (str, bytes)) or not isinstance(configs, Sequence) or len(configs) == 0:
            raise TypeError(f"configs must be a non-empty sequence of EnvConfig, got {configs!r}")
        configs = check_batch_configs(configs, len(configs))
        venv = cls(len(configs), config=configs[0], autoreset_mode=autoreset_mode)
        venv.set_configs(configs)
        return venv

    @classmethod
    def like(cls, env: Any, num_envs: int, **overrides: Any) -> CartPoleVectorEnv:
        """``num_envs`` envs configured as the single env ``env`` (a
        :class:`~smc_gym.env.CartPoleEnv`, wrapped or not; its render mode
        excepted); ``overrides`` are further constructor arguments
        (``autoreset_mode=...``, ``render_mode=...``)."""
        single = getattr(env, "unwrapped", env)
        if not isinstance(single, CartPoleEnv):
            raise TypeError(f"env must be a CartPoleEnv (or a wrapper of one), got {env!r}")
        autoreset = {"autoreset_mode": overrides.pop("autoreset_mode")} if "autoreset_mode" in overrides else {}
        return cls(num_envs, config=single.config.replace(render_mode=None, **overrides), **autoreset)

    # ------------------------------------------------------------------ resets

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all envs (or those of ``options["reset_mask"]``).

        Args:
            seed: ``None`` (each env continues its streams; an env never seeded
                takes a root seed from the vector env's ``np_random``), an int
                ``s`` (env ``i`` gets ``s + i``) or a list of ``num_envs`` ints
                or ``None``.
            options: ``"state"`` (``(4,)`` or ``(num_envs, 4)``: the reset envs'
                initial states), ``"params"`` (one plant, or a list of one per
                reset env: their true plants for this episode) and
                ``"reset_mask"`` (boolean ``(num_envs,)``).

        Returns:
            The observations ``(num_envs, 4)`` (not-reset envs keep their last
            one) and the infos of the reset envs (the ``_key`` masks say which).
        """
        seeds = check_seeds(seed, self.num_envs)
        if is_integer(seed):
            super().reset(seed=int(seed))  # type: ignore[arg-type]
        options = {} if options is None else dict(options)
        unknown = set(options) - {"state", "reset_mask", "params"}
        if unknown:
            raise ValueError(f"options has unknown keys {sorted(unknown)}; allowed: ['params', 'reset_mask', "
                             f"'state']")
        index = check_reset_mask(options.get("reset_mask"), self.num_envs)
        index = self._all_envs if index is None else index
        states = check_states(options["state"], index, self.num_envs) if "state" in options else None
        episode_plants = self._checked_plants('options["params"]', options["params"], index, 0.0) \
            if "params" in options else None
        for i in index.tolist():
            if seeds[i] is not None or not self._draws.seeded(i):
                self._draws.seed(i, seeds[i] if seeds[i] is not None else int(self.np_random.integers(2**63)))
        drawn = self._new_episodes(index)
        if episode_plants is not None:  # this episode only: the next ones draw from set_params' plants again
            self._set_plants(index, *episode_plants)
            self._custom_plants = True
        self._needs_reset[index] = False
        self._ready = not self._needs_reset.any()
        self._autoreset = self._autoreset.copy()  # it may be the shared read-only mask of no env
        self._autoreset[index] = False
        self._any_ended = bool(self._autoreset.any())
        self._held[index] = False
        self._any_held = bool(self._held.any())
        obs, values = self._restart_rows(index, drawn if states is None else states)
        if len(index) < self.num_envs:  # not-reset envs keep their last observation
            kept = self._obs.copy()  # the last one was handed out: never write into it
            kept[index] = obs
            obs = kept
        self._obs = obs
        return obs, build_infos(values, index, self._everyone)

    def _new_episodes(self, index: np.ndarray) -> np.ndarray:
        """Start new episodes in the envs ``index``: plant, disturbance, clock;
        returns their drawn initial states ``(k, 4)`` (not yet written)."""
        drawn, factors = self._draws.next(index)
        self._start_episodes(index, factors)
        return drawn

    def _start_episodes(self, index: np.ndarray, factors: np.ndarray | None) -> None:
        """The envs ``index``' plants (``factors``: their parameter draws),
        disturbances, delay lines and clocks for a new episode."""
        if factors is not None or self._true_plants is not None:
            # set_params' plants, else the configurations' (one per env).
            base = self._nominal_arrays if self._true_plants is None else self._true_plants
            m_p, m_c, L = (b[index] for b in base)
            if factors is not None:  # the products of CartPoleParams.scaled, for k envs at once
                m_p, m_c, L = m_p * factors[:, 0], m_c * factors[:, 1], L * factors[:, 2]
            self._set_plants(index, m_p, m_c, L)
        if self._dist.draws:
            for i in index.tolist():
                self._dist.redraw(i, self._draws.stream(i, STREAM_DISTURBANCE))
        self._actuator.delay_line[index] = 0.0
        self._steps[index] = 0

    def _restart_rows(self, index: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, tuple]:
        """Write ``states`` into the envs ``index``, whose episodes have just
        started (time 0); their observations ``(k, 4)`` and the rows of their
        infos' values. Only their rows: an autoreset restarts one or two envs
        of a batch at a time, and an SB3 rollout pays for every array call."""
        self._state = self._state.copy()  # the last one was handed out in an info
        self._state[index] = states
        k = len(index)
        t = np.zeros(k)
        if self._ref_table is not None:  # the reference at t = 0, tabulated (and checked) once
            reference = np.empty((k, 2))
            reference[:] = self._ref_table[:, 0]
        else:
            reference = np.stack(reference_batch(self.reference, t)[:2], axis=1)
            if self._check_reference:
                check_finite_array("reference", reference, np.zeros((k, 2)))
        with np.errstate(over="ignore"):  # a huge user state overflows float32 to inf, as in the kernel
            errors = np.array(states, dtype=np.float64)
            errors[:, 2:] -= reference
            if self._draws.any_noisy:  # the float64 sum rounded to float32 once, as in the kernel
                noisy = self._draws.noisy[index]
                errors[noisy] += self._draws.noise(index)[index[noisy]]
            obs = errors.astype(np.float32)
        d_start = self._dist.start_values(self._steps)[index]
        if self._check_disturbance:
            check_finite_array("disturbance", d_start, t)
        return obs, (t, self._state[index], reference, d_start, np.zeros(k), np.zeros(k, np.int64))

    # -------------------------------------------------------------------- step

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every env with its action (``(num_envs, 1)`` in ``[-1, 1]``).

        Returns:
            ``(observations, rewards, terminations, truncations, infos)`` as
            Gymnasium vector envs do; see the class docstring for autoreset.
        """
        if not self._ready:
            raise RuntimeError("reset() must be called before step() (some envs were never reset)")
        actions = check_actions(actions, self.num_envs)
        restarted = self._restart_ended(actions)
        actuator = self._actuator._replace(noise=self._draws.noise(None)) if self._draws.any_noisy else self._actuator
        state, steps, obs, reward, terminated, truncated, failure, force, d_start, reference, time = self._kernel(
            self._state, self._steps, actions, restarted, self._draws.ahead_states, *self._stage_disturbances(),
            *self._references(restarted), self._m_p, self._m_t, self._L, self._constants, actuator, self._pole_trig,
            self._held if self._any_held else None, self._scratch)
        self._state, self._steps = state, steps
        infos = build_infos((time, state, reference, d_start, force, failure), None, self._everyone)
        ended = terminated | truncated
        self._any_ended = bool(ended.any())
        if self._any_ended and self.autoreset_mode is AutoresetMode.SAME_STEP:
            obs, infos = self._reset_same_step(np.flatnonzero(ended), obs, infos)
            ended, self._any_ended = self._nobody, False
        self._autoreset = ended
        self._obs = obs
        return obs, reward, terminated, truncated, infos

    def hold(self, envs: Sequence[int] | np.ndarray) -> None:
        """Hold the envs ``envs`` (indices) where they are until :meth:`release`
        or their next :meth:`reset`: their steps leave state and clock
        unchanged and report observation 0, reward 0 and no termination, their
        actions are not read, and a pending autoreset waits. An extension of
        Gymnasium's vector API for a harness that runs each env's episode once:
        it holds the envs whose episodes have ended, so that the rest of the
        batch does not pay for them (:func:`smc_gym.evaluation.rollout` does,
        and releases them at its end). The other envs' episodes do not change:
        the envs are independent."""
        index = self._env_indices(envs)
        fresh = index[~self._held[index]]
        self._held[fresh] = True
        self._any_held = bool(self._held.any())
        self._held_autoreset[fresh] = self._autoreset[fresh]
        if self._any_ended:
            self._autoreset = self._autoreset & ~self._held
            self._any_ended = bool(self._autoreset.any())

    def release(self, envs: Sequence[int] | np.ndarray) -> None:
        """Step the held envs ``envs`` again, as they were when held: an env whose
        episode had ended starts its next one at its next step (autoreset)."""
        index = self._env_indices(envs)
        index = index[self._held[index]]
        self._held[index] = False
        self._any_held = bool(self._held.any())
        pending = index[self._held_autoreset[index]]
        if pending.size:
            self._autoreset = self._autoreset.copy()  # it may be the shared read-only mask of no env
            self._autoreset[pending] = True
            self._any_ended = True

    def _env_indices(self, envs: Any) -> np.ndarray:
        index = np.asarray(envs)
        if index.ndim != 1 or (index.size and (index.dtype.kind not in "iu" or index.min() < 0
                                               or index.max() >= self.num_envs)):
            raise ValueError(f"envs must be a sequence of env indices in [0, {self.num_envs}), got {envs!r}")
        return index.astype(np.int64)

    def _restart_ended(self, actions: np.ndarray) -> np.ndarray:
        """Gymnasium's NEXT_STEP: the mask of the envs that ended at the last
        step, whose new episodes the kernel starts now from their next initial
        states drawn ahead. Python prepares them first where a new episode
        needs more than that: a plant drawn or set per episode, a disturbance
        drawn per episode or evaluated by step (not tabulated), or a draw
        ahead that may have run out; then it checks ``actions`` first, so
        that a bad one leaves every env as it was."""
        if not self._any_ended:
            return self._nobody
        ended = self._autoreset
        if self.autoreset_mode is AutoresetMode.DISABLED:
            raise RuntimeError(f"envs {np.flatnonzero(ended).tolist()} have ended; with autoreset_mode "
                               f"'Disabled' reset them with reset(options={{'reset_mask': mask}}) first")
        if self._draws.restarts_left < 1 or self._restarts_need_python or self._true_plants is not None:
            check_finite_actions(actions, self._held)
            index = np.flatnonzero(ended)
            self._start_episodes(index, self._draws.prepare(index))
        self._draws.restarts_left -= 1  # this step uses up at most one draw per env
        return ended

    def _stage_disturbances(self) -> tuple[np.ndarray, bool]:
        """``d`` at the stage times of this step, for the kernel: the table
        (by step index), or this step's ``(3 substeps, n)`` values (by env)."""
        if self._dist.table is not None:
            return self._dist.table, True
        values = self._dist.stage_values(self._steps)
        if self._check_disturbance:
            check_finite_array("disturbance", values,
                               np.array(stage_times(self._steps * self.dt, self.dt, self.substeps)))
        return values, False

    def _references(self, restarted: np.ndarray) -> tuple[np.ndarray, bool]:
        """``(x_d, x_dot_d)`` at each env's time after this step, for the kernel."""
        if self._ref_table is not None:
            return self._ref_table, True
        t = np.where(restarted, 0, self._steps + 1) * self.dt
        x_d, x_dot_d, _ = reference_batch(self.reference, t)
        values = np.array((x_d, x_dot_d))
        if self._check_reference:
            check_finite_array("reference", values, np.broadcast_to(t, values.shape))
        return values, False

    def _reset_same_step(self, index: np.ndarray, obs: np.ndarray, infos: dict[str, Any]
                         ) -> tuple[np.ndarray, dict[str, Any]]:
        """Gymnasium's SAME_STEP: reset the ended envs ``index`` now; their
        final observation and info go to ``final_obs`` and ``final_info``
        (the ended envs' entries only, masked, as ``SyncVectorEnv`` gives
        them). ``obs`` and the values of ``infos`` are this step's fresh
        arrays: the reset envs' rows are written into them in place."""
        n = self.num_envs
        final_obs = np.empty(n, dtype=object)
        for i in index.tolist():
            final_obs[i] = obs[i].copy()
        final_info = build_infos(tuple(infos[key][index] for key in INFO_KEYS), index, self._everyone)
        obs_rows, values = self._restart_rows(index, self._new_episodes(index))
        obs[index] = obs_rows
        for key, rows in zip(INFO_KEYS, values):  # the envs that go on keep their step info
            infos[key][index] = rows
        ended = np.zeros(n, dtype=np.bool_)
        ended[index] = True
        infos["final_obs"], infos["_final_obs"] = final_obs, ended
        infos["final_info"], infos["_final_info"] = final_info, ended.copy()
        return obs, infos

    # -------------------------------------------------------------- attributes

    @property
    def max_steps(self) -> int:
        """Steps per episode: ``ceil(horizon / dt)``, or ``max_episode_steps``
        (``gym.make_vec``'s) if that is fewer."""
        steps = self.config.max_steps
        return steps if self._step_limit is None else min(steps, self._step_limit)

    @property
    def time(self) -> np.ndarray:
        """Each env's episode time of its current state, s, ``(num_envs,)``."""
        return self._steps * self.dt

    @property
    def state(self) -> np.ndarray:
        """The true states ``[theta, theta_dot, x, x_dot]``, float64 ``(num_envs, 4)`` (a copy)."""
        return self._state.copy()

    @property
    def params(self) -> tuple[CartPoleParams, ...]:
        """The current episodes' true plants, one per env."""
        if not self._draws.any_param_noise and not self._custom_plants:
            return self._nominal
        g = self.nominal_params.g
        return tuple(CartPoleParams(m_p=float(mp), m_c=float(mc), L=float(L), g=g)
                     for mp, mc, L in zip(self._m_p, self._m_c, self._L))

    def render(self) -> tuple[np.ndarray, ...] | None:
        """``render_mode="rgb_array"``: one 400 x 600 x 3 frame per env (see ``CartPoleEnv``)."""
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make_vec")
            return None
        from .rendering import draw_frame

        t = self.time
        x_d = reference_batch(self.reference, t)[0]
        params = self.params
        return tuple(draw_frame(tuple(s), float(x_d[i]), float(t[i]), params[i].L)  # type: ignore[arg-type]
                     for i, s in enumerate(self.state.tolist()))

    def __repr__(self) -> str:
        return f"CartPoleVectorEnv(task={self.task.name!r}, num_envs={self.num_envs})"
