"""The cart-pendulum for ``n`` envs at once: a native ``gymnasium.vector.VectorEnv``.

``gym.make_vec("SmcCartPole-track-v0", num_envs=64)`` builds it (it is each
id's ``vector_entry_point``). The class owns the spaces, seeding, resets,
autoreset and infos; the physics lives below it, in
:class:`smc_gym.batch_physics.BatchPhysics` (the envs' arrays), whose step is
:func:`smc_gym.kernel.step_envs`: all envs in one compiled pass with the
single env's own functions (its definition, env by env:
:func:`smc_gym.batch_step.reference_step`; physics: ``docs/physics.md``).

Env ``i`` of a vector env reset with ``seed`` gives bit for bit the episodes
of ``gym.make(id)`` reset with ``seed + i`` (what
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

from .batch_physics import BatchPhysics
from .batch_plants import PerEnvParams
from .batch_settings import check_batch_configs
from .config import EnvConfig, check_state, make_config
from .dynamics import CartPoleParams
from .env import CartPoleEnv, ConfiguredEnv, check_same_observe, observation_space
from .episode_draws import EpisodeDraws
from .references import reference_batch
from .validation import as_action_array, check_finite_actions, check_number, is_integer

INFO_KEYS: tuple[str, ...] = ("time", "state", "reference", "disturbance", "force", "failure")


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


class EndedEnvs:
    """Which of ``n`` envs restart at their next step (Gymnasium's autoreset)
    and which are held (:meth:`CartPoleVectorEnv.hold`).

    Attributes:
        restart: bool ``(n,)``, the envs whose episodes ended and restart at
            the next step; when none, the one read-only mask :attr:`nobody`.
        held: bool ``(n,)``, the held envs, or ``None`` when none is (the
            kernel's build without the check).
    """

    def __init__(self, n: int) -> None:
        self.nobody = np.zeros(n, dtype=np.bool_)
        self.nobody.flags.writeable = False
        self.restart = self.nobody
        self.held: np.ndarray | None = None
        self._held_restart = np.zeros(n, dtype=np.bool_)  # whether a held env's restart was pending

    def set_restart(self, mask: np.ndarray) -> None:
        self.restart = mask if mask is not self.nobody and mask.any() else self.nobody

    def hold(self, index: np.ndarray) -> None:
        held = np.zeros(len(self.nobody), dtype=np.bool_) if self.held is None else self.held
        fresh = index[~held[index]]
        held[fresh] = True
        self.held = held if held.any() else None
        self._held_restart[fresh] = self.restart[fresh]
        self.set_restart(self.restart & ~held)

    def release(self, index: np.ndarray) -> None:
        if self.held is None:
            return
        index = index[self.held[index]]
        self.held[index] = False
        self.held = self.held if self.held.any() else None
        self.set_restart(self.restart | self._mask(index[self._held_restart[index]]))

    def reset(self, index: np.ndarray) -> None:
        """The envs ``index`` start new episodes: nothing pending, not held."""
        self.set_restart(self.restart & ~self._mask(index))
        self._held_restart[index] = False
        self.release(index)

    def _mask(self, index: np.ndarray) -> np.ndarray:
        mask = np.zeros(len(self.nobody), dtype=np.bool_)
        mask[index] = True
        return mask


class CartPoleVectorEnv(PerEnvParams, ConfiguredEnv, VectorEnv):
    """``num_envs`` cart-pendulum envs stepped together by one compiled kernel.

    The same env as :class:`smc_gym.env.CartPoleEnv` (whose docstring is the
    reference for the plant, observation, action, reward and episode end),
    batched: observations are float32 ``(num_envs, 4)``, actions
    ``(num_envs, 1)`` in ``[-1, 1]`` (clipped; NaN/inf or a wrong shape raise
    ``ValueError``, except that the action of an env restarting at this step
    is not read, as ``SyncVectorEnv`` ignores it), rewards float64 ``(num_envs,)``.

    **Autoreset.** Gymnasium's ``NEXT_STEP`` (default): the step after an env
    ends resets it, ignores its action and returns its reset observation with
    reward 0 and ``terminated = truncated = False``. ``"SameStep"`` resets it
    within the step that ends it (its last observation and info in
    ``info["final_obs"]`` and ``info["final_info"]``); ``"Disabled"`` never
    does (``reset(options={"reset_mask": mask})``).

    **Seeding.** ``reset(seed=s)`` seeds env ``i`` with ``s + i`` (a list: one
    seed or ``None`` per env). Each env has the single env's four streams
    (initial state, parameters, disturbance, observation noise,
    :func:`smc_gym.env.episode_streams`), so it draws what
    ``CartPoleEnv.reset(seed=s + i)`` and its later seedless resets draw.

    **Infos.** A dict of arrays, each with a boolean ``_key`` mask: ``"time"``
    (s), ``"state"`` (float64 ``(n, 4)``), ``"reference"`` (``(n, 2)``,
    ``[x_d, x_dot_d]``), ``"disturbance"`` (m/s^2 at the step's start),
    ``"force"`` (N applied; 0 on a reset), ``"failure"`` (int64: 0 none, 1
    fallen, 2 lost, 3 diverged, named by ``smc_gym.FAILURE_NAMES``).

    **Parameters per env** (:class:`~smc_gym.batch_plants.PerEnvParams`):
    ``call("set_params", p)`` or ``set_params(p, indices=[...])`` set the true
    plants from the next reset on, ``get_attr("params")`` reads them,
    ``set_attr("params", p)`` sets the current episodes', ``reset(options=
    {"params": p})`` the reset envs' for that episode (``p`` one plant or a
    list of one per env). The envs share ``g``: another raises ``ValueError``.

    **Arguments.** ``num_envs`` (``>= 1``), ``autoreset_mode`` (``"NextStep"``,
    ``"SameStep"``, ``"Disabled"`` or an :class:`~gymnasium.vector.AutoresetMode`;
    a plain keyword of ``gym.make_vec``), ``max_episode_steps`` (``None``/``-1``:
    the horizon's steps; else ``>= 1``: truncation at that step or the
    horizon, whichever is sooner, also in ``spec.max_episode_steps`` and
    ``max_steps``), ``config`` (an :class:`~smc_gym.config.EnvConfig`) and/or
    every keyword of :class:`smc_gym.env.CartPoleEnv`, except that
    ``render_mode`` is ``None`` or ``"rgb_array"`` (a tuple of frames).
    :meth:`like` copies a single env's configuration, :meth:`from_configs`
    gives each env its own (differing in
    :data:`smc_gym.batch_settings.PER_ENV_FIELDS`; ``configs`` holds them,
    ``config`` is env 0's). ``nominal_params`` is what a controller may know;
    ``params``, ``state`` and ``time`` the envs' true plants, states and
    clocks; ``physics`` the arrays and the compiled step below the env
    (:class:`~smc_gym.batch_physics.BatchPhysics`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, config: EnvConfig | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 max_episode_steps: int | None = None, **kwargs: Any) -> None:
        self.num_envs = n = check_number("num_envs", num_envs, low=1, integer=True)
        # gym.make_vec(..., max_episode_steps=N) passes N here; -1 is Gymnasium's "no TimeLimit".
        self._step_limit = None if max_episode_steps is None or max_episode_steps == -1 \
            else check_number("max_episode_steps", max_episode_steps, low=1, integer=True)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                             f"got {autoreset_mode!r}") from None
        first_config = make_config(config, kwargs, type(self).__name__)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.single_observation_space = observation_space(first_config)
        # observe="positions": the kernel computes the full observation (same noise draws), the env hands out
        # these columns of it, so their bits are the full observation's.
        self._columns = None if first_config.observe == "state" else np.array(first_config.observed_columns)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.physics = BatchPhysics(n)
        self.draws: EpisodeDraws | None = None  # each env's streams and the draws of its next episodes
        self._obs = np.zeros((n, 4), dtype=np.float32)
        self._never_reset: np.ndarray | None = np.ones(n, dtype=np.bool_)  # None once every env was reset
        self._everyone = np.ones(n, dtype=np.bool_)  # every env reports every info key: one read-only mask
        self._everyone.flags.writeable = False
        self._ended = EndedEnvs(n)
        self.set_config(first_config)

    def set_config(self, config: EnvConfig) -> None:
        """Use ``config`` from now on (episodes under way go on with their state
        and clock; new episodes draw from the new configuration)."""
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
        if getattr(self, "config", None) is not None:
            check_same_observe(config, self.config)
        if config.render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {config.render_mode!r}")
        self.config, self.configs = config, configs
        self.render_mode = config.render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / config.dt)),
                         "autoreset_mode": self.autoreset_mode}
        self.draws = EpisodeDraws(self.num_envs, config.initial_state_low, config.initial_state_high,
                                  np.array([c.param_noise for c in configs]), self.draws,
                                  np.array([c.obs_noise_std for c in configs], dtype=np.float64))
        self.physics.configure(configs, self.max_steps, self.draws)

    @classmethod
    def from_configs(cls, configs: Sequence[EnvConfig],
                     autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP) -> CartPoleVectorEnv:
        """One env per configuration, stepped together: env ``i`` gives the
        episodes of ``CartPoleEnv(config=configs[i])`` (bit for bit). They may
        differ in :data:`smc_gym.batch_settings.PER_ENV_FIELDS` only (else
        ``ValueError`` naming the field; not a sequence of
        :class:`~smc_gym.config.EnvConfig`: ``TypeError``)."""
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

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all envs, or those of ``options["reset_mask"]`` (boolean
        ``(num_envs,)``). ``seed``: ``None`` (the streams go on; a never seeded
        env takes a root seed from ``np_random``), ``s`` (env ``i`` gets
        ``s + i``) or one int or ``None`` per env. ``options["state"]``
        (``(4,)`` or ``(num_envs, 4)``) and ``options["params"]`` set the reset
        envs' initial states and this episode's plants. Returns the
        observations (not-reset envs keep theirs) and the reset envs' infos."""
        seeds = check_seeds(seed, self.num_envs)
        if is_integer(seed):
            super().reset(seed=int(seed))  # type: ignore[arg-type]
        options = {} if options is None else dict(options)
        unknown = set(options) - {"state", "reset_mask", "params"}
        if unknown:
            raise ValueError(f"options has unknown keys {sorted(unknown)}; allowed: ['params', 'reset_mask', "
                             f"'state']")
        index = check_reset_mask(options.get("reset_mask"), self.num_envs)
        index = np.arange(self.num_envs) if index is None else index
        states = check_states(options["state"], index, self.num_envs) if "state" in options else None
        plants = self.checked_plants('options["params"]', options["params"], index, 0.0) \
            if "params" in options else None
        draws = self.draws
        for i in index.tolist():
            if seeds[i] is not None or not draws.seeded(i):
                draws.seed(i, seeds[i] if seeds[i] is not None else int(self.np_random.integers(2**63)))
        drawn = self._new_episodes(index)  # before the plants of options, which are this episode's
        if plants is not None:
            self.physics.plants.set_now(index, plants)
        if self._never_reset is not None:
            self._never_reset[index] = False
            self._never_reset = self._never_reset if self._never_reset.any() else None
        self._ended.reset(index)
        obs, values = self.physics.write_states(index, drawn if states is None else states, draws)
        if len(index) < self.num_envs:  # not-reset envs keep their last observation
            kept = self._obs.copy()  # the last one was handed out: never write into it
            kept[index] = obs
            obs = kept
        self._obs = obs
        return self._observed(obs), build_infos(values, index, self._everyone)

    def _observed(self, obs: np.ndarray) -> np.ndarray:
        """The columns of the full observations ``obs`` that ``observe`` keeps (a new array)."""
        return obs if self._columns is None else obs[:, self._columns]

    def _new_episodes(self, index: np.ndarray) -> np.ndarray:
        """Start new episodes in the envs ``index``: plant, disturbance, clock;
        returns their drawn initial states ``(k, 4)`` (not yet written)."""
        drawn, factors = self.draws.next(index)
        self.physics.start_episodes(index, factors, self.draws)
        return drawn

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every env with its action (``(num_envs, 1)`` in ``[-1, 1]``): ``(observations,
        rewards, terminations, truncations, infos)``, as Gymnasium's vector envs."""
        if self._never_reset is not None:
            raise RuntimeError("reset() must be called before step() (some envs were never reset)")
        actions = as_action_array(actions, (self.num_envs, 1))
        restarted = self._restart_ended(actions)
        out = self.physics.step(actions, restarted, self.draws, self._ended.held)
        infos = build_infos((out.time, out.state, out.reference, out.d_start, out.force, out.failure), None,
                            self._everyone)
        ended = out.terminated | out.truncated
        obs = out.obs
        if self.autoreset_mode is AutoresetMode.SAME_STEP and ended.any():
            obs, infos = self._reset_same_step(np.flatnonzero(ended), obs, infos)
            ended = self._ended.nobody
        self._ended.set_restart(ended)
        self._obs = obs
        return self._observed(obs), out.reward, out.terminated, out.truncated, infos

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
        self._ended.hold(self._env_indices(envs))

    def release(self, envs: Sequence[int] | np.ndarray) -> None:
        """Step the held envs ``envs`` again, as they were when held: an env whose
        episode had ended starts its next one at its next step (autoreset)."""
        self._ended.release(self._env_indices(envs))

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
        needs more than that (:meth:`BatchPhysics.restarts_need_python
        <smc_gym.batch_physics.BatchPhysics.restarts_need_python>`), after
        checking ``actions``, so that a bad one leaves every env as it was."""
        ended = self._ended.restart
        if ended is self._ended.nobody:
            return ended
        if self.autoreset_mode is AutoresetMode.DISABLED:
            raise RuntimeError(f"envs {np.flatnonzero(ended).tolist()} have ended; with autoreset_mode "
                               f"'Disabled' reset them with reset(options={{'reset_mask': mask}}) first")
        if self.physics.restarts_need_python(self.draws):
            held = self._ended.held
            check_finite_actions(actions, ended if held is None else ended | held)  # the restarted's are not read
            index = np.flatnonzero(ended)
            self.physics.start_episodes(index, self.draws.prepare(index), self.draws)
        self.draws.restarts_left -= 1  # this step uses up at most one draw per env
        return ended

    def _reset_same_step(self, index: np.ndarray, obs: np.ndarray, infos: dict[str, Any]
                         ) -> tuple[np.ndarray, dict[str, Any]]:
        """Gymnasium's SAME_STEP: reset the ended envs ``index`` now; their
        final observation and info go to ``final_obs`` and ``final_info``
        (the ended envs' entries only, masked, as ``SyncVectorEnv`` gives
        them). ``obs`` and the values of ``infos`` are this step's fresh
        arrays: the reset envs' rows are written into them in place."""
        final_obs = np.empty(self.num_envs, dtype=object)
        observed = self._observed(obs)
        for i in index.tolist():
            final_obs[i] = observed[i].copy()
        final_info = build_infos(tuple(infos[key][index] for key in INFO_KEYS), index, self._everyone)
        obs_rows, values = self.physics.write_states(index, self._new_episodes(index), self.draws)
        obs[index] = obs_rows
        for key, rows in zip(INFO_KEYS, values):  # the envs that go on keep their step info
            infos[key][index] = rows
        ended = np.zeros(self.num_envs, dtype=np.bool_)
        ended[index] = True
        infos["final_obs"], infos["_final_obs"] = final_obs, ended
        infos["final_info"], infos["_final_info"] = final_info, ended.copy()
        return obs, infos

    @property
    def max_steps(self) -> int:
        """Steps per episode: ``ceil(horizon / dt)``, or ``max_episode_steps``
        (``gym.make_vec``'s) if that is fewer."""
        steps = self.config.max_steps
        return steps if self._step_limit is None else min(steps, self._step_limit)

    @property
    def time(self) -> np.ndarray:
        """Each env's episode time of its current state, s, ``(num_envs,)``."""
        return self.physics.steps * self.dt

    @property
    def state(self) -> np.ndarray:
        """The true states ``[theta, theta_dot, x, x_dot]``, float64 ``(num_envs, 4)`` (a copy)."""
        return self.physics.state.copy()

    @property
    def params(self) -> tuple[CartPoleParams, ...]:
        """The current episodes' true plants, one per env."""
        return self.physics.plants.params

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
