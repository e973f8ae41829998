"""Tests of smc_gym.controllers.observers and .output_feedback against independent facts: Levant's
differentiator's sliding phase (the backward difference) and its sqrt(noise) accuracy, the
high-gain observer's decay and peaking (worked by hand for the double pole), the Kalman gain from
scipy's DARE written out here, LQG's separation principle, the per-env memory, and the named
baselines on positions-only envs."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.controllers import (
    BASELINES,
    LQR,
    AdaptiveDecoupledSMC,
    HighGainObserver,
    KalmanFilter,
    LevantDifferentiator,
    OutputFeedback,
    linearise,
)
from smc_gym.controllers.observers import acceleration_bounds, levant_explicit_step, levant_implicit_step
from smc_gym.dynamics import CartPoleParams
from smc_gym.evaluation import rollout
from smc_gym.vector_env import CartPoleVectorEnv

OUTPUT_FEEDBACK = ("asmc-levant", "asmc-hgo", "lqg")
THESIS_STATE = [-0.5, 0.0, 0.5, 0.0]
C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
# Two double integrators in the full observation's layout: (theta, theta_dot), (e3, e4).
DOUBLE_INTEGRATORS = np.array([[0.0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]])


def _differentiate(step, y: np.ndarray, L: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    z0, z1 = np.array([y[0]]), np.zeros(1)
    out0, out1 = [z0[0]], [z1[0]]
    for sample in y[1:]:
        z0, z1 = step(z0, z1, np.array([sample]), L, dt)
        out0.append(z0[0])
        out1.append(z1[0])
    return np.array(out0), np.array(out1)


# ------------------------------------------------------------------- Levant


def test_implicit_levant_reaches_the_backward_difference_in_finite_time():
    """Sliding phase by hand: if z0 = y_k and z1 = (y_k - y_(k-1)) / dt, the predicted error
    a = -(y_(k+1) - 2 y_k + y_(k-1)) has |a| <= dt^2 max|y''| <= dt^2 l2 L, so s = 0 again and
    z1 becomes the next backward difference: exact, with error <= dt max|y''| / 2 + dt^2 max|y'''| / 6."""
    dt, L = 0.01, 1.0
    t = np.arange(0, 20, dt)
    y = np.sin(t)  # |y''| <= 1 = L
    z0, z1 = _differentiate(levant_implicit_step, y, L, dt)
    after = t >= 3.0  # from a zero derivative estimate (the true one is 1), the reaching is over by then
    np.testing.assert_array_equal(z0[after], y[after])
    backward = np.diff(y) / dt
    np.testing.assert_allclose(z1[1:][after[1:]], backward[after[1:]], rtol=0, atol=1e-9)
    assert np.max(np.abs(z1[after] - np.cos(t[after]))) <= dt / 2 + dt ** 2 / 6 + 1e-9
    assert abs(z1[1] - 1.0) > 0.5  # it did start away from the derivative


def test_explicit_levant_jumps_by_dt_l2_L_at_every_sample():
    """The explicit form's z1 moves by exactly dt l2 L each sample (sign(z0 - y) is never 0 on a
    sine), whatever the signal: the discretisation chattering the implicit form removes."""
    dt, L = 0.01, 50.0
    t = np.arange(0, 5, dt)
    _, z1 = _differentiate(levant_explicit_step, np.sin(t), L, dt)
    np.testing.assert_allclose(np.abs(np.diff(z1[100:])), dt * 1.1 * L, rtol=1e-9)


def test_levant_error_scales_as_the_square_root_of_the_noise():
    """Levant (1998): with measurement noise of magnitude eps the derivative error is O((L eps)^(1/2)):
    100 times the noise, about 10 times the error (exponent 0.5 within 0.15), and within a few
    (L eps)^(1/2)."""
    dt, L = 1e-3, 1.0
    t = np.arange(0, 30, dt)
    errors = []
    for eps in (1e-4, 1e-2):
        noise = eps * np.random.default_rng(7).uniform(-1, 1, t.size)
        _, z1 = _differentiate(levant_implicit_step, np.sin(t) + noise, L, dt)
        err = float(np.max(np.abs(z1 - np.cos(t))[t >= 10]))
        assert err <= 5 * math.sqrt(L * eps), (eps, err)
        errors.append(err)
    exponent = math.log(errors[1] / errors[0]) / math.log(100)
    assert 0.35 <= exponent <= 0.65, (errors, exponent)


def test_acceleration_bounds_bound_the_plant_over_the_region():
    p = CartPoleParams()
    th_max, x_max = acceleration_bounds(p, 50.0, 0.4)
    theta, rate, u = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, 61), np.linspace(-12, 12, 25), [-50.0, 50.0])
    s, c = np.sin(theta), np.cos(theta)
    Dn = (4 / 3) * p.m_t - p.m_p * c * c
    for sign in (-1.0, 1.0):  # both models
        th = (p.m_t * p.g * s - p.m_p * p.L * s * c * rate ** 2 + c * u) / (p.L * Dn)
        x = (sign * (4 / 3) * p.m_p * p.L * rate ** 2 * s + p.m_p * p.g * s * c + (4 / 3) * u) / Dn
        assert np.max(np.abs(th)) + 0.4 <= th_max and np.max(np.abs(x)) + 0.4 <= x_max
        assert np.max(np.abs(th)) + 0.4 > 0.7 * th_max  # and not far above
    assert (round(th_max, 1), round(x_max, 1)) == (94.6, 56.6)


# --------------------------------------------------------------- high gain


def _hgo(epsilon: float, dt: float = 1e-3) -> HighGainObserver:
    return HighGainObserver(DOUBLE_INTEGRATORS, np.zeros((4, 1)), dt, epsilon=epsilon, velocity_bound=(5.0, 5.0))


def test_high_gain_observer_error_decays_as_the_double_pole():
    """Position exact at the start, velocity estimate 0 against a true 1: the velocity error of
    e'' + (2/eps) e' + e / eps^2 = 0 with e1(0) = 0, e2(0) = -1: e1 = -t e^(-t/eps) and
    e2 = de1/dt + (2/eps) e1 = -(1 + t/eps) e^(-t/eps)."""
    eps, dt = 0.02, 1e-4
    obs = _hgo(eps, dt)
    t = np.arange(0, 10 * eps, dt)
    state = obs.initial(np.zeros((1, 2)))
    errors = []
    for tk in t[1:]:
        state = obs.update(state, np.array([[tk, tk]]), np.zeros(1))
        errors.append(state[0, 1] - 1.0)
    hand = -(1 + t[1:] / eps) * np.exp(-t[1:] / eps)
    np.testing.assert_allclose(errors, hand, rtol=0, atol=0.01)
    assert abs(errors[-1]) < 1e-3


def test_high_gain_peaking_grows_as_one_over_epsilon_and_the_saturation_bounds_it():
    """An initial position error e0 = 1: by hand the velocity error is -(t / eps^2) e^(-t/eps), whose
    peak is 1 / (e eps); halving eps doubles it. The estimate the controller reads stays within the bound."""
    peaks = {}
    for eps in (0.02, 0.01):
        obs = _hgo(eps)
        state = obs.initial(np.zeros((1, 2)))
        state[0, 0] = 1.0  # a wrong angle estimate
        raw, read = [], []
        for _ in range(200):
            state = obs.update(state, np.zeros((1, 2)), np.zeros(1))
            raw.append(state[0, 1])
            read.append(obs.estimate(state)[0, 1])
        peaks[eps] = max(np.abs(raw))
        np.testing.assert_allclose(peaks[eps], 1 / (math.e * eps), rtol=0.06)
        assert max(np.abs(read)) == 5.0  # saturated at velocity_bound
    np.testing.assert_allclose(peaks[0.01] / peaks[0.02], 2.0, rtol=0.06)


# ------------------------------------------------------------------ Kalman


def _discrete(A, B, dt):
    """Zero-order hold through the series of expm, written out here (not the module's zoh)."""
    n = A.shape[0]
    Ad, S, term = np.eye(n), np.zeros((n, n)), np.eye(n)
    for k in range(1, 30):
        S += term * dt / k  # sum A^(k-1) dt^k / k!
        term = term @ A * dt / k
        Ad += term
    return Ad, S @ B


def test_kalman_gain_is_the_dare_formula():
    p, dt = CartPoleParams(), 0.01
    A, B = linearise(p)
    kf = KalmanFilter(A, B, dt, D=0.4, measurement_std=(0.02, 0.005), model_std=3.0)
    Ad, Bd = _discrete(A, B, dt)
    _, G = _discrete(A, np.array([[0.0], [1], [0], [1]]), dt)
    _, G2 = _discrete(A, np.array([[0.0, 0], [1, 0], [0, 0], [0, 1]]), dt)
    Q = 0.16 * G @ G.T + 9.0 * G2 @ G2.T
    R = np.diag([0.02 ** 2, 0.005 ** 2])
    P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Q, R)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    np.testing.assert_allclose(kf.Ad, Ad, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(kf.Bd, Bd, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(kf.M, M, rtol=1e-8, atol=1e-12)
    # below the floor the design takes the floor
    floored = KalmanFilter(A, B, dt, measurement_std=(0.0, 0.0), noise_floor=0.004)
    np.testing.assert_array_equal(np.diag(floored.R), [0.004 ** 2] * 2)


def test_kalman_error_covariance_matches_the_empirical_one():
    """On the linear model with the stated noises, the error of 4000 independent filters after
    300 steps has the covariance P_post (each variance within 5 standard errors of its estimate)."""
    p, dt = CartPoleParams(), 0.01
    A, B = linearise(p)
    kf = KalmanFilter(A, B, dt, D=0.4, measurement_std=(0.01, 0.01), model_std=3.0)
    _, G2 = _discrete(A, np.array([[0.0, 0], [1, 0], [0, 0], [0, 1]]), dt)
    rng = np.random.default_rng(11)
    n = 4000
    x = np.zeros((n, 4))
    est = kf.initial(x @ C.T)
    for _ in range(300):
        x = x @ kf.Ad.T + (0.4 * rng.standard_normal((n, 1))) @ kf.G.T + (3.0 * rng.standard_normal((n, 2))) @ G2.T
        y = x @ C.T + 0.01 * rng.standard_normal((n, 2))
        est = kf.update(est, y, np.zeros(n))
    empirical = np.var(est - x, axis=0)
    expected = np.diag(kf.P_post)
    np.testing.assert_allclose(empirical, expected, rtol=5 * math.sqrt(2 / n))


def test_lqg_closed_loop_eigenvalues_are_lqrs_and_the_estimators():
    """Separation: on the discretised linear plant, the closed loop of LQR behind the Kalman filter
    (state: the plant's x_k and the estimate x_hat_(k-1)) has the eigenvalues of Ad - Bd K and of
    (I - M C) Ad. The loop's matrix is read from predict, column by column, at small amplitude."""
    env = gym.make("SmcCartPole-stabilise-v0", observe="positions")
    policy = BASELINES["lqg"](env)
    kf, K = policy.observer, policy.controller.K
    scale = 1e-4
    columns = []
    for j in range(8):
        v = np.zeros(8)
        v[j] = scale
        x, prev = v[:4], v[4:]
        force_prev = -K @ prev
        state = np.concatenate([prev, [x[2]], [force_prev]])[None, :]
        action, new = policy.predict((C @ x)[None, :], state, [False])
        x_next = kf.Ad @ x + kf.Bd[:, 0] * (50.0 * float(action[0, 0]))
        columns.append(np.concatenate([x_next, new[0, :4]]) / scale)
    loop = np.array(columns).T
    expected = np.concatenate([np.linalg.eigvals(kf.Ad - kf.Bd @ K[None, :]),
                               np.linalg.eigvals((np.eye(4) - kf.M @ C) @ kf.Ad)])
    got = np.linalg.eigvals(loop)
    for lam in expected:  # float32 actions: a few 1e-6 of the matrix's entries
        assert np.min(np.abs(got - lam)) < 2e-3, (lam, got)
    assert np.max(np.abs(expected)) < 1  # and the loop is stable


# ------------------------------------------------------------ the policy


@pytest.mark.parametrize("name", OUTPUT_FEEDBACK)
def test_batched_predict_equals_single_env_runs(name):
    policy = BASELINES[name](gym.make("SmcCartPole-track-v0", observe="positions"))
    rng = np.random.default_rng(3)
    n = 6
    batch_state, singles = None, [None] * n
    y = rng.uniform([-0.3, -1], [0.3, 1], size=(n, 2))
    for step in range(40):
        y = y + rng.normal(0, 0.01, size=(n, 2))
        starts = rng.random(n) < 0.15 if step else np.ones(n, dtype=bool)
        action, batch_state = policy.predict(y.astype(np.float32), batch_state, starts)
        assert action.shape == (n, 1) and action.dtype == np.float32
        for i in range(n):
            a_i, singles[i] = policy.predict(y[i].astype(np.float32), singles[i], starts[i])
            assert a_i.shape == (1,)
            np.testing.assert_array_equal(a_i, action[i])
            np.testing.assert_array_equal(singles[i], batch_state[i:i + 1])
    assert np.any(np.abs(batch_state[:, [1, 3]]) > 0)  # the velocity estimates did move
    full = np.zeros((n, 4))
    full[:, [0, 2]] = y
    np.testing.assert_array_equal(policy.predict(full, batch_state)[0], policy.predict(y, batch_state)[0])


def test_an_episode_start_restarts_the_observer_and_the_gain():
    policy = BASELINES["asmc-levant"](gym.make("SmcCartPole-stabilise-v0"))
    y = np.array([[0.2, 0.5], [0.1, -0.3]])
    _, state = policy.predict(y)
    for _ in range(20):
        _, state = policy.predict(y * 0.9, state)
        y = y * 0.9
    _, restarted = policy.predict(y, state, [True, False])
    fresh = policy.initial_state(y)
    np.testing.assert_array_equal(restarted[0, :4], fresh[0, :4])
    assert restarted[0, 1] == 0 and restarted[0, 3] == 0
    _, gain_after_one_step = policy.controller.predict(fresh[:1, :4], None)
    assert restarted[0, -1] == gain_after_one_step[0] != state[0, -1]  # K_hat restarted at K_hat0, then adapted once
    _, continued = policy.predict(y, state, [False, False])
    np.testing.assert_array_equal(restarted[1], continued[1])  # the other env went on


def test_a_reference_step_moves_the_estimate_not_the_velocity():
    policy = BASELINES["asmc-levant"](gym.make("SmcCartPole-square-v0"))
    y = np.array([[0.0, 0.0]])
    _, state = policy.predict(y)
    _, state = policy.predict(y, state)
    _, jumped = policy.predict(np.array([[0.0, 4.0]]), state)
    assert jumped[0, 2] == 4.0 and jumped[0, 3] == 0.0
    for _ in range(10):
        _, jumped = policy.predict(np.array([[0.0, 4.0]]), jumped)
    assert jumped[0, 3] == 0.0
    policy.reference_step = None
    seen = state
    for _ in range(11):
        _, seen = policy.predict(np.array([[0.0, 4.0]]), seen)
    assert seen[0, 3] > 3.0  # without the rule the differentiator reports the step as a speed


def _thesis_episode(name: str, observe: str, obs_noise: float = 0.0):
    env = CartPoleVectorEnv(1, task="stabilise", observe=observe, obs_noise=obs_noise)
    policy = BASELINES[name](env)
    return rollout(policy, env, [0], options={"state": np.array([THESIS_STATE])})


@pytest.mark.parametrize("name", ["asmc-levant", "lqg", "asmc-hgo"])
def test_output_feedback_stabilises_the_thesis_case_from_positions(name):
    r = _thesis_episode(name, "positions")
    assert not r.terminated[0] and r.length[0] == 2000
    last = r.observation[0, -200:]
    assert np.max(np.abs(last[:, 0])) < 0.05 and np.max(np.abs(last[:, 2])) < 0.25  # the sine's forced response


def test_a_full_observation_gives_the_positions_bits():
    for name in ("asmc-levant", "lqg"):
        a = _thesis_episode(name, "positions", obs_noise=1.0)
        b = _thesis_episode(name, "state", obs_noise=1.0)
        np.testing.assert_array_equal(a.action, b.action)


def test_bad_input_is_refused_by_name():
    policy = BASELINES["lqg"](gym.make("SmcCartPole-stabilise-v0", observe="positions"))
    for bad in (np.zeros(3), np.zeros((2, 3)), np.zeros((0, 2)), "y", np.zeros((2, 2, 2))):
        with pytest.raises(ValueError, match="observation must"):
            policy.predict(bad)
    with pytest.raises(ValueError, match="finite"):
        policy.predict(np.array([0.1, np.nan]))
    assert policy.predict(np.array([0.1, np.nan, 0.0, np.inf]))[0].shape == (1,)  # the velocities are never read
    with pytest.raises(ValueError, match=r"state must be None or of shape \(1, 6\)"):
        policy.predict(np.zeros(2), np.zeros(4))
    with pytest.raises(TypeError, match="controller must be a smc_gym Controller"):
        OutputFeedback(object(), policy.observer)
    with pytest.raises(ValueError, match="observer.dt"):
        OutputFeedback(LQR(dt=0.02), policy.observer)
    with pytest.raises(ValueError, match="L must be two finite numbers > 0"):
        LevantDifferentiator([1.0, -1.0], 0.01)
    with pytest.raises(ValueError, match="disturbance declares no bound.*L=\\.\\.\\."):
        LevantDifferentiator.from_env(gym.make("SmcCartPole-stabilise-v0", disturbance=lambda t: 0.0))
    with pytest.raises(ValueError, match="measurement_std"):
        KalmanFilter(*linearise(CartPoleParams()), 0.01, measurement_std=(0.1,))
    made = OutputFeedback.from_env(gym.make("SmcCartPole-stabilise-v0"), AdaptiveDecoupledSMC, HighGainObserver,
                                   epsilon=0.05)
    assert made.observer.epsilon == 0.05 and made.name == "ASMC-HGO"


def test_the_baselines_build_from_either_env_and_say_what_they_observe():
    for name in OUTPUT_FEEDBACK:
        for observe in ("state", "positions"):
            policy = BASELINES[name](gym.make("SmcCartPole-track-v0", observe=observe, dt=0.02, max_force=30.0))
            assert policy.observe == "positions" and policy.dt == 0.02 and policy.max_force == 30.0
    assert {n: BASELINES[n](gym.make("SmcCartPole-track-v0")).name for n in OUTPUT_FEEDBACK} == \
        {"asmc-levant": "ASMC-Levant", "asmc-hgo": "ASMC-HGO", "lqg": "LQG"}
    kf = BASELINES["lqg"](gym.make("SmcCartPole-track-v0", obs_noise=2.0)).observer
    np.testing.assert_allclose(np.sqrt(np.diag(kf.R)), [0.02, 0.02])  # designed for the env's sensor


def test_high_gain_observers_discrete_poles_are_the_double_pole_sampled():
    """The error's transition matrix Phi of the exact discretisation has the continuous poles
    -1/eps (double) sampled at dt: exp(-dt / eps) (twice per channel), so the error decays by
    exp(-dt / eps) per period."""
    for eps in (0.01, 0.05):
        obs = _hgo(eps, dt=0.01)
        got = np.sort(np.linalg.eigvals(obs.Phi).real)
        # a double eigenvalue is computed to about sqrt(machine epsilon)
        np.testing.assert_allclose(got, [math.exp(-0.01 / eps)] * 4, rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", ["asmc-levant", "lqg"])
def test_single_and_vector_env_from_positions_give_the_same_bits(name):
    """The baseline on observe="positions" with sensor noise, in the single env (predict's memory
    passed by hand, one row) and in the vector env (through rollout): the same float32 actions bit
    for bit over the whole episode, and the pole kept up."""
    kwargs = {"observe": "positions", "obs_noise": 1.0}
    vector = CartPoleVectorEnv(1, task="stabilise", **kwargs)
    r = rollout(BASELINES[name](vector), vector, [5], options={"state": np.array([THESIS_STATE])})
    single = gym.make("SmcCartPole-stabilise-v0", **kwargs)
    policy = BASELINES[name](single)
    obs, _ = single.reset(seed=5, options={"state": THESIS_STATE})
    assert obs.shape == (2,)
    actions, state, start = [], None, True
    for _ in range(r.length[0]):
        action, state = policy.predict(obs, state, start)
        start = False
        actions.append(action)
        obs, _, terminated, truncated, _ = single.step(action)
        if terminated or truncated:
            break
    assert not terminated and truncated and len(actions) == r.length[0] == 2000
    np.testing.assert_array_equal(np.array(actions, dtype=np.float32).reshape(-1),
                                  np.asarray(r.action[0], dtype=np.float32).reshape(-1)[:len(actions)])


def test_negative_or_zero_gains_are_refused_by_name():
    A, B = linearise(CartPoleParams())
    cases = [
        (lambda: LevantDifferentiator([90.0, 50.0], 0.01, l1=-1.5), "l1 must be"),
        (lambda: LevantDifferentiator([90.0, 50.0], 0.01, l2=0.0), "l2 must be"),
        (lambda: LevantDifferentiator([90.0, np.inf], 0.01), "L must be two finite numbers"),
        (lambda: LevantDifferentiator([90.0, 50.0], -0.01), "dt must be"),
        (lambda: HighGainObserver(A, B, 0.01, epsilon=-0.05), "epsilon must be"),
        (lambda: HighGainObserver(A, B, 0.01, a2=0.0), "a2 must be"),
        (lambda: HighGainObserver(A, B, 0.01, velocity_bound=(12.0, -1.0)), "velocity_bound must be"),
        (lambda: HighGainObserver(np.eye(3), B, 0.01), "A and B must be finite of shapes"),
        (lambda: KalmanFilter(A, B, 0.01, D=-0.4), "D must be"),
        (lambda: KalmanFilter(A, B, 0.01, model_std=-3.0), "model_std must be"),
        (lambda: KalmanFilter(A, B, 0.01, D=0.0, model_std=0.0), "D and model_std are both 0"),
        (lambda: KalmanFilter(A, B, 0.01, measurement_std=(0.01, -0.01)), "measurement_std must be"),
        (lambda: OutputFeedback(LQR(), LevantDifferentiator([90.0, 50.0], 0.01), reference_step=-1.0),
         "reference_step must be"),
        (lambda: OutputFeedback(LQR(), LevantDifferentiator([90.0, 50.0], 0.01), name=""), "name must be"),
    ]
    for make, message in cases:
        with pytest.raises(ValueError, match=message):
            make()


def test_a_full_state_controller_alone_still_refuses_a_positions_env():
    """Only the observer-based baseline reads a positions env: the law it wraps, on its own, is
    refused there (the observer is what makes it output feedback)."""
    env = gym.make("SmcCartPole-stabilise-v0", observe="positions")
    with pytest.raises(ValueError, match="observe"):
        BASELINES["asmc"](env)
    assert BASELINES["asmc-levant"](env).observe == "positions"


@pytest.mark.parametrize("name", OUTPUT_FEEDBACK)
def test_the_compiled_observer_gives_the_readable_forms_bits(name):
    """predict's compiled observer step against OutputFeedback.advance (the numpy form, the
    observer's update): the same float64 bits, on states in and out of Levant's sliding phase, with
    and without a reference step, over 200 periods of a closed loop on random measurements."""
    policy = BASELINES[name](gym.make("SmcCartPole-square-v0"))
    k = policy.observer.size
    rng = np.random.default_rng(21)
    n = 64
    y = rng.uniform([-0.5, -2], [0.5, 2], size=(n, 2))
    _, state = policy.predict(y)
    on_measurement = 0  # entries where the estimate equals the measurement: Levant's sliding phase
    for _ in range(200):
        y = y + rng.normal(0, 0.002, size=(n, 2)) * (1 + 50 * (rng.random((n, 1)) < 0.05))
        y[rng.random(n) < 0.02, 1] += 4.0  # reference steps
        out = np.full((n, policy.width), np.nan)
        assert policy.observer.compiled_advance(state, y, k, k + 1, policy.reference_step, out)
        np.testing.assert_array_equal(out[:, :k].view(np.uint64), policy.advance(state, y).view(np.uint64))
        on_measurement += int(np.sum(out[:, [0, 2]] == y))
        _, state = policy.predict(y, state)
    if name == "asmc-levant":  # both branches of the implicit step were compared
        assert 0.2 * 200 * n * 2 < on_measurement < 0.95 * 200 * n * 2, on_measurement


def test_a_subclass_that_changes_update_runs_its_own_update():
    class Lagging(LevantDifferentiator):
        def update(self, state, y, force):
            return state  # never moves

    base = BASELINES["asmc-levant"](gym.make("SmcCartPole-stabilise-v0")).observer
    policy = OutputFeedback(AdaptiveDecoupledSMC(), Lagging(base.L, base.dt))
    _, state = policy.predict(np.array([[0.1, 0.2]]))
    _, state = policy.predict(np.array([[0.3, 0.4]]), state)
    np.testing.assert_array_equal(state[0, :4], [0.1, 0.0, 0.2, 0.0])


@pytest.mark.parametrize("name", ["asmc-levant", "lqg"])
def test_the_evaluations_batch_equals_one_episode_at_a_time(name):
    """The evaluation's vector-env rollout, which cuts the batch's rows as episodes end, against the
    plain loop of one single env per episode (tests/reference_backends.py), on the square wave with
    sensor noise and episodes that fall: the same bits in every array, the observer's state included."""
    from reference_backends import lockstep, sequential

    from smc_gym.rollouts import Rollouts

    kwargs = dict(n_episodes=4, seed=7, env_kwargs={"horizon": 4.0, "obs_noise": 24.0})
    a = lockstep(BASELINES[name], "square", "mismatch", **kwargs)
    b = sequential(BASELINES[name], "square", "mismatch", **kwargs)
    assert a.terminated.any() and not a.terminated.all()  # the batch was cut while others went on
    for array in Rollouts.ARRAYS:
        x, y = getattr(a, array), getattr(b, array)
        assert x.shape == y.shape, array
        np.testing.assert_array_equal(x, y, err_msg=array)


def test_diagnostics_are_the_laws_on_the_estimate_and_the_actions_predicts():
    policy = BASELINES["asmc-levant"](gym.make("SmcCartPole-square-v0"))
    assert not hasattr(BASELINES["lqg"](gym.make("SmcCartPole-square-v0")), "predict_with_diagnostics")  # as lqr
    rng = np.random.default_rng(5)
    y = rng.uniform([-0.3, -1], [0.3, 1], size=(5, 2))
    state = None
    for step in range(30):
        y = y + rng.normal(0, 0.01, size=(5, 2))
        starts = rng.random(5) < 0.2 if step else None
        action, new_state = policy.predict(y, state, starts)
        action_d, state_d, diag = policy.predict_with_diagnostics(y, state, starts)
        np.testing.assert_array_equal(action, action_d)
        np.testing.assert_array_equal(new_state, state_d)
        estimate = policy.observer.estimate(new_state[:, :4])
        np.testing.assert_array_equal(diag["theta_dot_hat"], estimate[:, 1])
        np.testing.assert_array_equal(diag["e4_hat"], estimate[:, 3])
        gain = None if state is None else state[:, -1]
        restarted = np.ones(5, dtype=bool) if state is None else starts
        _, _, law = policy.controller.predict_with_diagnostics(estimate, gain, restarted)
        for key, value in law.items():
            np.testing.assert_array_equal(diag[key], value, err_msg=key)
        state = new_state
    _, _, single = policy.predict_with_diagnostics(y[0], state[:1])
    assert all(value.shape == (1,) for value in single.values()) and {"S1", "K", "theta_dot_hat"} <= set(single)
