"""Nonlinear MPC (``smc_gym.controllers.nmpc``) against facts outside its own output.

* its prediction model is the env's equations: one RK4 step of it equals smc_gym.dynamics.rk4_step;
* at small errors the nonlinear model is its linearisation, so the first move is the linear MPC's
  (the same weights, horizon and terminal cost), to second order in the error;
* every planned force is within the bound, and the plan's states obey the model (multiple shooting's
  continuity constraints hold at the solution);
* the warm start by shifting is per env: a batch's rows are the single envs' (tests/test_controllers.py
  checks the same bits), and an episode start forgets the previous solution;
* closed loop, it stabilises 0.9 rad, where LQR and the linear MPC let the pole fall.
"""

from __future__ import annotations

import numpy as np
import pytest

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.controllers import BASELINES, DEFAULT_BASELINES, LinearMPC, NonlinearMPC
from smc_gym.dynamics import CartPoleParams, Plant, centrifugal_sign, rk4_step
from smc_gym.evaluation import compare
from smc_gym.metrics import episode_metrics

pytest.importorskip("casadi")  # the mpc extra; CI installs it (the test extra includes all)
pytest.importorskip("proxsuite")

MAX_FORCE, DT = 50.0, 0.01


@pytest.mark.parametrize("model", ["lagrangian", "thesis"])
def test_the_prediction_model_is_the_envs_rk4_step(model: str) -> None:
    nmpc = NonlinearMPC(model=model)
    nmpc.solver()
    plant = Plant.of(CartPoleParams(), centrifugal_sign(model))
    for e, a in (((0.3, -1.0, 0.5, 2.0), 0.7), ((-1.2, 3.0, 0.0, -1.0), -1.0)):
        expected = rk4_step(e, a * MAX_FORCE, 0.0, 0.0, 0.0, DT, plant)
        np.testing.assert_allclose(np.asarray(nmpc._step(np.array(e), a)).ravel(), expected, rtol=1e-13, atol=1e-15)


def test_at_small_errors_the_first_move_is_the_linear_mpcs() -> None:
    nmpc, lmpc = NonlinearMPC(), LinearMPC()
    for scale in (1e-2, 1e-1):
        e = np.array([[0.1, -0.2, 0.3, 0.1], [-0.05, 0.1, -0.2, 0.0]]) * scale
        a_n, _ = nmpc.predict(e)
        a_l = lmpc.plan(e)[:, 0]
        # The two differ by the nonlinearity (second order in e) and by RK4 against the exact hold.
        assert np.abs(a_n[:, 0] - a_l).max() <= 0.02 * scale * np.abs(a_l).max() + 1e-6, (scale, a_n, a_l)


def test_a_large_state_plans_within_the_bound_on_the_model() -> None:
    nmpc = NonlinearMPC()
    e = np.array([[-0.5, 0.0, 0.5, 0.0], [0.6, 1.0, -1.0, 0.5]])
    action, memory = nmpc.predict(e)
    N = nmpc.horizon
    for row in range(2):
        states, plan = memory[row, :4 * (N + 1)].reshape(N + 1, 4), memory[row, 4 * (N + 1):]
        assert np.abs(plan).max() <= 1.0 + 1e-7 and np.sum(np.abs(plan) > 1.0 - 1e-6) >= 2  # the bound binds
        np.testing.assert_array_equal(states[0], e[row])
        for k in range(N):  # the plan's states obey the model (continuity at the solution)
            np.testing.assert_allclose(np.asarray(nmpc._step(states[k], plan[k])).ravel(), states[k + 1], atol=1e-7)
        assert abs(float(action[row, 0])) == 1.0
    assert nmpc.failures == 0


def test_warm_start_memory_is_per_env_and_reset_by_an_episode_start() -> None:
    nmpc = NonlinearMPC(horizon=10)
    e = np.array([[0.2, 0.0, 0.1, 0.0], [-0.1, 0.3, 0.0, 0.2]])
    _, memory = nmpc.predict(e)
    assert memory.shape == (2, 5 * 10 + 4) and np.all(np.isfinite(memory))
    _, again = nmpc.predict(e, memory, np.array([True, False]))
    fresh, _ = nmpc.predict(e[:1])
    np.testing.assert_array_equal(again[0], nmpc.predict(e[:1], None)[1][0])  # the start forgot row 0's plan
    assert fresh.shape == (1, 1)
    with pytest.raises(ValueError, match=r"^state must be None or of shape \(2, 54\)"):
        nmpc.predict(e, np.zeros(2))


def test_batched_predict_equals_single_calls_bit_for_bit() -> None:
    """The contract of tests/test_controllers.py's test of the same name, on 3 steps of 3 envs: the
    warm start is per env, so a batch's rows are the single envs' calls, memory included."""
    nmpc = NonlinearMPC()
    rng = np.random.default_rng(3)
    batch_state, single_states = None, [None] * 3
    for step in range(3):
        obs = rng.uniform([-0.6, -1, -2, -1], [0.6, 1, 2, 1], size=(3, 4)).astype(np.float32)
        starts = np.array([step == 0, step == 2, False])
        action, batch_state = nmpc.predict(obs, batch_state, starts)
        for i in range(3):
            a_i, single_states[i] = nmpc.predict(obs[i], single_states[i], starts[i])
            np.testing.assert_array_equal(a_i, action[i])
            np.testing.assert_array_equal(single_states[i], batch_state[i:i + 1])


@pytest.mark.slow
def test_nmpc_stabilises_a_large_angle_where_the_linear_laws_fail() -> None:
    """From 0.9 rad at rest, LQR and the linear MPC (both saturated at once, both planning on the
    linearisation, whose gravity term sin(theta) ~ theta overstates the restoring force's reach) let
    the pole fall; the nonlinear MPC plans on the real equations and brings it up."""
    runs = compare({name: BASELINES[name] for name in ("lqr", "lmpc", "nmpc")}, "stabilise", "nominal", 1,
                   initial_state=(0.9, 0.0, 0.0, 0.0))
    m = {name: episode_metrics(r) for name, r in runs.items()}
    assert m["lqr"]["success"][0] == 0.0 and m["lmpc"]["success"][0] == 0.0
    assert m["nmpc"]["success"][0] == 1.0 and m["nmpc"]["settled"][0] == 1.0 and m["nmpc"]["settling_time"][0] < 5.0
    force = runs["nmpc"].force[0]
    assert np.abs(force[np.isfinite(force)]).max() <= MAX_FORCE
    assert "nmpc" in BASELINES and "nmpc" not in DEFAULT_BASELINES


def test_bad_arguments_name_themselves() -> None:
    with pytest.raises(ValueError, match="horizon"):
        NonlinearMPC(horizon=0)
    with pytest.raises(ValueError, match="model"):
        NonlinearMPC(model="newtonian")
    with pytest.raises(ValueError, match="^R must"):
        NonlinearMPC(R=-1.0)
