"""The thesis's sliding-mode controllers as policies (chapters II and III).

Errors (the env's observation): ``e1 = theta``, ``e2 = theta_dot``,
``e3 = x - x_d``, ``e4 = x_dot - x_dot_d``. ``f1``, ``g1`` are the pendulum
terms of (III.1), ``theta_ddot = f1 + g1 u + d``, computed from the *nominal*
parameters by :func:`smc_gym.dynamics.pendulum_terms` (the one physics).

Decoupled SMC, (III.25)-(III.30) (:class:`DecoupledSMC`)::

    S2   = c2 e3 + e4                          (III.26)
    z    = z_U sat(S2 / phi_z),  0 < z_U < 1   (III.29), (III.30)
    S1   = c1 (e1 - z) + e2                    (III.25)
    u_eq = (-c1 e2 - f1) / g1                  (III.28), theta_ddot_d = 0
    u    = u_eq - K sw(S1 g1 / phi_1)          (III.27), sw = sat (thesis), sign or tanh

Adaptive gain, (III.31)-(III.39) (:class:`AdaptiveDecoupledSMC`)::

    u     = u_eq + u_n                         (III.31)
    u_n   = -K_hat sw(S1 g1 / phi_1)           (III.38) (sign in the thesis)
    dK_hat/dt = eta |S1 g1|                    (III.39), adaptation="thesis"

and the bounded law (adaptation="bounded", the default; see ``docs/controllers.md``)::

    dK_hat/dt = eta |S1 g1|              if |S1 g1| > phi_1   (outside the boundary layer)
              = -sigma (K_hat - K_min)   otherwise            (leakage to the floor)
    K_hat     projected onto [K_min, K_max]

Chapter II's single-input SMC (:class:`PendulumSMC`), (II.30)-(II.37), (II.49)::

    S = c e1 + e2,   u = (-c e2 - f1) / g1 - K sw(S g1 / phi)   (K optionally adaptive)

In every case the force sent to the plant is ``clip(u, -max_force, max_force)``
and the action ``u_sat / max_force``. The law is written once, vectorised over
``n_envs`` (:meth:`SlidingMode.compute_action`); a ``(4,)`` observation is the
``n = 1`` case. ``predict`` runs a compiled copy of it that gives the same bits
(:mod:`smc_gym.controllers.compiled`, "The compiled law" in ``docs/controllers.md``).

Choices the thesis leaves open (checked in ``tests/test_controllers.py``; the
measurements behind them are collected in ``docs/controllers.md``):

* ``phi_z = 5``: the cart loop's rate is about ``g z_U / phi_z`` (a lean of
  ``z`` rad accelerates the cart at about ``g z`` m/s^2), 1.85 /s here, well
  below the pendulum loop's ``c1 = 5`` /s, so the pendulum follows ``z``
  faster than ``z`` moves. With ``phi_z = 1`` the two rates are comparable
  (9.2 vs 5 /s) and the cart enters a limit cycle of metres (measured on
  the thesis case over 40 s: 7 m peak to peak with ``phi_z = 1``,
  0.13 m, the sine's forced response, with ``phi_z = 5``).
* ``phi_1 = 0.5``: inside the boundary layer ``S1`` decays at
  ``g1^2 K / phi_1`` (43 /s at ``K = 10``), fast against ``c1`` yet with
  ``rate * dt = 0.43 < 1``, so the sampled (100 Hz) loop does not chatter:
  measured on the thesis case, chattering sets in below ``phi_1 ~ 0.045``
  (the force's total variation jumps from ~60 N to ~39,000 N, as with
  ``sign``), ten times below the default. A wider layer weakens the reaching
  law: the residual band ``|S1| ~ phi_1 D / (g1^2 K)`` is ~0.01 here for
  ``D = 0.4``.
* Adaptive defaults ``K_hat(0) = 5``, ``K_min = 2``, ``K_max = max_force``
  (50 N), ``eta = 2``, ``sigma = 0.5`` /s: see :class:`AdaptiveDecoupledSMC`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import CartPoleParams, pendulum_terms
from ..validation import check_number
from .base import (
    STATE_CLIP,
    SWITCHING,
    ControlStep,
    DiagnosticController,
    clip,
    compiled_module,
    env_disturbance_bound,
    sat,
)

ADAPTATIONS: tuple[str, ...] = ("thesis", "bounded")

# |g1| is kept at least this far from 0 in the division of u_eq: near
# cos(theta) = 0 the force has no authority over theta and u_eq -> +-inf; with
# the floor u_eq stays finite (and the saturation sends +-max_force).
G1_FLOOR = 1.0e-6


def _check_switching(switching: Any) -> str:
    if switching not in SWITCHING:
        raise ValueError(f"switching must be one of {tuple(SWITCHING)}, got {switching!r}")
    return switching



def check_cart_surface(c2: float, z_U: float, phi_z: float) -> tuple[float, float, float]:
    """The cart surface's ``(c2, z_U, phi_z)`` of the decoupled design, checked: ``c2 > 0``,
    ``z_U`` in ``(0, 1)`` (III.29), ``phi_z > 0``."""
    c2 = check_number("c2", c2, low=0, low_open=True)
    z_U = check_number("z_U", z_U, low=0, low_open=True)
    if not z_U < 1.0:
        raise ValueError(f"z_U must be in (0, 1) (III.29), got {z_U!r}")
    return c2, z_U, check_number("phi_z", phi_z, low=0, low_open=True)

class SlidingMode(DiagnosticController):
    """What the sliding-mode controllers share: ``u_eq``, the switching term,
    the (optionally adaptive) gain, saturation and diagnostics.

    Subclasses provide :meth:`_surface` (the sliding variable ``S1`` and the
    extra diagnostics) and the surface slope ``_c`` used in ``u_eq``.
    """

    _c: float

    def __init__(self, *, K: float, phi_1: float, switching: str, adaptation: str | None,
                 eta: float, K_hat0: float, K_min: float, K_max: float | None, sigma: float,
                 params: CartPoleParams | None, dt: float, max_force: float, name: str | None) -> None:
        super().__init__(params=params, dt=dt, max_force=max_force, name=name)
        self.K = check_number("K", K, low=0, low_open=True)
        self.phi_1 = check_number("phi_1", phi_1, low=0, low_open=True)
        self.switching = _check_switching(switching)
        self._sw = SWITCHING[self.switching]
        if adaptation is not None and adaptation not in ADAPTATIONS:
            raise ValueError(f"adaptation must be one of {ADAPTATIONS} (or None for a fixed gain), got {adaptation!r}")
        self.adaptation = adaptation
        self.stateful = adaptation is not None
        self.eta = check_number("eta", eta, low=0, low_open=True)
        self.K_hat0 = check_number("K_hat0", K_hat0, low=0, low_open=True)
        self.K_min = check_number("K_min", K_min, low=0)
        self.K_max = self.max_force if K_max is None else check_number("K_max", K_max, low=0, low_open=True)
        self.sigma = check_number("sigma", sigma, low=0)
        if adaptation == "bounded":
            if not self.K_min <= self.K_hat0 <= self.K_max:
                raise ValueError(f"K_hat0 must lie in [K_min, K_max] = [{self.K_min}, {self.K_max}], "
                                 f"got {self.K_hat0}")
            if self.sigma * self.dt >= 1.0:
                raise ValueError(f"sigma * dt must be < 1 (the leakage step would overshoot K_min), "
                                 f"got sigma={self.sigma}, dt={self.dt}")

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> Any:
        """A controller for ``env`` (:meth:`Controller.from_env`), refused where its fixed gain
        would be a guess: a fixed-gain law's ``K`` is designed against the disturbance bound
        ``|d| <= D`` that the env declares (``env.unwrapped.disturbance_bound``), and a plain
        callable ``d(t)`` declares none (``inf``).

        Raises:
            ValueError: a fixed gain (no ``adaptation``), no ``K`` in ``overrides`` and an env
                whose disturbance declares no finite bound; the message says how to give one.
        """
        controller = super().from_env(env, **overrides)
        if controller.adaptation is None and "K" not in overrides:
            bound = float(env_disturbance_bound(env))
            if not np.isfinite(bound):
                raise ValueError(
                    f"{cls.__name__}.from_env: the env's disturbance declares no bound (disturbance_bound = "
                    f"{bound}: a plain callable d(t)), and the fixed gain K of {cls.__name__} is designed against "
                    "|d| <= D; give the bound, disturbance=FunctionDisturbance(d, bound=D), or choose the gain, "
                    f"{cls.__name__}.from_env(env, K=...), or use an adaptive law (AdaptiveDecoupledSMC)")
        return controller

    # ---------------------------------------------------------------- state

    def initial_state(self, n_envs: int) -> np.ndarray | None:
        """``K_hat(0)`` for ``n_envs`` envs (``None`` for a fixed gain)."""
        return np.full(n_envs, self.K_hat0) if self.stateful else None

    def _adapt(self, K: np.ndarray, s_abs: np.ndarray) -> np.ndarray:
        """``K_hat`` after one control period (explicit Euler with ``dt``)."""
        grow = K + self.dt * self.eta * s_abs
        if self.adaptation == "thesis":
            return grow  # (III.39): can only grow
        leak = K - self.dt * self.sigma * (K - self.K_min)
        return clip(np.where(s_abs > self.phi_1, grow, leak), self.K_min, self.K_max)

    # ------------------------------------------------------------------ law

    def _surface(self, e1: np.ndarray, e2: np.ndarray, e3: np.ndarray, e4: np.ndarray
                 ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        raise NotImplementedError

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        """The law on a checked ``(n, 4)`` batch (module docstring); the diagnostics as
        :meth:`predict_with_diagnostics` lists them."""
        # The readable form, and the one with diagnostics: predict runs the compiled copy of these lines
        # (smc_gym.controllers.compiled), which gives their bits, where this method is the library's own.
        e1, e2, e3, e4 = clip(obs, -STATE_CLIP, STATE_CLIP).T
        p = self.params
        f1, g1 = pendulum_terms(e1, e2, p.m_p, p.m_t, p.L, p.g, sin=np.sin, cos=np.cos)
        S1, extra = self._surface(e1, e2, e3, e4)
        g1_safe = np.where(g1 >= 0.0, np.maximum(g1, G1_FLOOR), np.minimum(g1, -G1_FLOOR))
        u_eq = (-self._c * e2 - f1) / g1_safe
        s = S1 * g1
        K = memory if memory is not None else np.full(obs.shape[0], self.K)
        u_switch = -K * self._sw(s / self.phi_1)
        force_unsat = u_eq + u_switch
        action = clip(force_unsat / self.max_force, -1.0, 1.0).astype(np.float32)
        new_memory = self._adapt(K, np.abs(s)) if memory is not None else None
        diagnostics = {"S1": S1, **extra, "g1": g1, "f1": f1, "u_eq": u_eq, "K": K.copy(),
                       "phi_1": np.full(obs.shape[0], self.phi_1), "u_switch": u_switch,
                       "force_unsat": force_unsat, "force": self.max_force * action.astype(np.float64)}
        return ControlStep(action, new_memory, diagnostics)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """:meth:`Controller.predict <smc_gym.controllers.base.Controller.predict>`: the same arguments,
        checks and results.

        The library's own law with ``"sat"`` or ``"sign"`` switching runs as one compiled call
        (:mod:`smc_gym.controllers.compiled`, numba, loaded at the first call), which gives the numpy
        law's actions and ``K_hat`` bit for bit; ``"tanh"`` switching and a subclass that overrides
        the law (``compute_action``, ``_surface`` or ``_adapt``) run :meth:`compute_action`.
        """
        constants = self.law_constants()
        if constants is None:
            return super().predict(observation, state, episode_start, deterministic)
        law = compiled_module("compiled").sliding_mode_step
        action, state, _ = self._run(observation, state, episode_start,
                                     lambda obs, memory: ControlStep(*law(obs, memory, constants)))
        return action, state

    def law_constants(self) -> tuple[float, ...] | None:
        """The constants of the compiled law at this call (``sliding_mode_step``), or ``None`` where
        :meth:`compute_action` must run: a subclass's own law, or ``"tanh"`` switching (numpy's
        ``np.tanh`` and libm's ``tanh``, which compiled code calls, differ in the last bit for about
        a quarter of arguments, so a compiled tanh law could not give the numpy law's bits)."""
        surface = _compiled_surface(type(self))
        switching = _COMPILED_SWITCHINGS.get(self._sw)  # the function compute_action calls
        if surface is None or switching is None:
            return None
        codes = compiled_module("compiled")
        decoupled = surface == "decoupled"
        c1, c2, z_U, phi_z = (self.c1, self.c2, self.z_U, self.phi_z) if decoupled else (self._c, 1.0, 1.0, 1.0)
        p = self.params
        return (codes.SURFACE_DECOUPLED if decoupled else codes.SURFACE_PENDULUM, self._c, c1, c2, z_U, phi_z,
                self.K, self.phi_1, codes.SWITCHING_SAT if switching == "sat" else codes.SWITCHING_SIGN,
                self.max_force, p.m_p, p.m_t, p.L, p.g,
                {None: codes.ADAPTATION_NONE, "thesis": codes.ADAPTATION_THESIS}.get(
                    self.adaptation, codes.ADAPTATION_BOUNDED),
                # the products compute_action's Python evaluates first (self.dt * self.eta * s_abs)
                self.dt * self.eta, self.dt * self.sigma, self.K_min, self.K_max, STATE_CLIP, G1_FLOOR)

    def predict_with_diagnostics(self, observation: Any, state: Any = None, episode_start: Any = None,
                                 deterministic: bool = True) -> tuple[np.ndarray, Any, dict[str, np.ndarray]]:
        """:meth:`predict` plus the law's internals at this observation.

        Returns ``(action, state, diagnostics)``; ``action`` and ``state`` are
        exactly :meth:`predict`'s. ``diagnostics`` maps ``"S1"``, ``"S2"``,
        ``"z"`` (decoupled only), ``"g1"``, ``"f1"``, ``"u_eq"`` (N), ``"K"``
        (the gain used for this action, before adaptation), ``"phi_1"``,
        ``"u_switch"`` (N, ``-K sw(S1 g1 / phi_1)``), ``"force_unsat"`` (N,
        ``u_eq + u_switch``) and ``"force"`` (N, ``max_force * action``) to
        float64 arrays of shape ``(n_envs,)`` (``(1,)`` for a ``(4,)``
        observation).
        """
        return self._run(observation, state, episode_start)

    def __repr__(self) -> str:
        gain = f"K={self.K}" if self.adaptation is None else (
            f"adaptation={self.adaptation!r}, eta={self.eta}, K_hat0={self.K_hat0}, "
            f"K_min={self.K_min}, K_max={self.K_max}")
        return f"{type(self).__name__}(name={self.name!r}, switching={self.switching!r}, phi_1={self.phi_1}, {gain})"


