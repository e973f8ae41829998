"""The sliding-mode law of :mod:`smc_gym.controllers.smc`, compiled: one call per ``predict``.

:func:`sliding_mode_step` evaluates :meth:`SlidingMode.compute_action
<smc_gym.controllers.smc.SlidingMode.compute_action>` (the decoupled and the
pendulum surface, ``"sat"`` and ``"sign"`` switching, a fixed gain or either
adaptation law) env by env in one loop, without the diagnostics: the ~25
numpy calls of the readable law cost more than its arithmetic on the batches
of the evaluation and of the robustness sweeps (80 to 1000 envs), and
:meth:`predict` takes this path whenever nobody asked for the diagnostics.

It gives the numpy law's bits: the same operations in the same order on the
same float64 values (no ``fastmath``, so no reassociation and no fused
multiply-add), :func:`smc_gym.dynamics.pendulum_terms` compiled as it is (with
libm's ``sin``/``cos``, whose results equal numpy's ``np.sin``/``np.cos`` on
this machine: ``tests/test_compiled_law.py`` checks both on angles of every
range), the clips written as numpy's ``np.maximum``/``np.minimum`` decide ties
and NaN, and the action rounded to float32 once, as ``astype`` does.
``"tanh"`` switching is not compiled: numpy's ``np.tanh`` and libm's ``tanh``
differ in the last bit for about a quarter of arguments, so those controllers
keep the numpy law.

:func:`super_twisting_step` and :func:`terminal_step` do the same for the laws of
:mod:`smc_gym.controllers.hosm` (``np.sqrt`` is correctly rounded everywhere; ``**`` is libm's
``pow``, as numpy's ``np.power``; ``tests/test_hosm.py`` compares the bits).

This module imports numba; :mod:`smc_gym.controllers.smc` imports it at the
first compiled ``predict``, never at ``import smc_gym``. Compiled code is
cached on disk (``cache=True``, in ``__pycache__`` beside this file).
"""

from __future__ import annotations

import hashlib
import inspect
from typing import Any

import numba
import numpy as np
from numba.extending import register_jitable

from ..dynamics import pendulum_terms

register_jitable(inline="never")(pendulum_terms)

# numba's cache is keyed on this file only; the law captures the digest of the
# function it compiles from dynamics.py, so an edit there compiles it anew.
SOURCE_DIGEST = hashlib.sha256(inspect.getsource(pendulum_terms).encode()).hexdigest()

# Codes of the constants tuple (floats, so that the tuple is one numba type).
SURFACE_DECOUPLED, SURFACE_PENDULUM = 0.0, 1.0
SWITCHING_SAT, SWITCHING_SIGN = 0.0, 1.0
ADAPTATION_NONE, ADAPTATION_THESIS, ADAPTATION_BOUNDED = 0.0, 1.0, 2.0


@register_jitable(inline="never")
def np_maximum(a: float, b: float) -> float:
    # np.maximum(a, b) for a float b that is not NaN: NaN a propagates, and of
    # two equal values (0.0 and -0.0) numpy returns the second.
    return a if a > b or a != a else b


@register_jitable(inline="never")
def np_minimum(a: float, b: float) -> float:
    return a if a < b or a != a else b


@register_jitable(inline="never")
def np_clip(x: float, low: float, high: float) -> float:
    # smc_gym.controllers.base.clip: np.minimum(np.maximum(x, low), high)
    return np_minimum(np_maximum(x, low), high)


@register_jitable(inline="never")
def np_sign(x: float) -> float:
    # np.sign: +-1, 0.0 for either zero (never -0.0), NaN for NaN
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x


