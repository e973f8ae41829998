"""Evaluation scenarios as data: a name (usable on the command line) -> the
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
"""

from __future__ import annotations

from typing import Any

SCENARIOS: dict[str, dict[str, Any]] = {
    "nominal": {"disturbance": "sine"},
    "none": {"disturbance": "none"},
    "noise": {"disturbance": "noise"},
    "mismatch": {"disturbance": "sine", "param_noise": 0.2},
}


def scenario_kwargs(name: str) -> dict[str, Any]:
    """A copy of the env keyword arguments of scenario ``name``.

    Raises:
        ValueError: ``name`` is not one of :data:`SCENARIOS`.
    """
    if name not in SCENARIOS:
        raise ValueError(f"scenario must be one of {tuple(SCENARIOS)}, got {name!r}")
    return dict(SCENARIOS[name])
