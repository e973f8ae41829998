"""Same-rollout comparison of policies: run them on identical episodes and
record what a recorder keeps (:mod:`smc_gym.recorders`): everything
(:class:`~smc_gym.rollouts.Rollouts`) or the episodes' metrics
(:class:`~smc_gym.summaries.EpisodeSummaries`). The tables are in
:mod:`smc_gym.tables`, the metrics in :mod:`smc_gym.metrics`.

Identical episodes: every policy of a comparison runs on the same task and
scenario with the same reset seeds ``seed, seed + 1, ...`` (default base
:data:`DEFAULT_SEED` = 1000). The env draws an episode's initial state, its
true plant parameters, its disturbance realisation and its sensor noise from
independent streams of the reset seed (:func:`smc_gym.env.episode_streams`),
so for a seed they are the same for every policy, whatever it does.

A policy is anything with the Stable-Baselines3 ``predict`` contract
(:class:`smc_gym.controllers.Policy`: the controllers, SB3 models, the trained
agents' adapters). Where it also has ``predict_with_diagnostics`` (the
sliding-mode family) and the recorder wants them, its diagnostics (``S1``,
``S2``, ``z``, ``u_eq``, ``K``, ...) are recorded at every step.

Two ways in:

* :func:`rollout`: one policy over a vector env you made (any Gymnasium
  ``VectorEnv`` of :class:`~smc_gym.env.CartPoleEnv`: ``SyncVectorEnv``, the
  native :class:`~smc_gym.vector_env.CartPoleVectorEnv`, or a single env), one
  episode per env;
* :func:`run_batch`: several policies x env configurations x seeds in one
  native vector env, each policy called once per step for all its envs. The
  comparisons (:func:`compare`, :func:`compare_scenarios`), the baseline
  evaluation's grid (:func:`smc_gym.report.run_grid`) and the robustness cells
  (:func:`smc_gym.robustness.run_cells`) all run through it.

Both run the same loop. Each env's episode depends only on its settings, its
seed and its actions, so an episode is the same whichever vector env ran it and
whatever else ran beside it (tested against one single env per episode), as far
as a policy gives a row the same action in a batch of any size: the controllers
do (numpy, row by row); a trained network's float32 matrix products may round a
row differently in a batch of another size.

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
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import SyncVectorEnv

from .config import check_keywords
from .env import CartPoleEnv
from .recorders import Recorder, RecordRollouts
from .rollouts import CUSTOM, Rollouts
from .scenarios import SCENARIOS, Scenario, as_scenario
from .tasks import FAILURE_NAMES, TASKS
from .validation import did_you_mean

if TYPE_CHECKING:
    from .config import EnvConfig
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


def _failure_names(codes: Any, index: np.ndarray) -> list[str]:
    """The failure names (``""`` for none) of the envs ``index`` from an info's
    integer failure codes (:data:`~smc_gym.tasks.FAILURE_NAMES`)."""
    return [FAILURE_NAMES[code] or "" for code in np.asarray(codes, dtype=np.int64)[index].tolist()]


def _label(policy: Any) -> str:
    return str(getattr(policy, "name", type(policy).__name__))


def _takes_rows(policy_state: Any, n: int) -> bool:
    """Whether a policy state can be cut to some envs' rows and put back: none, or one entry per env."""
    return policy_state is None or (isinstance(policy_state, np.ndarray) and policy_state.shape[:1] == (n,))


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


