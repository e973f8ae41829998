"""Intervals against hand-worked cases and textbook facts, not against the code."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy import stats as scipy_stats

from smc_gym import stats
from smc_gym.stats import Z95, holm, iqm, mcnemar_exact, stratified_bootstrap, stratified_bootstraps, wilson_interval


def test_wilson_hand_worked_cases():
    # z = 1.959964, z^2 = 3.841459. 0/10: upper = z^2 / (n + z^2) = 0.277533.
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.277533), abs=1e-6)
    assert wilson_interval(10, 10) == pytest.approx((0.722467, 1.0), abs=1e-6)
    # 5/10: center 0.5, half = z/(1 + z^2/n) sqrt(0.025 + z^2/400) = 0.263407.
    assert wilson_interval(5, 10) == pytest.approx((0.236593, 0.763407), abs=1e-6)
    # The end points are exact, not a rounding away.
    assert wilson_interval(0, 7)[0] == 0.0 and wilson_interval(7, 7)[1] == 1.0


def test_wilson_matches_the_closed_form_of_its_inverted_score_test():
    # The Wilson interval is where the score statistic |p - q| / sqrt(q (1-q) / n)
    # equals z: check both end points solve that equation.
    z = scipy_stats.norm.ppf(0.975)
    for k, n in ((3, 20), (17, 20), (49, 50), (1, 3)):
        p = k / n
        for q in wilson_interval(k, n):
            if 0.0 < q < 1.0:
                assert abs(p - q) / math.sqrt(q * (1 - q) / n) == pytest.approx(z, rel=1e-9)


def test_wilson_coverage_is_near_nominal():
    # Monte Carlo coverage at n = 50: Wilson's coverage oscillates around 95 %
    # (Brown, Cai & DasGupta 2001 report roughly 0.93-0.97 for such n and p).
    rng = np.random.default_rng(0)
    for p in (0.5, 0.8, 0.95):
        hits = [lo <= p <= hi for lo, hi in (wilson_interval(int(k), 50) for k in rng.binomial(50, p, 4000))]
        assert 0.92 <= np.mean(hits) <= 0.98


def test_wilson_refuses_bad_input():
    with pytest.raises(TypeError, match="successes"):
        wilson_interval(2.0, 10)
    with pytest.raises(ValueError, match=r"successes must be in \[0, n\]"):
        wilson_interval(11, 10)
    with pytest.raises(ValueError, match="n must be"):
        wilson_interval(0, 0)


def test_iqm_hand_worked():
    # 8 values: the lowest and highest 2 are trimmed, mean of 3, 4, 5, 6.
    assert iqm(np.array([1, 2, 3, 4, 5, 6, 7, 100.0])) == 4.5


def test_bootstrap_is_stratified_by_seed():
    # Seed A's episodes are all 0, seed B's all 1: resampling within each seed
    # keeps 10 of each, so every resampled mean is exactly 0.5. A bootstrap that
    # pooled the episodes as if they were runs would give about 0.5 +- 0.22.
    est = stratified_bootstrap([[0.0] * 10, [1.0] * 10])
    assert (est.value, est.low, est.high) == (0.5, 0.5, 0.5)


def test_bootstrap_one_stratum_matches_the_t_interval_of_a_normal_mean():
    # For a large normal sample the bootstrap percentile interval of the mean
    # approaches mean +- 1.96 s / sqrt(n).
    x = np.random.default_rng(1).normal(3.0, 2.0, 400)
    est = stratified_bootstrap([x])
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert est.value == pytest.approx(x.mean())
    assert est.low == pytest.approx(x.mean() - half, abs=0.15 * half)
    assert est.high == pytest.approx(x.mean() + half, abs=0.15 * half)


def test_bootstrap_iqm_and_reproducibility():
    rng = np.random.default_rng(2)
    strata = [rng.normal(0, 1, 30), rng.normal(1, 1, 30), rng.normal(0.5, 1, 30)]
    a = stratified_bootstrap(strata, "iqm", seed=7)
    assert a == stratified_bootstrap(strata, "iqm", seed=7)
    assert a.value == pytest.approx(scipy_stats.trim_mean(np.concatenate(strata), 0.25))
    assert a.low < a.value < a.high


def test_bootstrap_refuses_bad_input():
    with pytest.raises(ValueError, match="statistic"):
        stratified_bootstrap([[1.0, 2.0]], "median")
    with pytest.raises(ValueError, match="non-empty"):
        stratified_bootstrap([[1.0], []])
    with pytest.raises(ValueError, match="finite"):
        stratified_bootstrap([[1.0, float("nan")]])


def test_a_stratum_of_one_episode_is_held_fixed():
    # Seed A has one defined value (5.0), seed B the values 0 and 1. Every resample keeps A's 5.0
    # and draws B's two values with replacement: the pooled mean is (5 + b1 + b2) / 3 with
    # b1 + b2 in {0, 1, 2}, so the interval's end points are among 5/3, 2, 7/3, and the value is 2.
    est = stratified_bootstrap([[5.0], [0.0, 1.0]])
    assert est.value == 2.0
    assert est.low == pytest.approx(5 / 3) and est.high == pytest.approx(7 / 3)
    # Strata that are all single values are constant: the interval is the point.
    assert stratified_bootstrap([[1.0], [3.0]]) == stratified_bootstrap([[1.0], [3.0]], n_resamples=5)
    assert stratified_bootstrap([[1.0], [3.0]]).low == 2.0


def test_z95_is_the_normal_quantile():
    assert Z95 == float(scipy_stats.norm.ppf(0.975))


# ---- The resampling is scipy's, to the bit ----------------------------------------------------------------


def _scipy_reference(strata, statistic, confidence=0.95, n_resamples=2000, seed=0):
    """The tables' intervals as scipy computes them: ``scipy.stats.bootstrap`` with one sample per
    stratum of two or more values, the strata of one value joining every resampled pool as constants,
    the statistic ``np.mean`` or ``scipy.stats.trim_mean(., 0.25)`` of the pool."""
    samples = [np.asarray(s, dtype=np.float64) for s in strata]
    pooled = np.concatenate(samples)
    reduce = (lambda x, axis=-1: np.mean(x, axis=axis)) if statistic == "mean" else \
        (lambda x, axis=-1: scipy_stats.trim_mean(x, 0.25, axis=axis))
    value = float(reduce(pooled))
    varying = tuple(s for s in samples if s.size > 1)
    fixed = np.concatenate([s for s in samples if s.size == 1] or [np.empty(0)])
    if not varying or np.ptp(pooled) == 0.0:
        return value, value, value

    def pooled_statistic(*resampled, axis=-1):
        if fixed.size:
            resampled = (*resampled, np.broadcast_to(fixed, (*resampled[0].shape[:-1], fixed.size)))
        return reduce(np.concatenate(resampled, axis=axis), axis=axis)

    # scipy warns about its standard error (of one resample; of huge values), which is not used here.
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        result = scipy_stats.bootstrap(varying, pooled_statistic, n_resamples=n_resamples, paired=False,
                                       vectorized=True, confidence_level=confidence, method="percentile",
                                       rng=np.random.default_rng(seed))
    return value, float(result.confidence_interval.low), float(result.confidence_interval.high)


def _random_strata(rng, kind):
    sizes = rng.integers(1, 41, rng.integers(1, 7))
    if kind == "normal":
        return [rng.normal(rng.normal(0, 3), rng.exponential(2), n) for n in sizes]
    if kind == "ties":  # few distinct values, as a success flag or a rounded metric has
        return [rng.integers(0, 4, n).astype(np.float64) for n in sizes]
    if kind == "rounded":
        return [np.round(rng.normal(5, 2, n), 1) for n in sizes]
    return [rng.lognormal(0, 2, n) * 10.0 ** rng.integers(-3, 4) for n in sizes]  # skewed, many magnitudes


def _as_tuple(estimate):
    return estimate.value, estimate.low, estimate.high


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["normal", "ties", "rounded", "skewed"])
def test_bootstrap_equals_scipy_bootstrap_exactly(kind):
    rng = np.random.default_rng({"normal": 10, "ties": 11, "rounded": 12, "skewed": 13}[kind])
    for case in range(30):
        strata = _random_strata(rng, kind)
        confidence = (0.95, 0.9, 0.99, 0.5, 0.8)[case % 5]
        n_resamples = (2000, 2000, 333, 2, 1)[case % 5] if case < 25 else 2000
        seed = int(rng.integers(0, 1000))
        for statistic in ("mean", "iqm"):
            expected = _scipy_reference(strata, statistic, confidence, n_resamples, seed)
            got = stratified_bootstrap(strata, statistic, confidence, n_resamples, seed)
            assert _as_tuple(got) == expected, (kind, case, statistic, [len(s) for s in strata])


def test_bootstrap_equals_scipy_bootstrap_in_the_edge_layouts():
    rng = np.random.default_rng(20)
    cases = [
        [[5.0], [0.0, 1.0]],                       # a constant joins the resampled pool
        [[2.0], rng.normal(0, 1, 7), [3.0], rng.normal(0, 1, 2), [-1.0]],  # constants between the strata
        [rng.normal(0, 1, 40)] * 6,                 # the largest layout of the tables' kind
        [[0.0, 0.0, 1.0], [1.0, 1.0], [0.0, 1.0]],  # 0/1 values
        [[-0.0, 0.0, 1.0]],                         # zeros of both signs
        [[1e300, -1e300, 3.0, 4.0]],                # sums that cancel
    ]
    for strata in cases:
        for statistic in ("mean", "iqm"):
            for seed in (0, 1, 12345):
                expected = _scipy_reference(strata, statistic, 0.95, 2000, seed)
                assert _as_tuple(stratified_bootstrap(strata, statistic, seed=seed)) == expected
    # A seed that is not an integer (not kept with the resample indices) draws the same numbers.
    strata = [rng.normal(0, 1, 9), rng.normal(1, 1, 5)]
    seq = np.random.SeedSequence(7)
    got = stratified_bootstrap(strata, "iqm", seed=np.random.SeedSequence(7))
    assert _as_tuple(got) == _scipy_reference(strata, "iqm", seed=seq)


@pytest.mark.slow
def test_batched_bootstraps_equal_one_call_each():
    # A table row's metrics: most share a layout (the same episodes), some do not (a metric defined on
    # fewer episodes), some are constant, some have a stratum of one value.
    rng = np.random.default_rng(30)
    sets = []
    for _ in range(12):
        sets.append([rng.normal(0, 1, 20), rng.exponential(1, 17), rng.normal(3, 1, 20)])
    sets += [[rng.normal(0, 1, 20), rng.normal(0, 1, 3)], [[4.0] * 20, [4.0] * 17, [4.0] * 20],
             [[1.0], rng.normal(0, 1, 16)], [[2.0], [3.0]], [rng.integers(0, 2, 20).astype(float)] * 3]
    for statistics in (("mean", "iqm"), ("iqm", "mean"), ("iqm",), ("mean", "mean", "iqm", "iqm")):
        for confidence, seed in ((0.95, 0), (0.9, 3)):
            batched = stratified_bootstraps(sets, statistics, confidence, seed=seed)
            assert len(batched) == len(sets)
            for strata, estimates in zip(sets, batched):
                assert list(estimates) == list(dict.fromkeys(statistics))
                for statistic, estimate in estimates.items():
                    assert estimate == stratified_bootstrap(strata, statistic, confidence, seed=seed)
    assert stratified_bootstraps([], ("mean",)) == []


def test_batched_bootstraps_in_groups_equal_one_group(monkeypatch):
    # Sets of one layout are resampled together in groups that bound the memory: the group size must
    # not change a bit (each row reduces alone).
    rng = np.random.default_rng(31)
    sets = [[rng.normal(0, 1, 25), rng.normal(0, 1, 11)] for _ in range(7)]
    together = stratified_bootstraps(sets)
    monkeypatch.setattr(stats, "_MAX_RESAMPLED_VALUES", 3 * 2000 * 36)  # groups of 3, 3 and 1
    assert stratified_bootstraps(sets) == together
    monkeypatch.setattr(stats, "_MAX_RESAMPLED_VALUES", 1)  # one set at a time
    assert stratified_bootstraps(sets) == together


def test_kept_resample_indices_are_the_drawn_ones_and_stay_so():
    layout = ((20, 3), 2)
    kept = stats._resample_indices(layout, 2000, 0)
    assert np.array_equal(kept, stats._draw_resample_indices(layout, 2000, 0))
    stratified_bootstraps([[np.arange(20.0), [1.0, 2.0, 3.0], [4.0], [5.0]]] * 3)  # uses the kept ones
    assert stats._resample_indices(layout, 2000, 0) is kept
    assert np.array_equal(kept, stats._draw_resample_indices(layout, 2000, 0))
    # Each stratum's columns index its own place in the pool; the constants are the last two columns.
    assert kept[:, :20].min() == 0 and kept[:, :20].max() == 19
    assert kept[:, 20:23].min() == 20 and kept[:, 20:23].max() == 22
    assert (kept[:, 23:] == [23, 24]).all()


def test_iqm_equals_scipy_trim_mean_exactly():
    rng = np.random.default_rng(40)
    for n in (1, 2, 3, 4, 5, 8, 13, 20, 39, 40, 101):
        x = rng.normal(0, 1, (300, n)) * 10.0 ** rng.integers(-3, 4, (300, 1))
        ties = rng.integers(0, 3, (300, n)).astype(np.float64) / 3
        for a in (x, ties):
            assert np.array_equal(iqm(a), scipy_stats.trim_mean(a, 0.25, axis=-1))
            assert np.array_equal(iqm(a.T, axis=0), scipy_stats.trim_mean(a.T, 0.25, axis=0))
            assert iqm(a[0]) == scipy_stats.trim_mean(a[0], 0.25)
            # Stacked rows reduce as each row alone (the batched bootstrap relies on it).
            stacked = np.stack([a, a[::-1], a * 3])
            assert np.array_equal(iqm(stacked)[1], iqm(a[::-1]))
            assert np.array_equal(iqm(stacked.copy(), overwrite_input=True), iqm(stacked))
    ints = rng.integers(0, 100, (50, 17))
    assert np.array_equal(iqm(ints), scipy_stats.trim_mean(ints, 0.25, axis=-1))


def test_percentile_interval_equals_scipy_quantile_exactly():
    rng = np.random.default_rng(50)
    for n in (1, 2, 3, 10, 999, 2000):
        theta = np.round(rng.normal(0, 1, (5, n)), int(rng.integers(1, 6)))  # ties too
        for confidence in (0.95, 0.9, 0.5, 0.999, 0.01):
            low, high = stats._percentile_interval(theta, confidence)
            alpha = np.asarray((1 - confidence) / 2)
            expected = scipy_stats.quantile(theta, np.stack([alpha, 1 - alpha]), axis=-1)
            assert np.array_equal(low, expected[:, 0]) and np.array_equal(high, expected[:, 1])
    with_nan = np.array([[1.0, np.nan, 3.0], [1.0, 2.0, 3.0]])
    low, high = stats._percentile_interval(with_nan, 0.95)
    # Linear interpolation of 1, 2, 3 at p = 0.025 and 0.975: 1 + 2 p = 1.05 and 3 - 2 (1 - p) = 2.95.
    assert np.isnan(low[0]) and np.isnan(high[0])
    assert (low[1], high[1]) == pytest.approx((1.05, 2.95), abs=1e-12)


def test_batched_bootstraps_refuse_bad_input():
    with pytest.raises(TypeError, match="statistics must be a sequence"):
        stratified_bootstraps([[[1.0, 2.0]]], "mean")
    with pytest.raises(ValueError, match="statistic must be one of"):
        stratified_bootstraps([[[1.0, 2.0]]], ("mean", "median"))
    with pytest.raises(ValueError, match="confidence"):
        stratified_bootstraps([[[1.0, 2.0]]], confidence=1.0)
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="n_resamples"):
            stratified_bootstraps([[[1.0, 2.0]]], n_resamples=bad)
    with pytest.raises(ValueError, match="finite"):
        stratified_bootstraps([[[1.0, 2.0]], [[1.0, math.inf]]])
    with pytest.raises(ValueError, match="non-empty"):
        stratified_bootstraps([[[1.0, 2.0]], []])


def test_importing_the_tables_does_not_import_scipy_stats():
    code = "import sys, smc_gym.stats, smc_gym.tables; sys.exit('scipy.stats' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# ---- Paired comparisons -----------------------------------------------------------------------------------


def test_mcnemar_hand_worked_cases():
    # b = 2, c = 12: 14 discordant pairs; P(X <= 2) for X ~ binomial(14, 1/2) is
    # (C(14,0) + C(14,1) + C(14,2)) / 2^14 = (1 + 14 + 91) / 16384, doubled: 212 / 16384.
    assert mcnemar_exact(2, 12) == 212 / 16384 == 0.012939453125
    assert mcnemar_exact(12, 2) == mcnemar_exact(2, 12)  # two-sided: the same either way
    # b = 1, c = 9: 2 (1 + 10) / 1024; b = 2, c = 8: 2 (1 + 10 + 45) / 1024.
    assert mcnemar_exact(1, 9) == 22 / 1024 and mcnemar_exact(2, 8) == 112 / 1024
    # Five discordant pairs all one way: 2 / 32 = 0.0625, not below 0.05.
    assert mcnemar_exact(0, 5) == 0.0625 and mcnemar_exact(0, 6) == 0.03125
    # No discordant pair, or as many each way: no evidence (the doubled tail is capped at 1).
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(7, 7) == 1.0 and mcnemar_exact(3, 4) == 1.0


def test_mcnemar_equals_scipy_binomtest():
    # McNemar's exact test is the two-sided binomial test of b successes in b + c trials at 1/2.
    for b in range(0, 41, 3):
        for c in range(0, 41, 4):
            if b + c:
                assert mcnemar_exact(b, c) == pytest.approx(scipy_stats.binomtest(b, b + c, 0.5).pvalue,
                                                            rel=1e-12, abs=0), (b, c)
    # Large counts: exact integer arithmetic, no underflow of 2^-n.
    assert mcnemar_exact(450, 550) == pytest.approx(scipy_stats.binomtest(450, 1000, 0.5).pvalue, rel=1e-9)
    assert mcnemar_exact(0, 1060) == 2.0 ** -1059 > 0.0  # 2 / 2^1060, a subnormal float, not 0


def test_mcnemar_refuses_bad_counts():
    with pytest.raises(TypeError, match="b must be an integer"):
        mcnemar_exact(1.0, 2)
    with pytest.raises(TypeError, match="c must be an integer"):
        mcnemar_exact(1, True)
    with pytest.raises(ValueError, match="c must be >= 0, got -1"):
        mcnemar_exact(1, -1)


def test_holm_hand_worked():
    # Sorted: 0.005, 0.01, 0.03, 0.04 (m = 4) -> 4 x 0.005 = 0.02, 3 x 0.01 = 0.03, 2 x 0.03 = 0.06,
    # max(0.06, 1 x 0.04) = 0.06; back in the given order:
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02], abs=1e-15)
    # Capped at 1; a NaN is no test: it stays NaN and m counts the others only (m = 2 here).
    assert holm([0.5, 0.6]).tolist() == [1.0, 1.0]
    out = holm([np.nan, 0.01, 0.2])
    assert np.isnan(out[0]) and out[1:] == pytest.approx([0.02, 0.2])
    assert holm([]).size == 0
    with pytest.raises(ValueError, match=r"p_values must be in \[0, 1\]"):
        holm([0.2, 1.5])


def test_holm_rejects_what_the_step_down_procedure_rejects():
    # Holm's procedure as stated (Holm 1979): walk the sorted p-values, reject while
    # p_(i) <= alpha / (m - i + 1), stop at the first that is not. The adjusted p-values must
    # reject exactly those at every alpha.
    rng = np.random.default_rng(60)
    for _ in range(200):
        m = int(rng.integers(1, 30))
        p = np.where(rng.random(m) < 0.5, rng.random(m) * 0.01, rng.random(m))
        adjusted = holm(p)
        for alpha in (0.01, 0.05, 0.1):
            rejected = np.zeros(m, dtype=bool)
            for i, k in enumerate(np.argsort(p, kind="stable")):
                if p[k] > alpha / (m - i):
                    break
                rejected[k] = True
            assert np.array_equal(adjusted <= alpha, rejected)


def test_holm_holds_the_family_wise_error_rate():
    # 20 true null hypotheses (uniform p-values), 4000 families: at most 5 % of them may reject any.
    p = np.random.default_rng(61).random((4000, 20))
    any_rejected = np.array([(holm(row) <= 0.05).any() for row in p])
    assert any_rejected.mean() <= 0.06


def _scipy_paired(episodes, n_resamples, seed):
    """The paired interval and p-value as scipy computes them: ``scipy.stats.bootstrap`` of the
    differences (one pair per episode), or, with several pairs per episode, ``paired=True`` over the
    episodes' sums and numbers of pairs with the statistic sum / number; the p-value counted from the
    resampled means scipy keeps."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if all(len(e) == 1 for e in episodes):
            data, paired = (np.array([e[0] for e in episodes], dtype=np.float64),), False
            statistic = np.mean
        else:
            data, paired = (np.array([np.sum(e) for e in episodes]), np.array([float(len(e)) for e in episodes])), True

            def statistic(sums, counts, axis=-1):
                return sums.sum(axis=axis) / counts.sum(axis=axis)
        result = scipy_stats.bootstrap(data, statistic, n_resamples=n_resamples, paired=paired, vectorized=True,
                                       method="percentile", rng=np.random.default_rng(seed))
    means = result.bootstrap_distribution
    p = min(1.0, 2 * (1 + min(int((means <= 0).sum()), int((means >= 0).sum()))) / (n_resamples + 1))
    return float(result.confidence_interval.low), float(result.confidence_interval.high), p


