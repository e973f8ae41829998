"""Output feedback: observers that estimate the velocities from the measured positions, and the
policy that puts one in front of any full-state controller.

With ``observe="positions"`` the env measures ``y = [theta, x - x_d]`` (with ``obs_noise``). An
:class:`Observer` turns the measurements into an estimate of the full observation
``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``; :class:`OutputFeedback` runs one per env and
hands its estimate to a full-state :class:`~smc_gym.controllers.base.Controller`. The cart's
channel is the *error* ``e3 = x - x_d``, and its estimated derivative is the error's, ``e4``: what
the full-state law reads.

Observers (every one vectorised over envs, its state one row per env, the layout of the full
observation so that the estimate is the state's first four columns):

* :class:`LevantDifferentiator`: Levant's robust exact differentiator (first order), one per
  channel, implicitly discretised (:func:`levant_implicit_step`);
* :class:`HighGainObserver`: a high-gain observer on the nominal linearisation, its velocity
  estimates saturated against peaking;
* :class:`KalmanFilter`: the steady-state Kalman filter on the discretised linearisation (with
  :class:`~smc_gym.controllers.lqr.LQR`: LQG).

Every observer starts an episode at the first measurement with zero velocities. The parameters and
the reasons for them: each class's docstring and ``docs/controllers.md`` ("Output feedback").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from ..dynamics import CartPoleParams
from ..validation import check_number
from .base import clip, compiled_module, env_disturbance_bound, env_sensor_noise, env_settings, times_transpose
from .lqr import linearise

# The measured columns of the full observation [theta, theta_dot, x - x_d, x_dot - x_dot_d].
POSITIONS = (0, 2)
VELOCITIES = (1, 3)
FULL = 4
# C: the measurement y = C e of the full-state error e.
C_POSITIONS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
# How the disturbance d enters the errors' derivatives (both accelerations, smc_gym.dynamics).
E_DISTURBANCE = np.array([[0.0], [1.0], [0.0], [1.0]])
# The linearisation's errors: an acceleration of each channel of its own.
E_EACH = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
# The largest pole rate |theta_dot| (rad/s) the bounds below are taken over: the region of
# attraction's grid ends at 12 rad/s, beyond which no law of the package recovers (smc_gym.robustness).
THETA_DOT_MAX = 12.0


def acceleration_bounds(params: CartPoleParams, max_force: float, D: float,
                        theta_dot_max: float = THETA_DOT_MAX) -> tuple[float, float]:
    """Bounds on ``|theta_ddot|`` (rad/s^2) and ``|x_ddot|`` (m/s^2) of the nominal plant for any
    ``|theta| <= pi/2``, ``|theta_dot| <= theta_dot_max``, ``|u| <= max_force`` and ``|d| <= D``.

    Each term of the equations of motion (``smc_gym.dynamics``) at its own maximum, over the
    smallest denominator ``D0 = (4/3) m_t - m_p`` (``|sin|, |cos| <= 1``, ``|sin cos| <= 1/2``)::

        |theta_ddot| <= (m_t g + m_p L theta_dot_max^2 / 2 + max_force) / (L D0) + D
        |x_ddot|     <= ((4/3) m_p L theta_dot_max^2 + m_p g / 2 + (4/3) max_force) / D0 + D

    (both models: they differ in the sign of the ``theta_dot^2`` term only). The built-in
    references have ``x_ddot_d = 0`` between the square wave's steps, so the second bounds the cart
    error's second derivative too. At the thesis's plant, 50 N and ``D = 0.4``: 94.6 and 56.6.
    """
    p = params
    D0 = (4.0 / 3.0) * p.m_t - p.m_p
    spin = theta_dot_max * theta_dot_max
    theta = (p.m_t * p.g + p.m_p * p.L * spin / 2.0 + max_force) / (p.L * D0) + D
    x = ((4.0 / 3.0) * p.m_p * p.L * spin + p.m_p * p.g / 2.0 + (4.0 / 3.0) * max_force) / D0 + D
    return theta, x


def levant_implicit_step(z0: np.ndarray, z1: np.ndarray, y: np.ndarray, L: Any, dt: float,
                         l1: float = 1.5, l2: float = 1.1) -> tuple[np.ndarray, np.ndarray]:
    """One period of Levant's first-order differentiator, implicitly (backward Euler) discretised::

        z0+ = z0 + dt (-l1 L^(1/2) |s|^(1/2) Sign(s) + z1+),   s = z0+ - y
        z1+ = z1 - dt l2 L Sign(s)

    with ``Sign`` set-valued at 0 (Carvajal-Rubio et al. 2019; Mojallizadeh, Brogliato et al. 2021).
    Its unique solution in closed form: with ``a = z0 + dt z1 - y`` (the error the previous estimate
    predicts), ``|a| <= dt^2 l2 L`` gives ``s = 0`` (``Sign(s) = a / (dt^2 l2 L)``); otherwise
    ``Sign(s) = sign(a)`` and ``r = |s|^(1/2)`` solves ``r^2 + dt l1 L^(1/2) r = |a| - dt^2 l2 L``.

    Args:
        z0, z1: the estimates of the signal and its derivative before the period, arrays of one shape.
        y: the sample at the period's end. L: the bound on ``|y''|`` (broadcast against ``y``).
        dt: the period, s. l1, l2: the differentiator's gains.

    Returns:
        ``(z0, z1)`` after the period: the estimates at ``y``'s time.
    """
    L = np.asarray(L, dtype=np.float64)
    a = z0 + dt * z1 - y
    band = dt * dt * l2 * L
    b = dt * l1 * np.sqrt(L)
    excess = np.maximum(np.abs(a) - band, 0.0)
    r = 2.0 * excess / (b + np.sqrt(b * b + 4.0 * excess))  # the root (-b + sqrt(b^2 + 4c)) / 2, cancellation-free
    sign = np.where(excess > 0.0, np.sign(a), a / band)
    return y + np.sign(a) * r * r, z1 - dt * l2 * L * sign


def levant_explicit_step(z0: np.ndarray, z1: np.ndarray, y: np.ndarray, L: Any, dt: float,
                         l1: float = 1.5, l2: float = 1.1) -> tuple[np.ndarray, np.ndarray]:
    """One period of Levant's first-order differentiator by explicit Euler, the sample ``y`` taken at
    the period's start (Levant 2003's discrete form)::

        z0+ = z0 + dt (-l1 L^(1/2) |z0 - y|^(1/2) sign(z0 - y) + z1),   z1+ = z1 - dt l2 L sign(z0 - y)

    Kept beside :func:`levant_implicit_step` for the comparison of ``docs/controllers.md``: its
    ``z1`` jumps by ``dt l2 L`` at every sample, whatever the signal."""
    L = np.asarray(L, dtype=np.float64)
    e = z0 - y
    sign = np.sign(e)
    return z0 + dt * (-l1 * np.sqrt(L) * np.sqrt(np.abs(e)) * sign + z1), z1 - dt * l2 * L * sign


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(expm(A dt), int_0^dt expm(A s) ds B)``: ``dx/dt = A x + B w`` over ``dt`` with ``w`` held."""
    n, m = A.shape[0], B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    full = scipy.linalg.expm(block * dt)
    return full[:n, :n], full[:n, n:]


