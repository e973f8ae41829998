"""The PPO loader under its first name; the code lives in :mod:`smc_gym.controllers.trained`.

``from smc_gym.controllers.ppo import load_ppo, PPOPolicy`` keeps working.
"""

from __future__ import annotations

from .trained import MODEL_FILE, VECNORMALIZE_FILE, PPOPolicy, load_ppo

__all__ = ["MODEL_FILE", "VECNORMALIZE_FILE", "PPOPolicy", "load_ppo"]