def test_paired_bootstrap_equals_scipy_bootstrap_of_the_episodes():
    rng = np.random.default_rng(62)
    cases = [[[d] for d in rng.normal(0.2, 1.0, 20)],                         # two controllers
             [rng.normal(0.1, 1.0, 3) for _ in range(20)],                    # three seeds against one run
             [rng.normal(-0.3, 2.0, int(rng.integers(1, 4))) for _ in range(17)],  # pairs missing here and there
             # Success differences: -1, 0, 1; the resampled means that are exactly 0 count to both sides.
             [rng.integers(-1, 2, 3).astype(np.float64) for _ in range(20)]]
    for episodes in cases:
        for n_resamples, seed in ((10_000, 0), (2000, 5)):
            got = stats.paired_bootstrap(episodes, n_resamples=n_resamples, seed=seed)
            low, high, p = _scipy_paired(episodes, n_resamples, seed)
            pooled = np.concatenate(episodes)
            assert got.value == pytest.approx(pooled.mean(), rel=1e-14)
            assert (got.low, got.high) == pytest.approx((low, high), rel=1e-12, abs=1e-15)
            assert got.p_value == max(p, 2.0 ** (1 - len(episodes)))
            assert (got.n_episodes, got.n_pairs) == (len(episodes), pooled.size)
    # Batched: the same numbers as one call each.
    assert stats.paired_bootstraps(cases) == [stats.paired_bootstrap(e) for e in cases]


