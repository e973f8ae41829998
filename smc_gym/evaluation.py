"""Same-rollout comparison of policies: run them on identical episodes and
record everything (:class:`~smc_gym.rollouts.Rollouts`); the tables are in
:mod:`smc_gym.tables`, the metrics in :mod:`smc_gym.metrics`.

Identical episodes: every policy of a comparison runs on the same task and
scenario with the same reset seeds ``seed, seed + 1, ...`` (default base
:data:`DEFAULT_SEED` = 1000). The env draws an episode's initial state, its
true plant parameters and its disturbance realisation from three independent
streams of the reset seed (:func:`smc_gym.env.episode_streams`), so for a seed
all three are the same for every policy, whatever it does.

A policy is anything with the Stable-Baselines3 ``predict`` contract
(:class:`smc_gym.controllers.Policy`: the controllers, SB3 models, the PPO
adapter). Where it also has ``predict_with_diagnostics`` (the sliding-mode
family), its diagnostics (``S1``, ``S2``, ``z``, ``u_eq``, ``K``, ...) are
recorded at every step.

There is one rollout loop, :func:`rollout`, over a Gymnasium vector env (as
Stable-Baselines3 wraps a single env into a ``DummyVecEnv``, a single env is
the one-env case). The backends of :func:`run_rollouts` only choose which
vector env runs the episodes, never what is computed, and give the same
numbers (tested):

* :func:`vector_backend` (the default from :data:`VECTOR_MIN_EPISODES`
  episodes on): the native numpy :class:`~smc_gym.vector_env.CartPoleVectorEnv`;
* :func:`lockstep_backend` (the default for fewer): Gymnasium's
  ``SyncVectorEnv`` of single :class:`~smc_gym.env.CartPoleEnv`;
* :func:`sequential_backend`: one one-env run per seed (a reference for tests).

:func:`compare_together` gives :func:`compare`'s records with every policy
in one native vector env (:func:`rollout_together`, the same loop over blocks
of envs, one block per policy): the env steps once per step for all the
policies, not once per policy, with the same numbers (tested).
:func:`compare_scenarios` does so for several scenarios at once, each policy
called once per step for all of them; :func:`smc_gym.metric_runs.compare_metrics`
(what the baseline evaluation runs per task) keeps only the episodes' metrics
and the full record of the episodes it is asked for.

Example::

    from smc_gym.controllers import BASELINES
    from smc_gym.evaluation import compare
    from smc_gym.scenarios import Scenario
    from smc_gym.tables import summarise
    rollouts = compare({"asmc": BASELINES["asmc"], "lqr": BASELINES["lqr"]},
                       task="square", scenario="nominal", n_episodes=5)
    rows = summarise(rollouts)
    windy = Scenario("windy", {"disturbance": "noise", "param_noise": 0.1})
    rows += summarise(compare({"asmc": BASELINES["asmc"]}, "square", windy, n_episodes=5))
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import SyncVectorEnv

from .env import CartPoleEnv
from .rollouts import CUSTOM, Rollouts
from .scenarios import SCENARIOS, Scenario, as_scenario
from .tasks import FAILURE_NAMES, TASKS

if TYPE_CHECKING:
    from .controllers.base import Policy

DEFAULT_SEED = 1000
"""Base reset seed of the harness: episodes use ``1000, 1001, ...``."""

PolicyOrFactory = Any  # a Policy, or a callable env -> Policy (the BASELINES entries)


# ------------------------------------------------------------ the one loop


def as_vector_env(env: Any) -> gym.vector.VectorEnv:
    """``env`` as a vector env: a ``VectorEnv`` as it is, a single ``gym.Env``
    as a one-env ``SyncVectorEnv``, a sequence of them as their ``SyncVectorEnv``.

    Raises:
        TypeError: anything else.
    """
    if isinstance(env, gym.vector.VectorEnv):
        return env
    if isinstance(env, gym.Env):
        return SyncVectorEnv([lambda: env])
    if isinstance(env, Sequence) and env and all(isinstance(e, gym.Env) for e in env):
        return SyncVectorEnv([lambda e=e: e for e in env])
    raise TypeError(f"env must be a gymnasium VectorEnv, a gymnasium Env or a non-empty sequence of Envs, "
                    f"got {type(env).__name__} {env!r}")


def _per_env(venv: gym.vector.VectorEnv, name: str) -> tuple[Any, ...]:
    """Attribute ``name`` of each sub-env (a native vector env holds it for all its envs)."""
    if isinstance(venv, SyncVectorEnv):
        return tuple(venv.get_attr(name))
    value = getattr(venv, name)
    return tuple(value) if isinstance(value, (tuple, list)) else (value,) * venv.num_envs


def _shared(venv: gym.vector.VectorEnv, name: str) -> Any:
    values = set(_per_env(venv, name))
    if len(values) != 1:
        raise ValueError(f"envs must share dt and horizon, got {name} {sorted(values)}")
    return values.pop()


def _rows(value: Any, n: int) -> np.ndarray:
    """An info entry as float64 rows (Gymnasium stacks a tuple-valued entry as an object array)."""
    array = np.asarray(value)
    if array.dtype == object:
        array = np.array(array.tolist(), dtype=np.float64)
    return array.reshape(n, -1) if array.ndim > 1 else array


def _failure_names(codes: Any, index: np.ndarray) -> list[str]:
    """The failure names (``""`` for none) of the envs ``index`` from an info's
    integer failure codes (:data:`~smc_gym.tasks.FAILURE_NAMES`)."""
    return [FAILURE_NAMES[code] or "" for code in np.asarray(codes, dtype=np.int64)[index].tolist()]


def _label(policy: Any) -> str:
    return str(getattr(policy, "name", type(policy).__name__))


class RecordRollouts:
    """The loop's default recorder: everything, into a :class:`Rollouts`.

    A recorder is what :func:`rollout` hands each step's arrays to; another
    one (e.g. :class:`smc_gym.summaries.EpisodeSummaries`) may keep less, from
    the same loop. Its methods, called in this order:

    * ``begin(n, steps, dt, seeds, policy)`` once; ``wants_diagnostics`` is read after it;
    * ``reset(obs, info, params)``: the first observations, reset infos and true plants;
    * per step ``k``: ``act(k, rows, action, policy_state, diagnostics)`` (``diagnostics``
      None unless wanted), then ``step(k, rows, obs, reward, info)``, then for the
      episodes that ended at this step ``end(ended, k, terminated, failures)``;
      ``rows`` are the envs still running (a slice while all are);
    * ``result()``: what :func:`rollout` returns.
    """

    wants_diagnostics = True

    def __init__(self, task: str = CUSTOM, scenario: str = CUSTOM) -> None:
        self.task, self.scenario = task, scenario

    def begin(self, n: int, steps: int, dt: float, seeds: Sequence[int], policy: str) -> None:
        self.r = Rollouts.empty(n, steps, dt, seeds, policy, self.task, self.scenario)

    def reset(self, obs: np.ndarray, info: Mapping[str, Any], params: Sequence[Any]) -> None:
        r, n = self.r, self.r.n_episodes
        r.observation[:, 0] = obs
        r.state[:, 0] = _rows(info["state"], n)
        r.reference[:, 0] = _rows(info["reference"], n)
        r.params[:] = [(p.m_p, p.m_c, p.L) for p in params]

    def act(self, k: int, rows: np.ndarray | slice, action: np.ndarray, policy_state: Any,
            diagnostics: Mapping[str, Any] | None) -> None:
        r = self.r
        n, steps = r.action.shape
        every = isinstance(rows, slice) and rows == slice(None)  # every episode runs: whole columns (cheaper)
        for key, value in (diagnostics or {}).items():
            column = r.diagnostics.get(key)
            if column is None:
                column = r.diagnostics[key] = np.full((n, steps), math.nan)
            if every and type(value) is np.ndarray and value.shape == (n,):
                column[:, k] = value  # the assignment casts to float64 as asarray would
            else:
                column[rows, k] = np.asarray(value, dtype=np.float64).reshape(n)[rows]
        r.action[rows, k] = action[rows, 0]
        if isinstance(policy_state, np.ndarray) and policy_state.shape == (n,):
            if r.policy_state is None:
                r.policy_state = np.full((n, steps), math.nan)
            r.policy_state[rows, k] = policy_state[rows]

    def step(self, k: int, rows: np.ndarray | slice, obs: np.ndarray, reward: np.ndarray,
             info: Mapping[str, Any]) -> None:
        r, n = self.r, self.r.n_episodes
        r.observation[rows, k + 1] = obs[rows]
        r.state[rows, k + 1] = _rows(info["state"], n)[rows]
        r.reference[rows, k + 1] = _rows(info["reference"], n)[rows]
        r.force[rows, k] = _rows(info["force"], n)[rows]
        r.reward[rows, k] = reward[rows]
        r.disturbance[rows, k] = _rows(info["disturbance"], n)[rows]

    def end(self, ended: np.ndarray, k: int, terminated: np.ndarray, failures: Sequence[str]) -> None:
        self.r.length[ended] = k + 1
        self.r.terminated[ended] = terminated
        self.r.failure[ended] = failures

    def result(self) -> Rollouts:
        return self.r


def _takes_rows(policy_state: Any, n: int) -> bool:
    """Whether a policy state can be cut to some envs' rows and put back: none, or one entry per env."""
    return policy_state is None or (isinstance(policy_state, np.ndarray) and policy_state.shape[:1] == (n,))


