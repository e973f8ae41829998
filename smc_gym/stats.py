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
  The resampling is that of :func:`scipy.stats.bootstrap` with one sample per
  seed (``paired=False`` resamples each sample on its own, which is exactly the
  stratification), percentile intervals as in rliable, written out in numpy to
  the bit (tested against scipy) so that the metrics of a table row, which
  share their resamples, are resampled together
  (:func:`stratified_bootstraps`). A deterministic controller is the
  one-stratum case: a plain bootstrap over its episodes.

The point estimates are the mean and the interquartile mean (IQM: the mean of
the middle 50 % of the pooled values, ``scipy.stats.trim_mean(x, 0.25)``),
which is robust to the odd failed seed yet uses half the data, unlike a
median.

Two policies run on the same episodes are compared pair by pair, which two
rows' intervals cannot do (what the episodes share, their initial state and
disturbance, cancels in the difference):

* **A metric's mean difference**: :func:`paired_bootstrap`, a bootstrap that
  resamples the episodes, each with the pairs of every training seed on it
  (the seeds held fixed, as above; the pairs of one episode together), with
  the p-value of its percentile interval's inversion.
* **A binary outcome** (success): McNemar's exact test on the discordant
  episodes, :func:`mcnemar_exact`.
* **The many comparisons of a table**: Holm's step-down correction,
  :func:`holm`, which holds the family-wise error rate under any dependence.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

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


def iqm(values: np.ndarray, axis: int = -1, overwrite_input: bool = False) -> np.ndarray | float:
    """The interquartile mean: the mean of the middle 50 % of ``values``.

    The same numbers as ``scipy.stats.trim_mean(values, 0.25, axis=axis)``, bit for bit (tested): the same
    partition around the two cuts, then the mean of what lies between them, in the order the partition
    left it (the order of a sum decides its last bits). Written out, so that the bootstrap, which calls it
    on a few thousand resamples at once, skips scipy's per-call input handling. ``overwrite_input``:
    partition ``values`` (an ndarray) in place instead of a copy.
    """
    a = np.asarray(values)
    if a.size == 0:
        return np.nan
    n = a.shape[axis]
    low_cut = int(0.25 * n)
    high_cut = n - low_cut
    if overwrite_input:
        a.partition((low_cut, high_cut - 1), axis)
        parted = a
    else:
        parted = np.partition(a, (low_cut, high_cut - 1), axis)
    middle = [slice(None)] * parted.ndim
    middle[axis] = slice(low_cut, high_cut)
    trimmed = parted[tuple(middle)]
    if not np.issubdtype(trimmed.dtype, np.floating):
        trimmed = trimmed.astype(np.float64)
    return np.mean(trimmed, axis=axis)


def _mean(values: np.ndarray, axis: int = -1) -> np.ndarray | float:
    return np.mean(values, axis=axis)


STATISTICS: dict[str, Callable[..., np.ndarray | float]] = {"mean": _mean, "iqm": iqm}

