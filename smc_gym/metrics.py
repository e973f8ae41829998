"""Control metrics of recorded episodes, and their aggregates over seeds.

Notation for one episode of ``n`` control steps at period ``dt``: the recorded
states are the samples ``k = 0..n`` at times ``t_k = k dt`` (``k = 0`` the
initial state, ``k = n`` the last one, the terminating state if the episode
failed); ``e_k = x_k - x_d(t_k)`` is the cart error, ``theta_k`` the angle;
the forces ``u_k`` (N, after saturation), ``k = 0..n-1``, are each held over
``[t_k, t_{k+1})``; ``T = n dt`` is the episode's duration.

The metrics of a terminated episode cover its life only (a pole that falls
after 1 s has a small energy); read them together with ``success``.

Each metric has a direction (:data:`METRICS`): for ``return``, ``success`` and
``settled`` higher is better, for all others lower is better. The "worst 10 %"
aggregate is the mean of the worst ``ceil(n/10)`` episodes in that direction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .rollouts import Rollouts

# Settling band: cart error within 0.05 m and |theta| within 0.02 rad.
SETTLE_POSITION = 0.05
SETTLE_ANGLE = 0.02
# A segment counts as settled only if its final stretch inside the band lasts
# this long (s): the horizon ends the record, not the motion, and an error that
# oscillates about the band edge would otherwise "settle" at its last crossing.
SETTLE_DWELL = 2.0
# m: the smallest jump of x_d that starts a reference segment (segment_starts).
SEGMENT_JUMP_TOL = 1e-6


@dataclass(frozen=True)
class MetricInfo:
    """How a metric reads: a label for tables, its unit and its bad direction."""

    label: str
    unit: str
    higher_is_worse: bool
    formula: str


METRICS: dict[str, MetricInfo] = {
    "success": MetricInfo("success", "", False, "1 if the horizon was reached without termination, else 0"),
    "rmse_x": MetricInfo("RMSE x-x_d", "m", True, "sqrt(mean_k e_k^2), k = 0..n"),
    "rmse_theta": MetricInfo("RMSE theta", "rad", True, "sqrt(mean_k theta_k^2), k = 0..n"),
    "iae_x": MetricInfo("IAE x-x_d", "m s", True, "trapezoidal integral of |e| over [0, T]"),
    "max_abs_theta": MetricInfo("max |theta|", "rad", True, "max_k |theta_k|, k = 0..n"),
    "settling_time": MetricInfo("settling", "s", True,
                                "max over reference segments of the time from the segment's start until "
                                "|e| <= 0.05 m and |theta| <= 0.02 rad for the rest of the segment, at least "
                                "the last 2 s of it (inf: never)"),
    "settled": MetricInfo("settled", "", False, "1 if every reference segment settled, else 0"),
    "control_energy": MetricInfo("energy", "N^2 s", True, "sum_k u_k^2 dt = integral of u^2 dt (zero-order hold)"),
    "chattering": MetricInfo("chattering", "N/s", True, "sum_k |u_{k+1} - u_k| / T (total variation per second)"),
    "return": MetricInfo("return", "", False, "sum of the rewards"),
    "final_K_hat": MetricInfo("final K_hat", "", True, "adaptive gain after the last step (NaN if not adaptive)"),
}

# Aggregates derived from a metric over a subset of the episodes.
DERIVED: dict[str, MetricInfo] = {
    "settling_time_settled": MetricInfo("settling*", "s", True,
                                        "settling_time over the episodes that settled (finite values only)"),
}


def _sum(values: np.ndarray) -> float:
    """``values[0] + values[1] + ...`` left to right (0 if empty). Every sum of the metrics runs in
    the order of the samples: a recorder that accumulates them while the episode runs
    (:class:`smc_gym.summaries.EpisodeSummaries`) then gets the same bits. ``np.sum``'s pairwise
    order differs in the last bits; for the few thousand samples of an episode, both are within
    ~1e-13 of the exact sum, far below the tables' printed digits."""
    return float(np.add.accumulate(values)[-1]) if values.size else 0.0


def rmse(signal: np.ndarray) -> float:
    """Root mean square ``sqrt(1/N sum_k s_k^2)`` of the samples ``s`` (any unit).

    Args:
        signal: 1-D array of ``N >= 1`` samples.
    """
    s = np.asarray(signal, dtype=np.float64).ravel()
    return math.sqrt(_sum(s * s) / s.size) if s.size else math.nan


def iae(signal: np.ndarray, dt: float) -> float:
    """Integral of the absolute value, trapezoidal rule on a uniform grid:
    ``dt * sum_k (|s_k| + |s_{k+1}|) / 2`` (unit of ``s`` times s).

    Args:
        signal: 1-D array of samples at ``t_k = k dt``.
        dt: sample period in s.
    """
    a = np.abs(np.asarray(signal, dtype=np.float64))
    if a.size < 2:
        return 0.0
    return float(dt * (_sum(a) - 0.5 * (a[0] + a[-1])))


