"""Interval estimates for the comparison tables.

Two kinds of uncertainty meet in the tables, and each gets the interval its
sampling scheme calls for:

* **A success rate** (how many of ``n`` episodes reached the horizon): the
  Wilson score interval, which, unlike the normal approximation, stays inside
  ``[0, 1]`` and keeps its coverage at rates of 0 and 1, where the robustness
  sweeps live (Wilson 1927; Brown, Cai & DasGupta 2001).
* **A metric averaged over episodes of several training seeds** (an RL
  algorithm's RMSE, say): a stratified bootstrap that resamples episodes
  *within* each training seed and pools them, as rliable does (Agarwal et al.
  2021). Each seed keeps its number of episodes in every resample, so the
  interval never pretends that episodes of one seed are independent runs.
  The resampling is :func:`scipy.stats.bootstrap` with one sample per seed
  (``paired=False`` resamples each sample on its own, which is exactly the
  stratification), percentile intervals as in rliable. A deterministic
  controller is the one-stratum case: a plain bootstrap over its episodes.

The point estimates are the mean and the interquartile mean (IQM: the mean of
the middle 50 % of the pooled values, ``scipy.stats.trim_mean(x, 0.25)``),
which is robust to the odd failed seed yet uses half the data, unlike a
median.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

# z for a two-sided 95 % interval: the 0.975 quantile of the standard normal (scipy.stats.norm.ppf(0.975),
# tested). Written out, so that importing this module does not import scipy.stats (~0.4 s): a process
# that only writes the tables (the evaluation's parent) never needs it.
Z95 = 1.959963984540054

# Bootstrap resamples: enough that the percentile end points move by well
# under the tables' printed precision between seeds of the resampling.
N_RESAMPLES = 2000


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval ``(low, high)`` of a success rate ``successes / n``.

    ``center = (p + z^2 / 2n) / (1 + z^2 / n)``,
    ``half = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2)``, with ``z``
    the two-sided normal quantile of ``confidence``. ``0 / 10`` gives
    ``(0, 0.2775)`` at 95 %.

    Raises:
        TypeError: ``successes`` or ``n`` is not an integer.
        ValueError: ``n < 1``, ``successes`` outside ``[0, n]``, or
            ``confidence`` outside ``(0, 1)``.
    """
    for name, value in (("successes", successes), ("n", n)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name} must be an integer, got {value!r}")
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n!r}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n] = [0, {n}], got {successes!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if confidence == 0.95:
        z = Z95
    else:
        from scipy import stats as scipy_stats

        z = float(scipy_stats.norm.ppf(0.5 + confidence / 2))
    p = successes / n
    z2n = z * z / n
    center = (p + z2n / 2) / (1 + z2n)
    half = z / (1 + z2n) * math.sqrt(p * (1 - p) / n + z2n / (4 * n))
    # At 0/n and n/n one end is exactly 0 or 1; the formula gets there only
    # up to rounding.
    low = 0.0 if successes == 0 else center - half
    high = 1.0 if successes == n else center + half
    return low, high


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray | float:
    """The interquartile mean: the mean of the middle 50 % of ``values``."""
    from scipy import stats as scipy_stats

    return scipy_stats.trim_mean(values, 0.25, axis=axis)


def _mean(values: np.ndarray, axis: int = -1) -> np.ndarray | float:
    return np.mean(values, axis=axis)


STATISTICS: dict[str, Callable[..., np.ndarray | float]] = {"mean": _mean, "iqm": iqm}


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95 % interval: ``value`` in ``[low, high]``."""

    value: float
    low: float
    high: float


def stratified_bootstrap(strata: Sequence[Sequence[float]], statistic: str = "mean",
                         confidence: float = 0.95, n_resamples: int = N_RESAMPLES,
                         seed: int = 0) -> Estimate:
    """``statistic`` of the pooled values of ``strata`` with a stratified
    bootstrap percentile interval.

    Args:
        strata: one sequence of per-episode values per training seed (a
            deterministic controller: one stratum). Every stratum keeps its size
            in each resample (a stratum of one value is that value in each).
        statistic: ``"mean"`` or ``"iqm"`` of the pooled values.
        confidence: the interval's level.
        n_resamples: bootstrap resamples.
        seed: the resampling's random seed (the tables are reproducible).

    Returns:
        The :class:`Estimate`. Non-finite values are refused, not dropped: a
        metric that is undefined for some episodes (a settling time of an
        episode that never settled) must be summarised by the caller over the
        episodes where it is defined.
    """
    if statistic not in STATISTICS:
        raise ValueError(f"statistic must be one of {sorted(STATISTICS)}, got {statistic!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be an integer >= 1, got {n_resamples!r}")
    samples = [np.asarray(s, dtype=np.float64).ravel() for s in strata]
    if not samples or any(s.size == 0 for s in samples):
        raise ValueError(f"strata must be one or more non-empty sequences, got sizes {[s.size for s in samples]}")
    pooled = np.concatenate(samples)
    if not np.isfinite(pooled).all():
        raise ValueError("strata must hold finite values only (summarise an undefined metric where it is defined)")
    reduce = STATISTICS[statistic]
    value = float(reduce(pooled))
    if np.ptp(pooled) == 0.0:
        # Every resample is the same number: the interval is that point
        # (scipy warns and returns NaN on a degenerate distribution).
        return Estimate(value, value, value)

    # A stratum of one episode is that episode in every resample (scipy refuses samples of one
    # value): it joins each resampled pool as a constant.
    varying = tuple(s for s in samples if s.size > 1)
    fixed = np.concatenate([s for s in samples if s.size == 1] or [np.empty(0)])
    if not varying:
        return Estimate(value, value, value)

    def pooled_statistic(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        if fixed.size:
            shape = (*resampled[0].shape[:-1], fixed.size)
            resampled = (*resampled, np.broadcast_to(fixed, shape))
        return reduce(np.concatenate(resampled, axis=axis), axis=axis)

    from scipy import stats as scipy_stats

    result = scipy_stats.bootstrap(varying, pooled_statistic, n_resamples=int(n_resamples),
                                    paired=False, vectorized=True, confidence_level=confidence,
                                    method="percentile", rng=np.random.default_rng(seed))
    low, high = result.confidence_interval
    return Estimate(value, float(low), float(high))


__all__ = ["N_RESAMPLES", "STATISTICS", "Z95", "Estimate", "iqm", "stratified_bootstrap", "wilson_interval"]
