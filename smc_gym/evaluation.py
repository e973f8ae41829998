"""Same-rollout comparison of policies: run them on identical episodes, record
everything, compute metrics, tabulate.

Identical episodes: every policy of a comparison runs on the same task and
scenario with the same reset seeds ``seed, seed + 1, ...`` (default base
:data:`DEFAULT_SEED` = 1000). The env draws an episode's initial state, its
true plant parameters and its disturbance realisation from three independent
streams of the reset seed (:func:`smc_gym.env.episode_streams`), so for a seed
all three are the same for every policy, whatever it does.

A policy is anything with the Stable-Baselines3 ``predict`` contract
(``smc_gym.controllers``, SB3 models, the PPO adapter). Where it also has
``predict_with_diagnostics`` (the sliding-mode family), its diagnostics
(``S1``, ``S2``, ``z``, ``u_eq``, ``K``, ...) are recorded at every step.

Rollout backends (``backend=`` of :func:`run_rollouts`) are small functions
``(policy, envs, seeds, options, record_diagnostics) -> Rollouts``:
:func:`vector_backend` (the default from :data:`VECTOR_MIN_EPISODES` episodes
on) runs them as the rows of one native numpy vector env
(:class:`smc_gym.vector_env.CartPoleVectorEnv`), :func:`lockstep_backend` (the
default for fewer) steps all the episodes' single envs together; both call the
policy once per step on the stacked observations and give the same numbers.
:func:`sequential_backend` is the plain one-env loop (reference for tests).

Example::

    from smc_gym.controllers import BASELINES
    from smc_gym.evaluation import compare, summarise
    rollouts = compare({"asmc": BASELINES["asmc"], "lqr": BASELINES["lqr"]},
                       task="square", scenario="nominal", n_episodes=5)
    rows = summarise(rollouts)
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .env import CartPoleEnv
from .io import atomic_write, atomic_write_text
from .metrics import DERIVED, METRICS, aggregate, episode_metrics
from .scenarios import SCENARIOS, scenario_kwargs
from .tasks import TASKS

DEFAULT_SEED = 1000
"""Base reset seed of the harness (``CONTRACTS.md``): episodes use ``1000, 1001, ...``."""


class Policy(Protocol):
    """The Stable-Baselines3 ``predict`` contract."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


PolicyOrFactory = Any  # a Policy, or a callable env -> Policy (the BASELINES entries)


# --------------------------------------------------------------------- record