def control_energy(force: np.ndarray, dt: float) -> float:
    """``integral u^2 dt = dt sum_k u_k^2`` (N^2 s), exact for a force held
    constant over each control period.

    Args:
        force: 1-D array of the forces ``u_k`` in N, ``k = 0..n-1``.
        dt: control period in s.
    """
    u = np.asarray(force, dtype=np.float64).ravel()
    return float(dt * _sum(u * u))


def chattering(force: np.ndarray, dt: float) -> float:
    """Total variation of the force per second, ``sum_k |u_{k+1} - u_k| / T``
    with ``T = n dt`` (N/s). ``0`` for a constant force; ``2 A w / pi`` for
    ``u = A sin(w t)`` over whole periods.

    Args:
        force: 1-D array of the forces ``u_k`` in N, ``k = 0..n-1`` (``n >= 1``).
        dt: control period in s.
    """
    u = np.asarray(force, dtype=np.float64)
    if u.size == 0:
        return math.nan
    return float(_sum(np.abs(np.diff(u))) / (u.size * dt))


def segment_starts(x_d: np.ndarray, x_dot_d: np.ndarray, dt: float, tol: float = SEGMENT_JUMP_TOL) -> np.ndarray:
    """Sample indices where a reference segment starts: ``0`` and every ``k``
    where ``x_d`` jumps, i.e. ``|x_d[k] - x_d[k-1] - dt (x_dot_d[k-1] + x_dot_d[k]) / 2| > tol``
    (a ramp's regular increase is not a jump).

    Args:
        x_d, x_dot_d: the reference position (m) and velocity (m/s) at the samples.
        dt: sample period in s.
        tol: m, the smallest jump recognised.
    """
    x_d = np.asarray(x_d, dtype=np.float64)
    x_dot_d = np.asarray(x_dot_d, dtype=np.float64)
    step = np.diff(x_d) - 0.5 * dt * (x_dot_d[1:] + x_dot_d[:-1])
    jumps = np.flatnonzero(np.abs(step) > tol) + 1
    return np.concatenate(([0], jumps)).astype(np.int64)


def settling_times(time: np.ndarray, error: np.ndarray, theta: np.ndarray, starts: np.ndarray,
                   n_samples: int | None = None, position_tol: float = SETTLE_POSITION,
                   angle_tol: float = SETTLE_ANGLE, min_dwell: float = SETTLE_DWELL) -> np.ndarray:
    """Settling time of each reference segment (s).

    Segment ``j`` holds the samples ``starts[j] <= k < starts[j+1]`` (the last one
    up to the last recorded sample). Its settling time is ``t_m - t_{starts[j]}``
    for the smallest ``m`` in the segment such that every sample ``k >= m`` of
    the segment has ``|e_k| <= position_tol`` and ``|theta_k| <= angle_tol``
    (0 if the whole segment is inside the band); ``inf`` if it never settles:
    the segment's final stretch inside the band, from ``t_m`` to its last
    sample, is shorter than ``min_dwell`` (in particular if the last sample is
    outside, e.g. the episode ended in a fall); ``NaN`` if the episode ended
    before the segment started. A NaN sample counts as outside the band.

    Args:
        time: sample times in s, shape ``(N,)``.
        error: cart error ``x - x_d`` in m, shape ``(N,)``.
        theta: pole angle in rad, shape ``(N,)``.
        starts: segment start indices (:func:`segment_starts`), increasing, ``starts[0] == 0``.
        n_samples: how many leading samples are valid (the rest is ignored); all if ``None``.
        position_tol: m. angle_tol: rad.
        min_dwell: s, the shortest final stretch inside the band that counts as settled.
    """
    n = len(time) if n_samples is None else int(n_samples)
    inside = (np.abs(np.asarray(error[:n], dtype=np.float64)) <= position_tol) \
        & (np.abs(np.asarray(theta[:n], dtype=np.float64)) <= angle_tol)
    out = np.full(len(starts), math.nan)
    bounds = [*(int(s) for s in starts), None]
    for j in range(len(starts)):
        lo = bounds[j]
        hi = n if bounds[j + 1] is None else min(n, bounds[j + 1])
        if lo >= n:
            continue
        outside = np.flatnonzero(~inside[lo:hi])
        if outside.size == 0:
            out[j] = 0.0
        elif outside[-1] == hi - lo - 1 or time[hi - 1] - time[lo + outside[-1] + 1] < min_dwell - 1e-9:
            out[j] = math.inf
        else:
            out[j] = float(time[lo + outside[-1] + 1] - time[lo])
    return out