class Observer:
    """A batched state estimator from the measured ``y = [theta, x - x_d]``.

    Its state is one float64 row per env whose first four columns are the estimate of the full
    observation ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]`` (so an :class:`OutputFeedback` can
    shift the cart's column by a reference step). A subclass sets ``size`` and implements
    :meth:`update`; it may override :meth:`estimate` (the default: the first four columns).
    """

    size: int = FULL
    name: str = "observer"

    def __init__(self, dt: float) -> None:
        self.dt = check_number("dt", dt, low=0, low_open=True)

    def initial(self, y: np.ndarray) -> np.ndarray:
        """The state at an episode's first measurement ``y`` ``(n, 2)``: the measured positions and
        zero velocities (nothing else is known: the issue's "zero estimate of the velocities")."""
        state = np.zeros((y.shape[0], self.size))
        state[:, POSITIONS] = y
        return state

    def update(self, state: np.ndarray, y: np.ndarray, force: np.ndarray) -> np.ndarray:
        """The state after one control period: ``state`` the previous period's (a new array is
        returned), ``y`` ``(n, 2)`` this period's measurement, ``force`` ``(n,)`` the force (N) the
        controller commanded over the period that just ended."""
        raise NotImplementedError

    def estimate(self, state: np.ndarray) -> np.ndarray:
        """The full-state estimate ``(n, 4)`` that the controller reads."""
        return state[:, :FULL]

    def compiled_advance(self, memory: np.ndarray, y: np.ndarray, last: int, force: int,
                         reference_step: float | None, out: np.ndarray) -> bool:
        """Write into ``out[:, :size]`` what :class:`~smc_gym.controllers.output_feedback.OutputFeedback`
        computes with :meth:`update` (the reference-step shift of ``memory``'s cart estimate, then
        one period), in one compiled call with the same bits, and return True; or return False
        where there is no compiled form (the base class, a subclass that changes :meth:`update`).

        ``memory``: OutputFeedback's checked state, the observer's columns first, the last measured
        cart error at column ``last`` and the last force at column ``force``."""
        return False

    def _own_update(self, cls: type) -> bool:
        # The compiled kernel copies cls.update: a subclass with another update has none.
        return type(self).update is cls.update