def _act(policy: Policy, obs: np.ndarray, policy_state: Any, episode_start: np.ndarray, with_diag: bool,
         recorder: Any, running: np.ndarray, k: int) -> tuple[np.ndarray, Any]:
    """One batched policy call at step ``k`` for a block of ``n`` envs of which
    ``running`` (indices) still run: the ``(n, 1)`` action (0 for the ended
    envs) and the new policy state, handed to the recorder with the diagnostics.

    The policy sees the running envs' rows only, so an ended episode costs
    nothing (a sweep's failed episodes are a third to two thirds of its
    env-steps); an ended env keeps its last policy state. A state that is not
    one entry per env (a user's recurrent policy) cannot be cut: the policy
    then gets the whole block, the ended envs' observations zero.
    """
    n = obs.shape[0]
    every = running.size == n
    cut = not every and _takes_rows(policy_state, n)
    if cut:
        obs, episode_start = obs[running], episode_start[running]
        given = None if policy_state is None else policy_state[running]
    else:
        given = policy_state
    diag = None
    if with_diag:
        action, new_state, diag = policy.predict_with_diagnostics(  # type: ignore[attr-defined]
            obs, given, episode_start, deterministic=True)
    else:
        action, new_state = policy.predict(obs, state=given, episode_start=episode_start, deterministic=True)
    action = np.asarray(action).reshape(obs.shape[0], 1)
    if cut:
        action = _put_rows(action, running, n, 0.0)
        if new_state is not None:
            new_state = _put_rows(new_state, running, n, math.nan, into=policy_state)
        if diag is not None:
            diag = {key: _put_rows(np.asarray(value, dtype=np.float64).reshape(-1), running, n, math.nan)
                    for key, value in diag.items()}
    elif not every:
        action = action.copy()
        action[np.setdiff1d(np.arange(n), running)] = 0.0
    recorder.act(k, slice(None) if every else running, action, new_state, diag)
    return action, new_state