@dataclass
class Rollouts:
    """Recorded episodes of one policy on one task and scenario.

    ``n`` episodes, ``T`` = the task's number of control steps. State-like
    arrays have ``T + 1`` rows per episode (row ``k`` at time ``t_k = k dt``,
    row 0 the initial state); step-like arrays have ``T`` rows (row ``k`` the
    step from ``t_k`` to ``t_{k+1}``). An episode of ``length[i] = L`` steps has
    valid state rows ``0..L`` and step rows ``0..L-1``; later rows are NaN (an
    env that terminated stays done).

    Attributes:
        policy: the policy's label.
        task, scenario: names (``scenario`` may be ``"custom"``).
        dt: control period, s.
        seeds: ``(n,)`` reset seeds.
        time: ``(T + 1,)`` sample times, s.
        state: ``(n, T + 1, 4)`` true state ``[theta, theta_dot, x, x_dot]`` (rad, rad/s, m, m/s).
        observation: ``(n, T + 1, 4)`` observation ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``.
        reference: ``(n, T + 1, 2)`` ``(x_d, x_dot_d)`` (m, m/s).
        action: ``(n, T)`` the action the policy returned (before the env's clipping to [-1, 1]).
        force: ``(n, T)`` force applied, N.
        reward: ``(n, T)`` reward of the step.
        disturbance: ``(n, T)`` ``d(t_k)`` at the step's start, m/s^2.
        length: ``(n,)`` steps taken.
        terminated: ``(n,)`` True if the episode ended by a failure.
        failure: ``(n,)`` failure name, ``""`` if none.
        params: ``(n, 3)`` the true plant's ``(m_p, m_c, L)`` (kg, kg, m).
        diagnostics: name -> ``(n, T)``, the controller's diagnostics at each step's observation.
        policy_state: ``(n, T)`` the policy's per-env scalar state after each step (the
            adaptive gain ``K_hat``), or ``None`` for a stateless policy.
    """

    policy: str
    task: str
    scenario: str
    dt: float
    seeds: np.ndarray
    time: np.ndarray
    state: np.ndarray
    observation: np.ndarray
    reference: np.ndarray
    action: np.ndarray
    force: np.ndarray
    reward: np.ndarray
    disturbance: np.ndarray
    length: np.ndarray
    terminated: np.ndarray
    failure: np.ndarray
    params: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    policy_state: np.ndarray | None = None

    _ARRAYS = ("seeds", "time", "state", "observation", "reference", "action", "force", "reward",
               "disturbance", "length", "terminated", "failure", "params")

    @property
    def n_episodes(self) -> int:
        return int(len(self.seeds))

    @property
    def error(self) -> np.ndarray:
        """``(n, T + 1)`` cart error ``x - x_d``, m."""
        return self.state[..., 2] - self.reference[..., 0]

    def metrics(self) -> dict[str, np.ndarray]:
        """Per-episode metrics (:func:`smc_gym.metrics.episode_metrics`)."""
        return episode_metrics(self)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save to a compressed ``.npz`` file, atomically (reload with :meth:`load`)."""
        arrays: dict[str, np.ndarray] = {name: getattr(self, name) for name in self._ARRAYS}
        arrays["meta"] = np.array([self.policy, self.task, self.scenario])
        arrays["dt"] = np.array(self.dt)
        for key, value in self.diagnostics.items():
            arrays[f"diag_{key}"] = value
        if self.policy_state is not None:
            arrays["policy_state"] = self.policy_state
        return atomic_write(path, lambda f: np.savez_compressed(f, **arrays), binary=True)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Rollouts:
        """Load a file written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            policy, task, scenario = (str(s) for s in data["meta"])
            kwargs = {name: data[name] for name in cls._ARRAYS}
            diagnostics = {k[len("diag_"):]: data[k] for k in data.files if k.startswith("diag_")}
            policy_state = data["policy_state"] if "policy_state" in data.files else None
            return cls(policy=policy, task=task, scenario=scenario, dt=float(data["dt"]),
                       diagnostics=diagnostics, policy_state=policy_state, **kwargs)

    def select(self, indices: Sequence[int]) -> Rollouts:
        """A record of the chosen episodes only (copies)."""
        idx = np.asarray(indices, dtype=np.int64)
        kwargs = {name: getattr(self, name)[idx].copy() for name in self._ARRAYS if name != "time"}
        return Rollouts(policy=self.policy, task=self.task, scenario=self.scenario, dt=self.dt, time=self.time.copy(),
                        diagnostics={k: v[idx].copy() for k, v in self.diagnostics.items()},
                        policy_state=None if self.policy_state is None else self.policy_state[idx].copy(), **kwargs)

    @classmethod
    def concatenate(cls, parts: Sequence[Rollouts]) -> Rollouts:
        """Episodes of several records of the same policy, task and scenario, in order."""
        first = parts[0]
        kwargs = {name: np.concatenate([getattr(p, name) for p in parts]) for name in cls._ARRAYS if name != "time"}
        keys = set(first.diagnostics)
        if any(set(p.diagnostics) != keys for p in parts):
            raise ValueError("parts have different diagnostics keys")
        diagnostics = {k: np.concatenate([p.diagnostics[k] for p in parts]) for k in first.diagnostics}
        states = [p.policy_state for p in parts]
        policy_state = None if any(s is None for s in states) else np.concatenate(states)  # type: ignore[arg-type]
        return cls(policy=first.policy, task=first.task, scenario=first.scenario, dt=first.dt, time=first.time,
                   diagnostics=diagnostics, policy_state=policy_state, **kwargs)


# ------------------------------------------------------------------- backends