class DecoupledSMC(SlidingMode):
    """Decoupled sliding-mode control with a fixed gain, thesis (III.25)-(III.30).

    ::

        S2   = c2 e3 + e4                          (III.26)
        z    = z_U sat(S2 / phi_z)                 (III.30), |z| <= z_U < 1 (III.29)
        S1   = c1 (e1 - z) + e2                    (III.25)
        u_eq = (-c1 e2 - f1) / g1                  (III.28), theta_ddot_d = 0
        u    = u_eq - K sw(S1 g1 / phi_1)          (III.27)

    The cart's error enters through ``z``: a cart right of its reference
    (``S2 > 0``) asks for ``theta = z > 0``, a lean towards ``-x``, which the
    cart can only hold by accelerating towards ``-x``.

    Args:
        c1: slope of ``S1`` in 1/s (thesis: 5).
        c2: slope of ``S2`` in 1/s (thesis: 0.5).
        z_U: bound of ``|z|`` in rad, ``0 < z_U < 1`` (thesis: 0.9425).
        K: switching gain in N (thesis: 10).
        phi_1: boundary layer of ``S1 g1`` (thesis: not given; 0.5, see the module docstring).
        phi_z: boundary layer of ``S2`` in m/s (thesis: not given; 5, see the module docstring).
        switching: ``"sat"`` (default; the thesis's continuous form), ``"sign"``
            (the discontinuous form, chatters) or ``"tanh"``.
        params: nominal plant (``from_env`` takes the env's nominal parameters).
        dt: control period in s.
        max_force: N, the force at action 1.
        name: table label; default ``"SMC"`` (``"SMC-sign"``, ``"SMC-tanh"``).
    """

    def __init__(self, c1: float = 5.0, c2: float = 0.5, z_U: float = 0.9425, K: float = 10.0,
                 phi_1: float = 0.5, phi_z: float = 5.0, switching: str = "sat", *,
                 params: CartPoleParams | None = None, dt: float = 0.01, max_force: float = 50.0,
                 name: str | None = None) -> None:
        self._init_surfaces(c1, c2, z_U, phi_z)
        SlidingMode.__init__(self, K=K, phi_1=phi_1, switching=switching, adaptation=None, eta=1.0,
                              K_hat0=K, K_min=0.0, K_max=None, sigma=0.0, params=params, dt=dt,
                              max_force=max_force, name=name or self._default_name(None, switching))

    def _init_surfaces(self, c1: float, c2: float, z_U: float, phi_z: float) -> None:
        self.c1 = check_number("c1", c1, low=0, low_open=True)
        self.c2, self.z_U, self.phi_z = check_cart_surface(c2, z_U, phi_z)
        self._c = self.c1

    @staticmethod
    def _default_name(adaptation: str | None, switching: str) -> str:
        base = "SMC" if adaptation is None else ("ASMC" if adaptation == "bounded" else "ASMC-thesis")
        return base if switching == "sat" else f"{base}-{switching}"

    def _surface(self, e1: np.ndarray, e2: np.ndarray, e3: np.ndarray, e4: np.ndarray
                 ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        S2 = self.c2 * e3 + e4
        z = self.z_U * clip(S2 / self.phi_z, -1.0, 1.0)
        S1 = self.c1 * (e1 - z) + e2
        return S1, {"S2": S2, "z": z}


class AdaptiveDecoupledSMC(DecoupledSMC):
    """Decoupled SMC with an adaptive gain ``K_hat``, thesis (III.31)-(III.39).

    ``u = u_eq + u_n`` (III.31), ``u_n = -K_hat sw(S1 g1 / phi_1)`` (III.38),
    with ``S1``, ``S2``, ``z``, ``u_eq`` as in :class:`DecoupledSMC`. (III.35)
    prints ``u_eq = (-c1 e1 - f1 + x_2d) / g1``; setting (III.33) to zero
    without ``dz/dt`` gives ``-c1 e2`` (as in (III.28)), which is used.
    ``K_hat`` is per-env memory, carried in ``predict``'s ``state``; each call
    acts with the current ``K_hat`` and returns it after one Euler step of
    length ``dt`` of the adaptation law:

    * ``adaptation="thesis"``: ``dK_hat/dt = eta |S1 g1|`` (III.39). ``K_hat``
      can only grow; under sampled control with ``sign`` switching ``|S1 g1|``
      never reaches 0 and ``K_hat`` drifts without bound (``docs/controllers.md``).
    * ``adaptation="bounded"`` (default): ``dK_hat/dt = eta |S1 g1|`` only
      outside the boundary layer (``|S1 g1| > phi_1``), leakage
      ``-sigma (K_hat - K_min)`` inside it, then projection onto
      ``[K_min, K_max]``.

    Defaults (the thesis gives none):

    * ``K_hat0 = 5`` N: half the thesis's fixed ``K = 10``, yet 18 times the
      gain ``D / g1 ~ 0.27`` N that the disturbance bound ``D = 0.4`` needs
      upright; the adaptation raises it during transients.
    * ``K_min = 2`` N: a floor ~7x ``D / g1`` (margin for 20 % parameter error),
      so leakage never strips the robustness term; inside the layer ``S1``
      still decays at ``g1^2 K_min / phi_1 ~ 9`` /s, faster than ``c1``.
    * ``K_max = max_force``: ``|u_switch| <= K_hat``, and beyond ``max_force``
      a larger gain cannot change the (saturated) force.
    * ``eta = 2``: transients have ``|S1 g1|`` of order 1-4, so ``K_hat`` rises
      by a few N per second while the state is off the surface: fast enough to
      matter within a transient, slow enough not to hit ``K_max`` on one.
    * ``sigma = 0.5`` /s: the gain decays back to the floor in a few seconds
      after a transient (time constant 2 s, comparable with the cart loop).

    Args:
        adaptation: ``"bounded"`` (default) or ``"thesis"``.
        eta: adaptation rate, N per unit of ``|S1 g1|`` per s.
        K_hat0: initial gain in N (at ``state=None`` and where ``episode_start``).
        K_min, K_max: projection bounds in N of the bounded law (``K_max=None``
            means ``max_force``); the thesis law ignores them.
        sigma: leakage rate in 1/s of the bounded law.
        c1, c2, z_U, phi_1, phi_z, switching, params, dt, max_force: as :class:`DecoupledSMC`.
        name: default ``"ASMC"`` (bounded) or ``"ASMC-thesis"``, suffixed by a
            non-``"sat"`` switching (``"ASMC-thesis-sign"``).
    """

    def __init__(self, c1: float = 5.0, c2: float = 0.5, z_U: float = 0.9425, phi_1: float = 0.5,
                 phi_z: float = 5.0, switching: str = "sat", adaptation: str = "bounded", eta: float = 2.0,
                 K_hat0: float = 5.0, K_min: float = 2.0, K_max: float | None = None, sigma: float = 0.5, *,
                 params: CartPoleParams | None = None, dt: float = 0.01, max_force: float = 50.0,
                 name: str | None = None) -> None:
        if adaptation not in ADAPTATIONS:
            raise ValueError(f"adaptation must be one of {ADAPTATIONS}, got {adaptation!r}")
        self._init_surfaces(c1, c2, z_U, phi_z)
        SlidingMode.__init__(self, K=K_hat0, phi_1=phi_1, switching=switching, adaptation=adaptation, eta=eta,
                              K_hat0=K_hat0, K_min=K_min, K_max=K_max, sigma=sigma, params=params, dt=dt,
                              max_force=max_force, name=name or self._default_name(adaptation, switching))


class PendulumSMC(SlidingMode):
    """Chapter II's single-input SMC on the pendulum alone (II.30)-(II.37), (II.49).

    ::

        S    = c e1 + e2
        u_eq = (-c e2 - f1) / g1                   (II.32), theta_ddot_d = 0
        u    = u_eq - K sw(S g1 / phi)             (II.49); sign: (II.36), (II.48)

    optionally with ``dK_hat/dt = eta |S g1|`` (II.37) (``adaptation="thesis"``)
    or the bounded law of :class:`AdaptiveDecoupledSMC`. The cart is not
    controlled: it keeps the pole up and lets the cart run away, the baseline
    that shows why chapter III couples the cart in through ``z``.
    Diagnostics name ``S`` ``"S1"`` (no ``"S2"``/``"z"``).

    Args:
        c: slope of ``S`` in 1/s (default 5, chapter III's ``c1``).
        K: fixed gain in N (thesis II.9: 10).
        phi: boundary layer of ``S g1`` (0.5, as ``phi_1`` of :class:`DecoupledSMC`).
        switching: ``"sat"``, ``"sign"`` or ``"tanh"``.
        adaptation: ``None`` (fixed gain, default), ``"thesis"`` or ``"bounded"``.
        eta, K_hat0, K_min, K_max, sigma: as :class:`AdaptiveDecoupledSMC`.
        params, dt, max_force: as :class:`DecoupledSMC`.
        name: default ``"PendulumSMC"`` (``"PendulumASMC"``, ``"PendulumASMC-thesis"`` when
            adaptive), suffixed by a non-``"sat"`` switching.
    """

    def __init__(self, c: float = 5.0, K: float = 10.0, phi: float = 0.5, switching: str = "sat",
                 adaptation: str | None = None, eta: float = 2.0, K_hat0: float = 5.0, K_min: float = 2.0,
                 K_max: float | None = None, sigma: float = 0.5, *, params: CartPoleParams | None = None,
                 dt: float = 0.01, max_force: float = 50.0, name: str | None = None) -> None:
        self.c = check_number("c", c, low=0, low_open=True)
        self._c = self.c
        if name is None:
            name = {None: "PendulumSMC", "bounded": "PendulumASMC"}.get(adaptation, "PendulumASMC-thesis")
            name = name if switching == "sat" else f"{name}-{switching}"
        super().__init__(K=K, phi_1=phi, switching=switching, adaptation=adaptation, eta=eta, K_hat0=K_hat0,
                         K_min=K_min, K_max=K_max, sigma=sigma, params=params, dt=dt, max_force=max_force,
                         name=name)

    def _surface(self, e1: np.ndarray, e2: np.ndarray, e3: np.ndarray, e4: np.ndarray
                 ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        return self.c * e1 + e2, {}


# The switching functions the compiled law has (by identity: the function an instance's law calls).
_COMPILED_SWITCHINGS: dict[Any, str] = {sat: "sat", np.sign: "sign"}
# Which surface a class's law is the library's, by class (None: the class changes the law).
_COMPILED_SURFACE: dict[type, str | None] = {}


def _compiled_surface(cls: type) -> str | None:
    """``"decoupled"`` or ``"pendulum"`` where ``cls`` keeps the library's law, else ``None``."""
    try:
        return _COMPILED_SURFACE[cls]
    except KeyError:
        pass
    own = cls.compute_action is SlidingMode.compute_action and cls._adapt is SlidingMode._adapt
    surface = {DecoupledSMC._surface: "decoupled", PendulumSMC._surface: "pendulum"}.get(cls._surface) if own else None
    _COMPILED_SURFACE[cls] = surface
    return surface