def _put_rows(values: np.ndarray, running: np.ndarray, n: int, fill: float, into: Any = None) -> np.ndarray:
    """``values`` of the running rows back in an ``n``-row array: a copy of ``into`` (the rows not
    running keep theirs), else ``fill`` there."""
    values = np.asarray(values)
    if isinstance(into, np.ndarray) and into.shape[1:] == values.shape[1:]:
        out = into.astype(np.result_type(into, values))  # a copy
    else:
        out = np.empty((n, *values.shape[1:]), dtype=values.dtype if values.dtype.kind == "f" else np.float64)
        out.fill(fill)
    out[running] = values
    return out


def rollout(policy: Policy, env: Any, seeds: Sequence[int], *, options: dict[str, Any] | None = None,
            record_diagnostics: bool = True, task: str = CUSTOM, scenario: str = CUSTOM,
            recorder: Any = None) -> Any:
    """Run one episode per env of ``env`` with the reset seeds ``seeds``, the
    policy called once per step on the stacked ``(n, 4)`` observations.

    An env whose episode ended stays done: its later record rows stay NaN,
    the policy is called on the other envs' rows only and the ended env's
    action is 0 (a vector env with autoreset restarts it, which is ignored). ``episode_start`` is
    True for every env at the first call only.

    Args:
        policy: SB3 ``predict`` contract; ``predict_with_diagnostics`` is used when present.
        env: a vector env of :class:`~smc_gym.env.CartPoleEnv` (native or ``SyncVectorEnv``), a
            single env, or a sequence of single envs (run as their ``SyncVectorEnv``); one
            ``dt`` and horizon for all. Not closed here.
        seeds: the reset seed of each env.
        options: ``reset`` options for every env (e.g. ``{"state": [...]}``).
        record_diagnostics: record ``predict_with_diagnostics``'s dict when the policy has it.
        task, scenario: labels stored in the result.
        recorder: what keeps the episodes (see :class:`RecordRollouts`); ``None``: a
            :class:`RecordRollouts`, and the result is a :class:`Rollouts`.

    Returns:
        The recorder's result: by default the :class:`Rollouts`.

    Raises:
        TypeError: ``env`` is not an env (see :func:`as_vector_env`).
        ValueError: as many seeds as envs are needed, and envs of one ``dt`` and horizon.
    """
    venv = as_vector_env(env)
    if len(seeds) != venv.num_envs:
        raise ValueError(f"seeds must hold one seed per env ({venv.num_envs}), got {len(seeds)}")
    recorder = RecordRollouts(task, scenario) if recorder is None else recorder
    _rollout_groups([policy], venv, seeds, recorder, [recorder], options, record_diagnostics)
    return recorder.result()


