"""The compiled part of :class:`smc_gym.summaries.EpisodeSummaries`: each
episode's metrics accumulated sample by sample while it runs.

:func:`add_samples` folds one new sample (and the step that led to it) of each
running env into that env's row of two accumulator arrays; :func:`close_episodes`
ends the episodes' last reference segment. The arithmetic is that of
:mod:`smc_gym.metrics` on a full record, operation for operation, so the
numbers are the same bits: every sum runs left to right over the samples in
their order, starting from the first term (as ``np.add.accumulate``, which
:mod:`smc_gym.metrics` sums with for that reason); a sample time is ``k * dt``
(``np.arange(n) * dt``); the settling rule and the segment-jump test are
:func:`~smc_gym.metrics.settling_times`' and :func:`~smc_gym.metrics.segment_starts`'.

Imported on the first :meth:`~smc_gym.summaries.EpisodeSummaries.begin`
(``import smc_gym`` does not load numba). ``cache=True`` keeps the compiled
code between runs; no fastmath, so IEEE arithmetic is kept.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Columns of the float64 accumulator, one row per env (an env's numbers share a cache line).
SUM_E2, SUM_THETA2, SUM_ABS_E, MAX_ABS_THETA, ABS_E0, LAST_E, LAST_THETA = range(7)
SUM_U2, SUM_DU, LAST_U, SUM_REWARD, PREV_X_D, PREV_X_DOT_D, SETTLING = range(7, 14)
N_FLOAT = 14
# Columns of the int64 accumulator: samples and steps seen, the open segment's first sample,
# its last sample outside the settling band (-1: none yet), 1 once a segment never settled.
SAMPLES, STEPS, SEGMENT_START, LAST_OUTSIDE, UNSETTLED = range(5)
N_INT = 5

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


def new_accumulators(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Empty accumulators for ``n`` envs (nothing seen yet)."""
    acc = np.zeros((n, N_FLOAT))
    counts = np.zeros((n, N_INT), dtype=np.int64)
    counts[:, LAST_OUTSIDE] = -1
    return acc, counts


@numba.njit(**_JIT)
def _close_segment(i: int, end: int, dt: float, dwell_limit: float, acc: np.ndarray, counts: np.ndarray) -> None:
    # The segment of samples counts[i, SEGMENT_START] .. end - 1: settling_times' rule.
    start, last_out = counts[i, SEGMENT_START], counts[i, LAST_OUTSIDE]
    if last_out < 0:
        value = 0.0
    elif last_out == end - 1 or (end - 1) * dt - (last_out + 1) * dt < dwell_limit:
        value = math.inf
    else:
        value = (last_out + 1) * dt - start * dt
    if start == 0 or value > acc[i, SETTLING]:
        acc[i, SETTLING] = value  # the max over the segments (none is NaN: each starts inside the episode)
    if not math.isfinite(value):
        counts[i, UNSETTLED] = 1


@numba.njit(**_JIT)
def add_samples(rows: np.ndarray, state: np.ndarray, reference: np.ndarray, force: np.ndarray,
                reward: np.ndarray, with_step: bool, dt: float, half_dt: float, jump_tol: float,
                position_tol: float, angle_tol: float, dwell_limit: float, acc: np.ndarray,
                counts: np.ndarray) -> None:
    """Fold the next sample of envs ``rows`` (their ``state`` and ``reference``
    rows) and, if ``with_step``, the step's ``force`` and ``reward``, into their accumulators."""
    for j in range(rows.size):
        i = rows[j]
        k = counts[i, SAMPLES]
        theta = state[i, 0]
        x_d, x_dot_d = reference[i, 0], reference[i, 1]
        e = state[i, 2] - x_d
        a_e, a_theta = abs(e), abs(theta)
        if k == 0:
            acc[i, SUM_E2], acc[i, SUM_THETA2], acc[i, SUM_ABS_E] = e * e, theta * theta, a_e
            acc[i, MAX_ABS_THETA], acc[i, ABS_E0] = a_theta, a_e
        else:
            # segment_starts: a jump of x_d that the ramp's velocity does not explain starts a segment.
            jump = (x_d - acc[i, PREV_X_D]) - half_dt * (x_dot_d + acc[i, PREV_X_DOT_D])
            if abs(jump) > jump_tol:
                _close_segment(i, k, dt, dwell_limit, acc, counts)
                counts[i, SEGMENT_START] = k
                counts[i, LAST_OUTSIDE] = -1
            acc[i, SUM_E2] += e * e
            acc[i, SUM_THETA2] += theta * theta
            acc[i, SUM_ABS_E] += a_e
            top = acc[i, MAX_ABS_THETA]
            if a_theta > top or a_theta != a_theta:  # np.max: NaN wins, and stays
                acc[i, MAX_ABS_THETA] = a_theta
        if not (a_e <= position_tol and a_theta <= angle_tol):  # a NaN is outside
            counts[i, LAST_OUTSIDE] = k
        acc[i, LAST_E], acc[i, LAST_THETA] = e, theta
        acc[i, PREV_X_D], acc[i, PREV_X_DOT_D] = x_d, x_dot_d
        counts[i, SAMPLES] = k + 1
        if with_step:
            u = force[i]
            if counts[i, STEPS] == 0:
                acc[i, SUM_U2], acc[i, SUM_REWARD] = u * u, reward[i]
            else:
                if counts[i, STEPS] == 1:
                    acc[i, SUM_DU] = abs(u - acc[i, LAST_U])
                else:
                    acc[i, SUM_DU] += abs(u - acc[i, LAST_U])
                acc[i, SUM_U2] += u * u
                acc[i, SUM_REWARD] += reward[i]
            acc[i, LAST_U] = u
            counts[i, STEPS] += 1


@numba.njit(**_JIT)
def close_episodes(rows: np.ndarray, dt: float, dwell_limit: float, acc: np.ndarray, counts: np.ndarray) -> None:
    """End the last reference segment of the episodes of envs ``rows`` at their last sample."""
    for j in range(rows.size):
        i = rows[j]
        _close_segment(i, counts[i, SAMPLES], dt, dwell_limit, acc, counts)