def _law(source_digest: str) -> Any:
    # A closure over the digest (numba keys its cache on closure variables).

    def sliding_mode_step(obs, memory, stateful, constants, action, new_memory, probe, probed):
        _ = source_digest
        (surface, c, c1, c2, z_U, phi_z, K_fixed, phi_1, switching, max_force, m_p, m_t, L, g, adaptation,
         dt_eta, dt_sigma, K_min, K_max, state_clip, g1_floor) = constants
        for i in range(obs.shape[0]):
            e1 = np_clip(obs[i, 0], -state_clip, state_clip)
            e2 = np_clip(obs[i, 1], -state_clip, state_clip)
            e3 = np_clip(obs[i, 2], -state_clip, state_clip)
            e4 = np_clip(obs[i, 3], -state_clip, state_clip)
            f1, g1 = pendulum_terms(e1, e2, m_p, m_t, L, g)
            if surface == SURFACE_DECOUPLED:
                S2 = c2 * e3 + e4
                z = z_U * np_clip(S2 / phi_z, -1.0, 1.0)
                S1 = c1 * (e1 - z) + e2
            else:
                S1 = c * e1 + e2
            g1_safe = np_maximum(g1, g1_floor) if g1 >= 0.0 else np_minimum(g1, -g1_floor)
            u_eq = (-c * e2 - f1) / g1_safe
            s = S1 * g1
            K = memory[i] if stateful else K_fixed
            ratio = s / phi_1
            sw = np_clip(ratio, -1.0, 1.0) if switching == SWITCHING_SAT else np_sign(ratio)
            u_switch = -K * sw
            force_unsat = u_eq + u_switch
            if probed:
                probe[i] = force_unsat
            action[i, 0] = np.float32(np_clip(force_unsat / max_force, -1.0, 1.0))
            if stateful:
                s_abs = abs(s)
                grow = K + dt_eta * s_abs
                if adaptation == ADAPTATION_THESIS:
                    new_memory[i] = grow
                else:
                    leak = K - dt_sigma * (K - K_min)
                    new_memory[i] = np_clip(grow if s_abs > phi_1 else leak, K_min, K_max)

    return sliding_mode_step


_step = numba.njit(cache=True, error_model="numpy")(_law(SOURCE_DIGEST))
_NO_MEMORY = np.empty(0)  # the memory (or probe) argument that is never read


