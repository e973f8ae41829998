"""The thesis's chapter II case (section II.9): the pendulum alone under adaptive SMC.

The task is ``balance`` (the cart is free: no failure, no part of the
reward); the controller is :class:`~smc_gym.controllers.PendulumSMC` with the
thesis's growing gain ``dK_hat/dt = eta |S g1|`` (II.37) from
``K_hat(0) = 10``, first with ``sign(S g1)`` (II.48, figures II.12-II.17),
then with ``sat(S g1 / phi)`` (II.49, figures II.18-II.24); one episode from
``x(0) = [theta, theta_dot] = [0.5, 0.5]`` (the cart at rest at 0) under
``d = 0.8 sin t``. The thesis gives neither the adaptation rate ``n`` nor the
surface slope nor ``phi``: they are :class:`PendulumSMC`'s defaults
(``eta = 2``, ``c = 5``, ``phi = 0.5``; ``docs/controllers.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .controllers import PendulumSMC
from .disturbances import Sine
from .evaluation import DEFAULT_SEED, compare
from .rollouts import Rollouts
from .scenarios import Scenario

TASK = "balance"
INITIAL_STATE = (0.5, 0.5, 0.0, 0.0)
K_HAT0 = 10.0
SCENARIO = Scenario("thesis-II.9", {"disturbance": Sine(amplitude=0.8)}, "d = 0.8 sin t (thesis II.9)")

# switching -> the run's label (the key of its figures' files).
LABELS: dict[str, str] = {"sign": "pendulum-asmc-sign", "sat": "pendulum-asmc-sat"}


def controller(env: Any, switching: str) -> PendulumSMC:
    """The chapter II adaptive SMC on ``env`` (its dt, force limit, nominal plant)."""
    if switching not in LABELS:
        raise ValueError(f"switching must be one of {tuple(LABELS)} (II.48, II.49), got {switching!r}")
    return PendulumSMC.from_env(env, switching=switching, adaptation="thesis", K_hat0=K_HAT0,
                                name=f"PendulumASMC-thesis-{switching}")


def _factory(switching: str) -> Any:
    return lambda env: controller(env, switching)


def thesis_runs(seed: int = DEFAULT_SEED) -> dict[str, Rollouts]:
    """label -> the one-episode record (with diagnostics) of each switching law,
    sign first. ``seed`` fixes nothing that matters here (the initial state is
    set and the sine has no randomness); it labels the record."""
    return compare({label: _factory(switching) for switching, label in LABELS.items()}, TASK, SCENARIO, 1, seed,
                   initial_state=INITIAL_STATE)


def figure_jobs(thesis: Mapping[tuple[str, str], Rollouts]) -> list[tuple[str, Callable[[], Any]]]:
    """``(file name, make figure)`` of chapter II's figures for the runs of
    :func:`thesis_runs` found in ``thesis`` (``(task, label) -> Rollouts``, as
    :class:`smc_gym.report.GridResult` keeps them): ``thesis_balance_<sign|sat>_<key>.png``."""
    from . import plotting

    jobs: list[tuple[str, Callable[[], Any]]] = []
    for switching, label in LABELS.items():
        r = thesis.get((TASK, label))
        if r is not None:
            # the runs' controllers keep PendulumSMC's default slope c, the phase plane's sliding line
            makers = plotting.chapter2_figure_makers(r, switching, c=PendulumSMC().c)
            jobs += [(f"thesis_{TASK}_{switching}_{key}.png", make) for key, make in makers.items()]
    return jobs


__all__ = ["INITIAL_STATE", "K_HAT0", "LABELS", "SCENARIO", "TASK", "controller", "figure_jobs", "thesis_runs"]
