"""Physics against independent facts: energy, the mass-matrix form of the
Lagrangian equations, a hand-worked state, and batch/single agreement."""

import math

import numpy as np
import pytest

from smc_gym.dynamics import (
    CartPoleParams,
    Plant,
    centrifugal_sign,
    derivatives,
    energy,
    integrate,
    pendulum_terms,
    rk4_step,
    stage_times,
)

P = CartPoleParams()
LAGRANGIAN = centrifugal_sign("lagrangian")
THESIS = centrifugal_sign("thesis")


def zero(t):
    return 0.0


def run(state, seconds, sign, dt=0.01):
    energies = [energy(state, P)]
    for k in range(int(round(seconds / dt))):
        state = integrate(state, 0.0, k * dt, dt, 1, zero, Plant.of(P, sign))
        energies.append(energy(state, P))
    return state, np.array(energies)


@pytest.mark.parametrize("state", [(0.5, 0.0, 0.0, 0.0), (-0.5, 0.0, 0.5, 0.0), (2.0, 1.0, 0.0, 0.3)])
def test_energy_is_conserved_by_the_lagrangian_model(state):
    _, energies = run(state, 10.0, LAGRANGIAN)
    drift = np.max(np.abs(energies - energies[0])) / abs(energies[0])
    assert drift < 1e-6


@pytest.mark.parametrize("state", [(0.5, 0.0, 0.0, 0.0), (2.0, 1.0, 0.0, 0.3)])
def test_energy_is_not_conserved_by_the_thesis_model(state):
    """(III.13) as printed gains or loses energy: the correction matters."""
    _, energies = run(state, 10.0, THESIS)
    drift = np.max(np.abs(energies - energies[0])) / abs(energies[0])
    assert drift > 1e-2


def test_closed_form_matches_the_mass_matrix_form_of_the_lagrangian(lagrangian):
    rng = np.random.default_rng(0)
    params = CartPoleParams(m_p=0.3, m_c=2.0, L=0.7, g=9.0)
    for _ in range(200):
        theta, theta_dot, u = rng.uniform(-3, 3), rng.uniform(-5, 5), rng.uniform(-50, 50)
        expected = lagrangian(theta, theta_dot, u, params)
        got = derivatives((theta, theta_dot, 0.0, 0.0), u, 0.0, Plant.of(params, LAGRANGIAN))
        assert got[1] == pytest.approx(expected[0], rel=1e-12, abs=1e-12)
        assert got[3] == pytest.approx(expected[1], rel=1e-12, abs=1e-12)


def test_models_differ_exactly_by_the_centrifugal_term_in_a_hand_worked_state():
    """theta = pi/6, theta_dot = 2, u = 0, d = 0, thesis parameters.

    sin = 1/2, cos^2 = 3/4; D = (4/3)(1.1) - 0.1 (3/4) = 1.391666...
    centrifugal term (4/3) m_p L theta_dot^2 sin = (4/3)(0.1)(0.5)(4)(0.5) = 0.133333...
    The models differ only in its sign, so x_ddot differs by 2 (0.1333...) / D
    = 0.26666.../1.391666... = 0.191616766..., and theta_ddot not at all.
    """
    state = (math.pi / 6, 2.0, 0.0, 0.0)
    lag = derivatives(state, 0.0, 0.0, Plant.of(P, LAGRANGIAN))
    the = derivatives(state, 0.0, 0.0, Plant.of(P, THESIS))
    assert the[1] == lag[1]
    assert the[3] - lag[3] == pytest.approx((0.8 / 3.0) / (4.4 / 3.0 - 0.075), rel=1e-12)
    assert the[3] - lag[3] == pytest.approx(0.191616766, rel=1e-8)