def _empty(n: int, steps: int, dt: float, policy: str, task: str, scenario: str, seeds: Sequence[int]) -> Rollouts:
    nan = math.nan
    return Rollouts(
        policy=policy, task=task, scenario=scenario, dt=dt, seeds=np.asarray(seeds, dtype=np.int64),
        time=np.arange(steps + 1) * dt,
        state=np.full((n, steps + 1, 4), nan), observation=np.full((n, steps + 1, 4), nan, dtype=np.float32),
        reference=np.full((n, steps + 1, 2), nan), action=np.full((n, steps), nan), force=np.full((n, steps), nan),
        reward=np.full((n, steps), nan), disturbance=np.full((n, steps), nan),
        length=np.zeros(n, dtype=np.int64), terminated=np.zeros(n, dtype=bool),
        failure=np.full(n, "", dtype="<U16"), params=np.full((n, 3), nan),
    )


def _record_reset(r: Rollouts, i: int, env: CartPoleEnv, obs: np.ndarray, info: dict[str, Any]) -> None:
    r.observation[i, 0] = obs
    r.state[i, 0] = info["state"]
    r.reference[i, 0] = info["reference"]
    p = env.params
    r.params[i] = (p.m_p, p.m_c, p.L)


def _record_step(r: Rollouts, i: int, k: int, obs: np.ndarray, reward: float, info: dict[str, Any]) -> None:
    r.observation[i, k + 1] = obs
    r.state[i, k + 1] = info["state"]
    r.reference[i, k + 1] = info["reference"]
    r.force[i, k] = info["force"]
    r.reward[i, k] = reward
    r.disturbance[i, k] = info["disturbance"]


def _label(policy: Any) -> str:
    return str(getattr(policy, "name", type(policy).__name__))


def _check_envs(envs: Sequence[CartPoleEnv], seeds: Sequence[int]) -> None:
    if len(envs) != len(seeds) or len(envs) == 0:
        raise ValueError(f"envs and seeds must be non-empty and of equal length, got {len(envs)} and {len(seeds)}")
    steps = {env.max_steps for env in envs}
    dts = {env.dt for env in envs}
    if len(steps) != 1 or len(dts) != 1:
        raise ValueError(f"envs must share dt and horizon, got dt {sorted(dts)} and steps {sorted(steps)}")


def _act(policy: Policy, obs: np.ndarray, policy_state: Any, episode_start: np.ndarray, with_diag: bool,
         r: Rollouts, active: np.ndarray, k: int) -> tuple[np.ndarray, Any]:
    """One batched policy call of a lockstep rollout at step ``k``: the
    ``(n, 1)`` action and the new policy state, with the action, the policy's
    per-env scalar state (``K_hat``) and its diagnostics recorded for the
    ``active`` envs."""
    n, steps = r.action.shape
    if with_diag:
        action, policy_state, diag = policy.predict_with_diagnostics(  # type: ignore[attr-defined]
            obs, policy_state, episode_start, deterministic=True)
        for key, value in diag.items():
            column = r.diagnostics.get(key)
            if column is None:
                column = r.diagnostics[key] = np.full((n, steps), math.nan)
            column[active, k] = np.asarray(value, dtype=np.float64).reshape(n)[active]
    else:
        action, policy_state = policy.predict(obs, state=policy_state, episode_start=episode_start,
                                              deterministic=True)
    action = np.asarray(action).reshape(n, 1)
    r.action[active, k] = action[active, 0]
    if isinstance(policy_state, np.ndarray) and policy_state.shape == (n,):
        if r.policy_state is None:
            r.policy_state = np.full((n, steps), math.nan)
        r.policy_state[active, k] = policy_state[active]
    return action, policy_state