class LevantDifferentiator(Observer):
    """Levant's robust exact differentiator (first order, Levant 1998), one per measured channel::

        dz0/dt = -l1 L^(1/2) |z0 - y|^(1/2) sign(z0 - y) + z1,   dz1/dt = -l2 L sign(z0 - y)

    ``z1`` estimates ``dy/dt``: ``theta_dot`` from ``theta``, ``e4`` from the cart error ``e3``.

    **Gains.** ``l1 = 1.5``, ``l2 = 1.1``, Levant's standard choice (Levant 2003). ``L`` bounds
    ``|y''|``: from the nominal plant, the force bound and the disturbance bound
    (:func:`acceleration_bounds`, 94.6 rad/s^2 and 56.6 m/s^2 at the defaults). The exact
    differentiator then converges in finite time for every signal with ``|y''| <= L``; with
    measurement noise of magnitude ``epsilon`` its derivative error is of order
    ``(L epsilon)^(1/2)`` (Levant 1998), and sampled at ``dt`` of order ``L dt``.

    **Discretisation: implicit (backward) Euler** (:func:`levant_implicit_step`), not explicit
    Euler. Explicit Euler (Levant's own discrete form, :func:`levant_explicit_step`) keeps the
    accuracy orders but its ``z1`` jumps by ``dt l2 L`` at every sample, 1.04 rad/s and 0.62 m/s
    here, whatever the signal: a chattering velocity estimate that the full-state law would turn
    into a chattering force. The implicit form has a closed-form solution (no iteration, one square
    root per channel) and no discretisation chattering: in its sliding phase ``z0 = y`` and ``z1``
    is exactly the backward difference ``(y_k - y_{k-1}) / dt``, whose error is at most
    ``dt max|y''| / 2`` (``tests/test_observers.py`` checks both); with noise it keeps the
    differentiator's ``(L epsilon)^(1/2)`` robustness.

    Args:
        L: the bounds on ``|theta_ddot|`` and ``|e3_ddot|``, two positive numbers.
        dt: the control period, s.
        l1, l2: the gains.
    """

    name = "Levant"

    def __init__(self, L: Any, dt: float, l1: float = 1.5, l2: float = 1.1) -> None:
        super().__init__(dt)
        L = np.asarray(L, dtype=np.float64)
        if L.shape != (2,) or not np.all(np.isfinite(L)) or not np.all(L > 0):
            raise ValueError(f"L must be two finite numbers > 0 (the bounds on |theta_ddot| and |e3_ddot|), got {L!r}")
        self.L = L
        self.l1 = check_number("l1", l1, low=0, low_open=True)
        self.l2 = check_number("l2", l2, low=0, low_open=True)

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> LevantDifferentiator:
        """The differentiator for ``env``: its ``dt`` and ``L`` from :func:`acceleration_bounds` of its
        nominal plant, force bound and disturbance bound (``overrides`` win)."""
        settings = env_settings(env)
        if "L" not in overrides:
            D = _finite_bound(env, cls.__name__, "L")
            overrides = {**overrides, "L": acceleration_bounds(settings["params"], settings["max_force"], D)}
        return cls(**{"dt": settings["dt"], **overrides})

    def update(self, state: np.ndarray, y: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One implicit step per channel (the force is not needed: the differentiator knows no model)."""
        z0, z1 = levant_implicit_step(state[:, POSITIONS], state[:, VELOCITIES], y, self.L, self.dt,
                                      self.l1, self.l2)
        out = np.empty_like(state)
        out[:, POSITIONS], out[:, VELOCITIES] = z0, z1
        return out

    def compiled_advance(self, memory: np.ndarray, y: np.ndarray, last: int, force: int,
                         reference_step: float | None, out: np.ndarray) -> bool:
        if not self._own_update(LevantDifferentiator):
            return False
        compiled_module("compiled_observers").levant_advance(
            memory, y, last, reference_step is not None, reference_step or 0.0, self.L, self.dt, self.l1, self.l2, out)
        return True

    def __repr__(self) -> str:
        return f"LevantDifferentiator(L={self.L.tolist()}, l1={self.l1}, l2={self.l2}, dt={self.dt})"


class HighGainObserver(Observer):
    """A high-gain observer (Khalil and Praly 2014) on the nominal linearisation ``(A, B)``::

        d e_hat/dt = A e_hat + B u + H (y - C e_hat),   H: per channel [a1 / eps, a2 / eps^2]

    so each channel's error obeys ``e'' + (a1 / eps) e' + (a2 / eps^2) e = (model error)``: the
    estimate converges at the rate ``1 / eps`` and the model's error is attenuated by ``eps^2``.

    **Parameters.** ``a1 = 2``, ``a2 = 1``: the double pole ``s = -1 / eps`` (critically damped: the
    fastest decay without overshoot of the position estimate). ``eps = 0.05`` s puts it at
    20 rad/s, four times the pendulum loop's ``c1 = 5`` /s and five times the upright pole's
    unstable eigenvalue (4.0 /s): fast against the loop, and no faster, because the observer
    amplifies the measurement noise by ``1 / eps``. Measured with ``asmc``, the sensor-noise
    sweep of ``baselines/robustness.py`` (8 episodes a level, stabilise / square): ``eps`` = 0.01,
    0.02, 0.05 break at 5.66 / 5.66, 11.3 / 11.3 and 22.6 / 16 times the default sensor noise.

    **Peaking.** An initial position error ``e0`` makes the velocity estimate peak at about
    ``e0 / (e eps)`` (``e0 a2 / eps`` times the largest ``t e^(-t/eps)``, ``eps / e``), which a
    full-state law turns into a force spike that can destabilise the loop before the estimate
    converges. Each episode starts at the measured positions (``e0`` is the noise only), but a
    sensor glitch or a large noise peaks all the same, so the velocity estimates the controller
    reads are saturated at ``velocity_bound`` (Khalil's remedy: saturate outside the region the
    state-feedback loop lives in): 12 rad/s (the region of attraction's grid) and 10 m/s (the
    cart's error is lost at 10 m, which a cart at 10 m/s crosses in a second). The observer's own
    state runs unsaturated, so its convergence is untouched.

    **Discretisation.** Exact for the linear system with ``u`` and ``y`` held over each period
    (:func:`zoh`), the sample ``y`` at the period's end: stable for any ``eps``.

    Args:
        A, B: the linearisation (``(4, 4)``, ``(4, 1)``), the full observation's layout.
        dt: the control period, s.
        epsilon: s, the observer's time constant.
        a1, a2: the gains' coefficients (``s^2 + a1 s + a2`` Hurwitz).
        velocity_bound: the saturation of the two velocity estimates (rad/s, m/s).
    """

    name = "HGO"

    def __init__(self, A: Any, B: Any, dt: float, epsilon: float = 0.05, a1: float = 2.0, a2: float = 1.0,
                 velocity_bound: Any = (THETA_DOT_MAX, 10.0)) -> None:
        super().__init__(dt)
        A, B = _check_model(A, B)
        self.epsilon = check_number("epsilon", epsilon, low=0, low_open=True)
        self.a1 = check_number("a1", a1, low=0, low_open=True)
        self.a2 = check_number("a2", a2, low=0, low_open=True)
        bound = np.asarray(velocity_bound, dtype=np.float64)
        if bound.shape != (2,) or not np.all(bound > 0):
            raise ValueError(f"velocity_bound must be two numbers > 0 (rad/s, m/s), got {velocity_bound!r}")
        self.velocity_bound = bound
        H = np.zeros((FULL, 2))
        H[POSITIONS, [0, 1]] = self.a1 / self.epsilon
        H[VELOCITIES, [0, 1]] = self.a2 / self.epsilon ** 2
        self.H = H
        self.Phi, Gamma = zoh(A - H @ C_POSITIONS, np.hstack([B, H]), self.dt)
        self.Gamma_u, self.Gamma_y = Gamma[:, :1], Gamma[:, 1:]

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> HighGainObserver:
        """The observer for ``env``: its ``dt`` and its nominal plant's linearisation."""
        settings = env_settings(env)
        A, B = linearise(settings["params"])
        return cls(**{"A": A, "B": B, "dt": settings["dt"], **overrides})

    def update(self, state: np.ndarray, y: np.ndarray, force: np.ndarray) -> np.ndarray:
        return times_transpose(state, self.Phi) + force[:, None] * self.Gamma_u[:, 0] + times_transpose(y, self.Gamma_y)

    def estimate(self, state: np.ndarray) -> np.ndarray:
        out = state.copy()
        out[:, VELOCITIES] = clip(out[:, VELOCITIES], -self.velocity_bound, self.velocity_bound)
        return out

    def compiled_advance(self, memory: np.ndarray, y: np.ndarray, last: int, force: int,
                         reference_step: float | None, out: np.ndarray) -> bool:
        if not self._own_update(HighGainObserver):
            return False
        compiled_module("compiled_observers").high_gain_advance(
            memory, y, force, last, reference_step is not None, reference_step or 0.0, self.Phi,
            self.Gamma_u[:, 0].copy(), self.Gamma_y, out)
        return True

    def __repr__(self) -> str:
        return f"HighGainObserver(epsilon={self.epsilon}, a1={self.a1}, a2={self.a2}, dt={self.dt})"


class KalmanFilter(Observer):
    """The steady-state Kalman filter on the nominal linearisation, discretised at ``dt``.

    **Model.** ``e_{k+1} = Ad e_k + Bd u_k + G w_k``, ``y_k = C e_k + v_k``: ``Ad, Bd`` the
    zero-order-hold discretisation of ``(A, B)`` (:func:`zoh`), ``G`` that of the disturbance's
    input (``d`` enters both accelerations, ``E = [0, 1, 0, 1]^T``): the disturbance as an
    acceleration held over each period (Bar-Shalom's discrete white-noise acceleration model).

    **Noises.** ``w`` has two parts: the disturbance, one acceleration of both channels with the
    standard deviation ``D``, the env's disturbance bound (a sine of amplitude ``D`` has the RMS
    ``D / sqrt(2)``; taking ``D`` is the safe side), and what the linearisation leaves out (``f1``'s
    nonlinearity, the plant's mismatch), an independent acceleration of each channel with the
    standard deviation ``model_std``. Independent, because the linearisation errs differently in
    the two: with the disturbance's shared input alone the filter reads a pendulum's model error as
    a cart's and the estimate leaves the measurement (measured: every square-wave episode of
    ``lqg`` then falls after the first step of the reference, where LQR's saturated force swings
    the pole to 1 rad). ``v`` has the env's ``obs_noise`` standard deviations of ``theta`` and
    ``x - x_d``, floored at ``noise_floor`` (an exact sensor would make the filter copy the
    measurement and differentiate it, unfiltered).

    **Gain.** ``P`` the prior covariance from :func:`scipy.linalg.solve_discrete_are`
    ``(Ad^T, C^T, Q, R)``, ``Q = D^2 G G^T + model_std^2 G_each G_each^T``,
    ``R = diag(sigma_v^2)``; the gain of the current estimator ``M = P C^T (C P C^T + R)^-1``.
    Each period: predict ``e- = Ad e + Bd u`` with the force the controller commanded, correct
    ``e = e- + M (y - C e-)``. The estimation error obeys ``(I - M C) Ad``, which with
    ``u = -K e_hat`` gives the separation principle: the closed loop's eigenvalues are those of
    ``Ad - Bd K`` and of ``(I - M C) Ad``.

    Args:
        A, B: the linearisation (``(4, 4)``, ``(4, 1)``), the full observation's layout.
        dt: the control period, s.
        D: the disturbance bound, m/s^2.
        measurement_std: the standard deviations of ``theta`` (rad) and ``x - x_d`` (m).
        model_std: rad/s^2 (and m/s^2), the linearisation's error as a random acceleration.
        noise_floor: the smallest measurement standard deviation the design takes.

    Attributes:
        Ad, Bd, G, Q, R: the model.
        P: the prior covariance.
        M: the gain, ``(4, 2)``.
        P_post: ``(I - M C) P``, the covariance after the correction.
    """

    name = "Kalman"

    def __init__(self, A: Any, B: Any, dt: float, D: float = 0.4, measurement_std: Any = (0.0, 0.0),
                 model_std: float = 3.0, noise_floor: float = 1.0e-3) -> None:
        super().__init__(dt)
        A, B = _check_model(A, B)
        self.D = check_number("D", D, low=0)
        self.model_std = check_number("model_std", model_std, low=0)
        self.noise_floor = check_number("noise_floor", noise_floor, low=0, low_open=True)
        std = np.asarray(measurement_std, dtype=np.float64)
        if std.shape != (2,) or not np.all(np.isfinite(std)) or not np.all(std >= 0):
            raise ValueError(f"measurement_std must be two numbers >= 0 (rad, m), got {measurement_std!r}")
        self.measurement_std = std
        self.Ad, self.Bd = zoh(A, B, self.dt)
        _, self.G = zoh(A, E_DISTURBANCE, self.dt)
        _, G_each = zoh(A, E_EACH, self.dt)
        if not (self.D > 0 or self.model_std > 0):
            raise ValueError("D and model_std are both 0: the filter would trust its model entirely; give one > 0")
        self.Q = self.D ** 2 * (self.G @ self.G.T) + self.model_std ** 2 * (G_each @ G_each.T)
        self.R = np.diag(np.maximum(std, self.noise_floor) ** 2)
        C = C_POSITIONS
        self.P = scipy.linalg.solve_discrete_are(self.Ad.T, C.T, self.Q, self.R)
        self.M = self.P @ C.T @ np.linalg.inv(C @ self.P @ C.T + self.R)
        self.P_post = (np.eye(FULL) - self.M @ C) @ self.P

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> KalmanFilter:
        """The filter for ``env``: its ``dt``, nominal linearisation, disturbance bound and
        ``obs_noise`` (``overrides`` win)."""
        settings = env_settings(env)
        A, B = linearise(settings["params"])
        kwargs: dict[str, Any] = {"A": A, "B": B, "dt": settings["dt"]}
        if "D" not in overrides:
            kwargs["D"] = _finite_bound(env, cls.__name__, "D")
        if "measurement_std" not in overrides:
            kwargs["measurement_std"] = np.asarray(env_sensor_noise(env))[list(POSITIONS)]
        return cls(**{**kwargs, **overrides})

    def update(self, state: np.ndarray, y: np.ndarray, force: np.ndarray) -> np.ndarray:
        prior = times_transpose(state, self.Ad) + force[:, None] * self.Bd[:, 0]
        return prior + times_transpose(y - prior[:, POSITIONS], self.M)

    def compiled_advance(self, memory: np.ndarray, y: np.ndarray, last: int, force: int,
                         reference_step: float | None, out: np.ndarray) -> bool:
        if not self._own_update(KalmanFilter):
            return False
        compiled_module("compiled_observers").kalman_advance(
            memory, y, force, last, reference_step is not None, reference_step or 0.0, self.Ad,
            self.Bd[:, 0].copy(), self.M, out)
        return True

    def __repr__(self) -> str:
        return (f"KalmanFilter(D={self.D}, model_std={self.model_std}, measurement_std="
                f"{self.measurement_std.tolist()}, dt={self.dt})")


def _check_model(A: Any, B: Any) -> tuple[np.ndarray, np.ndarray]:
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64).reshape(-1, 1) if np.ndim(B) == 1 else np.asarray(B, dtype=np.float64)
    if A.shape != (FULL, FULL) or B.shape != (FULL, 1) or not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ValueError(f"A and B must be finite of shapes (4, 4) and (4, 1) (the linearisation in the full "
                         f"observation's layout), got shapes {A.shape} and {B.shape}")
    return A, B


def _finite_bound(env: Any, who: str, what: str) -> float:
    """The env's disturbance bound ``D``, or a ``ValueError`` saying how to give one (``what``: the
    argument of ``who`` that is designed against it)."""
    bound = float(env_disturbance_bound(env))
    if not math.isfinite(bound):
        raise ValueError(f"{who}.from_env: the env's disturbance declares no bound (disturbance_bound = {bound}: a "
                         f"plain callable d(t)), and {what} of {who} is designed against |d| <= D; give the bound, "
                         f"disturbance=FunctionDisturbance(d, bound=D), or {what} itself, {who}.from_env(env, "
                         f"{what}=...)")
    return bound
