"""The observers of :mod:`smc_gym.controllers.observers`, compiled: one call per ``predict`` of an
:class:`~smc_gym.controllers.output_feedback.OutputFeedback`.

Each kernel does, env by env in one loop, what the readable form does in numpy on the whole
batch: the reference-step shift of the cart's estimate, then the observer's update
(:meth:`~smc_gym.controllers.observers.Observer.update`). At the robustness sweep's 1000 envs
the readable form's ~30 numpy calls per step cost three times the compiled sliding-mode law
behind it; compiled, the observer costs less than the law.

It gives the readable form's bits: the same operations in the same order on the same float64
values (no ``fastmath``, so no reassociation and no fused multiply-add; ``np.sqrt`` is correctly
rounded everywhere; a row's matrix product is
:func:`~smc_gym.controllers.observers.times_transpose`'s column-by-column sum).
``tests/test_observers.py`` compares the bits.

This module imports numba; :mod:`smc_gym.controllers.output_feedback` imports it at the first
``predict``, never at ``import smc_gym``. Compiled code is cached on disk (``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np

from .compiled import np_maximum, np_sign

# The memory's columns (OutputFeedback's layout): the observer's estimate [theta, theta_dot, e3, e4]
# first, its cart position at column 2; the last measured cart error at column ``last``, the last
# force at column ``force``.
_CART = 2


@numba.njit(cache=True, error_model="numpy")
def levant_advance(memory, y, last, shift_on, reference_step, L, dt, l1, l2, out):
    """``out[:, :4]``: the Levant differentiator's state after one period (both channels)."""
    # levant_implicit_step's expressions; those of L alone once per channel (the same values)
    band = np.empty(2)
    b = np.empty(2)
    b2 = np.empty(2)
    jump = np.empty(2)
    for c in range(2):
        band[c] = dt * dt * l2 * L[c]
        b[c] = dt * l1 * np.sqrt(L[c])
        b2[c] = b[c] * b[c]
        jump[c] = dt * l2 * L[c]
    for i in range(memory.shape[0]):
        for c in range(2):
            z0 = memory[i, 2 * c]
            z1 = memory[i, 2 * c + 1]
            yc = y[i, c]
            if c == 1 and shift_on:
                step = yc - memory[i, last]
                if abs(step) > reference_step:
                    z0 = z0 + step
            a = z0 + dt * z1 - yc
            excess = np_maximum(abs(a) - band[c], 0.0)
            sa = np_sign(a)
            if excess > 0.0:
                r = 2.0 * excess / (b[c] + np.sqrt(b2[c] + 4.0 * excess))
                sign = sa
            else:
                r = 0.0  # the formula's 2 * 0 / (b + sqrt(b^2)), exactly
                sign = a / band[c]
            out[i, 2 * c] = yc + sa * r * r
            out[i, 2 * c + 1] = z1 - jump[c] * sign


@numba.njit(cache=True, error_model="numpy")
def _shifted_estimate(memory, y, i, last, shift_on, reference_step, z):
    """``z``: row ``i``'s estimate, its cart error moved by the reference's step where the measured
    cart error jumped by more than ``reference_step`` since the last period (the model-based
    observers' shift, before :meth:`Observer.update` in OutputFeedback)."""
    for j in range(4):
        z[j] = memory[i, j]
    if shift_on:
        step = y[i, 1] - memory[i, last]
        if abs(step) > reference_step:
            z[_CART] = z[_CART] + step


@numba.njit(cache=True, error_model="numpy")
def _row_times(A, r, z):
    """``(A z)[r]``, summed left to right as :func:`~smc_gym.controllers.base.times_transpose` sums it
    (the numpy observers' bits)."""
    acc = z[0] * A[r, 0]
    for j in range(1, 4):
        acc = acc + z[j] * A[r, j]
    return acc


@numba.njit(cache=True, error_model="numpy")
def high_gain_advance(memory, y, force, last, shift_on, reference_step, Phi, Gamma_u, Gamma_y, out):
    """``out[:, :4]``: ``Phi z + Gamma_u u + Gamma_y y`` (HighGainObserver.update) row by row."""
    z = np.empty(4)
    for i in range(memory.shape[0]):
        _shifted_estimate(memory, y, i, last, shift_on, reference_step, z)
        u = memory[i, force]
        for r in range(4):
            measured = y[i, 0] * Gamma_y[r, 0] + y[i, 1] * Gamma_y[r, 1]
            out[i, r] = _row_times(Phi, r, z) + u * Gamma_u[r] + measured


@numba.njit(cache=True, error_model="numpy")
def kalman_advance(memory, y, force, last, shift_on, reference_step, Ad, Bd, M, out):
    """``out[:, :4]``: the prior ``Ad z + Bd u`` corrected by ``M (y - C prior)`` (KalmanFilter.update)."""
    z = np.empty(4)
    prior = np.empty(4)
    for i in range(memory.shape[0]):
        _shifted_estimate(memory, y, i, last, shift_on, reference_step, z)
        u = memory[i, force]
        for r in range(4):
            prior[r] = _row_times(Ad, r, z) + u * Bd[r]
        innovation0 = y[i, 0] - prior[0]
        innovation1 = y[i, 1] - prior[_CART]
        for r in range(4):
            out[i, r] = prior[r] + (innovation0 * M[r, 0] + innovation1 * M[r, 1])
