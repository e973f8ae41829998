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
from typing import Any, Literal, NamedTuple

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


class PlantCoefficients(NamedTuple):
    """The constant coefficients of the equations of motion of one plant
    (floats) or of one plant per env (``(n,)`` arrays), computed once per plant
    by :func:`plant_coefficients` rather than at every RK4 stage.

    Attributes:
        D0: ``(4/3) m_t`` in kg, so that ``D = D0 - m_p cos^2(theta)``.
        m_p: pole mass in kg.
        gravity: ``m_t g / L`` in kg/s^2 (the theta equation divided through by ``L``).
        g: gravitational acceleration in m/s^2.
        centrifugal: ``s_c (4/3) m_p L`` in kg m (see :func:`centrifugal_sign`).
        L: half the pole's length in m.
    """

    D0: Any
    m_p: Any
    gravity: Any
    g: Any
    centrifugal: Any
    L: Any


def plant_coefficients(m_p: Any, m_t: Any, L: Any, g: Any, sign: float) -> PlantCoefficients:
    """The :class:`PlantCoefficients` of a plant (``m_p``, ``m_t`` in kg, ``L``
    in m, ``g`` in m/s^2; floats or ``(n,)`` arrays) and ``sign``, the
    :func:`centrifugal_sign` of the model."""
    return PlantCoefficients((4.0 / 3.0) * m_t, m_p, m_t * g / L, g, sign * (4.0 / 3.0) * m_p * L, L)


def force_terms(u: Any, plant: PlantCoefficients) -> tuple[Any, Any]:
    """``(u / L, (4/3) u)``: how the force ``u`` (N) enters the theta and the x
    equation; constant over a control period (zero-order hold), so computed
    once per period, not at every stage."""
    return u / plant.L, (4.0 / 3.0) * u


def accelerations(theta: Any, theta_dot: Any, u_theta: Any, u_x: Any, d: Any, plant: PlantCoefficients,
                  sin: Callable = math.sin, cos: Callable = math.cos) -> tuple[Any, Any]:
    """``(theta_ddot, x_ddot)`` under the force terms ``(u_theta, u_x)`` of
    :func:`force_terms` and the disturbance ``d``: the equations of motion
    (module docstring), the only place they are written.

    Works on floats or arrays alike (pass ``np.sin``/``np.cos`` for arrays).
    The form is factored for the fewest operations (each is a numpy call on
    arrays), with the shared ``m_p cos`` computed once::

        theta_ddot = [sin (m_t g / L - m_p cos theta_dot^2) + cos u / L] / D + d
        x_ddot     = [sin (s_c (4/3) m_p L theta_dot^2 + g m_p cos) + (4/3) u] / D + d
    """
    D0, m_p, gravity, g, centrifugal, _ = plant
    s = sin(theta)
    c = cos(theta)
    mc = m_p * c
    D = D0 - mc * c
    w2 = theta_dot * theta_dot
    theta_ddot = (s * (gravity - mc * w2) + c * u_theta) / D + d
    x_ddot = (s * (centrifugal * w2 + g * mc) + u_x) / D + d
    return theta_ddot, x_ddot


def derivatives(state: State, u: Any, d: Any, m_p: Any, m_t: Any, L: Any, g: Any,
                sign: float, sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """Time derivative of ``state`` under force ``u`` and disturbance ``d``
    (see :func:`accelerations`)."""
    theta, theta_dot, _, x_dot = state
    plant = plant_coefficients(m_p, m_t, L, g, sign)
    theta_ddot, x_ddot = accelerations(theta, theta_dot, *force_terms(u, plant), d, plant, sin, cos)
    return theta_dot, theta_ddot, x_dot, x_ddot


def stage_disturbances(disturbance: Callable[[Any], Any], t: Any, dt: float) -> tuple[Any, Any, Any]:
    """The disturbance at the RK4 stage times of a step of length ``dt`` from
    ``t``: ``t``, ``t + dt/2`` (shared by stages 2 and 3) and ``t + dt``."""
    return disturbance(t), disturbance(t + 0.5 * dt), disturbance(t + dt)


def rk4_step(state: State, forcing: tuple[Any, Any], disturbances: Any, dt: float, plant: PlantCoefficients,
             sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """One classical Runge-Kutta 4 step of length ``dt``.

    ``forcing`` is :func:`force_terms` of the force, held over the step
    (zero-order hold); ``disturbances`` the three
    :func:`stage_disturbances` (any sequence of three). The stages are spelled
    out on the accelerations alone (the position rates are the velocities),
    which saves the single env a tuple per stage; the arithmetic is the
    textbook RK4 on :func:`derivatives`, rearranged as below.
    """
    u_theta, u_x = forcing
    d0, dm, d1 = disturbances
    h2 = 0.5 * dt
    th, om, x, v = state
    a1, b1 = accelerations(th, om, u_theta, u_x, d0, plant, sin, cos)
    om2 = om + h2 * a1
    a2, b2 = accelerations(th + h2 * om, om2, u_theta, u_x, dm, plant, sin, cos)
    om3 = om + h2 * a2
    a3, b3 = accelerations(th + h2 * om2, om3, u_theta, u_x, dm, plant, sin, cos)
    om4 = om + dt * a3
    a4, b4 = accelerations(th + dt * om3, om4, u_theta, u_x, d1, plant, sin, cos)
    # The textbook combination with the stage velocities substituted
    # (om_k = om + c_k dt a_{k-1}, likewise v_k): the positions advance by
    # dt v + dt^2/6 (b1 + b2 + b3), so the cart's stage velocities, which
    # nothing else needs (the accelerations depend on neither x nor x_dot),
    # are never formed; and 2 a2 + 2 a3 = 2 (a2 + a3). Equal in exact
    # arithmetic, a third fewer operations (each a numpy call on arrays).
    h6 = dt / 6.0
    hh6 = dt * h6
    a23 = a2 + a3
    b23 = b2 + b3
    return (
        th + dt * om + hh6 * (a1 + a23),
        om + h6 * (a1 + 2.0 * a23 + a4),
        x + dt * v + hh6 * (b1 + b23),
        v + h6 * (b1 + 2.0 * b23 + b4),
    )


def advance(state: State, u: Any, t: Any, dt: float, substeps: int, disturbance: Callable[[Any], Any],
            plant: PlantCoefficients, sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """Advance ``state`` by one control period ``dt`` (s) from time ``t`` (s)
    in ``substeps`` RK4 steps, under the force ``u`` (N, held) and
    ``disturbance(t)`` (m/s^2), for the plant of :func:`plant_coefficients`."""
    forcing = force_terms(u, plant)
    if substeps == 1:
        return rk4_step(state, forcing, stage_disturbances(disturbance, t, dt), dt, plant, sin, cos)
    h = dt / substeps
    for k in range(substeps):
        state = rk4_step(state, forcing, stage_disturbances(disturbance, t + k * h, h), h, plant, sin, cos)
    return state


def integrate(state: State, u: Any, t: Any, dt: float, substeps: int,
              disturbance: Callable[[Any], Any], m_p: Any, m_t: Any, L: Any, g: Any,
              sign: float, sin: Callable = math.sin, cos: Callable = math.cos) -> State:
    """:func:`advance` for the plant given by its parameters (``m_p``, ``m_t``
    in kg, ``L`` in m, ``g`` in m/s^2, ``sign`` the :func:`centrifugal_sign`);
    envs compute the coefficients once per plant and call :func:`advance`."""
    return advance(state, u, t, dt, substeps, disturbance, plant_coefficients(m_p, m_t, L, g, sign), sin, cos)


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
