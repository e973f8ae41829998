"""Cart with an inverted pendulum: parameters, equations of motion, RK4.

The equations are written once and serve two shapes:

* a single state, as Python floats, with ``math.sin``/``math.cos`` (fast for a
  single :class:`gymnasium.Env`: no numpy call per stage);
* a batch of states, as numpy arrays of shape ``(n,)`` per component, with
  ``np.sin``/``np.cos`` (the vector env).

Only arithmetic appears in the equations, so the sine and cosine are the only
thing that changes between the two shapes; they are passed in. Parameters may
also be arrays (one plant per env, as parameter randomisation needs).

State ``s = (theta, theta_dot, x, x_dot)`` in rad, rad/s, m, m/s. ``theta`` is
measured from upright and is positive when the pole leans towards **-x** (the
pole's top is at ``x - 2 L sin(theta)``), the thesis's convention. ``u`` is the
force on the cart in N (``u > 0`` pushes towards +x), ``d`` the disturbance
added to both accelerations, as in the thesis's (III.1) and (III.13).

With ``D(theta) = (4/3) m_t - m_p cos^2(theta)``::

    theta_ddot = [m_t g sin - m_p L sin cos theta_dot^2 + cos u] / (L D) + d
    x_ddot     = [s_c (4/3) m_p L theta_dot^2 sin + m_p g sin cos + (4/3) u] / D + d

where ``s_c = -1`` for ``model="lagrangian"`` (derived from the Lagrangian of a
cart and a uniform rod; conserves energy) and ``s_c = +1`` for
``model="thesis"`` (equation (III.13) as printed). See ``SPEC.md`` section 1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

Model = Literal["lagrangian", "thesis"]
MODELS: tuple[str, ...] = ("lagrangian", "thesis")

# A state is four components, each a float (single env) or an (n,) array (batch).
State = tuple[Any, Any, Any, Any]


@dataclass(frozen=True)
class CartPoleParams:
    """Physical parameters of the cart and pole (SI units).

    Attributes:
        m_p: pole mass in kg (a uniform rod).
        m_c: cart mass in kg.
        L: half the pole's length in m (distance from pivot to the rod's centre).
        g: gravitational acceleration in m/s^2.

    The defaults are the thesis's (section III.3.1). Each must be a finite
    positive number; anything else raises ``ValueError`` naming the field.
    """

    m_p: float = 0.1
    m_c: float = 1.0
    L: float = 0.5
    g: float = 9.81

    def __post_init__(self) -> None:
        for name in ("m_p", "m_c", "L", "g"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ValueError(f"CartPoleParams.{name} must be a positive number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"CartPoleParams.{name} must be a finite positive number, got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def m_t(self) -> float:
        """Total mass ``m_p + m_c`` in kg."""
        return self.m_p + self.m_c

    def scaled(self, m_p: float = 1.0, m_c: float = 1.0, L: float = 1.0) -> CartPoleParams:
        """A copy with ``m_p``, ``m_c`` and ``L`` multiplied by the given factors."""
        return CartPoleParams(m_p=self.m_p * m_p, m_c=self.m_c * m_c, L=self.L * L, g=self.g)


def centrifugal_sign(model: str) -> float:
    """The sign of the ``theta_dot^2`` term of the cart equation for ``model``."""
    if model == "lagrangian":
        return -1.0
    if model == "thesis":
        return 1.0
    raise ValueError(f"model must be one of {MODELS}, got {model!r}")


def pendulum_terms(theta: Any, theta_dot: Any, m_p: Any, m_t: Any, L: Any, g: Any,
                   sin: Callable = math.sin, cos: Callable = math.cos) -> tuple[Any, Any]:
    """``(f1, g1)`` of the thesis's (III.1): ``theta_ddot = f1 + g1 u + d``.

    ``f1 = (m_t g sin - m_p L sin cos theta_dot^2) / (L D)``, ``g1 = cos / (L D)``.
    Both models share them; controllers use them with the nominal parameters.
    """
    s = sin(theta)
    c = cos(theta)
    LD = L * ((4.0 / 3.0) * m_t - m_p * c * c)
    f1 = (m_t * g * s - m_p * L * s * c * theta_dot * theta_dot) / LD
    return f1, c / LD


def accelerations(theta: Any, theta_dot: Any, u: Any, d: Any, m_p: Any, m_t: Any, L: Any, g: Any,
                  sign: float, sin: Callable = math.sin, cos: Callable = math.cos) -> tuple[Any, Any]:
    """``(theta_ddot, x_ddot)`` under force ``u`` and disturbance ``d``: the
    equations of motion (module docstring), the only place they are written.

    ``sign`` is :func:`centrifugal_sign` of the model. Works on floats or
    arrays alike (pass ``np.sin``/``np.cos`` for arrays).
    """
    s = sin(theta)
    c = cos(theta)
    D = (4.0 / 3.0) * m_t - m_p * c * c
    w2 = theta_dot * theta_dot
    theta_ddot = (m_t * g * s - m_p * L * s * c * w2 + c * u) / (L * D) + d
    x_ddot = (sign * (4.0 / 3.0) * m_p * L * w2 * s + m_p * g * s * c + (4.0 / 3.0) * u) / D + d
    return theta_ddot, x_ddot


def derivatives(state: State, u: Any, d: Any, m_p: Any, m_t: Any, L: Any, g: Any,
                sign: float, sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """Time derivative of ``state`` under force ``u`` and disturbance ``d``
    (see :func:`accelerations`)."""
    theta, theta_dot, _, x_dot = state
    theta_ddot, x_ddot = accelerations(theta, theta_dot, u, d, m_p, m_t, L, g, sign, sin, cos)
    return theta_dot, theta_ddot, x_dot, x_ddot


def rk4_step(state: State, u: Any, t: Any, dt: float, disturbance: Callable[[Any], Any],
             m_p: Any, m_t: Any, L: Any, g: Any, sign: float,
             sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """One classical Runge-Kutta 4 step of length ``dt`` from time ``t``.

    ``u`` is held constant over the step (zero-order hold); the disturbance is
    evaluated at the stage times ``t``, ``t + dt/2`` (once, shared by stages 2
    and 3) and ``t + dt``. The stages are spelled out on the accelerations
    alone (the position rates are the velocities), which saves the single env
    a tuple per stage; the arithmetic is the textbook RK4 on :func:`derivatives`.
    """
    h2 = 0.5 * dt
    d0 = disturbance(t)
    dm = disturbance(t + h2)
    d1 = disturbance(t + dt)
    th, om, x, v = state
    a1, b1 = accelerations(th, om, u, d0, m_p, m_t, L, g, sign, sin, cos)
    om2 = om + h2 * a1
    v2 = v + h2 * b1
    a2, b2 = accelerations(th + h2 * om, om2, u, dm, m_p, m_t, L, g, sign, sin, cos)
    om3 = om + h2 * a2
    v3 = v + h2 * b2
    a3, b3 = accelerations(th + h2 * om2, om3, u, dm, m_p, m_t, L, g, sign, sin, cos)
    om4 = om + dt * a3
    v4 = v + dt * b3
    a4, b4 = accelerations(th + dt * om3, om4, u, d1, m_p, m_t, L, g, sign, sin, cos)
    h6 = dt / 6.0
    return (
        th + h6 * (om + 2.0 * om2 + 2.0 * om3 + om4),
        om + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        x + h6 * (v + 2.0 * v2 + 2.0 * v3 + v4),
        v + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
    )


def integrate(state: State, u: Any, t: Any, dt: float, substeps: int,
              disturbance: Callable[[Any], Any], m_p: Any, m_t: Any, L: Any, g: Any,
              sign: float, sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """Advance ``state`` by one control period ``dt`` in ``substeps`` RK4 steps."""
    if substeps == 1:
        return rk4_step(state, u, t, dt, disturbance, m_p, m_t, L, g, sign, sin, cos)
    h = dt / substeps
    for k in range(substeps):
        state = rk4_step(state, u, t + k * h, h, disturbance, m_p, m_t, L, g, sign, sin, cos)
    return state


def energy(state: State, params: CartPoleParams) -> Any:
    """Total mechanical energy in J (``SPEC.md`` section 1), conserved for
    ``model="lagrangian"`` with ``u = 0`` and ``d = 0``::

        E = 1/2 m_t x_dot^2 - m_p L cos(th) x_dot theta_dot
            + (2/3) m_p L^2 theta_dot^2 + m_p g L cos(th)
    """
    theta, theta_dot, _, x_dot = state
    c = np.cos(theta)
    p = params
    return (0.5 * p.m_t * x_dot**2 - p.m_p * p.L * c * x_dot * theta_dot
            + (2.0 / 3.0) * p.m_p * p.L**2 * theta_dot**2 + p.m_p * p.g * p.L * c)