def test_paired_bootstrap_refuses_bad_input():
    with pytest.raises(ValueError, match="one or more episodes of one or more pairs"):
        stats.paired_bootstrap([[1.0], []])
    with pytest.raises(ValueError, match="one or more episodes"):
        stats.paired_bootstrap([])
    with pytest.raises(ValueError, match="finite"):
        stats.paired_bootstrap([[1.0], [math.nan]])
    with pytest.raises(ValueError, match="confidence"):
        stats.paired_bootstrap([[1.0], [2.0]], confidence=95)


def test_paired_p_value_cannot_claim_more_than_its_episodes_show():
    # Every resample of 3 positive differences is positive, yet the exact sign-flip test of 3 pairs
    # cannot go below 2 / 2^3 = 0.25: the p-value is raised to that.
    assert stats.paired_bootstrap([[1.0], [2.0], [3.0]]).p_value == 0.25
    assert stats.paired_bootstrap([[4.0, 5.0, 6.0]]).p_value == 1.0  # one episode, however many pairs
    # 20 equal non-zero differences: the bootstrap's resolution, 2 / 10001, is the larger bound.
    constant = stats.paired_bootstrap([[0.5]] * 20)
    assert (constant.value, constant.low, constant.high, constant.p_value) == (0.5, 0.5, 0.5, 2 / 10001)
    assert stats.paired_bootstrap([[0.0]] * 20).p_value == 1.0


