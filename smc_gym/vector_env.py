"""The cart-pendulum for ``n`` envs at once: a native numpy ``gymnasium.vector.VectorEnv``.

``gym.make_vec("SmcCartPole-track-v0", num_envs=64)`` builds it (it is each
id's ``vector_entry_point``). It runs the single env's physics functions
(:func:`smc_gym.dynamics.rk4_step` and :func:`~smc_gym.dynamics.advance` with
``np.sin``/``np.cos`` on ``(n,)`` arrays, per-env parameters as arrays), the
task's reward and failure rules and the disturbance's batch evaluation
(tabulated per step for a disturbance that is one function of time), so env
``i`` of a vector env reset with
``seed`` gives bit for bit the episodes of ``gym.make(id)`` reset with
``seed + i`` (what :class:`gymnasium.vector.SyncVectorEnv` would give), for
every disturbance and parameter noise; ``tests/test_vector_env.py`` checks it
with ``np.array_equal``.

Differences from ``SyncVectorEnv`` of the single env, all in the infos:
``info["reference"]`` is a float ``(n, 2)`` array ``[x_d, x_dot_d]`` (not an
object array of tuples), and the ``_key`` masks are all ``True`` for every
key present (every env reports every key; these all-``True`` masks are one
read-only array shared by all steps).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .disturbances import Disturbance, _DeterministicBatch
from .dynamics import CartPoleParams, advance, force_terms, plant_coefficients, rk4_step, stage_disturbances
from .env import STREAM_DISTURBANCE, STREAM_INITIAL_STATE, STREAM_PARAMS, CartPoleEnv, _check_box, episode_streams
from .references import ReferenceFn, reference_batch
from .tasks import Task

# Episodes' initial states and parameter factors are drawn up to this many
# episodes ahead per env, in one call per stream: the draws are the same
# numbers, in the same order, as one call per episode (the single env's), and
# an autoreset of k envs becomes a few array operations instead of k
# Python-level draws. A refill of 128 episodes costs little more than one of 8
# (the call dominates), so refills are rare even when episodes are short.
# Fewer ahead for very many envs (the buffers hold at most DRAWS_BUFFER floats
# per stream).
DRAWS_AHEAD = 128
DRAWS_BUFFER = 1 << 22

# A disturbance that is one function of time for all envs (none, sine) is
# tabulated once at the RK4 stage times of every step of an episode: a step
# then reads its three stage values in one gather instead of evaluating three
# sines of (n,) arrays. Only for episodes of at most this many steps (memory:
# 24 bytes a step).
DISTURBANCE_TABLE_STEPS = 1 << 18

INFO_KEYS: tuple[str, ...] = ("time", "state", "reference", "disturbance", "force", "failure")


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _check_num_envs(num_envs: Any) -> int:
    if not _is_int(num_envs) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    return int(num_envs)


def single_env_config(env: CartPoleEnv) -> dict[str, Any]:
    """The constructor arguments that rebuild ``env``'s configuration (its
    validated values: task, reference, disturbance, dt, ..., horizon)."""
    return {"task": env.task, "reference": env.reference, "disturbance": env.disturbance, "dt": env.dt,
            "substeps": env.substeps, "max_force": env.max_force, "model": env.model,
            "params": env.nominal_params, "param_noise": env.param_noise,
            "initial_state_low": env.initial_state_low, "initial_state_high": env.initial_state_high,
            "horizon": env.horizon}


class CartPoleVectorEnv(VectorEnv):
    """``num_envs`` cart-pendulum envs stepped together in numpy.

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
    ``"force"`` (N applied; 0 on a reset), ``"failure"`` (object ``(n,)``,
    ``None`` or the failure name).

    ## Arguments

    ``num_envs`` (``>= 1``), ``autoreset_mode`` (``"NextStep"``, default;
    ``"SameStep"``; ``"Disabled"``; or an :class:`~gymnasium.vector.AutoresetMode`),
    and every argument of :class:`smc_gym.env.CartPoleEnv` with its meaning,
    default and validation (a template single env checks them), except that
    ``render_mode`` may only be ``None`` or ``"rgb_array"`` (a tuple of frames,
    one per env).

    ``CartPoleVectorEnv.like(env, n)`` builds ``n`` envs configured as a given
    single env. ``nominal_params`` holds the nominal parameters (all a
    controller may know); ``params`` the current episodes' true ones, one per
    env; ``state`` and ``time`` the envs' true states and clocks.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        task: str | Task = "stabilise",
        reference: str | ReferenceFn | None = None,
        disturbance: str | Disturbance | Callable[[float], float] | None = "sine",
        dt: float = 0.01,
        substeps: int = 1,
        max_force: float = 50.0,
        model: str = "lagrangian",
        params: CartPoleParams | None = None,
        param_noise: float = 0.0,
        initial_state_low: Sequence[float] | None = None,
        initial_state_high: Sequence[float] | None = None,
        horizon: float | None = None,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
    ) -> None:
        self.num_envs = n = _check_num_envs(num_envs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {render_mode!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                             f"got {autoreset_mode!r}") from None
        # The single env validates every argument and derives the constants; the
        # vector env reads them from it, so both always agree.
        single = CartPoleEnv(task=task, reference=reference, disturbance=disturbance, dt=dt, substeps=substeps,
                             max_force=max_force, model=model, params=params, param_noise=param_noise,
                             initial_state_low=initial_state_low, initial_state_high=initial_state_high,
                             horizon=horizon, render_mode=render_mode)
        self.task: Task = single.task
        self.reference: ReferenceFn = single.reference
        self.disturbance: Disturbance = single.disturbance
        self.dt: float = single.dt
        self.substeps: int = single.substeps
        self.max_force: float = single.max_force
        self.model: str = single.model
        self._sign = single._sign
        self.nominal_params: CartPoleParams = single.nominal_params
        self.param_noise: float = single.param_noise
        self.initial_state_low = single.initial_state_low
        self.initial_state_high = single.initial_state_high
        self.horizon: float = single.horizon
        self.max_steps: int = single.max_steps
        self.render_mode = render_mode
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "render_fps": single.metadata["render_fps"], "autoreset_mode": mode}

        self.single_action_space = single.action_space
        self.single_observation_space = single.observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)

        self._low = np.asarray(self.initial_state_low, dtype=np.float64)
        self._high = np.asarray(self.initial_state_high, dtype=np.float64)
        self._dist = self.disturbance.batch(n)
        nominal = self.nominal_params
        # Scalars while every env has the nominal plant (cheaper than arrays).
        self._m_p: Any = nominal.m_p
        self._m_t: Any = nominal.m_t
        self._L: Any = nominal.L
        if self.param_noise > 0:
            self._m_p = np.full(n, nominal.m_p)
            self._m_c = np.full(n, nominal.m_c)
            self._m_t = np.full(n, nominal.m_t)
            self._L = np.full(n, nominal.L)
        self._plant = plant_coefficients(self._m_p, self._m_t, self._L, nominal.g, self._sign)
        self._dist_table: np.ndarray | None = None
        if isinstance(self._dist, _DeterministicBatch) and self.substeps == 1 \
                and self.max_steps < DISTURBANCE_TABLE_STEPS:
            # Row j, column k: the j-th stage disturbance of a step from t = k dt,
            # at the times of stage_disturbances, so the bits of the single env's
            # own evaluations (t = k dt is how every clock computes its time). A
            # _DeterministicBatch is one function of time for every env, which
            # takes any array of times.
            t = np.arange(self.max_steps + 1) * self.dt
            self._dist_table = np.array(stage_disturbances(self._dist, t, self.dt))

        self._streams: list[list[np.random.Generator] | None] = [None] * n
        self._ahead = ahead = max(1, min(DRAWS_AHEAD, DRAWS_BUFFER // (4 * n)))
        self._state_draws = np.zeros((n, ahead, 4))
        self._factor_draws = np.ones((n, ahead, 3) if self.param_noise > 0 else (0, ahead, 3))
        self._cursor = np.full(n, ahead, dtype=np.int64)
        zeros = np.zeros(n)
        self._state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = (zeros, zeros.copy(), zeros.copy(),
                                                                             zeros.copy())
        self._steps = np.zeros(n, dtype=np.int64)
        self._obs = np.zeros((n, 4), dtype=np.float32)
        self._needs_reset = np.ones(n, dtype=np.bool_)  # never reset yet
        self._ready = False
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._any_ended = False
        self._all_envs = np.arange(n)
        # The "_key" mask of infos every env reports (read-only: shared by all steps).
        self._everyone = np.ones(n, dtype=np.bool_)
        self._everyone.flags.writeable = False

    @classmethod
    def like(cls, env: Any, num_envs: int, **overrides: Any) -> CartPoleVectorEnv:
        """``num_envs`` envs configured as the single env ``env`` (a
        :class:`~smc_gym.env.CartPoleEnv`, wrapped or not): same task,
        reference, disturbance, timing, plant, noise, initial-state box and
        horizon; ``overrides`` are further constructor arguments
        (``autoreset_mode=...``, ``render_mode=...``)."""
        single = getattr(env, "unwrapped", env)
        if not isinstance(single, CartPoleEnv):
            raise ValueError(f"env must be a CartPoleEnv (or a wrapper of one), got {env!r}")
        return cls(num_envs, **{**single_env_config(single), **overrides})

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
                initial states) and ``"reset_mask"`` (boolean ``(num_envs,)``).

        Returns:
            The observations ``(num_envs, 4)`` (not-reset envs keep their last
            one) and the infos of the reset envs (the ``_key`` masks say which).
        """
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif _is_int(seed):
            super().reset(seed=int(seed))  # type: ignore[arg-type]
            seeds = [int(seed) + i for i in range(n)]  # type: ignore[arg-type]
        elif isinstance(seed, Sequence) and len(seed) == n and all(s is None or _is_int(s) for s in seed):
            seeds = [None if s is None else int(s) for s in seed]
        else:
            raise ValueError(f"seed must be None, an int or a list of {n} ints or None, got {seed!r}")
        options = {} if options is None else dict(options)
        unknown = set(options) - {"state", "reset_mask"}
        if unknown:
            raise ValueError(f"options has unknown keys {sorted(unknown)}; allowed: ['reset_mask', 'state']")
        mask = options.get("reset_mask")
        if mask is None:
            index = self._all_envs
        else:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
                raise ValueError(f'options["reset_mask"] must be a boolean numpy array of shape ({n},) with at '
                                 f"least one True, got {mask!r}")
            index = np.flatnonzero(mask)
        states = self._check_states(options["state"], index) if "state" in options else None
        for i in index.tolist():
            if seeds[i] is not None or self._streams[i] is None:
                root = seeds[i] if seeds[i] is not None else int(self.np_random.integers(2**63))
                self._seed_env(i, root)
        drawn = self._new_episodes(index)
        self._put_states(self._state, index, drawn if states is None else states)
        self._needs_reset[index] = False
        self._ready = not self._needs_reset.any()
        self._autoreset[index] = False
        self._any_ended = bool(self._autoreset.any())
        t = self._steps * self.dt
        x_d, x_dot_d, _ = reference_batch(self.reference, t)
        stacked = np.array(self._state)
        with np.errstate(over="ignore"):  # see _observe
            obs = self._observe(stacked, x_d, x_dot_d)
        if len(index) < n:  # not-reset envs keep their last observation
            kept = np.array(self._obs)  # a copy: the last one was handed out, never write into it
            kept[index] = obs[index]
            obs = kept
        self._obs = obs
        infos = self._infos(t, stacked, x_d, x_dot_d, self._dist(t), np.zeros(n), None, index)
        return obs, infos

    def _check_states(self, value: Any, index: np.ndarray) -> np.ndarray:
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            arr = np.empty(0)
        if arr.shape == (4,):
            return np.tile(np.asarray(_check_box('options["state"]', arr)), (len(index), 1))
        if arr.shape == (self.num_envs, 4) and np.all(np.isfinite(arr)):
            return arr[index]
        raise ValueError(f'options["state"] must be four finite numbers [theta, theta_dot, x, x_dot] or a finite '
                         f"array of shape ({self.num_envs}, 4), got {value!r}")

    def _seed_env(self, i: int, root: int) -> None:
        self._streams[i] = episode_streams(root)
        self._cursor[i] = self._ahead  # the draws ahead belong to the old streams

    def _refill(self, i: int) -> None:
        streams = self._streams[i]
        assert streams is not None
        # One call for the episodes ahead: the same numbers in the same order as
        # the single env's one call per reset.
        ahead = self._ahead
        self._state_draws[i] = streams[STREAM_INITIAL_STATE].uniform(self._low, self._high, (ahead, 4))
        if self.param_noise > 0:
            r = self.param_noise
            self._factor_draws[i] = streams[STREAM_PARAMS].uniform(1.0 - r, 1.0 + r, (ahead, 3))
        self._cursor[i] = 0

    def _new_episodes(self, index: np.ndarray) -> np.ndarray:
        """Start new episodes in the envs ``index``: parameters, disturbance,
        clock; returns their drawn initial states ``(k, 4)`` (not yet written)."""
        cursor = self._cursor[index]
        exhausted = cursor >= self._ahead
        if exhausted.any():
            for i in index[exhausted].tolist():
                self._refill(i)
            cursor = self._cursor[index]
        drawn = self._state_draws[index, cursor]
        if self.param_noise > 0:
            f = self._factor_draws[index, cursor]
            p = self.nominal_params
            # The products of CartPoleParams.scaled, for k envs at once.
            m_p = p.m_p * f[:, 0]
            m_c = p.m_c * f[:, 1]
            self._m_p[index] = m_p
            self._m_c[index] = m_c
            self._m_t[index] = m_p + m_c
            self._L[index] = p.L * f[:, 2]
            self._plant = plant_coefficients(self._m_p, self._m_t, self._L, p.g, self._sign)
        self._cursor[index] = cursor + 1
        if self._dist.draws:
            streams = self._streams
            redraw = self._dist.redraw
            for i in index.tolist():
                redraw(i, streams[i][STREAM_DISTURBANCE])  # type: ignore[index]
        self._steps[index] = 0
        return drawn

    @staticmethod
    def _put_states(state: tuple[np.ndarray, ...], index: np.ndarray, values: np.ndarray) -> None:
        for component, column in zip(state, values.T):
            component[index] = column

    # -------------------------------------------------------------------- step

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every env with its action (``(num_envs, 1)`` in ``[-1, 1]``).

        Returns:
            ``(observations, rewards, terminations, truncations, infos)`` as
            Gymnasium vector envs do; see the class docstring for autoreset.
        """
        if not self._ready:
            raise RuntimeError("reset() must be called before step() (some envs were never reset)")
        a = self._check_actions(actions)
        mode = self.autoreset_mode
        index = None
        if self._any_ended:
            if mode is AutoresetMode.NEXT_STEP:
                index = np.flatnonzero(self._autoreset)
                drawn = self._new_episodes(index)  # the clock of these envs is now 0
            elif mode is AutoresetMode.DISABLED:
                raise RuntimeError(f"envs {np.flatnonzero(self._autoreset).tolist()} have ended; with autoreset_mode "
                                   f"'Disabled' reset them with reset(options={{'reset_mask': mask}}) first")

        force = self.max_force * a
        with np.errstate(over="ignore", invalid="ignore"):
            # An env that diverges turns to inf/NaN, is terminated ("diverged")
            # and reset; numpy need not warn meanwhile. Envs being reset this
            # step are integrated too (from their ended state) and overwritten.
            table = self._dist_table
            if table is not None:
                stage_d = table.take(self._steps, axis=1)  # (3, n): d at each env's stage times
                d0 = stage_d[0]
                state = rk4_step(self._state, force_terms(force, self._plant), stage_d, self.dt, self._plant,
                                 np.sin, np.cos)
            else:
                t0 = self._steps * self.dt
                dist = self._dist
                d0 = dist(t0)

                def disturbance(t: np.ndarray) -> np.ndarray:
                    # advance asks for d(t0) first: d0, already computed for the info.
                    return d0 if t is t0 else dist(t)

                state = advance(self._state, force, t0, self.dt, self.substeps, disturbance, self._plant,
                                np.sin, np.cos)
            steps = self._steps + 1
            if index is not None:
                self._put_states(state, index, drawn)
                steps[index] = 0
                force[index] = 0.0
            t = steps * self.dt
            x_d, x_dot_d, _ = reference_batch(self.reference, t)
            stacked = np.array(state)
            theta = state[0]
            error = state[2] - x_d
            finite = np.isfinite(stacked).all(axis=0)
            terminated = self.task.failed(theta, error, finite)
            reward = self.task.reward(theta, error, a, np.cos)
            if index is not None:
                terminated[index] = False
                reward[index] = 0.0
            truncated = steps >= self.max_steps
            failed = np.flatnonzero(terminated) if terminated.any() else None
            if failed is not None:
                reward[failed] = 0.0
                truncated[failed] = False  # a terminated episode is not also truncated
            obs = self._observe(stacked, x_d, x_dot_d, error)
        self._state = state
        self._steps = steps
        failure_args = None if failed is None else (theta, error, finite, failed)
        infos = self._infos(t, stacked, x_d, x_dot_d, d0, force, failure_args, None)
        ended = terminated | truncated
        any_ended = failed is not None or bool(truncated.any())
        if mode is AutoresetMode.SAME_STEP and any_ended:
            obs, infos = self._reset_same_step(np.flatnonzero(ended), obs, infos)
            any_ended = False
            ended = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset = ended
        self._any_ended = any_ended
        self._obs = obs
        return obs, reward, terminated, truncated, infos

    def _reset_same_step(self, index: np.ndarray, obs: np.ndarray, infos: dict[str, Any]
                         ) -> tuple[np.ndarray, dict[str, Any]]:
        """Gymnasium's SAME_STEP: reset the ended envs ``index`` now; their
        final observation and info go to ``final_obs`` and ``final_info``."""
        n = self.num_envs
        final_obs = np.empty(n, dtype=object)
        for i in index.tolist():
            final_obs[i] = obs[i].copy()
        self._put_states(self._state, index, self._new_episodes(index))
        t = self._steps * self.dt
        x_d, x_dot_d, _ = reference_batch(self.reference, t)
        stacked = np.array(self._state)
        with np.errstate(over="ignore"):  # see _observe
            new_obs = self._observe(stacked, x_d, x_dot_d)
        new_infos = self._infos(t, stacked, x_d, x_dot_d, self._dist(t), np.zeros(n), None, None)
        going_on = np.ones(n, dtype=np.bool_)
        going_on[index] = False
        new_obs[going_on] = obs[going_on]
        # Envs that go on keep their step info; the reset ones get the reset info.
        for key in INFO_KEYS:
            new_infos[key][going_on] = infos[key][going_on]
        ended = ~going_on
        new_infos["final_obs"], new_infos["_final_obs"] = final_obs, ended
        new_infos["final_info"], new_infos["_final_info"] = infos, ended
        return new_obs, new_infos

    def _check_actions(self, actions: Any) -> np.ndarray:
        """The vectorised :func:`smc_gym.env.check_action`: the clipped float64 ``(n,)`` actions."""
        n = self.num_envs
        if type(actions) is not np.ndarray or actions.shape != (n, 1):
            try:
                arr = np.asarray(actions, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"actions must be a finite number array of shape ({n}, 1), got {actions!r}") from None
            if arr.shape != (n, 1):
                raise ValueError(f"actions must have shape ({n}, 1), got shape {arr.shape}: {actions!r}")
            actions = arr
        a = actions[:, 0]
        if not np.isfinite(a).all():
            bad = int(np.flatnonzero(~np.isfinite(a))[0])
            raise ValueError(f"actions must be finite, got {float(a[bad])!r} for env {bad}")
        # The cast to float64 happens in the clipping's loop: one array operation fewer.
        return np.minimum(np.maximum(a, -1.0, dtype=np.float64), 1.0)

    def _observe(self, stacked: np.ndarray, x_d: np.ndarray, x_dot_d: np.ndarray,
                 error: np.ndarray | None = None) -> np.ndarray:
        # Built as (4, n) rows (contiguous writes), returned as its (n, 4)
        # transpose, as Gymnasium's CartPoleVectorEnv does. Callers silence
        # numpy's float32 overflow warning (within the errstate they are in
        # anyway): only a diverging env overflows (to inf, and is terminated).
        obs = stacked.astype(np.float32)
        obs[2] = stacked[2] - x_d if error is None else error
        obs[3] = stacked[3] - x_dot_d
        return obs.T

    def _infos(self, t: np.ndarray, stacked: np.ndarray, x_d: np.ndarray, x_dot_d: np.ndarray,
               d: np.ndarray, force: np.ndarray, failure_args: tuple | None,
               index: np.ndarray | None) -> dict[str, Any]:
        n = self.num_envs
        failure = np.empty(n, dtype=object)  # all None
        if failure_args:
            theta, error, finite, failed = failure_args
            name = self.task.failure
            # Python scalars of the failed envs in one go each (an element access
            # of a numpy array costs as much as the scalar rule itself).
            failure[failed] = [name(*args) for args in zip(theta[failed].tolist(), error[failed].tolist(),
                                                            finite[failed].tolist())]
        values = (t, stacked.T, np.array((x_d, x_dot_d)).T, d, force, failure)
        infos: dict[str, Any] = {}
        if index is None or len(index) == n:
            everyone = self._everyone
            for key, value in zip(INFO_KEYS, values):
                infos[key] = value
                infos["_" + key] = everyone
        else:
            mask = np.zeros(n, dtype=np.bool_)
            mask[index] = True
            for key, value in zip(INFO_KEYS, values):
                only = np.empty(n, dtype=object) if value.dtype == object else np.zeros_like(value)
                only[index] = value[index]
                infos[key] = only
                infos["_" + key] = mask.copy()
        return infos

    # -------------------------------------------------------------- attributes

    @property
    def time(self) -> np.ndarray:
        """Each env's episode time of its current state, s, ``(num_envs,)``."""
        return self._steps * self.dt

    @property
    def state(self) -> np.ndarray:
        """The true states ``[theta, theta_dot, x, x_dot]``, float64 ``(num_envs, 4)``."""
        return np.stack(self._state, axis=1)

    @property
    def params(self) -> tuple[CartPoleParams, ...]:
        """The current episodes' true plants, one per env."""
        if self.param_noise == 0:
            return (self.nominal_params,) * self.num_envs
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

