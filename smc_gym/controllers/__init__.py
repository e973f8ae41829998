"""Controllers as policies with Stable-Baselines3's ``predict`` interface.

``policy.predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``
on the env's observation ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``; see :mod:`.base`.
A custom controller subclasses :class:`Controller` and implements its one public
method ``compute_action(obs, memory)`` (``docs/controllers.md`` has an example).

* :class:`DecoupledSMC`, :class:`AdaptiveDecoupledSMC`, :class:`PendulumSMC` (:mod:`.smc`,
  thesis chapters III and II), with ``predict_with_diagnostics``;
* :class:`SuperTwistingSMC`, :class:`NonsingularTerminalSMC` (:mod:`.hosm`), on the same decoupled
  surfaces, with ``predict_with_diagnostics``;
* :class:`LQR` (:mod:`.lqr`);
* :class:`LinearMPC` (:mod:`.mpc`) and :class:`NonlinearMPC` (:mod:`.nmpc`), the force bound as a
  constraint (the ``mpc`` extra: proxsuite, CasADi);
* :class:`~smc_gym.controllers.trained.TrainedPolicy`, a trained SB3 agent (:mod:`.trained`;
  :func:`smc_gym.checkpoints.load` loads one from its folder).

``BASELINES`` maps the names used on the command line and in tables to a
factory ``env -> policy`` with the default settings, in table order; ``DEFAULT_BASELINES``
names those that the studies run by default.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from .base import Controller, ControlStep, DiagnosticController, Policy, env_settings
from .hosm import NonsingularTerminalSMC, SuperTwistingSMC
from .lqr import LQR, linearise
from .mpc import LinearMPC
from .nmpc import NonlinearMPC
from .smc import AdaptiveDecoupledSMC, DecoupledSMC, PendulumSMC

BASELINES: dict[str, Callable[[Any], Controller]] = {
    "smc": DecoupledSMC.from_env,
    "smc-sign": partial(DecoupledSMC.from_env, switching="sign"),
    "asmc": AdaptiveDecoupledSMC.from_env,
    "asmc-thesis": partial(AdaptiveDecoupledSMC.from_env, adaptation="thesis"),
    "pendulum-smc": PendulumSMC.from_env,
    "lqr": LQR.from_env,
    "sta": SuperTwistingSMC.from_env,
    "ntsmc": NonsingularTerminalSMC.from_env,
    "lmpc": LinearMPC.from_env,
    "nmpc": NonlinearMPC.from_env,
}

DEFAULT_BASELINES: tuple[str, ...] = ("smc", "smc-sign", "asmc", "asmc-thesis", "pendulum-smc", "lqr")
"""The baselines that the studies run when no ``--policies`` is given (``baselines/evaluate.py``,
``baselines/robustness.py``, the learning curves' reference lines), in table order; the others of
``BASELINES`` (``sta``, ``ntsmc``, ``lmpc``, ``nmpc``) run when named."""


__all__ = [
    "BASELINES", "DEFAULT_BASELINES", "LQR", "AdaptiveDecoupledSMC", "ControlStep", "Controller", "DecoupledSMC",
    "DiagnosticController", "LinearMPC", "NonlinearMPC", "NonsingularTerminalSMC", "PendulumSMC", "Policy",
    "SuperTwistingSMC", "env_settings", "linearise",
]