def test_disturbance_is_added_to_both_accelerations():
    state = (0.3, -0.4, 1.0, 0.2)
    base = derivatives(state, 5.0, 0.0, Plant.of(P, LAGRANGIAN))
    pushed = derivatives(state, 5.0, 0.25, Plant.of(P, LAGRANGIAN))
    assert pushed[1] - base[1] == pytest.approx(0.25)
    assert pushed[3] - base[3] == pytest.approx(0.25)
    assert pushed[0] == base[0] and pushed[2] == base[2]


def test_pendulum_terms_are_the_theta_equation():
    rng = np.random.default_rng(1)
    for _ in range(50):
        theta, theta_dot, u = rng.uniform(-1.5, 1.5), rng.uniform(-4, 4), rng.uniform(-50, 50)
        f1, g1 = pendulum_terms(theta, theta_dot, P.m_p, P.m_t, P.L, P.g)
        theta_ddot = derivatives((theta, theta_dot, 0, 0), u, 0.0, Plant.of(P, LAGRANGIAN))[1]
        assert f1 + g1 * u == pytest.approx(theta_ddot, rel=1e-12, abs=1e-12)


def test_rk4_step_is_the_textbook_combination_of_the_stages():
    """One RK4 step against the classical tableau written out on derivatives
    (k1..k4 at t, t + h/2, t + h/2, t + h), in exact-arithmetic order."""
    state, u, h = (0.4, -0.3, 0.2, 0.1), 7.0, 0.01
    d = (0.1, 0.2, 0.3)
    args = (Plant.of(P, LAGRANGIAN),)
    k1 = np.array(derivatives(state, u, d[0], *args))
    k2 = np.array(derivatives(tuple(np.array(state) + h / 2 * k1), u, d[1], *args))
    k3 = np.array(derivatives(tuple(np.array(state) + h / 2 * k2), u, d[1], *args))
    k4 = np.array(derivatives(tuple(np.array(state) + h * k3), u, d[2], *args))
    expected = np.array(state) + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(rk4_step(state, u, *d, h, *args), expected, rtol=1e-15, atol=1e-15)


def test_rk4_is_fourth_order():
    """Halving the step divides the error after 1 s by about 2^4 = 16."""
    state = (0.8, 0.0, 0.0, 0.0)

    def after_one_second(dt):
        s = state
        for k in range(int(round(1.0 / dt))):
            s = integrate(s, 3.0, k * dt, dt, 1, math.sin, Plant.of(P, LAGRANGIAN))
        return np.array(s)

    fine = after_one_second(0.0005)
    ratio = np.linalg.norm(after_one_second(0.02) - fine) / np.linalg.norm(after_one_second(0.01) - fine)
    assert 13 < ratio < 19


def test_substeps_split_the_period_at_the_stage_times():
    t, dt = 0.3, 0.01
    assert stage_times(t, dt, 1) == [t, t + 0.005, t + 0.01]
    times = stage_times(t, dt, 2)
    assert times == [t, t + 0.0025, t + 0.005, t + 0.005, t + 0.005 + 0.0025, t + 0.005 + 0.005]
    state = (0.2, 0.1, 0.0, 0.0)
    two = integrate(state, 1.0, t, dt, 2, math.sin, Plant.of(P, LAGRANGIAN))
    half = integrate(state, 1.0, t, dt / 2, 1, math.sin, Plant.of(P, LAGRANGIAN))
    assert two == integrate(half, 1.0, t + dt / 2, dt / 2, 1, math.sin, Plant.of(P, LAGRANGIAN))


@pytest.mark.parametrize("field", ["m_p", "m_c", "L", "g"])
@pytest.mark.parametrize("value, error", [(-0.1, ValueError), (0.0, ValueError), (float("nan"), ValueError),
                                          (float("inf"), ValueError), ("1", TypeError), (True, TypeError)])
def test_bad_parameters_are_refused_naming_the_field(field, value, error):
    with pytest.raises(error, match=rf"CartPoleParams\.{field} "):
        CartPoleParams(**{field: value})


def test_unknown_model_is_refused():
    with pytest.raises(ValueError, match="model"):
        centrifugal_sign("newton")