def test_paired_p_value_agrees_with_the_interval():
    # p < 0.05 where the 95 % interval excludes 0, except within a resample or two of the edge.
    rng = np.random.default_rng(63)
    sets = [[rng.normal(rng.uniform(-0.8, 0.8), 1.0, 3) for _ in range(20)] for _ in range(300)]
    disagree = 0
    for estimate in stats.paired_bootstraps(sets):
        excludes = estimate.low > 0 or estimate.high < 0
        if excludes != (estimate.p_value < 0.05):
            disagree += 1
            assert abs(estimate.p_value - 0.05) < 0.002
    assert disagree <= 3


def _seeds_against_one_run(rng, n_comparisons, difference):
    """Synthetic comparisons shaped as the evaluation's default: a trained policy's 3 seeds x 20 episodes
    against one run of a controller on the same 20 episodes. Each episode has a shared difficulty z
    (skewed; the pairing cancels it) and the reference its own noise on it, which all 3 seeds' pairs of
    the episode share; each seed its own offset. Returns (per-episode pairs, per-seed differences)."""
    offsets = difference + np.array([-0.2, 0.0, 0.2])  # per seed; their mean is the difference
    by_episode, by_seed = [], []
    for _ in range(n_comparisons):
        z = rng.exponential(1.0, 20)
        reference = z + rng.normal(0, 0.5, 20)
        policy = z + offsets[:, None] + rng.normal(0, 0.5, (3, 20)) + 0.3 * rng.standard_t(4, (3, 20))
        differences = policy - reference  # (seed, episode)
        by_episode.append(list(differences.T))
        by_seed.append(list(differences))
    return by_episode, by_seed


