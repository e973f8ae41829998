"""Evaluation scenarios as data: a name (usable on the command line) and the
keyword arguments it adds to :class:`smc_gym.env.CartPoleEnv`.

============  ===============================================================
name          what changes
============  ===============================================================
``nominal``   the thesis's disturbance ``d(t) = 0.4 sin t`` (the env default)
``none``      no disturbance, ``d = 0``
``noise``     bounded smooth noise (:class:`~smc_gym.disturbances.BoundedNoise`), ``|d| <= 0.4``
``mismatch``  ``m_p``, ``m_c``, ``L`` of the true plant scaled by ``U(0.8, 1.2)``
              at each reset (``param_noise=0.2``), with the sine disturbance
============  ===============================================================

A scenario never changes the task (reference, horizon, initial-state box), so
a seed gives the same initial state in every scenario (the env draws the
initial state, the parameters and the disturbance from separate streams).

A user's own settings are a :class:`Scenario` under a name of their choosing;
the harness and its tables label the runs with that name::

    windy = Scenario("windy", {"disturbance": Sine(amplitude=2.0, frequency=3.0)})
    compare({"asmc": BASELINES["asmc"]}, "track", windy)  # smc_gym.evaluation.compare
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .config import check_keywords


@dataclass(frozen=True)
class Scenario:
    """Env settings under a name.

    Args:
        name: the label of the runs in every record and table (non-empty).
        env_kwargs: keyword arguments of :class:`smc_gym.env.CartPoleEnv` (any but ``task``,
            which a run names separately); copied, not to be changed afterwards.
        description: one line for humans.

    Raises:
        TypeError: ``name`` is not a string, ``env_kwargs`` not a mapping with string keys, or a
            key that is no env keyword (the message names it and the nearest keyword:
            :func:`smc_gym.config.check_keywords`), at once, not when a comparison runs.
        ValueError: ``name`` is empty or ``env_kwargs`` sets ``task``.
    """

    name: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"Scenario name must be a str, got {type(self.name).__name__} {self.name!r}")
        if not self.name:
            raise ValueError("Scenario name must be a non-empty string, got ''")
        if not isinstance(self.env_kwargs, Mapping) or not all(isinstance(k, str) for k in self.env_kwargs):
            raise TypeError(f"Scenario env_kwargs must be a mapping of keyword names to values, "
                            f"got {self.env_kwargs!r}")
        if "task" in self.env_kwargs:
            raise ValueError(f"Scenario env_kwargs must not set task (a run names its task), "
                             f"got task={self.env_kwargs['task']!r}")
        check_keywords(self.env_kwargs, f"Scenario {self.name!r}")
        # A private copy (a plain dict, so that a Scenario pickles into worker processes).
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("nominal", {"disturbance": "sine"}, "the thesis's d(t) = 0.4 sin t"),
    Scenario("none", {"disturbance": "none"}, "no disturbance"),
    Scenario("noise", {"disturbance": "noise"}, "bounded smooth noise, |d| <= 0.4"),
    Scenario("mismatch", {"disturbance": "sine", "param_noise": 0.2},
             "true m_p, m_c, L scaled by U(0.8, 1.2) at each reset, sine disturbance"),
)}


def as_scenario(scenario: str | Scenario) -> Scenario:
    """``scenario`` itself if it is a :class:`Scenario`, else the built-in one of that name.

    Raises:
        TypeError: neither a string nor a :class:`Scenario`.
        ValueError: a name that is not one of :data:`SCENARIOS`.
    """
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, str):
        raise TypeError(f"scenario must be a name of {tuple(SCENARIOS)} or a Scenario, "
                        f"got {type(scenario).__name__} {scenario!r}")
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {tuple(SCENARIOS)} or a Scenario(name, env_kwargs) "
                         f"for other settings, got {scenario!r}")
    return SCENARIOS[scenario]


def scenario_kwargs(scenario: str | Scenario) -> dict[str, Any]:
    """A copy of the env keyword arguments of ``scenario`` (a name or a :class:`Scenario`).

    Raises:
        TypeError, ValueError: as :func:`as_scenario`.
    """
    return dict(as_scenario(scenario).env_kwargs)


__all__ = ["SCENARIOS", "Scenario", "as_scenario", "scenario_kwargs"]