def lockstep_backend(policy: Policy, envs: Sequence[CartPoleEnv], seeds: Sequence[int],
                     options: dict[str, Any] | None = None, record_diagnostics: bool = True,
                     task: str = "custom", scenario: str = "custom") -> Rollouts:
    """Run one episode per env, all envs stepped in lockstep, the policy called
    once per step on the stacked ``(n, 4)`` observations.

    An env that terminated or truncated stays done: it is not stepped again,
    and the policy sees zeros in its row (its actions are ignored, its later
    record rows stay NaN). ``episode_start`` is True for every env at the first
    call only.

    Args:
        policy: SB3 ``predict`` contract; ``predict_with_diagnostics`` is used when present.
        envs: unwrapped :class:`~smc_gym.env.CartPoleEnv`, one per episode, same dt and horizon.
        seeds: the reset seed of each env.
        options: ``reset`` options for every env (e.g. ``{"state": [...]}``).
        record_diagnostics: record ``predict_with_diagnostics``'s dict when the policy has it.
        task, scenario: labels stored in the result.
    """
    _check_envs(envs, seeds)
    n = len(envs)
    steps = envs[0].max_steps
    r = _empty(n, steps, envs[0].dt, _label(policy), task, scenario, seeds)
    obs = np.zeros((n, 4), dtype=np.float32)
    for i, env in enumerate(envs):
        o, info = env.reset(seed=int(seeds[i]), options=options)
        obs[i] = o
        _record_reset(r, i, env, o, info)
    with_diag = record_diagnostics and hasattr(policy, "predict_with_diagnostics")
    done = np.zeros(n, dtype=bool)
    policy_state: Any = None
    episode_start = np.ones(n, dtype=bool)
    not_start = np.zeros(n, dtype=bool)
    for k in range(steps):
        active = np.flatnonzero(~done)
        if active.size == 0:
            break
        if done.any():
            obs[done] = 0.0
        action, policy_state = _act(policy, obs, policy_state, episode_start, with_diag, r, active, k)
        episode_start = not_start
        for i in active:
            o, reward, terminated, truncated, info = envs[i].step(action[i])
            obs[i] = o
            _record_step(r, i, k, o, reward, info)
            if terminated or truncated:
                done[i] = True
                r.length[i] = k + 1
                r.terminated[i] = terminated
                r.failure[i] = info["failure"] or ""
    return r


def rollout_episode(policy: Policy, env: CartPoleEnv, seed: int, options: dict[str, Any] | None = None,
                    record_diagnostics: bool = True, task: str = "custom", scenario: str = "custom") -> Rollouts:
    """One episode in a plain loop: the policy sees the ``(4,)`` observation
    (the reference path for :func:`lockstep_backend`). Arguments as there."""
    steps = env.max_steps
    r = _empty(1, steps, env.dt, _label(policy), task, scenario, [seed])
    obs, info = env.reset(seed=int(seed), options=options)
    _record_reset(r, 0, env, obs, info)
    with_diag = record_diagnostics and hasattr(policy, "predict_with_diagnostics")
    policy_state: Any = None
    episode_start = np.ones(1, dtype=bool)
    for k in range(steps):
        if with_diag:
            action, policy_state, diag = policy.predict_with_diagnostics(  # type: ignore[attr-defined]
                obs, policy_state, episode_start, deterministic=True)
            for key, value in diag.items():
                column = r.diagnostics.setdefault(key, np.full((1, steps), math.nan))
                column[0, k] = float(np.asarray(value).reshape(-1)[0])
        else:
            action, policy_state = policy.predict(obs, state=policy_state, episode_start=episode_start,
                                                  deterministic=True)
        episode_start = np.zeros(1, dtype=bool)
        r.action[0, k] = float(np.asarray(action).reshape(-1)[0])
        if isinstance(policy_state, np.ndarray) and policy_state.size == 1:
            if r.policy_state is None:
                r.policy_state = np.full((1, steps), math.nan)
            r.policy_state[0, k] = float(policy_state.reshape(-1)[0])
        obs, reward, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32).reshape(1))
        _record_step(r, 0, k, obs, reward, info)
        if terminated or truncated:
            r.length[0] = k + 1
            r.terminated[0] = terminated
            r.failure[0] = info["failure"] or ""
            break
    return r


def sequential_backend(policy: Policy, envs: Sequence[CartPoleEnv], seeds: Sequence[int],
                       options: dict[str, Any] | None = None, record_diagnostics: bool = True,
                       task: str = "custom", scenario: str = "custom") -> Rollouts:
    """The episodes one after the other with :func:`rollout_episode` (same
    signature and result as :func:`lockstep_backend`, slower)."""
    _check_envs(envs, seeds)
    return Rollouts.concatenate([rollout_episode(policy, env, s, options, record_diagnostics, task, scenario)
                                 for env, s in zip(envs, seeds)])