def test_paired_interval_covers_a_known_difference():
    # 1000 comparisons with a true mean difference of 0.3: the 95 % interval must cover it in 92-98 %.
    # (It covers about 93.5 %: a percentile bootstrap of 20 episodes resamples with the variance's n, not
    # n - 1, a 2.5 % narrower interval, and the normal's quantile, not t's; 4000 replications of this and
    # of normal noise give 93.4-93.9 %.)
    by_episode, by_seed = _seeds_against_one_run(np.random.default_rng(64), 1000, 0.3)
    covered = np.mean([e.low <= 0.3 <= e.high for e in stats.paired_bootstraps(by_episode)])
    assert 0.92 <= covered <= 0.98, covered
    # Resampling each seed's pairs apart (stratified_bootstrap of the per-seed differences) would break
    # the episode that a run of the reference gives all three seeds' pairs: it counts the reference's
    # noise on 20 episodes as if it were on 60, and its interval covers far less often: its variance is
    # 0.43/60 + 0.25/60 against the true 0.43/60 + 0.25/20, a 0.76 times narrower interval that covers ~85 %.
    apart = np.mean([e["mean"].low <= 0.3 <= e["mean"].high for e in stratified_bootstraps(by_seed, ("mean",))])
    assert apart < 0.90, apart
    # With no difference, about 5 % reject at 0.05 (6-7 %: the complement of the coverage above).
    null, _ = _seeds_against_one_run(np.random.default_rng(65), 1000, 0.0)
    assert 0.03 <= np.mean([e.p_value <= 0.05 for e in stats.paired_bootstraps(null)]) <= 0.09


