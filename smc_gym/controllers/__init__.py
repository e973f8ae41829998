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
* :class:`OutputFeedback` (:mod:`.output_feedback`): any of them behind an :class:`Observer`
  (:mod:`.observers`: :class:`LevantDifferentiator`, :class:`HighGainObserver`,
  :class:`KalmanFilter`), on the measured positions only;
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
from .observers import HighGainObserver, KalmanFilter, LevantDifferentiator, Observer
from .output_feedback import OutputFeedback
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
    "asmc-levant": partial(OutputFeedback.from_env, controller=AdaptiveDecoupledSMC, observer=LevantDifferentiator,
                           name="ASMC-Levant"),
    "asmc-hgo": partial(OutputFeedback.from_env, controller=AdaptiveDecoupledSMC, observer=HighGainObserver,
                        name="ASMC-HGO"),
    "lqg": partial(OutputFeedback.from_env, controller=LQR, observer=KalmanFilter, name="LQG"),
    "lmpc": LinearMPC.from_env,
    "nmpc": NonlinearMPC.from_env,
}

DEFAULT_BASELINES: tuple[str, ...] = ("smc", "smc-sign", "asmc", "asmc-thesis", "pendulum-smc", "lqr", "sta", "ntsmc",
                                      "asmc-levant", "lqg", "lmpc")
"""The baselines that the evaluation runs when no ``--policies`` is given (``baselines/evaluate.py``,
``smc-gym report``, the learning curves' reference lines), in table order; ``asmc-hgo`` and ``nmpc``
run when named (``nmpc`` needs seconds per episode: docs/evaluation.md, the MPCs' run time)."""

SWEPT_BASELINES: tuple[str, ...] = tuple(name for name in DEFAULT_BASELINES if name != "lmpc")
"""The baselines that ``baselines/robustness.py`` runs when no ``--policies`` is given: the
evaluation's without the linear MPC, whose constrained steps (a batched active-set QP where the
force bound binds, as it does on most of a sweep's hard levels) cost tens of times a sliding-mode
law's; ``--policies lmpc`` runs it."""


__all__ = [
    "BASELINES", "DEFAULT_BASELINES", "LQR", "SWEPT_BASELINES", "AdaptiveDecoupledSMC", "ControlStep", "Controller",
    "DecoupledSMC", "DiagnosticController", "HighGainObserver", "KalmanFilter", "LevantDifferentiator", "LinearMPC",
    "NonlinearMPC", "NonsingularTerminalSMC", "Observer", "OutputFeedback", "PendulumSMC", "Policy",
    "SuperTwistingSMC", "env_settings", "linearise",
]
