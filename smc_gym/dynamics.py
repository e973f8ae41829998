"""Cart with an inverted pendulum: parameters, equations of motion, RK4.

The equations are written once, in :func:`accelerations_from_trig`, as plain
float arithmetic on the sine and cosine of the pole's angle, which
:func:`accelerations` computes with ``math.sin``/``math.cos``. The single env
calls them through :func:`advance`; :mod:`smc_gym.kernel` compiles these very
functions with numba for a batch of envs (and for the single env's step), so
there is no second copy of the equations anywhere. Derivation, sign conventions and the
integrator: ``docs/physics.md``.

The equations read the plant as one named structure, :class:`Plant`, which
:meth:`Plant.of` builds from :class:`CartPoleParams` and the model's sign: the
single env, the vector env (a :class:`Plant` whose fields are per-env arrays)
and the kernel all take it from there, so a new physical constant is a field
of both classes and a term of :func:`accelerations_from_trig`, in this file
alone (``docs/adding-a-constant.md`` walks through one).

State ``s = (theta, theta_dot, x, x_dot)`` in rad, rad/s, m, m/s. ``theta`` is
measured from upright and is positive when the pole leans towards **-x** (the
pole's top is at ``x - 2 L sin(theta)``). ``force`` is the force on the cart in
N (``> 0`` pushes towards +x), ``disturbance`` the ``d`` added to both
accelerations. With ``D(theta) = (4/3) m_t - m_p cos^2(theta)``::

    theta_ddot = [m_t g sin - m_p L sin cos theta_dot^2 + cos u] / (L D) + d
    x_ddot     = [s_c (4/3) m_p L theta_dot^2 sin + m_p g sin cos + (4/3) u] / D + d

where ``s_c = -1`` for ``model="lagrangian"`` (derived from the Lagrangian of a
cart and a uniform rod; conserves energy) and ``s_c = +1`` for
``model="thesis"`` (the thesis's equation (III.13) as printed).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .validation import check_number, lookup

# The sign s_c of the cart equation's theta_dot^2 term, by model name.
CENTRIFUGAL_SIGN: dict[str, float] = {"lagrangian": -1.0, "thesis": 1.0}
MODELS: tuple[str, ...] = tuple(CENTRIFUGAL_SIGN)

# A state: four floats (theta, theta_dot, x, x_dot).
State = tuple[float, float, float, float]


@dataclass(frozen=True)
class CartPoleParams:
    """Physical parameters of the cart and pole (SI units).

    Attributes:
        m_p: pole mass in kg (a uniform rod).
        m_c: cart mass in kg.
        L: half the pole's length in m (distance from pivot to the rod's centre).
        g: gravitational acceleration in m/s^2.

    The defaults are the thesis's (section III.3.1). Each must be a finite
    number > 0: another type raises ``TypeError``, another value ``ValueError``,
    naming the field.
    """

    m_p: float = 0.1
    m_c: float = 1.0
    L: float = 0.5
    g: float = 9.81

    def __post_init__(self) -> None:
        for name in ("m_p", "m_c", "L", "g"):
            object.__setattr__(self, name, check_number(f"CartPoleParams.{name}", getattr(self, name),
                                                        low=0.0, low_open=True))

    @property
    def m_t(self) -> float:
        """Total mass ``m_p + m_c`` in kg."""
        return self.m_p + self.m_c

    def scaled(self, m_p: float = 1.0, m_c: float = 1.0, L: float = 1.0) -> CartPoleParams:
        """A copy with ``m_p``, ``m_c`` and ``L`` (:data:`SCALED_FIELDS`) multiplied by the given factors."""
        return dataclasses.replace(self, m_p=self.m_p * m_p, m_c=self.m_c * m_c, L=self.L * L)


SCALED_FIELDS: tuple[str, ...] = ("m_p", "m_c", "L")
"""The fields that ``param_noise`` draws a factor for, in the order of the draw
(:meth:`CartPoleParams.scaled`'s arguments)."""


class Plant(NamedTuple):
    """The plant as the equations read it (SI units): :class:`CartPoleParams`
    with the total mass worked out and the model's sign.

    A tuple, so numba compiles the equations on it as on plain floats (its
    fields are a struct's members). The vector env holds a batch's plants as
    ``np.array(Plant.of(p, sign))``, a column per env with the rows in this
    order (:func:`smc_gym.kernel.plant_at` reads env ``j``'s).

    Attributes:
        m_p: pole mass, kg. m_t: total mass ``m_p + m_c``, kg.
        L: half the pole's length, m. g: m/s^2.
        sign: the cart equation's centrifugal sign, :func:`centrifugal_sign`.
    """

    m_p: Any
    m_t: Any
    L: Any
    g: Any
    sign: Any

    @classmethod
    def of(cls, params: Any, sign: Any) -> Plant:
        """The plant of ``params`` (a :class:`CartPoleParams`, or any object
        whose ``m_p``, ``m_c``, ``L``, ``g`` are arrays, one value per env)
        under the model of centrifugal ``sign``: the one place a plant's
        constants are read from its parameters."""
        return cls(m_p=params.m_p, m_t=params.m_p + params.m_c, L=params.L, g=params.g, sign=sign)


def centrifugal_sign(model: str) -> float:
    """The sign ``s_c`` of the ``theta_dot^2`` term of the cart equation for ``model``."""
    return lookup("model", model, CENTRIFUGAL_SIGN)


def pendulum_terms(theta: Any, theta_dot: Any, m_p: Any, m_t: Any, L: Any, g: Any,
                   sin: Callable = math.sin, cos: Callable = math.cos) -> tuple[Any, Any]:
    """``(f1, g1)`` of the thesis's (III.1): ``theta_ddot = f1 + g1 u + d``.

    ``f1 = (m_t g sin - m_p L sin cos theta_dot^2) / (L D)``, ``g1 = cos / (L D)``:
    the theta equation of :func:`accelerations` split into its force-free part
    and its gain (both models share it). The controllers evaluate it on
    arrays of observations with the nominal parameters (``sin=np.sin``,
    ``cos=np.cos``).
    """
    s = sin(theta)
    c = cos(theta)
    LD = L * ((4.0 / 3.0) * m_t - m_p * c * c)
    f1 = (m_t * g * s - m_p * L * s * c * theta_dot * theta_dot) / LD
    return f1, c / LD


def accelerations(theta: float, theta_dot: float, force: float, disturbance: float,
                  plant: Plant) -> tuple[float, float]:
    """``(theta_ddot, x_ddot)`` in rad/s^2 and m/s^2: the equations of motion
    (module docstring, written out in :func:`accelerations_from_trig`).

    Args:
        theta, theta_dot: the pole's angle (rad) and rate (rad/s).
        force: N on the cart. disturbance: m/s^2, added to both accelerations.
        plant: the :class:`Plant` (masses, length, gravity, the model's sign).
    """
    return accelerations_from_trig(math.sin(theta), math.cos(theta), theta_dot, force, disturbance, plant)


def accelerations_from_trig(sin: float, cos: float, theta_dot: float, force: float, disturbance: float,
                            plant: Plant) -> tuple[float, float]:
    """:func:`accelerations` given ``sin`` and ``cos`` of the pole's angle:
    the only place the equations are written.

    The angle enters the equations only through its sine and cosine, so a
    caller that has them already passes them in rather than computing the same
    libm values again (the same floats, so the same bits): the compiled vector
    kernel (:mod:`smc_gym.kernel`) keeps them from the end of each env's step,
    where the reward needs the cosine, for the first RK4 stage of its next
    step, which saves one of the nine sine or cosine calls of a step.
    """
    m_p, m_t, L, g, sign = plant.m_p, plant.m_t, plant.L, plant.g, plant.sign
    D = (4.0 / 3.0) * m_t - m_p * cos * cos
    spin = theta_dot * theta_dot
    theta_ddot = (m_t * g * sin - m_p * L * sin * cos * spin + cos * force) / (L * D) + disturbance
    x_ddot = (sign * (4.0 / 3.0) * m_p * L * spin * sin + m_p * g * sin * cos + (4.0 / 3.0) * force) / D \
        + disturbance
    return theta_ddot, x_ddot


def derivatives(state: State, force: float, disturbance: float, plant: Plant) -> State:
    """The time derivative ``ds/dt`` of ``state`` (see :func:`accelerations`)."""
    theta, theta_dot, _, x_dot = state
    theta_ddot, x_ddot = accelerations(theta, theta_dot, force, disturbance, plant)
    return theta_dot, theta_ddot, x_dot, x_ddot


def derivatives_from_trig(state: State, sin: float, cos: float, force: float, disturbance: float,
                          plant: Plant) -> State:
    """:func:`derivatives` given ``sin`` and ``cos`` of ``state``'s angle."""
    theta_ddot, x_ddot = accelerations_from_trig(sin, cos, state[1], force, disturbance, plant)
    return state[1], theta_ddot, state[3], x_ddot


def euler_shift(state: State, rate: State, h: float) -> State:
    """``state + h rate``, component by component (written out: numba compiles no generator)."""
    return (state[0] + h * rate[0], state[1] + h * rate[1], state[2] + h * rate[2], state[3] + h * rate[3])


def rk4_step(state: State, force: float, d_start: float, d_mid: float, d_end: float, h: float,
             plant: Plant) -> State:
    """One classical Runge-Kutta 4 step of length ``h`` (s) on :func:`derivatives`.

    ``force`` is held over the step (zero-order hold); ``d_start``, ``d_mid``
    and ``d_end`` are the disturbance at the step's start, middle (stages 2
    and 3) and end (see :func:`stage_times`).
    """
    return rk4_step_from_trig(state, math.sin(state[0]), math.cos(state[0]), force, d_start, d_mid, d_end, h, plant)


def rk4_step_from_trig(state: State, sin: float, cos: float, force: float, d_start: float, d_mid: float,
                       d_end: float, h: float, plant: Plant) -> State:
    """:func:`rk4_step` given ``sin`` and ``cos`` of ``state``'s angle, which
    its first stage needs (see :func:`accelerations_from_trig` for why)."""
    k1 = derivatives_from_trig(state, sin, cos, force, d_start, plant)
    k2 = derivatives(euler_shift(state, k1, 0.5 * h), force, d_mid, plant)
    k3 = derivatives(euler_shift(state, k2, 0.5 * h), force, d_mid, plant)
    k4 = derivatives(euler_shift(state, k3, h), force, d_end, plant)
    return rk4_combine(state, k1, k2, k3, k4, h)


def rk4_combine(state: State, k1: State, k2: State, k3: State, k4: State, h: float) -> State:
    """The end of an RK4 step of length ``h`` from ``state`` with stage rates ``k1`` to ``k4``:
    ``state + h/6 (k1 + 2 k2 + 2 k3 + k4)``, summed left to right."""
    h6 = h / 6.0
    return (state[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            state[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            state[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            state[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]))


def stage_times(t: Any, dt: float, substeps: int) -> list[Any]:
    """The ``3 substeps`` times (s) at which a control period of ``dt`` from
    ``t`` evaluates the disturbance: for each RK4 step ``k`` of length
    ``h = dt / substeps``, its start ``t_k = t + k h``, middle ``t_k + h/2``
    and end ``t_k + h``. ``t`` may be a float or an array (one time per env)."""
    h = dt / substeps
    times = []
    for k in range(substeps):
        start = t + k * h
        times += [start, start + 0.5 * h, start + h]
    return times


def advance(state: State, force: float, disturbances: Sequence[float], dt: float, substeps: int,
            plant: Plant) -> State:
    """Advance ``state`` by one control period ``dt`` (s) in ``substeps`` RK4
    steps under the held ``force`` (N); ``disturbances`` are the ``3 substeps``
    values of ``d`` (m/s^2) at the :func:`stage_times`."""
    h = dt / substeps
    for k in range(substeps):
        state = rk4_step(state, force, disturbances[3 * k], disturbances[3 * k + 1], disturbances[3 * k + 2], h,
                         plant)
    return state


def integrate(state: State, force: float, t: float, dt: float, substeps: int,
              disturbance: Callable[[float], float], plant: Plant) -> State:
    """:func:`advance` from time ``t`` (s) under the function ``disturbance(t)``,
    evaluated at the :func:`stage_times`."""
    return advance(state, force, [disturbance(s) for s in stage_times(t, dt, substeps)], dt, substeps, plant)


def energy(state: Any, params: CartPoleParams) -> Any:
    """Total mechanical energy in J, conserved for ``model="lagrangian"`` with
    ``u = 0`` and ``d = 0`` (``docs/physics.md``)::

        E = 1/2 m_t x_dot^2 - m_p L cos(th) x_dot theta_dot
            + (2/3) m_p L^2 theta_dot^2 + m_p g L cos(th)
    """
    theta, theta_dot, _, x_dot = state
    c = np.cos(theta)
    p = params
    return (0.5 * p.m_t * x_dot**2 - p.m_p * p.L * c * x_dot * theta_dot
            + (2.0 / 3.0) * p.m_p * p.L**2 * theta_dot**2 + p.m_p * p.g * p.L * c)