def rollout_together(policies: Sequence[Policy], env: Any, seeds: Sequence[int], *,
                     options: dict[str, Any] | None = None, record_diagnostics: bool = True, task: str = CUSTOM,
                     scenario: str = CUSTOM) -> list[Rollouts]:
    """:func:`rollout` of every policy on the same seeds, all in one vector env:
    policy ``g`` drives the envs ``g * n .. (g + 1) * n - 1`` (``n = len(seeds)``),
    whose reset seeds are ``seeds``. Each env's episode depends only on its
    seed and its actions, and each policy sees exactly the observations of its
    own run, so the records are :func:`rollout`'s of each policy alone (tested);
    the env is stepped once per step for all of them, not once per policy.

    Args:
        policies: the policies (SB3 ``predict`` contract).
        env: a vector env of ``len(policies) * len(seeds)`` envs (as in :func:`rollout`). Not closed here.
        seeds, options, record_diagnostics, task, scenario: as in :func:`rollout`, for every policy.

    Returns:
        One :class:`Rollouts` per policy, in order.

    Raises:
        ValueError: no policy, or not ``len(policies) * len(seeds)`` envs.
    """
    venv = as_vector_env(env)
    if not policies:
        raise ValueError("policies must hold at least one policy, got none")
    if len(policies) * len(seeds) != venv.num_envs:
        raise ValueError(f"env must have one env per policy and seed ({len(policies)} x {len(seeds)}), "
                         f"got {venv.num_envs}")
    n = len(seeds)
    everyone = RecordRollouts(task, scenario)  # what the env gives, for all envs at once
    own = [RecordRollouts(task, scenario) for _ in policies]  # what each policy does
    _rollout_groups(list(policies), venv, list(seeds) * len(policies), everyone, own, options, record_diagnostics)
    together = everyone.result()
    runs = []
    for g, recorder in enumerate(own):
        r = recorder.result()
        for name in _ENV_FIELDS:  # its block of envs (views)
            setattr(r, name, getattr(together, name)[g * n:(g + 1) * n])
        runs.append(r)
    return runs


# The fields of a record written by RecordRollouts.reset/step/end (the env's side); act writes the others.
_ENV_FIELDS = ("state", "observation", "reference", "force", "reward", "disturbance", "length", "terminated",
               "failure", "params")


