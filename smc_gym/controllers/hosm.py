"""Super-twisting and nonsingular terminal sliding modes on the thesis's decoupled surfaces.

Both laws keep the decoupled design of chapter III (:class:`~smc_gym.controllers.smc.DecoupledSMC`):
the cart's error enters through the commanded lean ``z``, and the pendulum is steered onto it::

    S2 = c2 e3 + e4,   z = z_U sat(S2 / phi_z)          (III.26), (III.30)

and they change what the pendulum loop does with its error ``e1 - z``.

Super-twisting (:class:`SuperTwistingSMC`, Levant 1993) on ``S1 = c1 (e1 - z) + e2`` (III.25)::

    u    = u_eq + w / g1,   u_eq = (-c1 e2 - f1) / g1     (III.28)
    w    = -k1 |S1|^(1/2) sign(S1) + v
    dv/dt = -k2 sign(S1)                                   (v: per-env memory)

Nonsingular terminal sliding mode (:class:`NonsingularTerminalSMC`, Feng, Yu and Man 2002) on the
error pair ``(e1 - z, e2)``, the second-order error dynamics of the decoupled design::

    s = (e1 - z) + e2^(p/q) / beta,   p, q odd, 1 < p/q < 2
    u = (-f1 - (beta q / p) e2^(2 - p/q) - k sat(s / phi)) / g1

``x^(p/q)`` with odd ``p, q`` is the real odd power ``sign(x) |x|^(p/q)``. In both, the force sent
to the plant is ``clip(u, -max_force, max_force)``, as for the thesis's laws. ``predict`` runs a
compiled copy of each law (:mod:`smc_gym.controllers.compiled`) that gives :meth:`compute_action`'s
bits; ``predict_with_diagnostics`` runs the numpy law. The gains and their conditions are derived in
each class's docstring and in ``docs/controllers.md``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..dynamics import CartPoleParams, pendulum_terms
from ..validation import check_number
from .base import STATE_CLIP, ControlStep, DiagnosticController, clip, compiled_module, env_disturbance_bound, sat
from .smc import G1_FLOOR, check_cart_surface


def super_twisting(S: np.ndarray, v: np.ndarray, k1: float, dt_k2: float, v_max: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """One control period of the super-twisting algorithm on the sliding variable ``S``: the output
    ``w = -k1 |S|^(1/2) sign(S) + v`` and the integral state after ``dt``,
    ``clip(v - dt k2 sign(S), -v_max, v_max)`` (``dt_k2 = dt * k2``)."""
    sign = np.sign(S)
    w = -k1 * np.sqrt(np.abs(S)) * sign + v
    return w, clip(v - dt_k2 * sign, -v_max, v_max)


def odd_power(x: np.ndarray, r: float) -> np.ndarray:
    """``x^(p/q)`` for odd ``p, q`` (``r = p/q``), the real odd power ``sign(x) |x|^r``."""
    return np.sign(x) * np.power(np.abs(x), r)


def terminal_surface(eps: np.ndarray, rate: np.ndarray, r: float, beta: float) -> np.ndarray:
    """The nonsingular terminal surface ``s = eps + rate^r / beta`` (Feng, Yu and Man 2002)."""
    return eps + odd_power(rate, r) / beta


def terminal_acceleration(rate: np.ndarray, s: np.ndarray, beta_over_r: float, two_minus_r: float, k: float,
                          phi: float) -> np.ndarray:
    """The acceleration the terminal law asks of ``d rate/dt`` beside the cancelled drift:
    ``-(beta / r) rate^(2 - r) - k sat(s / phi)``."""
    return -beta_over_r * odd_power(rate, two_minus_r) - k * sat(s / phi)


class _DecoupledSurfaces(DiagnosticController):
    """The cart's surface ``S2`` and the commanded lean ``z`` (III.26), (III.30), shared by both laws,
    and the disturbance bound their gains are designed against."""

    def __init__(self, c2: float, z_U: float, phi_z: float, D: float, *, params: CartPoleParams | None,
                 dt: float, max_force: float, name: str | None) -> None:
        super().__init__(params=params, dt=dt, max_force=max_force, name=name)
        self.c2, self.z_U, self.phi_z = check_cart_surface(c2, z_U, phi_z)
        self.D = check_number("D", D, low=0)

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> Any:
        """A controller for ``env`` whose gains are designed against the env's disturbance bound
        ``D = env.unwrapped.disturbance_bound`` (unless ``D`` is among ``overrides``).

        Raises:
            ValueError: no ``D`` in ``overrides`` and an env whose disturbance declares no finite
                bound (a plain callable ``d(t)``); the message says how to give one.
        """
        if "D" not in overrides:
            bound = float(env_disturbance_bound(env))
            if not np.isfinite(bound):
                raise ValueError(
                    f"{cls.__name__}.from_env: the env's disturbance declares no bound (disturbance_bound = "
                    f"{bound}: a plain callable d(t)), and the gains of {cls.__name__} are designed against "
                    "|d| <= D; give the bound, disturbance=FunctionDisturbance(d, bound=D), or give it to the "
                    f"controller, {cls.__name__}.from_env(env, D=...)")
            overrides = {**overrides, "D": bound}
        return super().from_env(env, **overrides)

    def _errors(self, obs: np.ndarray) -> tuple[np.ndarray, ...]:
        """``e1, e2, f1, g1, g1_safe, S2, z`` of a checked batch."""
        e1, e2, e3, e4 = clip(obs, -STATE_CLIP, STATE_CLIP).T
        p = self.params
        f1, g1 = pendulum_terms(e1, e2, p.m_p, p.m_t, p.L, p.g, sin=np.sin, cos=np.cos)
        g1_safe = np.where(g1 >= 0.0, np.maximum(g1, G1_FLOOR), np.minimum(g1, -G1_FLOOR))
        S2 = self.c2 * e3 + e4
        z = self.z_U * clip(S2 / self.phi_z, -1.0, 1.0)
        return e1, e2, f1, g1, g1_safe, S2, z

    def _plant_constants(self) -> tuple[float, ...]:
        p = self.params
        return (self.c2, self.z_U, self.phi_z, self.max_force, p.m_p, p.m_t, p.L, p.g, STATE_CLIP, G1_FLOOR)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """:meth:`Controller.predict <smc_gym.controllers.base.Controller.predict>`, on the compiled
        law (numba, loaded at the first call), which gives :meth:`compute_action`'s actions and memory
        bit for bit; a subclass that overrides ``compute_action`` runs its own."""
        if type(self).compute_action is not type(self)._own_law:
            return super().predict(observation, state, episode_start, deterministic)
        step = self._compiled_step()
        action, state, _ = self._run(observation, state, episode_start,
                                     lambda obs, memory: ControlStep(*step(obs, memory)))
        return action, state

    _own_law: Any = None

    def _compiled_step(self) -> Any:
        raise NotImplementedError


class SuperTwistingSMC(_DecoupledSurfaces):
    """Super-twisting control (Levant 1993) on the decoupled surface ``S1`` (module docstring).

    **The loop in S1.** ``S1 = c1 (e1 - z) + e2`` has relative degree 1: with
    ``theta_ddot = f1 + g1 u + d`` and ``u = u_eq + w / g1``::

        dS1/dt = c1 e2 - c1 dz/dt + f1 + g1 u + d = w + delta,   delta = d - c1 dz/dt

    so ``S1`` is the super-twisting system ``dS1/dt = -k1 |S1|^(1/2) sign(S1) + v + delta``,
    ``dv/dt = -k2 sign(S1)``, which reaches ``S1 = dS1/dt = 0`` in finite time when
    ``|d delta / dt| <= L`` and the gains meet a sufficient condition. This class uses the standard
    choice ``k1 = 1.5 sqrt(L)``, ``k2 = 1.1 L`` (Levant's, e.g. for his differentiator, 2003);
    Moreno and Osorio (IEEE TAC 57(4), 2012, "Strict Lyapunov functions for the super-twisting
    algorithm") give a quadratic Lyapunov function in ``(|S1|^(1/2) sign S1, v)`` that proves the
    finite-time convergence and bounds its time for gains meeting their condition.

    **L from the disturbance bound and the plant.** ``delta`` has two parts:

    * ``d(t)``, ``|d| <= D`` (the env's ``disturbance_bound``). A bound on ``d`` alone bounds no
      derivative; for a disturbance whose frequencies lie below ``omega_d``, Bernstein's inequality
      gives ``|dd/dt| <= omega_d D`` (equality for a sine of amplitude ``D`` at ``omega_d``; the
      package's ``BoundedNoise``, ``sum a_k sin(w_k t + p_k)`` with ``sum a_k = D`` and
      ``w_k <= bandwidth``, meets it with ``omega_d = bandwidth``). Default ``omega_d = 5`` rad/s,
      the noise's default bandwidth, above the thesis's ``0.4 sin t``.
    * ``-c1 dz/dt``, the cart loop: inside ``z``'s boundary layer ``dz/dt = (z_U / phi_z) dS2/dt``,
      and ``dS2/dt`` carries the cart's acceleration ``f2 + g2 u``, so its derivative carries
      ``du/dt``: no bound exists before the loop is closed. It is the slow loop (rate about
      ``g z_U / phi_z = 1.85`` /s against ``c1 = 5`` /s, ``DecoupledSMC``'s docstring), and the
      thesis's own ``u_eq`` neglects ``dz/dt``; here it is covered by a design margin ``L_cart``,
      chosen by measurement, not by a proof: on 4 seeded episodes of each task (reset seeds
      1000-1003, ``d = 0.4 sin t``), over the last 5 s, ``L_cart = 5`` leaves the cart in a limit
      cycle of metres (max ``|x - x_d|`` 4.8 m on stabilise), ``20`` still on track (1.9 m), ``30``
      and ``40`` settle every task to the sine's forced response (0.077 m, 0.016 rad); the default
      is 40 rad/s^3, the margin above 30. The force's total variation is then about 29 N/s (the
      thesis's ASMC: about 1).

    Hence ``L = omega_d D + L_cart`` (42 rad/s^3 at ``D = 0.4``: ``k1 = 9.72``, ``k2 = 46.2``).

    **Sampled control.** ``v`` is per-env memory (``predict``'s ``state``, 0 at an episode's start),
    advanced by one explicit Euler step per control period, ``v <- v - dt k2 sign(S1)``, then clipped
    to ``+-v_max`` (anti-windup: ``v`` acts through the force, which saturates at ``max_force``, so
    ``v_max = g1(0) max_force``, the largest ``w`` the force can deliver upright). ``w`` is continuous
    in ``S1``; the switching sits in ``dv/dt``, so the force moves by at most ``dt k2 / g1`` per
    period from ``v`` (0.32 N at the defaults) where a first-order law's jumps by ``2 K``.

    Args:
        c1, c2, z_U, phi_z: the decoupled surfaces, as :class:`~smc_gym.controllers.smc.DecoupledSMC`.
        D: disturbance bound in m/s^2 (``from_env``: the env's ``disturbance_bound``).
        omega_d: the disturbance's highest angular frequency in rad/s (above).
        L_cart: margin for the cart loop's ``c1 d^2z/dt^2`` in rad/s^3 (above).
        k1, k2: the gains (``None``: ``1.5 sqrt(L)``, ``1.1 L``), in rad^(1/2)/s^(3/2) and rad/s^3.
        params, dt, max_force: as :class:`~smc_gym.controllers.smc.DecoupledSMC`.
        name: default ``"STA"``.
    """

    name = "STA"
    stateful = True
    state_is_gain = False  # v is no gain: the evaluation's records leave it out of final_K_hat (v: a diagnostic)

    def __init__(self, c1: float = 5.0, c2: float = 0.5, z_U: float = 0.9425, phi_z: float = 5.0,
                 D: float = 0.4, omega_d: float = 5.0, L_cart: float = 40.0, k1: float | None = None,
                 k2: float | None = None, *, params: CartPoleParams | None = None, dt: float = 0.01,
                 max_force: float = 50.0, name: str | None = None) -> None:
        super().__init__(c2, z_U, phi_z, D, params=params, dt=dt, max_force=max_force, name=name)
        self.c1 = check_number("c1", c1, low=0, low_open=True)
        self.omega_d = check_number("omega_d", omega_d, low=0)
        self.L_cart = check_number("L_cart", L_cart, low=0)
        self.L = self.omega_d * self.D + self.L_cart
        if k1 is None or k2 is None:
            if not self.L > 0:
                raise ValueError("L = omega_d D + L_cart must be > 0 to design k1, k2 (give k1 and k2, or a "
                                 f"positive D, omega_d or L_cart), got L = {self.L}")
        self.k1 = 1.5 * math.sqrt(self.L) if k1 is None else check_number("k1", k1, low=0, low_open=True)
        self.k2 = 1.1 * self.L if k2 is None else check_number("k2", k2, low=0, low_open=True)
        _, g1_up = pendulum_terms(0.0, 0.0, self.params.m_p, self.params.m_t, self.params.L, self.params.g,
                                  sin=math.sin, cos=math.cos)
        self.v_max = g1_up * self.max_force
        self._dt_k2 = self.dt * self.k2

    def initial_state(self, n_envs: int) -> np.ndarray:
        """``v(0) = 0`` for ``n_envs`` envs."""
        return np.zeros(n_envs)

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        """The law on a checked ``(n, 4)`` batch (class docstring), ``memory`` each env's ``v``;
        diagnostics ``S1``, ``S2``, ``z``, ``g1``, ``f1``, ``u_eq`` (N), ``v``, ``w`` (rad/s^2),
        ``force_unsat`` and ``force`` (N)."""
        e1, e2, f1, g1, g1_safe, S2, z = self._errors(obs)
        v = memory if memory is not None else self.initial_state(obs.shape[0])
        S1 = self.c1 * (e1 - z) + e2
        u_eq = (-self.c1 * e2 - f1) / g1_safe
        w, new_v = super_twisting(S1, v, self.k1, self._dt_k2, self.v_max)
        force_unsat = u_eq + w / g1_safe
        action = clip(force_unsat / self.max_force, -1.0, 1.0).astype(np.float32)
        diagnostics = {"S1": S1, "S2": S2, "z": z, "g1": g1, "f1": f1, "u_eq": u_eq, "v": v.copy(), "w": w,
                       "force_unsat": force_unsat, "force": self.max_force * action.astype(np.float64)}
        return ControlStep(action, new_v, diagnostics)

    def law_constants(self) -> tuple[float, ...]:
        """The constants of the compiled law (``super_twisting_step``)."""
        return (self.c1, self.k1, self._dt_k2, self.v_max, *self._plant_constants())

    def _compiled_step(self) -> Any:
        constants = self.law_constants()
        codes = compiled_module("compiled")
        return lambda obs, memory: codes.super_twisting_step(obs, memory, constants)

    def __repr__(self) -> str:
        return (f"SuperTwistingSMC(name={self.name!r}, k1={self.k1:.4g}, k2={self.k2:.4g}, L={self.L:.4g}, "
                f"D={self.D})")


SuperTwistingSMC._own_law = SuperTwistingSMC.compute_action


class NonsingularTerminalSMC(_DecoupledSurfaces):
    """Nonsingular terminal sliding mode (Feng, Yu and Man, Automatica 38(12), 2002) on the decoupled
    design's pendulum error (module docstring).

    **The error pair.** The decoupled design asks the pendulum to follow the lean ``z`` that the
    cart's surface commands: its error is ``eps = e1 - z``, and the thesis's ``S1 = c1 eps + e2``
    treats ``e2`` as ``eps``'s rate (its ``u_eq`` neglects ``dz/dt``). The terminal surface replaces
    that linear surface on the same pair, ``(eps, e2)``, with ``d e2/dt = theta_ddot = f1 + g1 u + d``::

        s = eps + e2^(p/q) / beta
        ds/dt = e2 - dz/dt + (p / (q beta)) |e2|^(p/q - 1) (f1 + g1 u + d)

    and ``g1 u = -f1 - (beta q / p) e2^(2 - p/q) - k sat(s / phi)`` cancels ``e2`` and leaves
    ``ds/dt = -dz/dt + (p / (q beta)) |e2|^(p/q - 1) (d - k sat(s / phi))``. No negative power of
    ``e2`` appears (``2 - p/q > 0``): the law is nonsingular, unlike the terminal surface
    ``e2 + beta eps^(q/p)``, whose derivative carries ``eps^(q/p - 1)``.

    **Gain from the disturbance bound.** Outside the layer ``s ds/dt <= -(p / (q beta))
    |e2|^(p/q - 1) (k - D) |s|`` (``dz/dt`` aside, as in the thesis), so ``k = D + eta`` with
    ``eta > 0`` reaches the surface; ``e2 = 0`` off the surface is no resting point, since there
    ``d e2/dt = -k sign(s) + d`` (Feng et al.). On ``s = 0``, ``e2 = -(beta eps)^(q/p)`` and ``eps``
    reaches 0 in ``t_s = p / (p - q) |eps(t_r)|^(1 - q/p) / beta^(q/p)``.

    Defaults: ``p/q = 5/3``; ``beta = 2`` so that the surface's rate ``|e2 / eps| = beta^(3/5)
    |eps|^(-2/5)`` is 2.0 /s at ``eps = 0.5`` rad and 9.6 /s at 0.01 rad, around the thesis's
    ``c1 = 5`` /s; ``phi = 0.05`` rad, the layer in which ``sat`` replaces ``sign`` for the 100 Hz
    loop; ``eta = 5`` rad/s^2 (``k = 5.4`` at ``D = 0.4``). Measured on 4 seeded episodes of each
    task (reset seeds 1000-1003), over the last 5 s: with ``eta = 5`` the pole stays within
    0.016 rad and the force's total variation is about 3 N/s; ``eta = 15`` chatters (39 N/s, 0.031
    rad), ``eta = 2`` loses a square-wave episode (cart lost).

    Args:
        p, q: odd positive integers with ``1 < p/q < 2``.
        beta: the surface's coefficient, ``> 0``.
        eta: reaching margin in rad/s^2 (``k = D + eta`` unless ``k`` is given).
        k: the reaching gain in rad/s^2 (``None``: ``D + eta``).
        phi: boundary layer of ``s`` in rad, ``> 0``.
        c2, z_U, phi_z, D, params, dt, max_force: as :class:`SuperTwistingSMC`.
        name: default ``"NTSMC"``.
    """

    name = "NTSMC"

    def __init__(self, p: int = 5, q: int = 3, beta: float = 2.0, eta: float = 5.0, phi: float = 0.05,
                 c2: float = 0.5, z_U: float = 0.9425, phi_z: float = 5.0, D: float = 0.4,
                 k: float | None = None, *, params: CartPoleParams | None = None, dt: float = 0.01,
                 max_force: float = 50.0, name: str | None = None) -> None:
        super().__init__(c2, z_U, phi_z, D, params=params, dt=dt, max_force=max_force, name=name)
        self.p = check_number("p", p, low=1, integer=True)
        self.q = check_number("q", q, low=1, integer=True)
        if self.p % 2 == 0 or self.q % 2 == 0 or not 1 < self.p / self.q < 2:
            raise ValueError(f"p and q must be odd with 1 < p/q < 2 (Feng, Yu and Man 2002), got p={p!r}, q={q!r}")
        self.beta = check_number("beta", beta, low=0, low_open=True)
        self.eta = check_number("eta", eta, low=0, low_open=True)
        self.k = self.D + self.eta if k is None else check_number("k", k, low=0, low_open=True)
        self.phi = check_number("phi", phi, low=0, low_open=True)
        self.r = self.p / self.q
        self._beta_over_r = self.beta / self.r
        self._two_minus_r = 2.0 - self.r

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        """The law on a checked ``(n, 4)`` batch (class docstring); diagnostics ``s``, ``eps``,
        ``S2``, ``z``, ``g1``, ``f1``, ``force_unsat`` and ``force`` (N)."""
        e1, e2, f1, g1, g1_safe, S2, z = self._errors(obs)
        eps = e1 - z
        s = terminal_surface(eps, e2, self.r, self.beta)
        accel = -f1 + terminal_acceleration(e2, s, self._beta_over_r, self._two_minus_r, self.k, self.phi)
        force_unsat = accel / g1_safe
        action = clip(force_unsat / self.max_force, -1.0, 1.0).astype(np.float32)
        diagnostics = {"s": s, "eps": eps, "S2": S2, "z": z, "g1": g1, "f1": f1, "force_unsat": force_unsat,
                       "force": self.max_force * action.astype(np.float64)}
        return ControlStep(action, None, diagnostics)

    def law_constants(self) -> tuple[float, ...]:
        """The constants of the compiled law (``terminal_step``)."""
        return (self.r, self.beta, self._beta_over_r, self._two_minus_r, self.k, self.phi,
                *self._plant_constants())

    def _compiled_step(self) -> Any:
        constants = self.law_constants()
        codes = compiled_module("compiled")
        return lambda obs, memory: (codes.terminal_step(obs, constants), None)

    def __repr__(self) -> str:
        return (f"NonsingularTerminalSMC(name={self.name!r}, p={self.p}, q={self.q}, beta={self.beta}, "
                f"k={self.k:.4g}, phi={self.phi}, D={self.D})")


NonsingularTerminalSMC._own_law = NonsingularTerminalSMC.compute_action