# Resampled values held at once (8 bytes each): metrics that share their resample indices are resampled
# together in groups of at most this many values.
_MAX_RESAMPLED_VALUES = 1 << 22
# Resample indices kept for reuse (up to 16 layouts) only up to this many (8 bytes each).
_MAX_KEPT_INDICES = 1 << 18


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95 % interval: ``value`` in ``[low, high]``."""

    value: float
    low: float
    high: float


@dataclass(frozen=True)
class _Pool:
    """One set of strata, ready to resample.

    ``pooled`` is the strata's values in their order (the point estimates). ``resampled_order`` is the
    order of a resampled pool: the strata of two or more values in their order, then the strata of one
    value (the constants), as scipy's bootstrap pooled them; ``None`` if every resample is the same pool
    (all values equal, or no stratum of two or more). ``layout`` (the sizes of the resampled strata, the
    number of constants) decides the resample indices, so pools of one layout share them.
    """

    pooled: np.ndarray
    resampled_order: np.ndarray | None
    layout: tuple[tuple[int, ...], int]


def _pool(strata: Sequence[Sequence[float]]) -> _Pool:
    samples = [np.asarray(s, dtype=np.float64).ravel() for s in strata]
    if not samples or any(s.size == 0 for s in samples):
        raise ValueError(f"strata must be one or more non-empty sequences, got sizes {[s.size for s in samples]}")
    pooled = np.concatenate(samples)
    if not np.isfinite(pooled).all():
        raise ValueError("strata must hold finite values only (summarise an undefined metric where it is defined)")
    varying = [s for s in samples if s.size > 1]
    fixed = [s for s in samples if s.size == 1]
    layout = (tuple(s.size for s in varying), len(fixed))
    if not varying or np.ptp(pooled) == 0.0:
        return _Pool(pooled, None, layout)
    return _Pool(pooled, np.concatenate(varying + fixed), layout)


def _resample_indices(layout: tuple[tuple[int, ...], int], n_resamples: int, seed: Any) -> np.ndarray:
    """``(n_resamples, pool size)`` indices into a pool of ``layout``: row ``b`` picks resample ``b``.

    The draws are scipy's bootstrap's with ``rng=np.random.default_rng(seed)``: for each resampled
    stratum in order, ``rng.integers(0, size, (n_resamples, size))``; here offset to the stratum's
    place in the pool, so that one gather builds the whole resampled pool. A table's rows mostly share
    a few layouts (the same episodes per seed), so the indices of small ones are kept: shared, never to
    be written (not flagged read-only, which makes ``np.take`` copy them on every call, 7x its time).
    """
    if isinstance(seed, (int, np.integer)) and n_resamples * (sum(layout[0]) + layout[1]) <= _MAX_KEPT_INDICES:
        return _kept_resample_indices(layout, n_resamples, int(seed))
    return _draw_resample_indices(layout, n_resamples, seed)


@functools.lru_cache(maxsize=16)
def _kept_resample_indices(layout: tuple[tuple[int, ...], int], n_resamples: int, seed: int) -> np.ndarray:
    return _draw_resample_indices(layout, n_resamples, seed)


def _draw_resample_indices(layout: tuple[tuple[int, ...], int], n_resamples: int, seed: Any) -> np.ndarray:
    sizes, n_fixed = layout
    rng = np.random.default_rng(seed)
    indices = np.empty((n_resamples, sum(sizes) + n_fixed), dtype=np.int64)
    start = 0
    for size in sizes:
        block = indices[:, start:start + size]
        block[...] = rng.integers(0, size, (n_resamples, size), dtype=np.int64)
        block += start
        start += size
    indices[:, start:] = np.arange(start, start + n_fixed)
    return indices


def _percentile_interval(theta: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    """The percentile interval of each row of ``theta`` (resampled statistics, resamples last).

    ``scipy.stats.quantile(theta, [alpha, 1 - alpha], axis=-1)`` with its default ``method="linear"``,
    written out operation for operation (the same bits): the sorted values ``y``, ``j + g = p (n - 1)``
    as scipy computes it (``p n + (1 - p)``, 1-based), ``(1 - g) y[j] + g y[j + 1]``; a row holding a NaN
    gives NaN.
    """
    alpha = np.asarray((1 - confidence) / 2, dtype=np.float64)
    p = np.stack([alpha, 1 - alpha])
    n = np.float64(theta.shape[-1])
    position = p * n + (1 - p)
    upper = position // 1
    lower = upper - 1
    g = position % 1
    g[lower < 0] = 0
    lower = np.clip(lower, 0.0, n - 1).astype(np.int64)
    upper = np.clip(upper, 0.0, n - 1).astype(np.int64)
    ordered = np.sort(theta, axis=-1)
    ends = (1 - g) * ordered[..., lower] + g * ordered[..., upper]
    ends[np.isnan(theta).any(axis=-1)] = np.nan
    return ends[..., 0], ends[..., 1]


def _check_options(statistics: Sequence[str], confidence: float, n_resamples: int) -> None:
    for statistic in statistics:
        if statistic not in STATISTICS:
            raise ValueError(f"statistic must be one of {sorted(STATISTICS)}, got {statistic!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)) or n_resamples < 1:
        raise ValueError(f"n_resamples must be an integer >= 1, got {n_resamples!r}")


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

    The numbers are those of ``scipy.stats.bootstrap`` with one sample per stratum of two or more values
    (``paired=False``, ``vectorized=True``, ``method="percentile"``,
    ``rng=np.random.default_rng(seed)``), the constants joining each resampled pool, to the bit (tested);
    :func:`stratified_bootstraps` computes several at once.
    """
    return stratified_bootstraps([strata], (statistic,), confidence, n_resamples, seed)[0][statistic]