def vector_backend(policy: Policy, envs: Sequence[CartPoleEnv], seeds: Sequence[int],
                   options: dict[str, Any] | None = None, record_diagnostics: bool = True,
                   task: str = "custom", scenario: str = "custom") -> Rollouts:
    """:func:`lockstep_backend` on the native vector env: the episodes are the
    rows of one :class:`~smc_gym.vector_env.CartPoleVectorEnv` (configured as
    ``envs[0]``; all ``envs`` must share its configuration), stepped in numpy
    all at once, the policy called once per step on the stacked observations.
    The same numbers as :func:`lockstep_backend` (an env that ended stays done,
    the policy sees zeros in its row), faster for many seeds. Arguments as there.
    """
    from .vector_env import CartPoleVectorEnv, single_env_config

    _check_envs(envs, seeds)
    config = single_env_config(envs[0])
    if any(single_env_config(env) != config for env in envs[1:]):
        raise ValueError("vector_backend runs envs of one configuration (one vector env); these differ, "
                         "use lockstep_backend")
    n = len(envs)
    steps = envs[0].max_steps
    venv = CartPoleVectorEnv(n, **config)
    r = _empty(n, steps, envs[0].dt, _label(policy), task, scenario, seeds)
    obs, info = venv.reset(seed=[int(s) for s in seeds], options=options)
    r.observation[:, 0] = obs
    r.state[:, 0] = info["state"]
    r.reference[:, 0] = info["reference"]
    r.params[:] = [(p.m_p, p.m_c, p.L) for p in venv.params]
    with_diag = record_diagnostics and hasattr(policy, "predict_with_diagnostics")
    done = np.zeros(n, dtype=bool)
    policy_state: Any = None
    episode_start = np.ones(n, dtype=bool)
    not_start = np.zeros(n, dtype=bool)
    obs = np.array(obs)
    for k in range(steps):
        active = np.flatnonzero(~done)
        if active.size == 0:
            break
        action, policy_state = _act(policy, obs, policy_state, episode_start, with_diag, r, active, k)
        episode_start = not_start
        if done.any():  # ended envs are stepped too (and autoreset), with a harmless action, and ignored
            action = action.copy()
            action[done] = 0.0
        obs, reward, terminated, truncated, info = venv.step(action)
        rows = active if active.size < n else slice(None)  # a slice while every episode runs (cheaper)
        r.observation[rows, k + 1] = obs[rows]
        r.state[rows, k + 1] = info["state"][rows]
        r.reference[rows, k + 1] = info["reference"][rows]
        r.force[rows, k] = info["force"][rows]
        r.reward[rows, k] = reward[rows]
        r.disturbance[rows, k] = info["disturbance"][rows]
        ended = active[(terminated | truncated)[active]]
        if ended.size:
            done[ended] = True
            r.length[ended] = k + 1
            r.terminated[ended] = terminated[ended]
            r.failure[ended] = [name or "" for name in info["failure"][ended]]
        obs = np.array(obs)
        if done.any():
            obs[done] = 0.0  # as lockstep_backend: the policy sees zeros for ended envs
    return r


Backend = Callable[..., Rollouts]

VECTOR_MIN_EPISODES = 16
"""From this many episodes on :func:`run_rollouts` uses :func:`vector_backend`
by default (fewer: :func:`lockstep_backend`, faster there; both give the same
numbers). Measured crossover on a 2-core Xeon: about 14-16 episodes."""


# -------------------------------------------------------------------- running


