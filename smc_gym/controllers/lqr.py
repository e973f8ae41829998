"""Linear-quadratic regulator on the nominal linearisation about upright.

Linearising the equations of motion (``docs/physics.md``) about ``theta = theta_dot = 0``
(``sin th ~ th``, ``cos th ~ 1``, ``theta_dot^2 ~ 0``; both models agree, as
they differ only in a ``theta_dot^2`` term), with ``D0 = (4/3) m_t - m_p``::

    theta_ddot = (m_t g theta + u) / (L D0)
    x_ddot     = (m_p g theta + (4/3) u) / D0

so in the error coordinates ``e = [theta, theta_dot, x - x_d, x_dot - x_dot_d]``
(exact for the tasks' references: ``x_ddot_d = 0`` except at the square
wave's jumps)::

    de/dt = A e + B u,   A = [[0, 1, 0, 0], [m_t g/(L D0), 0, 0, 0], [0, 0, 0, 1], [m_p g/D0, 0, 0, 0]]
                         B = [0, 1/(L D0), 0, 4/(3 D0)]^T

Both entries of ``B`` are positive in the thesis's convention (``theta > 0``
leaning towards ``-x``): pushing the cart towards ``+x`` tips the pole
further towards ``-x``. The gain ``K = R^-1 B^T P`` comes from
:func:`scipy.linalg.solve_continuous_are` and ``u = -K e``, saturated to
``+-max_force``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from ..dynamics import CartPoleParams
from ..validation import check_number
from .base import STATE_CLIP, Controller, ControlStep, clip

# Bryson-style default weights: errors of about 0.3 rad, 1 rad/s, 0.3 m and
# 1 m/s cost as much as a force of 10 N (a fifth of max_force), which keeps
# the initial forces of the thesis case (theta = -0.5, x = 0.5) near the
# saturation rather than far beyond it.
DEFAULT_Q = np.diag([10.0, 1.0, 10.0, 1.0])
DEFAULT_R = 0.01


def linearise(params: CartPoleParams) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the plant linearised about upright (module docstring), ``B`` of shape (4, 1)."""
    p = params
    D0 = (4.0 / 3.0) * p.m_t - p.m_p
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [p.m_t * p.g / (p.L * D0), 0.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [p.m_p * p.g / D0, 0.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0 / (p.L * D0)], [0.0], [4.0 / (3.0 * D0)]])
    return A, B


def check_weight(Q: Any) -> np.ndarray:
    """``Q`` as a float64 (4, 4) state weight: a finite symmetric positive semi-definite matrix, or 4
    diagonal entries; ``ValueError`` (naming ``Q``) otherwise."""
    try:
        Q = np.asarray(Q, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"Q must be a (4, 4) matrix or 4 diagonal entries, got {Q!r}") from None
    if Q.shape == (4,):
        Q = np.diag(Q)
    if Q.shape != (4, 4) or not np.all(np.isfinite(Q)) or not np.allclose(Q, Q.T) \
            or np.linalg.eigvalsh(Q).min() < -1e-12:
        raise ValueError(f"Q must be a finite symmetric positive semi-definite (4, 4) matrix or 4 "
                         f"non-negative diagonal entries, got {Q!r}")
    return Q


class LQR(Controller):
    """LQR state feedback ``u = -K e`` on the nominal linearisation (module docstring).

    Stateless: ``predict`` returns ``state`` unchanged. No diagnostics.

    Args:
        Q: state weight, a (4, 4) symmetric positive semi-definite matrix or 4
            diagonal entries (default ``diag(10, 1, 10, 1)``).
        R: force weight in 1/N^2, a positive number (default 0.01).
        params: nominal plant parameters (``from_env`` takes the env's nominal ones).
        dt: control period in s (the design is continuous-time; ``dt`` is kept for the contract).
        max_force: N, the force at action 1.
        name: default ``"LQR"``.

    Attributes:
        A, B: the linearisation; ``P``: the Riccati solution; ``K``: gain of shape (4,) in N per unit error.
    """

    name = "LQR"

    def __init__(self, Q: Any = None, R: float = DEFAULT_R, *, params: CartPoleParams | None = None,
                 dt: float = 0.01, max_force: float = 50.0, name: str | None = None) -> None:
        super().__init__(params=params, dt=dt, max_force=max_force, name=name)
        self.Q = check_weight(DEFAULT_Q if Q is None else Q)
        self.R = check_number("R", R, low=0, low_open=True)
        self.A, self.B = linearise(self.params)
        self.P = scipy.linalg.solve_continuous_are(self.A, self.B, self.Q, np.array([[self.R]]))
        self.K = (self.B.T @ self.P / self.R).ravel()

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        """``clip(-K e / max_force, -1, 1)`` on a checked ``(n, 4)`` batch; no memory, no diagnostics."""
        force = -clip(obs, -STATE_CLIP, STATE_CLIP) @ self.K
        return ControlStep(clip(force / self.max_force, -1.0, 1.0))

    def __repr__(self) -> str:
        return f"LQR(name={self.name!r}, K={np.array2string(self.K, precision=3)}, R={self.R})"
