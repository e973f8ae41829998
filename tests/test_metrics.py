"""Each metric against a hand-computed case: closed-form integrals of known
signals, the settling time of a known exponential step response, and the
per-episode glue on a synthetic record whose every metric is known."""

import math

import numpy as np
import pytest

from smc_gym.metrics import (
    METRICS,
    aggregate,
    chattering,
    control_energy,
    episode_metrics,
    iae,
    rmse,
    segment_starts,
    settling_times,
    worst_decile_mean,
)
from smc_gym.references import Ramp, Square
from smc_gym.rollouts import Rollouts

DT = 0.01


def test_rmse_of_known_signals():
    t = np.arange(1000) * (2 * math.pi / 1000)  # exactly one period, uniform samples
    assert rmse(3.0 * np.sin(t)) == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)
    assert rmse(np.full(7, -0.25)) == pytest.approx(0.25, rel=1e-15)
    assert rmse(np.array([3.0, 4.0])) == pytest.approx(math.sqrt(12.5))


def test_sums_run_in_sample_order_and_stay_close_to_the_exact_sum():
    # The metrics sum left to right (so that a recorder accumulating them while the episode runs gets the same
    # bits): the running sum of float64 additions in order, and within 1e-13 of the exactly rounded sum
    # (math.fsum) over an episode's 6000 samples of mixed magnitude.
    x = np.random.default_rng(3).normal(size=6001) * np.geomspace(1e-3, 10.0, 6001)
    in_order = 0.0
    for v in (x * x).tolist():
        in_order += v
    assert rmse(x) == math.sqrt(in_order / x.size)
    assert rmse(x) == pytest.approx(math.sqrt(math.fsum((x * x).tolist()) / x.size), rel=1e-13)
    u = x[:-1]
    assert control_energy(u, DT) == pytest.approx(DT * math.fsum((u * u).tolist()), rel=1e-13)
    assert chattering(u, DT) == pytest.approx(math.fsum(np.abs(np.diff(u)).tolist()) / (u.size * DT), rel=1e-13)
    assert math.isnan(rmse(np.zeros(0)))


def test_iae_of_known_signals():
    # Trapezoidal rule is exact for a piecewise-linear |e|: |t - 1| on [0, 3] has area 0.5 + 2 = 2.5.
    t = np.arange(301) * DT
    assert iae(t - 1.0, DT) == pytest.approx(2.5, abs=1e-12)
    # integral of |sin t| over [0, 2 pi] = 4 (trapezoid error O(dt^2)).
    n = 10_000
    h = 2 * math.pi / n
    assert iae(np.sin(np.arange(n + 1) * h), h) == pytest.approx(4.0, abs=1e-6)
    assert iae(np.array([5.0]), DT) == 0.0


def test_control_energy_of_known_forces():
    # Constant 3 N for 200 steps of 0.01 s: 9 N^2 * 2 s.
    assert control_energy(np.full(200, 3.0), DT) == pytest.approx(18.0, rel=1e-12)
    # A sin(w t) over whole periods, zero-order hold: integral = A^2 T / 2.
    w, periods = 2.0, 3
    steps = round(periods * 2 * math.pi / w / DT)
    h = periods * 2 * math.pi / w / steps
    u = 4.0 * np.sin(w * np.arange(steps) * h)
    assert control_energy(u, h) == pytest.approx(16.0 * steps * h / 2, rel=1e-10)


def test_chattering_is_total_variation_per_second():
    # u = A sin(w t) over whole periods: variation 4 A per period of 2 pi / w, so 2 A w / pi per second.
    A, w = 10.0, 3.0
    steps = 20_000
    h = 4 * (2 * math.pi / w) / steps  # four whole periods
    u = A * np.sin(w * np.arange(steps) * h)
    assert chattering(u, h) == pytest.approx(2 * A * w / math.pi, rel=1e-3)
    # Bang-bang +-50 N every step: each step changes by 100 N.
    bang = 50.0 * (-1.0) ** np.arange(100)
    assert chattering(bang, DT) == pytest.approx(99 * 100.0 / (100 * DT))
    assert chattering(np.full(50, 7.0), DT) == 0.0