def episode_metrics(rollouts: Rollouts) -> dict[str, np.ndarray]:
    """Every metric of :data:`METRICS` for each episode of ``rollouts``.

    Returns:
        name -> float64 array of shape ``(n_episodes,)``.
    """
    r = rollouts
    out = empty_metrics(r.n_episodes)
    for i in range(r.n_episodes):
        n_steps = int(r.length[i])
        final_k_hat = math.nan
        if r.policy_state is not None and n_steps > 0:
            final_k_hat = float(r.policy_state[i, n_steps - 1])
        fill_episode_metrics(out, i, theta=r.state[i, : n_steps + 1, 0],
                             error=r.state[i, : n_steps + 1, 2] - r.reference[i, : n_steps + 1, 0],
                             x_d=r.reference[i, : n_steps + 1, 0], x_dot_d=r.reference[i, : n_steps + 1, 1],
                             force=r.force[i, :n_steps], reward=r.reward[i, :n_steps], time=r.time[: n_steps + 1],
                             dt=r.dt, terminated=bool(r.terminated[i]), final_k_hat=final_k_hat)
    return out


def empty_metrics(n_episodes: int) -> dict[str, np.ndarray]:
    """name -> ``(n_episodes,)`` NaN, for :func:`fill_episode_metrics` to fill."""
    return {name: np.full(n_episodes, math.nan) for name in METRICS}


def fill_episode_metrics(out: Mapping[str, np.ndarray], i: int, *, theta: np.ndarray, error: np.ndarray,
                         x_d: np.ndarray, x_dot_d: np.ndarray, force: np.ndarray, reward: np.ndarray,
                         time: np.ndarray, dt: float, terminated: bool, final_k_hat: float) -> None:
    """Write every metric of episode ``i`` into ``out[name][i]``, from its
    samples ``k = 0..n`` (``theta``, ``error``, ``x_d``, ``x_dot_d``, ``time``)
    and steps ``k = 0..n-1`` (``force``, ``reward``). The one place the
    per-episode metrics are computed: a full record (:func:`episode_metrics`)
    and a compact one give the same numbers."""
    out["success"][i] = 0.0 if terminated else 1.0
    out["rmse_x"][i] = rmse(error)
    out["rmse_theta"][i] = rmse(theta)
    out["iae_x"][i] = iae(error, dt)
    out["max_abs_theta"][i] = float(np.max(np.abs(theta)))
    settle = settling_times(time, error, theta, segment_starts(x_d, x_dot_d, dt))
    out["settling_time"][i] = float(np.nanmax(settle))
    out["settled"][i] = float(np.all(np.isfinite(settle)))
    out["control_energy"][i] = control_energy(force, dt)
    out["chattering"][i] = chattering(force, dt)
    out["return"][i] = _sum(np.asarray(reward, dtype=np.float64).ravel())
    out["final_K_hat"][i] = final_k_hat


def worst_decile_mean(values: np.ndarray, higher_is_worse: bool) -> float:
    """Mean of the worst ``max(1, ceil(n/10))`` of the ``n`` non-NaN values
    (the largest if ``higher_is_worse``, else the smallest); NaN if none."""
    v = np.asarray(values, dtype=np.float64)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    k = max(1, math.ceil(0.1 * v.size))
    v = np.sort(v)
    worst = v[-k:] if higher_is_worse else v[:k]
    with np.errstate(invalid="ignore"):
        return float(np.mean(worst))


def aggregate(values: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Aggregates over episodes of per-episode metrics.

    For each metric ``m``: ``m_mean`` (mean), ``m_std`` (population standard
    deviation) and ``m_worst10`` (:func:`worst_decile_mean` in the metric's bad
    direction), all ignoring NaN (a metric that does not apply); an infinite
    value (a segment that never settles) makes the mean infinite. For
    ``settling_time`` also ``settling_time_settled_{mean,std,worst10}``: the same
    over the episodes that settled (NaN if none did), see :data:`DERIVED`.

    Args:
        values: name -> per-episode values, as from :func:`episode_metrics`.
    """
    out: dict[str, float] = {}
    items = list(values.items())
    if "settling_time" in values:
        v = np.asarray(values["settling_time"], dtype=np.float64)
        items.append(("settling_time_settled", np.where(np.isfinite(v), v, np.nan)))
    for name, v in items:
        v = np.asarray(v, dtype=np.float64)
        finite_or_inf = v[~np.isnan(v)]
        with np.errstate(invalid="ignore"):
            mean = float(np.mean(finite_or_inf)) if finite_or_inf.size else math.nan
            std = float(np.std(finite_or_inf)) if finite_or_inf.size else math.nan
        info = METRICS.get(name) or DERIVED.get(name)
        out[f"{name}_mean"] = mean
        out[f"{name}_std"] = std
        out[f"{name}_worst10"] = worst_decile_mean(v, True if info is None else info.higher_is_worse)
    return out


__all__ = [
    "DERIVED", "METRICS", "SEGMENT_JUMP_TOL",
    "SETTLE_ANGLE", "SETTLE_DWELL", "SETTLE_POSITION", "MetricInfo", "aggregate", "chattering",
    "control_energy", "empty_metrics", "episode_metrics", "fill_episode_metrics",
    "iae", "rmse", "segment_starts", "settling_times", "worst_decile_mean",
]