def _rollout_groups(policies: list[Policy], venv: gym.vector.VectorEnv, seeds: Sequence[int], recorder: Any,
                    act_recorders: list[Any], options: dict[str, Any] | None, record_diagnostics: bool) -> None:
    """The loop of :func:`rollout` and :func:`rollout_together`: policy ``g`` drives
    the ``g``-th of ``len(policies)`` equal blocks of envs, handing its actions to
    ``act_recorders[g]`` (block rows); ``recorder`` gets the env's side of every
    env (reset, step, end). One policy: one recorder in both roles."""
    n_groups, n_all = len(policies), venv.num_envs
    n = n_all // n_groups
    steps, dt = int(_shared(venv, "max_steps")), float(_shared(venv, "dt"))
    recorder.begin(n_all, steps, dt, seeds, _label(policies[0]))
    blocks = [slice(g * n, (g + 1) * n) for g in range(n_groups)]
    for policy, act_recorder, block in zip(policies, act_recorders, blocks):
        if act_recorder is not recorder:
            act_recorder.begin(n, steps, dt, seeds[block], _label(policy))
    obs, info = venv.reset(seed=[int(s) for s in seeds], options=options)
    recorder.reset(obs, info, _per_env(venv, "params"))
    obs = np.array(obs)
    with_diag = [record_diagnostics and r.wants_diagnostics and hasattr(p, "predict_with_diagnostics")
                 for p, r in zip(policies, act_recorders)]
    done = np.zeros(n_all, dtype=bool)
    group_done = done.reshape(n_groups, n)  # a view: row g is group g's envs
    actives = [np.arange(n)] * n_groups  # each group's running envs (block indices), updated when one ends
    policy_states: list[Any] = [None] * n_groups
    episode_start, not_start = np.ones(n, dtype=bool), np.zeros(n, dtype=bool)
    idle = np.zeros((n, 1), dtype=np.float32)  # the action of a group whose episodes have all ended
    active = np.arange(n_all)  # the envs still running, updated when one ends
    # The native vector env stops stepping the ended envs (hold), and steps them again at the end.
    hold, release = getattr(venv, "hold", None), getattr(venv, "release", None)
    zeroed = False  # whether a policy may see ended envs' rows (a state that cannot be cut), which must be zero
    for k in range(steps):
        actions = []
        for g, policy in enumerate(policies):
            running = active if n_groups == 1 else actives[g]
            if running.size == 0:
                actions.append(idle)
                continue
            action, policy_states[g] = _act(policy, obs if n_groups == 1 else obs[blocks[g]], policy_states[g],
                                            episode_start, with_diag[g], act_recorders[g], running, k)
            zeroed = zeroed or (running.size < n and not _takes_rows(policy_states[g], n))
            actions.append(action)
        episode_start = not_start
        obs, reward, terminated, truncated, info = venv.step(actions[0] if n_groups == 1 else np.concatenate(actions))
        recorder.step(k, active if active.size < n_all else slice(None), obs, reward, info)
        ended = active[(terminated | truncated)[active]]
        if ended.size:
            done[ended] = True
            recorder.end(ended, k, terminated[ended], _failure_names(info["failure"], ended))
            if hold is not None:
                hold(ended)
            for g in np.unique(ended // n).tolist():
                actives[g] = np.flatnonzero(~group_done[g])
            active = np.flatnonzero(~done)
            if active.size == 0:
                break
        obs = np.array(obs)
        if zeroed or ended.size:
            obs[done] = 0.0
    if release is not None:
        release(np.flatnonzero(done))


# ---------------------------------------------------------------- backends


def _check_env_kwargs(env_kwargs: Any) -> dict[str, Any]:
    if not isinstance(env_kwargs, Mapping):
        raise TypeError(f"env_kwargs must be a mapping of CartPoleEnv keyword arguments (including task), got "
                        f"{type(env_kwargs).__name__}; to roll out envs you made, call rollout(policy, envs, seeds)")
    return dict(env_kwargs)


def _rollout_and_close(policy: Policy, venv: gym.vector.VectorEnv, seeds: Sequence[int], **kwargs: Any) -> Rollouts:
    """:func:`rollout` on ``venv``, which a backend built and so closes (also on an error)."""
    try:
        return rollout(policy, venv, seeds, **kwargs)
    finally:
        venv.close()


def vector_backend(policy: Policy, env_kwargs: Mapping[str, Any], seeds: Sequence[int],
                   options: dict[str, Any] | None = None, record_diagnostics: bool = True,
                   task: str = CUSTOM, scenario: str = CUSTOM) -> Rollouts:
    """:func:`rollout` on one native :class:`~smc_gym.vector_env.CartPoleVectorEnv`
    of ``len(seeds)`` envs built from ``env_kwargs`` (``CartPoleEnv`` keywords,
    ``task`` included), stepped in numpy all at once."""
    from .vector_env import CartPoleVectorEnv

    venv = CartPoleVectorEnv(num_envs=len(seeds), **_check_env_kwargs(env_kwargs))
    return _rollout_and_close(policy, venv, seeds, options=options, record_diagnostics=record_diagnostics,
                              task=task, scenario=scenario)


def lockstep_backend(policy: Policy, env_kwargs: Mapping[str, Any], seeds: Sequence[int],
                     options: dict[str, Any] | None = None, record_diagnostics: bool = True,
                     task: str = CUSTOM, scenario: str = CUSTOM) -> Rollouts:
    """:func:`rollout` on Gymnasium's ``SyncVectorEnv`` of ``len(seeds)``
    single :class:`~smc_gym.env.CartPoleEnv` built from ``env_kwargs``."""
    venv = SyncVectorEnv([partial(CartPoleEnv, **_check_env_kwargs(env_kwargs))] * len(seeds))
    return _rollout_and_close(policy, venv, seeds, options=options, record_diagnostics=record_diagnostics,
                              task=task, scenario=scenario)


def sequential_backend(policy: Policy, env_kwargs: Mapping[str, Any], seeds: Sequence[int],
                       options: dict[str, Any] | None = None, record_diagnostics: bool = True,
                       task: str = CUSTOM, scenario: str = CUSTOM) -> Rollouts:
    """The episodes one after the other, each :func:`rollout` on one single
    env (same signature and result as :func:`lockstep_backend`, slower)."""
    kwargs = _check_env_kwargs(env_kwargs)
    if len(seeds) == 0:
        raise ValueError("seeds must hold at least one seed, got none")
    return Rollouts.concatenate([
        rollout(policy, CartPoleEnv(**kwargs), [s], options=options, record_diagnostics=record_diagnostics,
                task=task, scenario=scenario) for s in seeds])


Backend = Callable[..., Rollouts]
"""``(policy, env_kwargs, seeds, options, record_diagnostics, task=, scenario=) -> Rollouts``."""

VECTOR_MIN_EPISODES = 6
"""From this many episodes on :func:`run_rollouts` uses :func:`vector_backend`
by default (fewer: :func:`lockstep_backend`, faster there; both give the same
numbers). Measured on a 2-core Xeon (ASMC, 10 s of the track task, CPU time):
equal at 4 episodes, the vector env 1.25x faster at 8 and 1.75x at 16, the
lockstep envs 1.5x faster for one episode."""


# ----------------------------------------------------------------- running


def episode_seeds(n_episodes: int, seed: int = DEFAULT_SEED) -> list[int]:
    """The reset seeds ``seed, seed + 1, ..., seed + n_episodes - 1``."""
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be an integer >= 1, got {n_episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return list(range(int(seed), int(seed) + int(n_episodes)))


def env_kwargs_of(task: str, scenario: str | Scenario = "nominal", **env_kwargs: Any) -> dict[str, Any]:
    """The ``CartPoleEnv`` keyword arguments of a task in a scenario; ``env_kwargs`` override the scenario's.

    Raises:
        ValueError: unknown task or scenario name. TypeError: ``scenario`` neither a name nor a Scenario.
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    return {"task": task, **as_scenario(scenario).env_kwargs, **env_kwargs}


def make_env(task: str, scenario: str | Scenario = "nominal", **env_kwargs: Any) -> CartPoleEnv:
    """The (unwrapped) env of a task in a scenario; ``env_kwargs`` override the scenario's.

    Raises:
        ValueError: unknown task or scenario (or a bad env argument).
    """
    return CartPoleEnv(**env_kwargs_of(task, scenario, **env_kwargs))


def _as_policy(policy: PolicyOrFactory, env: CartPoleEnv) -> Policy:
    if hasattr(policy, "predict"):
        return policy
    if callable(policy):
        built = policy(env)
        if not hasattr(built, "predict"):
            raise ValueError(f"policy factory {policy!r} returned {built!r}, which has no predict()")
        return built
    raise ValueError(f"policy must have predict() or be a callable env -> policy, got {policy!r}")


def run_rollouts(policy: PolicyOrFactory, task: str, scenario: str | Scenario = "nominal", n_episodes: int = 20,
                 seed: int = DEFAULT_SEED, *, initial_state: Sequence[float] | None = None,
                 env_kwargs: Mapping[str, Any] | None = None, backend: Backend | None = None,
                 record_diagnostics: bool = True, label: str | None = None) -> Rollouts:
    """Roll out one policy on ``n_episodes`` seeded episodes of a task and scenario.

    Args:
        policy: a policy (``predict``) or a factory ``env -> policy`` (built on a fresh env,
            which carries the nominal parameters, dt and max force).
        task: ``"stabilise"``, ``"track"`` or ``"square"``.
        scenario: a name of :data:`smc_gym.scenarios.SCENARIOS`, or a
            :class:`~smc_gym.scenarios.Scenario` (the user's settings under the user's name,
            which labels the result and so every table).
        n_episodes: number of episodes (seeds ``seed .. seed + n_episodes - 1``).
        seed: the base reset seed.
        initial_state: if given, every episode starts there (``[theta, theta_dot, x, x_dot]``)
            instead of its seed's draw (the seed still fixes parameters and disturbance).
        env_kwargs: extra env arguments (override the scenario's; the label stays the scenario's).
        backend: :func:`vector_backend`, :func:`lockstep_backend` or :func:`sequential_backend` (or a
            compatible function); ``None``: ``vector_backend`` from :data:`VECTOR_MIN_EPISODES` episodes
            on, else ``lockstep_backend`` (the same numbers either way).
        record_diagnostics: record the controller's diagnostics where it has them.
        label: the policy's name in the result (default: its ``name`` attribute).
    """
    seeds = episode_seeds(n_episodes, seed)
    chosen = as_scenario(scenario)
    kwargs = env_kwargs_of(task, chosen, **dict(env_kwargs or {}))
    if label is not None and not isinstance(label, str):
        raise TypeError(f"label must be a str or None, got {type(label).__name__} {label!r}")
    built = _as_policy(policy, CartPoleEnv(**kwargs))
    options = None if initial_state is None else {"state": list(initial_state)}
    if backend is None:
        backend = vector_backend if len(seeds) >= VECTOR_MIN_EPISODES else lockstep_backend
    r = backend(built, kwargs, seeds, options, record_diagnostics, task=task, scenario=chosen.name)
    r.policy = label if label is not None else _label(built)
    return r


def compare(policies: Mapping[str, PolicyOrFactory], task: str, scenario: str | Scenario = "nominal",
            n_episodes: int = 20, seed: int = DEFAULT_SEED, **kwargs: Any) -> dict[str, Rollouts]:
    """:func:`run_rollouts` of every policy (label -> policy or factory) on the
    same seeds; keyword arguments as there. Returns label -> :class:`Rollouts`."""
    return {label: run_rollouts(p, task, scenario, n_episodes, seed, label=label, **kwargs)
            for label, p in policies.items()}


def compare_together(policies: Mapping[str, PolicyOrFactory], task: str, scenario: str | Scenario = "nominal",
                     n_episodes: int = 20, seed: int = DEFAULT_SEED, *, env_kwargs: Mapping[str, Any] | None = None,
                     record_diagnostics: bool = True) -> dict[str, Rollouts]:
    """:func:`compare`'s records (label -> :class:`Rollouts`), all policies run in
    one native vector env of ``len(policies) * n_episodes`` envs
    (:func:`rollout_together`): the env steps once per step for all of them,
    which is what a comparison of many policies on few seeds spends its time
    on. Same numbers as :func:`compare` (tested). Arguments as there; the
    one-scenario case of :func:`compare_scenarios`.

    Raises:
        ValueError: no policy; an unknown task or scenario.
    """
    chosen = as_scenario(scenario)
    return compare_scenarios(policies, task, [chosen], n_episodes, seed, env_kwargs=env_kwargs,
                             record_diagnostics=record_diagnostics)[chosen.name]


# ------------------------------------------------------ several scenarios at once
#
# A comparison over several scenarios runs them in one vector env too, whose envs differ in
# their settings (CartPoleVectorEnv.from_configs): env g * S * n + s * n + i is episode i
# (seed ``seed + i``) of scenario s for policy g, so each policy drives one block of S * n envs
# and is called once per step on S * n rows instead of S times on n rows. Each env's episode
# depends only on its settings, its seed and its actions, so the numbers are those of one
# scenario at a time (tested), as far as a policy gives a row the same action in a batch of
# S * n rows as of n: the controllers do (numpy, row by row); a trained network's float32
# matrix products may round a row differently in a batch of another size (on x86 with MKL
# rows in whole blocks of 4 round alike, so 20 episodes per scenario give the same bits, and
# 3 episodes differ in the last bits of the actions).


def _scenario_configs(task: str, scenarios: Sequence[str | Scenario], env_kwargs: Mapping[str, Any] | None
                      ) -> tuple[list[Scenario], list[Any]]:
    """The scenarios, checked, and the env configuration of each (``env_kwargs`` override theirs)."""
    from .config import EnvConfig

    if isinstance(scenarios, (str, Scenario)) or not isinstance(scenarios, Sequence):
        raise TypeError(f"scenarios must be a sequence of scenario names or Scenarios, got {scenarios!r}")
    chosen = [as_scenario(s) for s in scenarios]
    names = [s.name for s in chosen]
    if not chosen or len(set(names)) != len(names):
        raise ValueError(f"scenarios must be at least one scenario, with distinct names, got {names}")
    return chosen, [EnvConfig(**env_kwargs_of(task, s, **dict(env_kwargs or {}))) for s in chosen]


def _build_policies(policies: Mapping[str, PolicyOrFactory], config: Any) -> dict[str, Policy]:
    """label -> policy, a factory built on one env of ``config`` (a controller reads only the nominal
    model, dt and max force, which every scenario of a vector env shares)."""
    if not policies:
        raise ValueError("policies must hold at least one label -> policy, got none")
    return {label: _as_policy(p, CartPoleEnv(config=config)) for label, p in policies.items()}


def _scenario_venv(configs: Sequence[Any], n_policies: int, n_episodes: int) -> gym.vector.VectorEnv:
    """The native vector env of the layout above."""
    from .vector_env import CartPoleVectorEnv

    return CartPoleVectorEnv.from_configs([c for _ in range(n_policies) for c in configs for _ in range(n_episodes)])


def compare_scenarios(policies: Mapping[str, PolicyOrFactory], task: str, scenarios: Sequence[str | Scenario],
                      n_episodes: int = 20, seed: int = DEFAULT_SEED, *, env_kwargs: Mapping[str, Any] | None = None,
                      record_diagnostics: bool = True) -> dict[str, dict[str, Rollouts]]:
    """:func:`compare_together` of every scenario (scenario name -> label ->
    :class:`Rollouts`), all scenarios in one vector env of ``len(scenarios) *
    len(policies) * n_episodes`` envs: each policy is called once per step for
    all its scenarios. The scenarios may differ only in what the envs of one
    vector env may (disturbance, parameter noise, true plant, sensors, actuator;
    every built-in scenario qualifies); a factory is built once, on the env of
    the first scenario. Same numbers as one scenario at a time (tested; a
    trained network's actions may differ in their last float32 bits, see the
    comment above).

    The full record of every episode is kept (~100 bytes per env-step, more with
    diagnostics); :func:`smc_gym.metric_runs.compare_metrics` keeps the per-episode metrics only.

    Raises:
        ValueError: no policy, no scenario, two scenarios of one name, scenarios that
            differ in a setting the envs of one vector env share, an unknown task or scenario.
        TypeError: ``scenarios`` is not a sequence.
    """
    seeds = episode_seeds(n_episodes, seed)
    chosen, configs = _scenario_configs(task, scenarios, env_kwargs)
    built = _build_policies(policies, configs[0])
    n = len(seeds)
    venv = _scenario_venv(configs, len(built), n)
    try:
        runs = rollout_together(list(built.values()), venv, seeds * len(chosen), record_diagnostics=record_diagnostics,
                                task=task)
    finally:
        venv.close()
    out: dict[str, dict[str, Rollouts]] = {}
    for s, scenario in enumerate(chosen):
        out[scenario.name] = {}
        for label, r in zip(built, runs):
            part = r if len(chosen) == 1 else r.block(s * n, (s + 1) * n)
            part.policy, part.scenario = label, scenario.name
            out[scenario.name][label] = part
    return out


__all__ = [
    "DEFAULT_SEED", "SCENARIOS", "VECTOR_MIN_EPISODES", "Backend", "PolicyOrFactory", "RecordRollouts", "Rollouts",
    "Scenario",
    "as_vector_env",
    "compare", "compare_scenarios", "compare_together", "env_kwargs_of", "episode_seeds",
    "lockstep_backend", "make_env", "rollout", "rollout_together", "run_rollouts",
    "sequential_backend", "vector_backend",
]