def sliding_mode_step(obs: np.ndarray, memory: np.ndarray | None, constants: tuple[float, ...],
                      force_unsat: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The action and the next memory of the sliding-mode law on a checked batch.

    Args:
        obs: float64 ``(n, 4)``, checked finite (``as_observation_batch``).
        memory: float64 ``(n,)``, each env's ``K_hat`` before this step, or
            ``None`` for a fixed gain.
        constants: 21 floats, as ``SlidingMode.law_constants`` builds them:
            ``(surface, c, c1, c2, z_U, phi_z, K, phi_1, switching, max_force,
            m_p, m_t, L, g, adaptation, dt * eta, dt * sigma, K_min, K_max,
            STATE_CLIP, G1_FLOOR)`` with the codes of this module.
        force_unsat: a float64 ``(n,)`` array to receive ``u_eq + u_switch``
            (N), or ``None``: the tests compare these float64 values with the
            numpy law's (the float32 action hides differences in their last bits).

    Returns:
        ``(action, memory)``: float32 ``(n, 1)`` actions and the float64 ``(n,)``
        ``K_hat`` after one control period (``None`` for a fixed gain).
    """
    n = obs.shape[0]
    action = np.empty((n, 1), np.float32)
    probed = force_unsat is not None
    probe = force_unsat if probed else _NO_MEMORY
    if memory is None:
        _step(obs, _NO_MEMORY, False, constants, action, _NO_MEMORY, probe, probed)
        return action, None
    new_memory = np.empty(n)
    _step(obs, memory, True, constants, action, new_memory, probe, probed)
    return action, new_memory


# ------------------------------------------- super-twisting and terminal sliding modes (.hosm)


@register_jitable(inline="never")
def _lean(e3: float, e4: float, c2: float, z_U: float, phi_z: float) -> tuple[float, float]:
    # S2 = c2 e3 + e4, z = z_U sat(S2 / phi_z): the decoupled design's cart surface and commanded lean
    S2 = c2 * e3 + e4
    return S2, z_U * np_clip(S2 / phi_z, -1.0, 1.0)


@register_jitable(inline="never")
def _decoupled_terms(obs: np.ndarray, i: int, c2: float, z_U: float, phi_z: float, m_p: float, m_t: float,
                     L: float, g: float, state_clip: float, g1_floor: float
                     ) -> tuple[float, float, float, float, float]:
    # Row i's clipped pole errors e1, e2, the pendulum's f1 and its gain g1 kept off zero, and the
    # commanded lean z: what both higher-order laws start from.
    e1 = np_clip(obs[i, 0], -state_clip, state_clip)
    e2 = np_clip(obs[i, 1], -state_clip, state_clip)
    e3 = np_clip(obs[i, 2], -state_clip, state_clip)
    e4 = np_clip(obs[i, 3], -state_clip, state_clip)
    f1, g1 = pendulum_terms(e1, e2, m_p, m_t, L, g)
    g1_safe = np_maximum(g1, g1_floor) if g1 >= 0.0 else np_minimum(g1, -g1_floor)
    _, z = _lean(e3, e4, c2, z_U, phi_z)
    return e1, e2, f1, g1_safe, z


def _hosm_laws(source_digest: str) -> Any:
    # Closures over the digest, as _law (numba keys its cache on closure variables).

    def super_twisting(obs, memory, constants, action, new_memory):
        _ = source_digest
        (c1, k1, dt_k2, v_max, c2, z_U, phi_z, max_force, m_p, m_t, L, g, state_clip, g1_floor) = constants
        for i in range(obs.shape[0]):
            e1, e2, f1, g1_safe, z = _decoupled_terms(obs, i, c2, z_U, phi_z, m_p, m_t, L, g, state_clip, g1_floor)
            S1 = c1 * (e1 - z) + e2
            u_eq = (-c1 * e2 - f1) / g1_safe
            sign = np_sign(S1)
            w = -k1 * np.sqrt(abs(S1)) * sign + memory[i]
            force_unsat = u_eq + w / g1_safe
            action[i, 0] = np.float32(np_clip(force_unsat / max_force, -1.0, 1.0))
            new_memory[i] = np_clip(memory[i] - dt_k2 * sign, -v_max, v_max)

    def terminal(obs, constants, action):
        _ = source_digest
        (r, beta, beta_over_r, two_minus_r, k, phi, c2, z_U, phi_z, max_force, m_p, m_t, L, g, state_clip,
         g1_floor) = constants
        for i in range(obs.shape[0]):
            e1, e2, f1, g1_safe, z = _decoupled_terms(obs, i, c2, z_U, phi_z, m_p, m_t, L, g, state_clip, g1_floor)
            eps = e1 - z
            sign2 = np_sign(e2)
            abs2 = abs(e2)
            s = eps + sign2 * abs2 ** r / beta
            accel = -f1 + (-beta_over_r * (sign2 * abs2 ** two_minus_r) - k * np_clip(s / phi, -1.0, 1.0))
            force_unsat = accel / g1_safe
            action[i, 0] = np.float32(np_clip(force_unsat / max_force, -1.0, 1.0))

    return super_twisting, terminal


_super_twisting, _terminal = (numba.njit(cache=True, error_model="numpy")(law) for law in _hosm_laws(SOURCE_DIGEST))


def super_twisting_step(obs: np.ndarray, memory: np.ndarray, constants: tuple[float, ...]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The action and the next ``v`` of :class:`~smc_gym.controllers.hosm.SuperTwistingSMC` on a
    checked batch: ``obs`` float64 ``(n, 4)``, ``memory`` each env's ``v``, float64 ``(n,)``,
    ``constants`` as ``SuperTwistingSMC.law_constants`` builds them."""
    n = obs.shape[0]
    action = np.empty((n, 1), np.float32)
    new_memory = np.empty(n)
    _super_twisting(obs, memory, constants, action, new_memory)
    return action, new_memory


def terminal_step(obs: np.ndarray, constants: tuple[float, ...]) -> np.ndarray:
    """The action of :class:`~smc_gym.controllers.hosm.NonsingularTerminalSMC` on a checked batch,
    ``constants`` as ``NonsingularTerminalSMC.law_constants`` builds them."""
    action = np.empty((obs.shape[0], 1), np.float32)
    _terminal(obs, constants, action)
    return action
