"""Controllers as policies with Stable-Baselines3's ``predict`` interface.

``policy.predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``
on the env's observation ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``; see :mod:`.base`.
A custom controller subclasses :class:`Controller` and implements its one public
method ``compute_action(obs, memory)`` (``docs/controllers.md`` has an example).

* :class:`DecoupledSMC`, :class:`AdaptiveDecoupledSMC`, :class:`PendulumSMC` (:mod:`.smc`,
  thesis chapters III and II), with ``predict_with_diagnostics``;
* :class:`LQR` (:mod:`.lqr`);
* :func:`load_policy` (any shipped algorithm) and :func:`load_ppo`, trained agents
  (:mod:`.trained`; import torch / SB3 only when called).

``BASELINES`` maps the names used on the command line and in tables to a
factory ``env -> policy`` with the default settings, in table order.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from .base import Controller, ControlStep, DiagnosticController, Policy, env_settings
from .lqr import LQR, linearise
from .smc import AdaptiveDecoupledSMC, DecoupledSMC, PendulumSMC

BASELINES: dict[str, Callable[[Any], Controller]] = {
    "smc": DecoupledSMC.from_env,
    "smc-sign": partial(DecoupledSMC.from_env, switching="sign"),
    "asmc": AdaptiveDecoupledSMC.from_env,
    "asmc-thesis": partial(AdaptiveDecoupledSMC.from_env, adaptation="thesis"),
    "pendulum-smc": PendulumSMC.from_env,
    "lqr": LQR.from_env,
}


def load_ppo(path: Any, *args: Any, **kwargs: Any) -> Any:
    """A trained PPO agent as a policy (see :func:`smc_gym.controllers.ppo.load_ppo`).

    Imports :mod:`smc_gym.controllers.ppo` (and so torch and SB3) only when
    called, so ``import smc_gym.controllers`` stays light.
    """
    from .ppo import load_ppo as _load_ppo

    return _load_ppo(path, *args, **kwargs)


def load_policy(path: Any, *args: Any, **kwargs: Any) -> Any:
    """A trained SB3 agent of any shipped algorithm as a policy (see
    :func:`smc_gym.controllers.trained.load_policy`); torch and SB3 load only when called."""
    from .trained import load_policy as _load_policy

    return _load_policy(path, *args, **kwargs)


__all__ = [
    "BASELINES", "LQR", "AdaptiveDecoupledSMC", "ControlStep", "Controller", "DecoupledSMC", "DiagnosticController",
    "PendulumSMC", "Policy", "env_settings", "linearise", "load_policy", "load_ppo",
]