class _Block:
    """One policy driving a block of consecutive envs of the loop: its running envs and its state.

    The policy sees the running envs' rows only, so an ended episode costs
    nothing (a sweep's failed episodes are a third to two thirds of its
    env-steps); an ended env keeps its last policy state and gets the action 0.
    A state that is not one entry per env (a user's recurrent policy) cannot
    be cut: the policy then gets the whole block, the ended envs' observations
    zero (``uncut``).
    """

    def __init__(self, policy: Policy, envs: slice, with_diagnostics: bool) -> None:
        self.policy, self.envs, self.with_diagnostics = policy, envs, with_diagnostics
        self.n = envs.stop - envs.start
        self.running = np.arange(self.n)  # block indices, updated when an episode ends
        self.state: Any = None
        self.episode_start = np.ones(self.n, dtype=bool)  # True at the first call only
        self.not_start = np.zeros(self.n, dtype=bool)
        self.uncut = False
        self.idle = np.zeros((self.n, 1), dtype=np.float32)  # the action once every episode has ended
        self.compute_ns: list[float] = []  # each call's wall time in ns per env it acted for

    def act(self, k: int, obs: np.ndarray, recorder: Recorder) -> np.ndarray:
        """The block's ``(n, 1)`` action at step ``k`` from the block's observations, handed to the recorder."""
        n, running = self.n, self.running
        if running.size == 0:
            return self.idle
        episode_start, self.episode_start = self.episode_start, self.not_start
        every = running.size == n
        cut = not every and _takes_rows(self.state, n)
        given = self.state
        if cut:
            obs, episode_start = obs[running], episode_start[running]
            given = None if self.state is None else self.state[running]
        diag = None
        started = time.perf_counter_ns()
        if self.with_diagnostics:
            action, new_state, diag = self.policy.predict_with_diagnostics(  # type: ignore[attr-defined]
                obs, given, episode_start, deterministic=True)
        else:
            action, new_state = self.policy.predict(obs, state=given, episode_start=episode_start,
                                                    deterministic=True)
        self.compute_ns.append((time.perf_counter_ns() - started) / obs.shape[0])
        action = np.asarray(action).reshape(obs.shape[0], 1)
        if cut:
            action = _put_rows(action, running, n, 0.0)
            if new_state is not None:
                new_state = _put_rows(new_state, running, n, math.nan, into=self.state)
            if diag is not None:
                diag = {key: _put_rows(np.asarray(value, dtype=np.float64).reshape(-1), running, n, math.nan)
                        for key, value in diag.items()}
        elif not every:
            action = action.copy()
            action[np.setdiff1d(np.arange(n), running)] = 0.0
        self.state = new_state
        self.uncut = self.uncut or (not every and not _takes_rows(new_state, n))
        # The record's policy state is read as the adaptive gain (the tables' final_K_hat); a
        # controller whose memory is something else (the super-twisting integral) says so.
        recorded = new_state if getattr(self.policy, "state_is_gain", True) else None
        recorder.act(k, self.envs, slice(None) if every else running, action, recorded, diag)
        return action


