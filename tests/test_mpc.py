"""Linear MPC (``smc_gym.controllers.mpc``) against facts computed here, not its own output.

* unconstrained, the MPC with the DARE terminal cost is the discrete LQR, whose gain is found here by
  iterating the Riccati difference equation to its fixed point (not scipy's DARE solver), on a ZOH
  discretisation made by scipy.signal.cont2discrete (not the module's matrix exponential);
* with a bound active, the action sits exactly on it, the QP's KKT conditions hold, and a tiny QP's
  solution matches a brute-force enumeration of its active sets;
* it stabilises the thesis's initial state.
"""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
import scipy.signal

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.controllers import BASELINES, DEFAULT_BASELINES, LinearMPC
from smc_gym.controllers.lqr import DEFAULT_Q, DEFAULT_R, linearise
from smc_gym.dynamics import CartPoleParams
from smc_gym.evaluation import compare
from smc_gym.metrics import episode_metrics
from smc_gym.report import THESIS_INITIAL_STATE

pytest.importorskip("proxsuite")  # the mpc extra; CI installs it (the test extra includes all)

MAX_FORCE, DT = 50.0, 0.01


def _discrete_lqr_gain() -> np.ndarray:
    """The discrete LQR gain per unit action, by the Riccati recursion run to its fixed point."""
    A, B = linearise(CartPoleParams())
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B * MAX_FORCE, np.eye(4), np.zeros((4, 1))), DT, method="zoh")
    r = DEFAULT_R * MAX_FORCE ** 2
    P = DEFAULT_Q.copy()
    for _ in range(20000):
        K = np.linalg.solve(r + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
        P_next = DEFAULT_Q + Ad.T @ P @ (Ad - Bd @ K)
        if np.max(np.abs(P_next - P)) <= 1e-12 * np.max(np.abs(P)):
            break
        P = P_next
    return K.ravel()


def test_unconstrained_mpc_is_the_discrete_lqr_for_any_horizon() -> None:
    K = _discrete_lqr_gain()
    e = np.array([[0.02, -0.05, 0.1, 0.03], [-0.01, 0.02, -0.05, 0.0], [0.0, 0.0, 0.0, 0.0]])
    for horizon in (1, 5, 50, 200):
        mpc = LinearMPC(horizon=horizon)
        plan = mpc.plan(e)
        assert np.abs(plan).max() < 1.0  # no bound active: the QP is the unconstrained problem
        np.testing.assert_allclose(plan[:, 0], -e @ K, rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(mpc.predict(e)[0][:, 0], -e @ K, rtol=1e-6, atol=1e-7)  # float32 actions
    # And the continuous LQR's gain (per unit action) to within the discretisation's few percent.
    np.testing.assert_allclose(K * MAX_FORCE, BASELINES["lqr"](gym.make("SmcCartPole-stabilise-v0")).K, rtol=0.15)


def _kkt_violation(mpc: LinearMPC, e: np.ndarray, a: np.ndarray) -> float:
    """The largest violation of the box QP's KKT conditions at ``a``: the gradient ``H a + F e``
    vanishes where ``|a_i| < 1``, points outwards (``-g a_i >= 0``) where ``a_i`` is on a bound."""
    g = mpc.H @ a + mpc.F @ e
    free = np.abs(a) < 1.0 - 1e-6
    return float(max(np.abs(g[free]).max(initial=0.0), np.maximum(0.0, g[~free] * np.sign(a[~free])).max(initial=0.0),
                     np.maximum(0.0, np.abs(a) - 1.0).max()))


def _brute_force_box_qp(H: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``min 1/2 a' H a + f' a`` on ``[-1, 1]^n``: every assignment of each variable to -1, +1 or
    free, the free ones solving their equations, the best feasible one kept."""
    n, best, best_cost = len(f), None, np.inf
    for pattern in itertools.product((-1.0, 0.0, 1.0), repeat=n):
        a = np.array(pattern)
        free = a == 0.0
        if free.any():
            fixed = ~free
            a[free] = np.linalg.solve(H[np.ix_(free, free)], -(f[free] + H[np.ix_(free, fixed)] @ a[fixed]))
        if np.abs(a).max() <= 1.0 + 1e-12:
            cost = 0.5 * a @ H @ a + f @ a
            if cost < best_cost:
                best, best_cost = a, cost
    return best


def test_an_active_bound_is_met_exactly_and_the_qp_is_solved() -> None:
    e0 = np.array(THESIS_INITIAL_STATE)
    mpc = LinearMPC()
    plan = mpc.plan(e0[None, :])[0]
    assert np.abs(e0 @ mpc.plan_gain.T).max() > 1.0  # the unconstrained plan breaks the bound
    action, _ = mpc.predict(e0)
    assert action.dtype == np.float32 and abs(float(action[0])) == 1.0  # on the bound, exactly
    assert np.sum(np.abs(plan) > 1.0 - 1e-6) >= 2  # the bound binds for a stretch of the plan
    assert _kkt_violation(mpc, e0, plan) < 1e-6
    tiny = LinearMPC(horizon=6)
    for e in (e0, np.array([0.2, 0.5, -1.0, 0.0]), np.array([-0.05, 1.0, 0.0, -1.0])):
        np.testing.assert_allclose(tiny.plan(e[None, :])[0], _brute_force_box_qp(tiny.H, tiny.F @ e), atol=1e-7)


def test_batched_plans_are_the_single_plans_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    e = rng.normal(size=(64, 4)) * [0.3, 0.5, 1.0, 0.5]
    mpc = LinearMPC()
    batch = mpc.plan(e)
    assert 0 < np.mean(np.abs(batch).max(axis=1) >= 1.0 - 1e-9) < 1  # both kinds of rows
    for i in (0, 7, 63):
        assert np.array_equal(mpc.plan(e[i:i + 1])[0], batch[i])


def test_lmpc_stabilises_the_thesis_initial_state() -> None:
    r = compare({"lmpc": BASELINES["lmpc"]}, "stabilise", "nominal", 1, initial_state=THESIS_INITIAL_STATE)["lmpc"]
    m = episode_metrics(r)
    assert m["success"][0] == 1.0 and m["settled"][0] == 1.0 and m["settling_time"][0] < 5.0
    assert np.abs(r.force[0][np.isfinite(r.force[0])]).max() <= MAX_FORCE
    assert "lmpc" in BASELINES and "lmpc" in DEFAULT_BASELINES


def test_bad_arguments_name_themselves() -> None:
    with pytest.raises(ValueError, match="horizon"):
        LinearMPC(horizon=0)
    with pytest.raises(TypeError, match="^horizon must be an integer >= 1, got float 2.5$"):
        LinearMPC(horizon=2.5)
    with pytest.raises(ValueError, match="^Q must"):
        LinearMPC(Q=[1.0, -1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="^R must"):
        LinearMPC(R=0.0)


def test_the_qp_solution_is_osqps_on_the_full_horizon() -> None:
    """A second, independent QP solver (OSQP, ADMM rather than proxsuite's proximal augmented
    Lagrangian) on the same condensed QP, at the default horizon, where the bound binds."""
    osqp = pytest.importorskip("osqp")
    import scipy.sparse

    mpc = LinearMPC()
    n = mpc.horizon
    for e in (np.array(THESIS_INITIAL_STATE), np.array([0.6, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 3.0, 0.0])):
        solver = osqp.OSQP()
        solver.setup(P=scipy.sparse.csc_matrix(np.triu(mpc.H)), q=mpc.F @ e, A=scipy.sparse.identity(n, format="csc"),
                     l=-np.ones(n), u=np.ones(n), eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polish=True,
                     verbose=False)
        reference = solver.solve().x
        plan = mpc.plan(e[None, :])[0]
        assert np.sum(np.abs(reference) > 1.0 - 1e-6) >= 1  # a bound is active: a real constrained case
        np.testing.assert_allclose(plan, reference, atol=1e-7)


@pytest.mark.parametrize("scale", [1.0, 10.0, 100.0])
def test_a_large_state_plans_every_force_within_the_bound(scale: float) -> None:
    rng = np.random.default_rng(11)
    e = rng.normal(size=(32, 4)) * [0.5, 1.0, 1.0, 1.0] * scale
    mpc = LinearMPC()
    plans = mpc.plan(e)
    assert np.abs(plans).max() <= 1.0 + 1e-7  # every planned force, not only the applied one, is feasible
    action, _ = mpc.predict(e)
    assert np.abs(action).max() <= 1.0 and np.mean(np.abs(action) == 1.0) > 0.5  # mostly saturated at this size


def test_the_proxsuite_fallback_gives_the_active_set_methods_solution(monkeypatch) -> None:
    """With no active-set iteration allowed every bound env goes to proxsuite: the two methods
    (an exact active-set fixed point, an interior proximal method) agree."""
    import smc_gym.controllers.mpc as mpc_module

    rng = np.random.default_rng(5)
    e = rng.normal(size=(24, 4)) * [0.5, 1.0, 1.0, 1.0]
    mpc = LinearMPC()
    active_set = mpc.plan(e)
    monkeypatch.setattr(mpc_module, "ACTIVE_SET_ITERATIONS", 0)
    fallback = mpc.plan(e)
    assert np.sum(np.abs(active_set).max(axis=1) >= 1.0 - 1e-9) >= 8  # many envs are bound
    np.testing.assert_allclose(fallback, active_set, atol=1e-7)
