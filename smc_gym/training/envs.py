"""The training and evaluation envs of a run, and their seeds.

Training env ``i`` is seeded ``seed + i`` (as SB3's ``make_vec_env``);
evaluation env ``i`` is seeded :data:`EVAL_SEED` ``+ i`` before every
evaluation, so every evaluation (and every baseline line of a learning-curve
figure) plays the same episodes. Both seed ranges are disjoint from the
harness's held-out seeds (1000 ..).
"""

from __future__ import annotations

from typing import Any

# Seed of evaluation env 0 (env i gets EVAL_SEED + i); disjoint from training (0..) and the harness (1000..).
EVAL_SEED = 10_000
VEC_CHOICES = ("dummy", "subproc", "native")
# The fastest vectorisation here: the native batched env (the env steps in ~10 us;
# subprocesses cost more in pickling than they save on 2 cores).
DEFAULT_VEC = "native"


class EnvFactory:
    """A picklable ``() -> gym.make(env_id, **env_kwargs)`` (SubprocVecEnv sends it to workers)."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any]) -> None:
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs)

    def __call__(self) -> Any:
        import gymnasium as gym

        import smc_gym  # noqa: F401  (registers the envs in a fresh worker)

        return gym.make(self.env_id, **self.env_kwargs)


def make_train_env(env_id: str, n_envs: int, seed: int, vec: str, env_kwargs: dict[str, Any]) -> Any:
    """``n_envs`` training envs seeded ``seed .. seed + n_envs - 1``, under one ``VecMonitor``.

    The wrapper chain (``VecMonitor`` over the base VecEnv) is the evaluation
    env's too (:func:`make_eval_env`), as SB3's normalisation sync requires.

    Args:
        env_id: registered env id.
        n_envs: number of training envs.
        seed: seed of env 0.
        vec: one of :data:`VEC_CHOICES`.
        env_kwargs: keyword arguments of ``gym.make``.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if vec not in VEC_CHOICES:
        raise ValueError(f"vec must be one of {VEC_CHOICES}, got {vec!r}")
    if vec == "native":
        from smc_gym.sb3_vec_env import SmcSB3VecEnv

        return VecMonitor(SmcSB3VecEnv(env_id, n_envs, seed=seed, env_kwargs=env_kwargs))
    cls = SubprocVecEnv if vec == "subproc" else DummyVecEnv
    env = VecMonitor(cls([EnvFactory(env_id, env_kwargs)] * n_envs))
    env.seed(seed)  # env i: seed + i at its first reset, as make_vec_env does
    return env


def make_eval_env(env_id: str, n_episodes: int, env_kwargs: dict[str, Any]) -> Any:
    """The evaluation envs: ``VecMonitor(DummyVecEnv)`` of single ``gym.make`` envs, one per episode.

    Env ``i`` is seeded ``EVAL_SEED + i``; call ``.seed(EVAL_SEED)`` before each
    evaluation (the training's evaluation callback does) so every evaluation
    plays the same episodes.

    Args:
        env_id: registered env id.
        n_episodes: number of envs = episodes per evaluation.
        env_kwargs: keyword arguments of ``gym.make``.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    env = VecMonitor(DummyVecEnv([EnvFactory(env_id, env_kwargs)] * n_episodes))
    env.seed(EVAL_SEED)
    return env


def evaluation_episode_returns(policy: Any, env_id: str, n_episodes: int, env_kwargs: dict[str, Any]
                               ) -> Any:
    """Returns of ``policy`` on the evaluation callback's episodes.

    Args:
        policy: anything with the SB3 ``predict`` contract on raw observations.
        env_id: registered env id.
        n_episodes: number of episodes (= eval envs, env ``i`` seeded ``EVAL_SEED + i``).
        env_kwargs: the config's ``eval_env_kwargs``.

    Returns:
        float array ``(n_episodes,)`` of undiscounted episode returns, in the order the
        episodes ended (``evaluate_policy``'s order, as in ``evaluations.npz``).
    """
    import numpy as np
    from stable_baselines3.common.evaluation import evaluate_policy

    env = make_eval_env(env_id, n_episodes, env_kwargs)
    env.seed(EVAL_SEED)
    returns, _ = evaluate_policy(policy, env, n_eval_episodes=n_episodes, deterministic=True,
                                 return_episode_rewards=True)
    env.close()
    return np.asarray(returns, dtype=np.float64)