def test_paired_interval_is_tighter_than_the_unpaired_one_on_correlated_pairs():
    # Pairs that share most of their variation (correlation 0.9, equal variances): the variance of a
    # difference is 2 s^2 (1 - rho) paired, 2 s^2 unpaired, so the paired interval is sqrt(1 - rho) =
    # 0.32 times as wide as the unpaired one (the bootstrap of mean(y) - mean(x), x and y resampled apart).
    rng = np.random.default_rng(65)
    n, rho = 200, 0.9
    shared = rng.normal(0, 1, n)
    x = np.sqrt(rho) * shared + np.sqrt(1 - rho) * rng.normal(0, 1, n)
    y = 0.1 + np.sqrt(rho) * shared + np.sqrt(1 - rho) * rng.normal(0, 1, n)
    paired = stats.paired_bootstrap((y - x)[:, None])
    draws = np.random.default_rng(0)
    unpaired = y[draws.integers(0, n, (10_000, n))].mean(axis=1) - x[draws.integers(0, n, (10_000, n))].mean(axis=1)
    low, high = np.percentile(unpaired, [2.5, 97.5])
    ratio = (paired.high - paired.low) / (high - low)
    assert 0.25 <= ratio <= 0.40, ratio
    # The unpaired interval holds 0 (the overlap reading sees no difference); the paired one excludes it.
    assert low < 0 < high and paired.low > 0