def test_segment_starts_of_square_and_ramp():
    t = np.arange(6001) * DT
    x_d, x_dot_d, _ = Square().batch(t)
    starts = segment_starts(x_d, x_dot_d, DT)
    # x_d = -2 for 20 <= t <= 40: the first sample at -2 is t = 20, the first back at +2 is t = 40.01.
    assert t[starts].tolist() == pytest.approx([0.0, 20.0, 40.01])
    x_d, x_dot_d, _ = Ramp(1.0).batch(t)
    assert segment_starts(x_d, x_dot_d, DT).tolist() == [0]


def test_settling_time_of_exponential_step_responses():
    # Segment 0 from t = 0: e = 1.0 exp(-t / 0.5), theta = 0; band |e| <= 0.05 is entered at
    # t = 0.5 ln(20). Segment 1 from t = 10: e = -2 exp(-(t-10)/1), theta = 0.3 exp(-(t-10)/0.4);
    # e enters at ln(40), theta at 0.4 ln(15); the later one counts.
    t = np.arange(2001) * DT
    e = np.where(t < 10, np.exp(-t / 0.5), -2.0 * np.exp(-(t - 10.0)))
    theta = np.where(t < 10, 0.0, 0.3 * np.exp(-(t - 10.0) / 0.4))
    ts = settling_times(t, e, theta, np.array([0, 1000]))
    assert ts[0] == pytest.approx(0.5 * math.log(20.0), abs=DT)
    assert ts[1] == pytest.approx(max(math.log(40.0), 0.4 * math.log(15.0)), abs=DT)
    # The first sample inside the band, not before it.
    assert abs(e[round(ts[0] / DT)]) <= 0.05 < abs(e[round(ts[0] / DT) - 1])


def test_settling_time_special_cases():
    t = np.arange(1001) * DT
    inside = np.zeros_like(t)
    assert settling_times(t, inside, inside, np.array([0])).tolist() == [0.0]
    # A sustained oscillation of 0.1 m never stays within 0.05 m.
    assert settling_times(t, 0.1 * np.sin(5 * t), inside, np.array([0])).tolist() == [math.inf]
    # Settled, then leaves the band at the last sample (e.g. a fall): never settles.
    late = inside.copy()
    late[-1] = 1.0
    assert settling_times(t, late, inside, np.array([0])).tolist() == [math.inf]
    # Entering the band 1 s before the end is too late to count (dwell 2 s); 3 s before counts.
    enters = np.where(t < 9.0, 1.0, 0.0)
    assert settling_times(t, enters, inside, np.array([0])).tolist() == [math.inf]
    enters = np.where(t < 7.0, 1.0, 0.0)
    assert settling_times(t, enters, inside, np.array([0])).tolist() == pytest.approx([7.0])
    # The episode ended (600 valid samples) before the second segment started: NaN.
    ts = settling_times(t, inside, inside, np.array([0, 700]), n_samples=600)
    assert ts[0] == 0.0 and math.isnan(ts[1])
    # A NaN sample counts as outside the band.
    nan_end = inside.copy()
    nan_end[-1] = math.nan
    assert settling_times(t, inside, nan_end, np.array([0])).tolist() == [math.inf]


def test_worst_decile_mean_direction_and_size():
    v = np.arange(1.0, 21.0)  # 20 values: the worst 10 % is 2 values
    assert worst_decile_mean(v, higher_is_worse=True) == pytest.approx(19.5)
    assert worst_decile_mean(v, higher_is_worse=False) == pytest.approx(1.5)
    assert worst_decile_mean(np.array([3.0, math.nan, 1.0, 2.0]), True) == 3.0  # ceil(0.3) = 1, NaN ignored
    assert math.isnan(worst_decile_mean(np.array([math.nan]), True))
    assert worst_decile_mean(np.array([1.0, math.inf]), True) == math.inf


def test_aggregate_mean_std_worst():
    agg = aggregate({"rmse_x": np.array([1.0, 2.0, 3.0, 6.0]), "return": np.array([10.0, 20.0, 30.0, 40.0]),
                     "final_K_hat": np.full(4, math.nan)})
    assert agg["rmse_x_mean"] == 3.0 and agg["rmse_x_std"] == pytest.approx(math.sqrt(3.5))
    assert agg["rmse_x_worst10"] == 6.0 and agg["return_worst10"] == 10.0
    assert math.isnan(agg["final_K_hat_mean"]) and math.isnan(agg["final_K_hat_worst10"])