def _loop(policies: Sequence[Policy], venv: gym.vector.VectorEnv, seeds: Sequence[int], recorder: Recorder,
          options: dict[str, Any] | None, diagnostics: bool = True) -> list[np.ndarray]:
    """The loop of :func:`rollout` and :func:`run_batch`: policy ``g`` drives the ``g``-th of
    ``len(policies)`` equal blocks of envs; the recorder gets every env. ``diagnostics``: call
    ``predict_with_diagnostics`` where a policy has it and the recorder wants them.

    Returns each policy's compute: per call, the wall time of its ``predict`` in microseconds per
    env it acted for (:mod:`smc_gym.compute`). A time is not reproducible, so it never enters the
    recorder, whose result is a pure function of the seeds."""
    n_all = venv.num_envs
    n = n_all // len(policies)
    steps, dt = int(_shared(venv, "max_steps")), float(_shared(venv, "dt"))
    recorder.begin(n_all, steps, dt, seeds)
    obs, info = venv.reset(seed=[int(s) for s in seeds], options=options)
    recorder.reset(obs, info, _per_env(venv, "params"))
    obs = np.array(obs)
    blocks = [_Block(p, slice(g * n, (g + 1) * n),
                     diagnostics and recorder.wants_diagnostics and hasattr(p, "predict_with_diagnostics"))
              for g, p in enumerate(policies)]
    done = np.zeros(n_all, dtype=bool)
    active = np.arange(n_all)  # the envs still running, updated when one ends
    # The native vector env stops stepping the ended envs (hold), and steps them again at the end.
    hold, release = getattr(venv, "hold", None), getattr(venv, "release", None)
    for k in range(steps):
        if len(blocks) == 1:
            actions = blocks[0].act(k, obs, recorder)
        else:
            actions = np.concatenate([b.act(k, obs[b.envs], recorder) for b in blocks])
        obs, reward, terminated, truncated, info = venv.step(actions)
        recorder.step(k, active if active.size < n_all else slice(None), obs, reward, info)
        ended = active[(terminated | truncated)[active]]
        if ended.size:
            done[ended] = True
            recorder.end(ended, k, terminated[ended], _failure_names(info["failure"], ended))
            if hold is not None:
                hold(ended)
            for g in np.unique(ended // n).tolist():
                blocks[g].running = np.flatnonzero(~done[blocks[g].envs])
            active = np.flatnonzero(~done)
            if active.size == 0:
                break
        obs = np.array(obs)
        if ended.size or any(b.uncut for b in blocks):
            obs[done] = 0.0  # what a policy that cannot be cut sees of its ended envs
    if release is not None:
        release(np.flatnonzero(done))
    return [np.asarray(b.compute_ns, dtype=np.float64) / 1e3 for b in blocks]


def rollout(policy: Policy, env: Any, seeds: Sequence[int], *, recorder: Recorder | None = None,
            options: dict[str, Any] | None = None, record_diagnostics: bool = True, task: str = CUSTOM,
            scenario: str = CUSTOM) -> Any:
    """Run one episode per env of ``env`` with the reset seeds ``seeds``, the
    policy called once per step on the stacked ``(n, 4)`` observations.

    An env whose episode ended stays done: the policy is called on the other
    envs' rows only and the ended env's action is 0 (a vector env with
    autoreset restarts it, which is ignored). ``episode_start`` is True for
    every env at the first call only.

    Args:
        policy: SB3 ``predict`` contract; ``predict_with_diagnostics`` is used when present
            and the recorder wants diagnostics.
        env: a vector env of :class:`~smc_gym.env.CartPoleEnv` (native or ``SyncVectorEnv``), a
            single env, or a sequence of single envs (run as their ``SyncVectorEnv``); one
            ``dt`` and horizon for all. Not closed here.
        seeds: the reset seed of each env.
        recorder: what keeps the episodes (:class:`~smc_gym.recorders.Recorder`); ``None``: a
            :class:`~smc_gym.recorders.RecordRollouts` with the diagnostics, labelled with the
            policy's ``name``, ``task`` and ``scenario``.
        options: ``reset`` options for every env (e.g. ``{"state": [...]}``).
        record_diagnostics: ``False``: never ask the policy for its diagnostics (a recorder that
            wants them then gets none).
        task, scenario: the default record's labels.

    Returns:
        The recorder's result: by default the :class:`~smc_gym.rollouts.Rollouts`.

    Raises:
        TypeError: ``env`` is not an env (see :func:`as_vector_env`).
        ValueError: as many seeds as envs are needed, and envs of one ``dt`` and horizon.
    """
    check_not_a_class(policy)
    venv = as_vector_env(env)
    if len(seeds) != venv.num_envs:
        raise ValueError(f"seeds must hold one seed per env ({venv.num_envs}), got {len(seeds)}")
    recorder = RecordRollouts(_label(policy), task, scenario) if recorder is None else recorder
    _loop([policy], venv, seeds, recorder, options, record_diagnostics)
    return recorder.result()


# ---------------------------------------------------------- the batched entry


def episode_seeds(n_episodes: int, seed: int = DEFAULT_SEED) -> tuple[int, ...]:
    """The reset seeds ``seed, seed + 1, ..., seed + n_episodes - 1``.

    Raises:
        ValueError: ``n_episodes`` not an integer >= 1, or ``seed`` not an integer >= 0.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be an integer >= 1, got {n_episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return tuple(range(int(seed), int(seed) + int(n_episodes)))


def env_kwargs_of(task: str, scenario: str | Scenario = "nominal", **env_kwargs: Any) -> dict[str, Any]:
    """The ``CartPoleEnv`` keyword arguments of a task in a scenario; ``env_kwargs`` override the scenario's.

    Raises:
        ValueError: unknown task or scenario name. TypeError: ``scenario`` neither a name nor a Scenario,
            or an unknown keyword in ``env_kwargs`` (the message names the nearest one).
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}{did_you_mean(task, TASKS)}")
    check_keywords(env_kwargs, "env_kwargs")
    return {"task": task, **as_scenario(scenario).env_kwargs, **env_kwargs}


def make_env(task: str, scenario: str | Scenario = "nominal", **env_kwargs: Any) -> CartPoleEnv:
    """The (unwrapped) env of a task in a scenario; ``env_kwargs`` override the scenario's.

    Raises:
        ValueError: unknown task or scenario (or a bad env argument).
    """
    return CartPoleEnv(**env_kwargs_of(task, scenario, **env_kwargs))


def check_not_a_class(policy: Any, label: str = "policy") -> None:
    """``TypeError`` for a class passed where a policy or a factory was meant (``LQR`` for
    ``LQR.from_env``), saying what to pass: a class has ``predict`` too, unbound, and would fail
    later with a message about ``predict``'s arguments."""
    if isinstance(policy, type):
        name = policy.__name__
        fix = (f"{name}.from_env (a factory env -> policy, built on the run's env) or an instance "
               f"({name}.from_env(env), {name}(...))") if hasattr(policy, "from_env") else \
            f"an instance ({name}(...)) or a factory env -> policy"
        raise TypeError(f"{label} is the class {name}, not a policy: pass {fix}")