def stratified_bootstraps(strata_sets: Sequence[Sequence[Sequence[float]]],
                          statistics: Sequence[str] = ("mean", "iqm"), confidence: float = 0.95,
                          n_resamples: int = N_RESAMPLES, seed: int = 0) -> list[dict[str, Estimate]]:
    """:func:`stratified_bootstrap` of every set of strata (a table row's metrics, say) and statistic,
    computed together: ``out[k][s] == stratified_bootstrap(strata_sets[k], s, confidence, n_resamples,
    seed)``, the same numbers to the bit (tested).

    With one seed, strata of the same sizes get the same resample indices, whatever their values and
    statistic: the indices are drawn once per layout of sizes, the resamples of all the sets of that
    layout gathered at once, and each statistic reduces them all in one call (row by row, the same
    arithmetic as one set alone).

    Raises:
        TypeError: ``statistics`` is a single string, not a sequence of names.
        ValueError: as :func:`stratified_bootstrap`, for any set or statistic.
    """
    if isinstance(statistics, str):
        raise TypeError(f"statistics must be a sequence of names such as ('mean', 'iqm'), got {statistics!r}")
    statistics = tuple(dict.fromkeys(statistics))
    _check_options(statistics, confidence, n_resamples)
    pools = [_pool(strata) for strata in strata_sets]
    out: list[dict[str, Estimate]] = []
    by_layout: dict[tuple[tuple[int, ...], int], list[int]] = {}
    for k, pool in enumerate(pools):
        values = {s: float(STATISTICS[s](pool.pooled)) for s in statistics}
        out.append({s: Estimate(v, v, v) for s, v in values.items()})
        if pool.resampled_order is not None:
            by_layout.setdefault(pool.layout, []).append(k)
    for layout, members in by_layout.items():
        indices = _resample_indices(layout, int(n_resamples), seed)
        per_group = max(1, _MAX_RESAMPLED_VALUES // indices.size)
        for first in range(0, len(members), per_group):
            group = members[first:first + per_group]
            # np.take, not fancy indexing, which would lay the result out metric-fastest: the reductions
            # must run along contiguous rows, as on scipy's concatenated resamples, to add in its order.
            resampled = np.take(np.stack([pools[k].resampled_order for k in group]), indices, axis=1)
            # The iqm partitions the resamples in place (no copy of them): after the statistics that read them.
            for s in sorted(statistics, key=lambda s: s == "iqm"):
                theta = iqm(resampled, overwrite_input=True) if s == "iqm" else STATISTICS[s](resampled, axis=-1)
                lows, highs = _percentile_interval(theta, confidence)
                for k, low, high in zip(group, lows.tolist(), highs.tolist()):
                    out[k][s] = Estimate(out[k][s].value, low, high)
    return out



# Paired resamples: enough that the smallest p-value a paired bootstrap can give, 2 / 10001 = 2.0e-4, still
# passes Holm's correction at 0.05 over a table of up to 250 comparisons (the default evaluation's largest
# has 8 policies x 10 metrics = 80); 2000 would leave nothing separable past 50.
PAIRED_RESAMPLES = 10_000


@dataclass(frozen=True)
class PairedEstimate:
    """A mean paired difference with its 95 % interval and a two-sided p-value of "no difference".

    Attributes:
        value: the mean of the per-pair differences.
        low, high: its bootstrap percentile interval, over the episodes.
        p_value: the bootstrap's two-sided p-value of a zero mean difference (:func:`paired_bootstrap`).
        n_episodes: the episodes (the resampled units); ``n_pairs``: the pairs on them.
    """

    value: float
    low: float
    high: float
    p_value: float
    n_episodes: int
    n_pairs: int


def paired_bootstrap(differences_by_episode: Sequence[Sequence[float]], confidence: float = 0.95,
                     n_resamples: int = PAIRED_RESAMPLES, seed: int = 0) -> PairedEstimate:
    """The mean of paired differences (policy minus reference), its bootstrap interval over the
    episodes, and the bootstrap's two-sided p-value of a zero mean difference.

    Args:
        differences_by_episode: per episode (a reset seed both policies ran), the differences of its
            pairs of runs: one for two controllers that are not trained; for a trained policy, one per
            training seed (each seed's run of the episode against the reference's). The episodes are
            resampled, each with all its pairs: every training seed keeps its number of pairs in every
            resample (held fixed, as in :func:`stratified_bootstrap`), and the pairs of one episode, which
            share its initial state and disturbance (and, against a controller, its one run), stay together.
        confidence: the interval's level.
        n_resamples: bootstrap resamples (the p-value's resolution: it is never below
            ``2 / (n_resamples + 1)``).
        seed: the resampling's random seed.

    Returns:
        The :class:`PairedEstimate`: the mean over all the pairs, and over the resampled episodes
        ``sum(differences) / number of pairs``, whose percentile interval it gives; with one pair per
        episode, ``scipy.stats.bootstrap`` of the differences (``method="percentile"``,
        ``rng=np.random.default_rng(seed)``), with several ``scipy.stats.bootstrap(..., paired=True)`` of
        the episodes' sums and counts (the same resamples; tested). The p-value is the percentile
        interval's inversion, twice the smaller share of resampled means on either side of 0 (a resampled
        mean of exactly 0 counts to both), with the Monte Carlo correction of Davison & Hinkley (1997,
        eq. 4.11): ``p = min(1, 2 min(1 + #{m* <= 0}, 1 + #{m* >= 0}) / (n_resamples + 1))``; so ``p < 1 -
        confidence`` where the interval excludes 0, up to a resample or two at its end. It is raised to at
        least ``2 ** (1 - n)`` for ``n`` episodes, the smallest p-value of the exact sign-flip test of
        ``n`` paired values: the bootstrap alone gives its smallest p to any few episodes of one sign (every
        resample of 3 positive differences is positive), claiming what 3 episodes cannot show (a sign
        test's p there is 0.25).

    Raises:
        ValueError: no episode, an episode without a pair, a non-finite difference, or a bad option.
    """
    return paired_bootstraps([differences_by_episode], confidence, n_resamples, seed)[0]


def paired_bootstraps(difference_sets: Sequence[Sequence[Sequence[float]]], confidence: float = 0.95,
                      n_resamples: int = PAIRED_RESAMPLES, seed: int = 0) -> list[PairedEstimate]:
    """:func:`paired_bootstrap` of every set of episodes, computed together: ``out[k] ==
    paired_bootstrap(difference_sets[k], confidence, n_resamples, seed)``.

    With one seed, sets of the same number of episodes get the same resample indices. A resampled
    mean is the product of the resample's counts (how often it drew each episode) with the episodes'
    sums of differences, over that with their numbers of pairs: a vector-matrix product per set, many
    times faster than gathering the resamples, and the same numbers up to rounding.

    Raises:
        ValueError: as :func:`paired_bootstrap`, for any set.
    """
    _check_options(("mean",), confidence, n_resamples)
    sums, counts = zip(*(_episode_sums(episodes) for episodes in difference_sets)) if difference_sets else ((), ())
    by_size: dict[int, list[int]] = {}
    for k, total in enumerate(sums):
        by_size.setdefault(total.size, []).append(k)
    out: list[PairedEstimate | None] = [None] * len(sums)
    for size, members in by_size.items():
        drawn = _draw_resample_indices(((size,), 0), int(n_resamples), seed)
        rows = np.arange(n_resamples, dtype=np.int64)[:, None] * size
        times = np.bincount((drawn + rows).ravel(), minlength=n_resamples * size).reshape(n_resamples, size)
        times_t = np.ascontiguousarray(times.T, dtype=np.float64)
        per_group = max(1, _MAX_RESAMPLED_VALUES // n_resamples)
        for first in range(0, len(members), per_group):
            group = members[first:first + per_group]
            # One vector-matrix product per set, never a matrix product of several: its rounding would
            # then depend on which other sets share the call.
            theta = np.stack([(sums[k] @ times_t) / (counts[k] @ times_t) for k in group])
            lows, highs = _percentile_interval(theta, confidence)
            below, above = (theta <= 0.0).sum(axis=-1).tolist(), (theta >= 0.0).sum(axis=-1).tolist()
            for j, k in enumerate(group):
                p = min(1.0, 2.0 * (1 + min(below[j], above[j])) / (n_resamples + 1))
                out[k] = PairedEstimate(float(sums[k].sum() / counts[k].sum()), float(lows[j]), float(highs[j]),
                                        max(p, min(1.0, 2.0 ** (1 - size))), size, int(counts[k].sum()))
    return out  # type: ignore[return-value]


def _episode_sums(episodes: Sequence[Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Each episode's sum of differences and number of pairs, checked."""
    pairs = [np.asarray(e, dtype=np.float64).ravel() for e in episodes]
    if not pairs or any(e.size == 0 for e in pairs):
        raise ValueError(f"differences must be one or more episodes of one or more pairs each, got sizes "
                         f"{[e.size for e in pairs]}")
    if not all(np.isfinite(e).all() for e in pairs):
        raise ValueError("differences must be finite (pair the episodes where the metric is defined for both)")
    return np.array([math.fsum(e) for e in pairs]), np.array([float(e.size) for e in pairs])


def mcnemar_exact(b: int, c: int) -> float:
    """McNemar's exact test of paired binary outcomes: the two-sided p-value of ``b`` against ``c``.

    ``b``: the pairs where only the first of the two succeeded; ``c``: where only the second did (the
    discordant pairs; the concordant ones say nothing about a difference). Under "no difference" each
    discordant pair falls either way with probability 1/2, so ``b`` is binomial(``b + c``, 1/2) and
    ``p = min(1, 2 P(X <= min(b, c)))`` (``scipy.stats.binomtest(b, b + c, 0.5).pvalue``, tested),
    computed in exact integer arithmetic; ``1.0`` without discordant pairs. E.g. ``b = 1``, ``c = 9``:
    ``2 (1 + 10) / 2^10 = 0.0215``; ``b = 0``, ``c = 5``: ``2 / 2^5 = 0.0625``, five discordant pairs all
    one way being too few for 0.05.

    Raises:
        TypeError: ``b`` or ``c`` is not an integer.
        ValueError: ``b`` or ``c`` is negative.
    """
    for name, value in (("b", b), ("c", c)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name} must be an integer count of discordant pairs, got {value!r}")
        if value < 0:
            raise ValueError(f"{name} must be >= 0, got {value!r}")
    n, k = int(b) + int(c), min(int(b), int(c))
    if n == 0:
        return 1.0
    # Integer arithmetic, one correctly rounded division: no underflow of 2^-n for large n.
    tail = sum(math.comb(n, i) for i in range(k + 1))
    return min(1.0, 2 * tail / 2 ** n)


def holm(p_values: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjustment of a family's p-values, in their order.

    With the ``m`` finite p-values sorted, ``p_(1) <= ... <= p_(m)``, the adjusted ``i``-th is
    ``min(1, max_{j <= i} (m - j + 1) p_(j))``; a hypothesis is rejected at level ``alpha`` where
    its adjusted p-value is ``<= alpha``: the family-wise error rate stays at most ``alpha`` whatever
    the dependence between the tests (Holm 1979). E.g. ``[0.01, 0.04, 0.03, 0.005]`` gives ``[0.03,
    0.06, 0.06, 0.02]``. A NaN (no test) stays NaN and does not count in ``m``.

    Raises:
        ValueError: a p-value outside ``[0, 1]`` (or infinite).
    """
    p = np.asarray(p_values, dtype=np.float64).ravel()
    tested = ~np.isnan(p)
    if ((p[tested] < 0.0) | (p[tested] > 1.0)).any():
        raise ValueError(f"p_values must be in [0, 1] (or NaN: no test), got {p[tested].tolist()}")
    out = np.full(p.shape, np.nan)
    where = np.flatnonzero(tested)
    order = where[np.argsort(p[where], kind="stable")]
    m = order.size
    steps = (m - np.arange(m)) * p[order]
    out[order] = np.minimum(1.0, np.maximum.accumulate(steps))
    return out

__all__ = ["N_RESAMPLES", "PAIRED_RESAMPLES", "STATISTICS", "Z95", "Estimate", "PairedEstimate", "holm", "iqm",
           "mcnemar_exact", "paired_bootstrap", "paired_bootstraps", "stratified_bootstrap", "stratified_bootstraps",
           "wilson_interval"]