def synthetic_rollouts() -> Rollouts:
    """Two episodes of a 10 s task whose every metric is known in closed form.

    Episode 0 survives 1000 steps: theta = 0.1 sin(t), x_d = 0, x = 0.2 cos(t)... chosen so the
    sums are exact on the grid: x - x_d = 0.2 (constant), force = 3 (constant) except it
    alternates +-3 in the last 100 steps, rewards 0.5 each, policy_state (K_hat) = 2 + k.
    Episode 1 falls after 250 steps with theta = 2.0 at its last sample.
    """
    n, steps = 2, 1000
    time = np.arange(steps + 1) * DT
    state = np.full((n, steps + 1, 4), math.nan)
    reference = np.full((n, steps + 1, 2), math.nan)
    force = np.full((n, steps), math.nan)
    reward = np.full((n, steps), math.nan)
    policy_state = np.full((n, steps), math.nan)
    # episode 0
    state[0, :, 0] = 0.1 * np.sin(time)
    state[0, :, 2] = 5.0 + 0.2
    reference[0, :, 0] = 5.0
    reference[0, :, 1] = 0.0
    force[0] = 3.0
    force[0, 900:] = 3.0 * (-1.0) ** np.arange(100)
    reward[0] = 0.5
    policy_state[0] = 2.0 + np.arange(steps)
    # episode 1: 250 steps, at rest on the reference then a fall at the last sample
    L1 = 250
    state[1, : L1 + 1, 0] = 0.0
    state[1, L1, 0] = 2.0
    state[1, : L1 + 1, 2] = 0.0
    reference[1, : L1 + 1] = 0.0
    force[1, :L1] = 0.0
    reward[1, :L1] = 1.0
    reward[1, L1 - 1] = 0.0
    policy_state[1, :L1] = 7.0
    return Rollouts(policy="X", task="custom", scenario="custom", dt=DT, seeds=np.array([1, 2]), time=time,
                    state=state, observation=np.zeros((n, steps + 1, 4), np.float32), reference=reference,
                    action=force / 50.0, force=force, reward=reward, disturbance=np.zeros((n, steps)),
                    length=np.array([steps, L1]), terminated=np.array([False, True]),
                    failure=np.array(["", "fallen"]), params=np.zeros((n, 3)), policy_state=policy_state)


def test_episode_metrics_on_a_synthetic_record():
    m = episode_metrics(synthetic_rollouts())
    assert set(m) == set(METRICS)
    assert m["success"].tolist() == [1.0, 0.0]
    assert m["rmse_x"][0] == pytest.approx(0.2) and m["rmse_x"][1] == 0.0
    theta0 = 0.1 * np.sin(np.arange(1001) * DT)
    assert m["rmse_theta"][0] == pytest.approx(math.sqrt(np.mean(theta0**2)), rel=1e-12)
    assert m["rmse_theta"][1] == pytest.approx(2.0 / math.sqrt(251))
    assert m["iae_x"][0] == pytest.approx(0.2 * 10.0) and m["iae_x"][1] == 0.0
    assert m["max_abs_theta"][0] == pytest.approx(0.1, abs=1e-6) and m["max_abs_theta"][1] == 2.0
    # theta = 0.1 sin t leaves the 0.02 band every half period up to the end: never settles.
    assert m["settling_time"][0] == math.inf and m["settled"][0] == 0.0
    assert m["settling_time"][1] == math.inf  # it fell
    assert m["control_energy"][0] == pytest.approx(9.0 * 10.0) and m["control_energy"][1] == 0.0
    # Variation: one jump 3 -> 3 (none) then 99 alternations of 6 N, over 10 s.
    assert m["chattering"][0] == pytest.approx(99 * 6.0 / 10.0)
    assert m["return"].tolist() == pytest.approx([500.0, 249.0])
    assert m["final_K_hat"].tolist() == [2.0 + 999, 7.0]
