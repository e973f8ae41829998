"""Physics against independent facts: energy, the mass-matrix form of the
Lagrangian equations, a hand-worked state, and batch/single agreement."""

import math

import numpy as np
import pytest

from smc_gym.dynamics import (
    CartPoleParams,
    centrifugal_sign,
    derivatives,
    energy,
    integrate,
    pendulum_terms,
)

P = CartPoleParams()
LAGRANGIAN = centrifugal_sign("lagrangian")
THESIS = centrifugal_sign("thesis")


def zero(t):
    return 0.0


def lagrangian_accelerations(theta, theta_dot, u, params):
    """Accelerations from the Lagrangian of a cart and a uniform rod, solved as
    the 2x2 mass-matrix system (independent of the closed form in dynamics.py).

    Pole centre at (x - L sin th, L cos th); T = 1/2 m_t xd^2 - m_p L c xd thd
    + 2/3 m_p L^2 thd^2; V = m_p g L c. Lagrange's equations:
        m_t xdd - m_p L c thdd = u - m_p L s thd^2
        -c xdd + 4/3 L thdd    = g s
    """
    s, c = math.sin(theta), math.cos(theta)
    mass = np.array([[params.m_t, -params.m_p * params.L * c], [-c, 4.0 / 3.0 * params.L]])
    rhs = np.array([u - params.m_p * params.L * s * theta_dot**2, params.g * s])
    x_ddot, theta_ddot = np.linalg.solve(mass, rhs)
    return theta_ddot, x_ddot


def run(state, seconds, sign, dt=0.01):
    energies = [energy(state, P)]
    for k in range(int(round(seconds / dt))):
        state = integrate(state, 0.0, k * dt, dt, 1, zero, P.m_p, P.m_t, P.L, P.g, sign)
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


def test_closed_form_matches_the_mass_matrix_form_of_the_lagrangian():
    rng = np.random.default_rng(0)
    params = CartPoleParams(m_p=0.3, m_c=2.0, L=0.7, g=9.0)
    for _ in range(200):
        theta, theta_dot, u = rng.uniform(-3, 3), rng.uniform(-5, 5), rng.uniform(-50, 50)
        expected = lagrangian_accelerations(theta, theta_dot, u, params)
        got = derivatives((theta, theta_dot, 0.0, 0.0), u, 0.0, params.m_p, params.m_t, params.L, params.g,
                          LAGRANGIAN)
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
    lag = derivatives(state, 0.0, 0.0, P.m_p, P.m_t, P.L, P.g, LAGRANGIAN)
    the = derivatives(state, 0.0, 0.0, P.m_p, P.m_t, P.L, P.g, THESIS)
    assert the[1] == lag[1]
    assert the[3] - lag[3] == pytest.approx((0.8 / 3.0) / (4.4 / 3.0 - 0.075), rel=1e-12)
    assert the[3] - lag[3] == pytest.approx(0.191616766, rel=1e-8)


def test_disturbance_is_added_to_both_accelerations():
    state = (0.3, -0.4, 1.0, 0.2)
    base = derivatives(state, 5.0, 0.0, P.m_p, P.m_t, P.L, P.g, LAGRANGIAN)
    pushed = derivatives(state, 5.0, 0.25, P.m_p, P.m_t, P.L, P.g, LAGRANGIAN)
    assert pushed[1] - base[1] == pytest.approx(0.25)
    assert pushed[3] - base[3] == pytest.approx(0.25)
    assert pushed[0] == base[0] and pushed[2] == base[2]


def test_pendulum_terms_are_the_theta_equation():
    rng = np.random.default_rng(1)
    for _ in range(50):
        theta, theta_dot, u = rng.uniform(-1.5, 1.5), rng.uniform(-4, 4), rng.uniform(-50, 50)
        f1, g1 = pendulum_terms(theta, theta_dot, P.m_p, P.m_t, P.L, P.g)
        theta_ddot = derivatives((theta, theta_dot, 0, 0), u, 0.0, P.m_p, P.m_t, P.L, P.g, LAGRANGIAN)[1]
        assert f1 + g1 * u == pytest.approx(theta_ddot, rel=1e-12, abs=1e-12)


def test_one_implementation_serves_a_batch_and_a_single_state_bit_for_bit():
    rng = np.random.default_rng(2)
    n = 64
    batch = tuple(rng.uniform(-1, 1, n) for _ in range(4))
    u = rng.uniform(-50, 50, n)
    m_p = P.m_p * rng.uniform(0.8, 1.2, n)

    def d_batch(t):
        return 0.4 * np.sin(t)

    def d_single(t):
        return 0.4 * math.sin(t)

    t = np.full(n, 0.37)
    out = integrate(batch, u, t, 0.01, 2, d_batch, m_p, m_p + P.m_c, P.L, P.g, LAGRANGIAN, np.sin, np.cos)
    for i in range(n):
        single = integrate(tuple(float(c[i]) for c in batch), float(u[i]), 0.37, 0.01, 2, d_single,
                           float(m_p[i]), float(m_p[i]) + P.m_c, P.L, P.g, LAGRANGIAN)
        assert tuple(float(c[i]) for c in out) == single


@pytest.mark.parametrize("field", ["m_p", "m_c", "L", "g"])
@pytest.mark.parametrize("value", [-0.1, 0.0, float("nan"), float("inf"), "1", True])
def test_bad_parameters_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"CartPoleParams\.{field} "):
        CartPoleParams(**{field: value})


def test_unknown_model_is_refused():
    with pytest.raises(ValueError, match="model"):
        centrifugal_sign("newton")