def _as_policy(policy: PolicyOrFactory, env: CartPoleEnv, label: str = "policy") -> Policy:
    check_not_a_class(policy, label)
    if hasattr(policy, "predict"):
        return policy
    if callable(policy):
        built = policy(env)
        if not hasattr(built, "predict"):
            raise ValueError(f"policy factory {policy!r} returned {built!r}, which has no predict()")
        return built
    raise ValueError(f"policy must have predict() or be a callable env -> policy, got {policy!r}")


@dataclass(frozen=True)
class Batch:
    """What :func:`run_batch` ran and its recorder's result.

    Env ``(g * n_configs + c) * n_seeds + i`` ran episode ``i`` (seed ``seeds[i]``) of
    configuration ``c`` for policy ``g`` (the ``g``-th label): each policy drives one block of
    ``n_configs * n_seeds`` consecutive envs, configuration-major.

    Attributes:
        labels: the policies' labels, in block order.
        policies: label -> the policy that ran (a factory's build).
        n_configs, n_seeds: the layout's sizes.
        result: the recorder's result over every env.
        compute_us: label -> the policy's compute per call, in microseconds per env-step (its
            ``predict``'s wall time over the envs it acted for; :mod:`smc_gym.compute`). Measured,
            so not reproducible, unlike ``result``.
    """

    labels: tuple[str, ...]
    policies: dict[str, Any]
    n_configs: int
    n_seeds: int
    result: Any
    compute_us: dict[str, np.ndarray] = field(default_factory=dict)

    def envs(self, label: str, config: int) -> slice:
        """The envs of one policy (by label) on one configuration (by index)."""
        first = (self.labels.index(label) * self.n_configs + config) * self.n_seeds
        return slice(first, first + self.n_seeds)


def run_batch(policies: Mapping[str, PolicyOrFactory], configs: Sequence[EnvConfig], seeds: Sequence[int], *,
              recorder: Recorder | None = None, options: dict[str, Any] | None = None) -> Batch:
    """Every policy on every configuration with every seed, in one native
    :class:`~smc_gym.vector_env.CartPoleVectorEnv` (layout: :class:`Batch`),
    each policy called once per step for all its envs.

    The configurations may differ only in what the envs of one vector env may
    (disturbance, parameter noise, true plant, sensors, actuator: every
    built-in scenario and sweep qualifies). A factory is built once, on an env
    of the first configuration (a controller reads only the nominal model, dt
    and max force, which every configuration of a vector env shares).

    Args:
        policies: label -> policy or factory ``env -> policy``.
        configs: the env configurations (:class:`~smc_gym.config.EnvConfig`).
        seeds: the reset seeds of every policy and configuration.
        recorder: what keeps the episodes (:class:`~smc_gym.recorders.Recorder`); ``None``: a
            :class:`~smc_gym.recorders.RecordRollouts` of every env, with the diagnostics.
        options: ``reset`` options for every env (a per-env array in the layout's env order).

    Raises:
        ValueError: no policy, no configuration or no seed; configurations a vector env cannot mix.
    """
    from .vector_env import CartPoleVectorEnv

    if not policies:
        raise ValueError("policies must hold at least one label -> policy, got none")
    if not configs or not seeds:
        raise ValueError(f"configs and seeds must be non-empty, got {len(configs)} configs and {len(seeds)} seeds")
    env, built = None, {}
    for label, policy in policies.items():
        check_not_a_class(policy, f"policies[{label!r}]")
        if env is None and not hasattr(policy, "predict"):
            env = CartPoleEnv(config=configs[0])  # what a factory is built on
        built[label] = _as_policy(policy, env, f"policies[{label!r}]")  # type: ignore[arg-type]
    recorder = RecordRollouts() if recorder is None else recorder
    seeds = [int(s) for s in seeds]
    venv = CartPoleVectorEnv.from_configs([c for _ in built for c in configs for _ in seeds])
    try:
        compute = _loop(list(built.values()), venv, seeds * (len(configs) * len(built)), recorder, options)
    finally:
        venv.close()
    return Batch(labels=tuple(built), policies=built, n_configs=len(configs), n_seeds=len(seeds),
                 result=recorder.result(), compute_us=dict(zip(built, compute)))


# ------------------------------------------------------------ comparisons


