"""Intervals against hand-worked cases and textbook facts, not against the code."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from smc_gym.stats import Z95, iqm, stratified_bootstrap, wilson_interval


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