def episode_seeds(n_episodes: int, seed: int = DEFAULT_SEED) -> list[int]:
    """The reset seeds ``seed, seed + 1, ..., seed + n_episodes - 1``."""
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be an integer >= 1, got {n_episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return list(range(int(seed), int(seed) + int(n_episodes)))


def make_env(task: str, scenario: str = "nominal", **env_kwargs: Any) -> CartPoleEnv:
    """The (unwrapped) env of a task in a scenario; ``env_kwargs`` override the scenario's.

    Raises:
        ValueError: unknown task or scenario (or a bad env argument).
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    return CartPoleEnv(task=task, **{**scenario_kwargs(scenario), **env_kwargs})


def _as_policy(policy: PolicyOrFactory, env: CartPoleEnv) -> Policy:
    if hasattr(policy, "predict"):
        return policy
    if callable(policy):
        built = policy(env)
        if not hasattr(built, "predict"):
            raise ValueError(f"policy factory {policy!r} returned {built!r}, which has no predict()")
        return built
    raise ValueError(f"policy must have predict() or be a callable env -> policy, got {policy!r}")


def run_rollouts(policy: PolicyOrFactory, task: str, scenario: str = "nominal", n_episodes: int = 20,
                 seed: int = DEFAULT_SEED, *, initial_state: Sequence[float] | None = None,
                 env_kwargs: Mapping[str, Any] | None = None, backend: Backend | None = None,
                 record_diagnostics: bool = True, label: str | None = None) -> Rollouts:
    """Roll out one policy on ``n_episodes`` seeded episodes of a task and scenario.

    Args:
        policy: a policy (``predict``) or a factory ``env -> policy`` (built on the first env,
            which carries the nominal parameters, dt and max force).
        task: ``"stabilise"``, ``"track"`` or ``"square"``.
        scenario: a name of :data:`smc_gym.scenarios.SCENARIOS`.
        n_episodes: number of episodes (seeds ``seed .. seed + n_episodes - 1``).
        seed: the base reset seed.
        initial_state: if given, every episode starts there (``[theta, theta_dot, x, x_dot]``)
            instead of its seed's draw (the seed still fixes parameters and disturbance).
        env_kwargs: extra env arguments (override the scenario's).
        backend: :func:`vector_backend`, :func:`lockstep_backend` or :func:`sequential_backend` (or a
            compatible function); ``None``: ``vector_backend`` from :data:`VECTOR_MIN_EPISODES` episodes
            on, else ``lockstep_backend`` (the same numbers either way).
        record_diagnostics: record the controller's diagnostics where it has them.
        label: the policy's name in the result (default: its ``name`` attribute).
    """
    seeds = episode_seeds(n_episodes, seed)
    kwargs = dict(env_kwargs or {})
    envs = [make_env(task, scenario, **kwargs) for _ in seeds]
    built = _as_policy(policy, envs[0])
    options = None if initial_state is None else {"state": list(initial_state)}
    if backend is None:
        backend = vector_backend if len(seeds) >= VECTOR_MIN_EPISODES else lockstep_backend
    r = backend(built, envs, seeds, options, record_diagnostics, task=task, scenario=scenario)
    r.policy = label if label is not None else _label(built)
    return r


def compare(policies: Mapping[str, PolicyOrFactory], task: str, scenario: str = "nominal", n_episodes: int = 20,
            seed: int = DEFAULT_SEED, **kwargs: Any) -> dict[str, Rollouts]:
    """:func:`run_rollouts` of every policy (label -> policy or factory) on the
    same seeds; keyword arguments as there. Returns label -> :class:`Rollouts`."""
    return {label: run_rollouts(p, task, scenario, n_episodes, seed, label=label, **kwargs)
            for label, p in policies.items()}


# -------------------------------------------------------------------- summary

SUMMARY_KEYS = ("policy", "task", "scenario", "episodes", "seed")


def summary_row(rollouts: Rollouts, seed: int | None = None) -> dict[str, Any]:
    """One table row: the labels and :func:`smc_gym.metrics.aggregate` of the episodes' metrics."""
    r = rollouts
    row: dict[str, Any] = {"policy": r.policy, "task": r.task, "scenario": r.scenario,
                           "episodes": r.n_episodes, "seed": int(r.seeds[0]) if seed is None else seed}
    row.update(aggregate(r.metrics()))
    return row


def summarise(rollouts: Mapping[str, Rollouts] | Iterable[Rollouts]) -> list[dict[str, Any]]:
    """:func:`summary_row` of each record."""
    values = rollouts.values() if isinstance(rollouts, Mapping) else rollouts
    return [summary_row(r) for r in values]


def summary_columns() -> list[str]:
    """The CSV columns: labels, then ``<metric>_{mean,std,worst10}`` for every metric."""
    return [*SUMMARY_KEYS, *(f"{m}_{a}" for m in (*METRICS, *DERIVED) for a in ("mean", "std", "worst10"))]


def write_summary_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write the rows to a CSV file atomically (columns :func:`summary_columns`;
    floats with 6 significant digits, ``inf``/``nan`` spelled so)."""
    columns = summary_columns()

    def write(f: Any) -> None:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({c: (f"{row[c]:.6g}" if isinstance(row[c], float) else row[c]) for c in columns})

    return atomic_write(path, write)


def read_summary_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a file of :func:`write_summary_csv` back (numbers as floats/ints)."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key, value in row.items():
            if key in ("episodes", "seed"):
                row[key] = int(value)
            elif key not in SUMMARY_KEYS:
                row[key] = float(value)
    return rows


# The table's columns: metric, number format. The full set is in the CSV.
TABLE_METRICS: tuple[tuple[str, str], ...] = (
    ("success", ".2f"), ("rmse_x", ".3f"), ("rmse_theta", ".4f"), ("max_abs_theta", ".3f"),
    ("settled", ".2f"), ("settling_time_settled", ".1f"), ("control_energy", ".0f"), ("chattering", ".0f"),
    ("return", ".0f"), ("final_K_hat", ".1f"),
)


def _cell(value: float, fmt: str) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return format(value, fmt)


LABEL_KEYS = ("task", "scenario", "policy")


def table_header(metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                 keys: Sequence[str] = LABEL_KEYS) -> list[str]:
    """Column titles: the label columns ``keys``, then each metric's label and unit."""
    titles = []
    for m, _ in metrics:
        info = METRICS[m] if m in METRICS else DERIVED[m]
        titles.append(f"{info.label} [{info.unit}]" if info.unit else info.label)
    return [*keys, *titles]


def table_cells(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                worst: bool = False, keys: Sequence[str] = LABEL_KEYS) -> list[list[str]]:
    """Text cells of the table: the label columns ``keys``, then the mean of
    each metric (``worst=True``: also the worst-10 % mean in parentheses);
    ``-`` where it does not apply."""
    out = []
    for row in rows:
        cells = [str(row[k]) for k in keys]
        for m, fmt in metrics:
            text = _cell(row[f"{m}_mean"], fmt)
            if worst and text != "-":
                text += f" ({_cell(row[f'{m}_worst10'], fmt)})"
            cells.append(text)
        out.append(cells)
    return out


def summary_markdown(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                     worst: bool = True, keys: Sequence[str] = LABEL_KEYS) -> str:
    """A Markdown table of the rows (one line per row, label columns ``keys``):
    mean over the episodes, the worst-10 % mean in parentheses (``worst``)."""
    header = [h.replace("|", "\\|") for h in table_header(metrics, keys)]
    buf = io.StringIO()
    buf.write("| " + " | ".join(header) + " |\n")
    buf.write("|" + "|".join("---" if i < len(keys) else "---:" for i in range(len(header))) + "|\n")
    for cells in table_cells(rows, metrics, worst, keys):
        buf.write("| " + " | ".join(cells) + " |\n")
    return buf.getvalue()


def summary_text(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS) -> str:
    """The table as plain aligned text (means only)."""
    table = [table_header(metrics), *table_cells(rows, metrics)]
    widths = [max(len(r[j]) for r in table) for j in range(len(table[0]))]
    lines = ["  ".join(c.ljust(w) if j < 3 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths)))
             for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n"


def write_summary_markdown(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str],
                           preamble: str = "") -> Path:
    """Write ``preamble`` then :func:`summary_markdown` to ``path`` atomically."""
    return atomic_write_text(path, preamble + summary_markdown(rows))


__all__ = [
    "DEFAULT_SEED", "SCENARIOS", "Rollouts", "compare", "episode_seeds", "lockstep_backend", "make_env",
    "read_summary_csv", "rollout_episode", "run_rollouts", "sequential_backend", "summarise", "summary_columns",
    "summary_markdown", "summary_row", "summary_text", "write_summary_csv", "write_summary_markdown",
]
