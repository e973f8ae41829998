"""A trained Stable-Baselines3 PPO model as a policy on raw env observations.

``load_ppo("models/stabilise")`` returns a :class:`PPOPolicy` with the policy
contract of the other controllers (SB3 ``predict``; see ``CONTRACTS.md``): it
takes the env's raw observations, applies the observation normalisation saved
beside the model (``vecnormalize.pkl``, exactly as ``VecNormalize`` does:
``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)``) and calls
``model.predict``. The policy is stateless (PPO with an MLP has no memory):
``state`` passes through unchanged.

This module imports torch and Stable-Baselines3; ``smc_gym.controllers``
reaches it only when ``load_ppo`` is called.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"


class PPOPolicy:
    """A PPO model plus its (optional) observation normalisation.

    Args:
        model: a Stable-Baselines3 ``PPO`` (or any model with ``predict``).
        obs_mean, obs_var: running mean/variance of the observations from
            ``VecNormalize.obs_rms``, shape ``(4,)``; ``None`` for a model trained
            without normalisation.
        clip_obs: ``VecNormalize.clip_obs``, the bound of normalised observations.
        epsilon: ``VecNormalize.epsilon``, added to the variance.
    """

    name = "PPO"

    def __init__(self, model: Any, obs_mean: np.ndarray | None = None, obs_var: np.ndarray | None = None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        if (obs_mean is None) != (obs_var is None):
            raise ValueError("obs_mean and obs_var must be given together (both None: no normalisation)")
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.obs_dim = int(np.prod(model.observation_space.shape))

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the model saw it in training (identity without normalisation)."""
        obs = np.asarray(observation)
        if self.obs_mean is None:
            return obs
        return np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The action for raw observations.

        Args:
            observation: shape ``(4,)`` or ``(n_envs, 4)``, the env's raw observation(s).
            state: passed through unchanged (the policy has no memory).
            episode_start: ignored (no memory to reset); accepted for the contract.
            deterministic: the Gaussian's mean (default) or a sample.

        Returns:
            ``(action, state)``, action float32 of shape ``(1,)`` or ``(n_envs, 1)`` in ``[-1, 1]``.
        """
        obs = np.asarray(observation)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            raise ValueError(f"observation must have shape ({self.obs_dim},) or (n_envs, {self.obs_dim}), "
                             f"got shape {obs.shape}")
        action, _ = self.model.predict(self.normalize(obs), deterministic=deterministic)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0), state

    def __repr__(self) -> str:
        return f"PPOPolicy(normalised={self.obs_mean is not None})"


def load_ppo(path: str | Path, device: str = "cpu") -> PPOPolicy:
    """Load a trained PPO as a policy on raw observations.

    Args:
        path: a training folder (``models/<task>``, holding ``model.zip`` and,
            if trained with normalisation, ``vecnormalize.pkl``) or the ``.zip``
            itself (its folder is searched for ``vecnormalize.pkl``).
        device: torch device for the network (``"cpu"``).

    Raises:
        FileNotFoundError: no model at ``path``.
    """
    from stable_baselines3 import PPO

    path = Path(path)
    zip_path = path / MODEL_FILE if path.is_dir() else path
    if not zip_path.is_file():
        raise FileNotFoundError(f"load_ppo: no PPO model at {zip_path} (path must be a folder holding "
                                f"{MODEL_FILE} or the .zip itself)")
    model = PPO.load(zip_path, device=device)
    stats_path = zip_path.parent / VECNORMALIZE_FILE
    if not stats_path.is_file():
        return PPOPolicy(model)
    with stats_path.open("rb") as f:
        vec_normalize = pickle.load(f)  # a VecNormalize without its envs: the statistics only
    if not vec_normalize.norm_obs:
        return PPOPolicy(model)
    rms = vec_normalize.obs_rms
    return PPOPolicy(model, rms.mean, rms.var, clip_obs=vec_normalize.clip_obs, epsilon=vec_normalize.epsilon)
