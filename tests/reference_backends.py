"""References for the batched path: the episodes run env by env.

:func:`sequential` is the definition of an evaluation's episodes: one single
:class:`~smc_gym.env.CartPoleEnv` per episode, each run by
:func:`smc_gym.evaluation.rollout` alone. :func:`lockstep` runs them side by side
in Gymnasium's ``SyncVectorEnv`` of single envs. The tests check that
:func:`smc_gym.evaluation.run_batch` (every policy, configuration and seed in one
native vector env) gives their numbers, bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import partial
from typing import Any

from gymnasium.vector import SyncVectorEnv

from smc_gym.env import CartPoleEnv
from smc_gym.evaluation import DEFAULT_SEED, env_kwargs_of, episode_seeds, rollout
from smc_gym.recorders import RecordRollouts
from smc_gym.rollouts import Rollouts
from smc_gym.scenarios import Scenario, as_scenario


def _setup(policy: Any, task: str, scenario: str | Scenario, env_kwargs: Mapping[str, Any] | None,
           initial_state: Sequence[float] | None) -> tuple[dict[str, Any], Any, dict[str, Any] | None]:
    kwargs = env_kwargs_of(task, scenario, **dict(env_kwargs or {}))
    built = policy if hasattr(policy, "predict") else policy(CartPoleEnv(**kwargs))
    return kwargs, built, None if initial_state is None else {"state": list(initial_state)}


def sequential(policy: Any, task: str, scenario: str | Scenario = "nominal", n_episodes: int = 20,
               seed: int = DEFAULT_SEED, *, env_kwargs: Mapping[str, Any] | None = None,
               initial_state: Sequence[float] | None = None, record_diagnostics: bool = True,
               label: str = "policy") -> Rollouts:
    """The episodes one after the other, each in its own single env."""
    kwargs, built, options = _setup(policy, task, scenario, env_kwargs, initial_state)
    name = as_scenario(scenario).name
    return Rollouts.concatenate([
        rollout(built, CartPoleEnv(**kwargs), [s], options=options,
                recorder=RecordRollouts(label, task, name, diagnostics=record_diagnostics))
        for s in episode_seeds(n_episodes, seed)])


def lockstep(policy: Any, task: str, scenario: str | Scenario = "nominal", n_episodes: int = 20,
             seed: int = DEFAULT_SEED, *, env_kwargs: Mapping[str, Any] | None = None,
             initial_state: Sequence[float] | None = None, record_diagnostics: bool = True,
             label: str = "policy") -> Rollouts:
    """The episodes side by side in Gymnasium's ``SyncVectorEnv`` of single envs."""
    kwargs, built, options = _setup(policy, task, scenario, env_kwargs, initial_state)
    venv = SyncVectorEnv([partial(CartPoleEnv, **kwargs)] * n_episodes)
    try:
        return rollout(built, venv, episode_seeds(n_episodes, seed), options=options,
                       recorder=RecordRollouts(label, task, as_scenario(scenario).name,
                                               diagnostics=record_diagnostics))
    finally:
        venv.close()