def _scenario_configs(task: str, scenarios: Sequence[str | Scenario], env_kwargs: Mapping[str, Any] | None
                      ) -> tuple[list[Scenario], list[EnvConfig]]:
    """The scenarios, checked, and the env configuration of each (``env_kwargs`` override theirs)."""
    from .config import EnvConfig

    if isinstance(scenarios, (str, Scenario)) or not isinstance(scenarios, Sequence):
        raise TypeError(f"scenarios must be a sequence of scenario names or Scenarios, got {scenarios!r}")
    chosen = [as_scenario(s) for s in scenarios]
    names = [s.name for s in chosen]
    if not chosen or len(set(names)) != len(names):
        raise ValueError(f"scenarios must be at least one scenario, with distinct names, got {names}")
    return chosen, [EnvConfig(**env_kwargs_of(task, s, **dict(env_kwargs or {}))) for s in chosen]


def compare_scenarios(policies: Mapping[str, PolicyOrFactory], task: str, scenarios: Sequence[str | Scenario],
                      n_episodes: int = 20, seed: int = DEFAULT_SEED, *, env_kwargs: Mapping[str, Any] | None = None,
                      initial_state: Sequence[float] | None = None,
                      record_diagnostics: bool = True) -> dict[str, dict[str, Rollouts]]:
    """Every policy in every scenario of a task on the same seeds, in one
    :func:`run_batch`: scenario name -> label -> :class:`Rollouts`.

    Args:
        policies: label -> policy, factory ``env -> policy`` (built on an env of the first
            scenario, which carries the nominal parameters, dt and max force) or policy spec
            (:mod:`smc_gym.policy_spec`: ``"lqr"``, ``"ppo"`` (its training seed 0),
            ``"runs/mysac"``, ``"mypkg.control:make_pd"``, ``"path/to/file.py:make_pd"``).
        task: a task name of :data:`smc_gym.tasks.TASKS`.
        scenarios: names of :data:`smc_gym.scenarios.SCENARIOS` or
            :class:`~smc_gym.scenarios.Scenario` (the user's settings under the user's name,
            which labels the records and so every table).
        n_episodes: episodes per policy and scenario (seeds ``seed .. seed + n_episodes - 1``).
        seed: the base reset seed.
        env_kwargs: extra env arguments (override the scenarios'; the labels stay the scenarios').
        initial_state: if given, every episode starts there (``[theta, theta_dot, x, x_dot]``)
            instead of its seed's draw (the seed still fixes parameters and disturbance).
        record_diagnostics: record the controllers' diagnostics where they have them.

    Raises:
        ValueError: no policy, no scenario, two scenarios of one name, scenarios that
            differ in a setting the envs of one vector env share, an unknown task or scenario.
        TypeError: ``scenarios`` is not a sequence.
    """
    from .policy_spec import as_policy

    policies = {label: as_policy(policy, task) for label, policy in policies.items()}
    seeds = episode_seeds(n_episodes, seed)
    chosen, configs = _scenario_configs(task, scenarios, env_kwargs)
    recorder = RecordRollouts(task=task, diagnostics=record_diagnostics)
    options = None if initial_state is None else {"state": list(initial_state)}
    batch = run_batch(policies, configs, seeds, recorder=recorder, options=options)
    out: dict[str, dict[str, Rollouts]] = {}
    for c, scenario in enumerate(chosen):
        out[scenario.name] = {}
        for label in batch.labels:
            envs = batch.envs(label, c)
            part = recorder.part(envs.start, envs.stop)
            part.policy, part.scenario = label, scenario.name
            out[scenario.name][label] = part
    return out


def compare(policies: Mapping[str, PolicyOrFactory], task: str, scenario: str | Scenario = "nominal",
            n_episodes: int = 20, seed: int = DEFAULT_SEED, **kwargs: Any) -> dict[str, Rollouts]:
    """:func:`compare_scenarios` in one scenario: label -> :class:`Rollouts`; keyword
    arguments (``env_kwargs``, ``initial_state``, ``record_diagnostics``) as there."""
    chosen = as_scenario(scenario)
    return compare_scenarios(policies, task, [chosen], n_episodes, seed, **kwargs)[chosen.name]


__all__ = [
    "DEFAULT_SEED", "SCENARIOS", "Batch", "PolicyOrFactory", "RecordRollouts", "Recorder", "Rollouts", "Scenario",
    "as_vector_env", "check_not_a_class", "compare", "compare_scenarios", "env_kwargs_of", "episode_seeds", "make_env",
    "rollout",
    "run_batch",
]
