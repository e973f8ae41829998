"""Chapter II of the thesis (section II.9): the ``balance`` task's rules, the
pendulum-alone adaptive SMC's closed loop against hand-worked sliding-mode
bounds and the thesis's statements, and the figures II.12-II.24.

Hand-worked numbers (thesis plant m = 0.1 kg, M = 1 kg, L = 0.5 m, (II.47)):
``g1(x1) = (cos x1 / (M + m)) / (L (4/3 - m cos^2 x1 / (M + m)))`` is 1.4634
upright and 1.2631 at |x1| = 0.5; ``S(0) = c 0.5 + 0.5 = 3`` with c = 5.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import smc_gym
from smc_gym import chapter2
from smc_gym.tasks import FAILURE_NAMES, TASKS

M_POLE, M_CART, HALF_LENGTH = 0.1, 1.0, 0.5
C, PHI, D_BOUND = 5.0, 0.5, 0.8


def g1_thesis(x1: float) -> float:
    """(II.47)'s input gain, written out here independently of smc_gym.dynamics."""
    m_t = M_POLE + M_CART
    return (math.cos(x1) / m_t) / (HALF_LENGTH * (4.0 / 3.0 - M_POLE * math.cos(x1) ** 2 / m_t))


def test_hand_worked_g1_values() -> None:
    assert g1_thesis(0.0) == pytest.approx(1.4634, abs=1e-4)
    assert g1_thesis(0.5) == pytest.approx(1.2631, abs=1e-4)


# ------------------------------------------------------------------ the task


def test_balance_task_is_registered_with_the_thesis_case_in_its_box() -> None:
    assert "SmcCartPole-balance-v0" in smc_gym.ENV_IDS
    task = TASKS["balance"]
    assert task.horizon == 20.0 and task.thesis_section == "II.9"
    low, high = np.array(task.initial_low), np.array(task.initial_high)
    assert np.all(low <= chapter2.INITIAL_STATE) and np.all(chapter2.INITIAL_STATE <= high)
    assert tuple(high[:2]) == (0.5, 0.5) and tuple(low[2:]) == tuple(high[2:]) == (0.0, 0.0)
    env = gym.make("SmcCartPole-balance-v0")
    for seed in range(20):
        state = env.reset(seed=seed)[1]["state"]
        assert np.all(low <= state) and np.all(state <= high) and state[2] == state[3] == 0.0


def test_reward_is_the_upright_term_alone() -> None:
    task = TASKS["balance"]
    for theta in (0.0, math.pi / 3, -1.2):
        expected = (1.0 + math.cos(theta)) / 2.0  # pi/3: 0.75
        for error, action in ((0.0, 0.0), (1e6, 1.0), (-37.5, -0.4)):
            assert task.reward(theta, error, action) == pytest.approx(expected, rel=1e-15)
    assert task.reward(math.pi / 3, 5.0, 1.0) == 0.75


def _one_step(env_id: str, state: list[float], action: float, vector: bool) -> tuple[float, bool, str | None, float]:
    """(reward, terminated, failure, theta after the step) of one step from ``state``."""
    if vector:
        env = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point")
        env.reset(seed=0, options={"state": state})
        _, reward, terminated, _, info = env.step(np.array([[action]], dtype=np.float32))
        return float(reward[0]), bool(terminated[0]), FAILURE_NAMES[info["failure"][0]], float(info["state"][0, 0])
    env = gym.make(env_id)
    env.reset(seed=0, options={"state": state})
    _, reward, terminated, _, info = env.step(np.array([action], dtype=np.float32))
    return float(reward), bool(terminated), FAILURE_NAMES[info["failure"]], float(info["state"][0])


@pytest.mark.parametrize("vector", [False, True])
def test_cart_far_away_is_no_failure_and_no_part_of_the_reward(vector: bool) -> None:
    near = _one_step("SmcCartPole-balance-v0", [0.2, 0.0, 0.0, 0.0], 0.3, vector)
    for far in ([0.2, 0.0, 1e3, 0.0], [0.2, 0.0, -250.0, 40.0]):
        reward, terminated, failure, theta = _one_step("SmcCartPole-balance-v0", far, 0.3, vector)
        assert not terminated and failure is None
        # the cart's position and speed do not enter the pendulum's dynamics: same theta, same reward
        assert theta == pytest.approx(near[3], abs=1e-12)
        assert reward == pytest.approx((1.0 + math.cos(theta)) / 2.0, rel=1e-6) == pytest.approx(near[0], rel=1e-6)
    # the same far-away cart is "lost" on the chapter III tasks
    assert _one_step("SmcCartPole-stabilise-v0", [0.2, 0.0, 1e3, 0.0], 0.3, vector)[2] == "lost"


@pytest.mark.parametrize("vector", [False, True])
def test_pole_past_half_pi_is_a_failure(vector: bool) -> None:
    reward, terminated, failure, _ = _one_step("SmcCartPole-balance-v0", [math.pi / 2 + 0.05, 0.5, 0.0, 0.0],
                                               0.0, vector)
    assert terminated and failure == "fallen" and reward == 0.0


# ------------------------------------------------------- the closed loop


@pytest.fixture(scope="module")
def runs():
    return chapter2.thesis_runs()


def _first_time(mask: np.ndarray, dt: float) -> float:
    return float(np.argmax(mask)) * dt if mask.any() else math.inf


@pytest.mark.parametrize("switching", ["sign", "sat"])
def test_reaching_time_within_the_sliding_mode_bound(runs, switching) -> None:
    """d|S|/dt <= -(g1 K_hat - D) off the surface, with g1 >= g1(0.5) and K_hat >= 10:
    S(0) = 3 reaches the surface by 3 / (1.2631 * 10 - 0.8) = 0.254 s (plus a sampling step)."""
    r = runs[chapter2.LABELS[switching]]
    S = r.diagnostics["S1"][0]
    assert S[0] == pytest.approx(C * 0.5 + 0.5)
    bound = 3.0 / (g1_thesis(0.5) * chapter2.K_HAT0 - D_BOUND)
    assert bound == pytest.approx(0.2536, abs=1e-3)
    reached = _first_time(np.abs(S) < 0.1, r.dt)
    assert reached <= bound + 2 * r.dt
    assert np.max(np.abs(r.force[0])) < 50.0  # the bound assumes an unsaturated force


@pytest.mark.parametrize("switching", ["sign", "sat"])
def test_pendulum_converges_and_cart_runs_free(runs, switching) -> None:
    """II.12/II.18: theta and theta_dot converge to the set-point 0; the cart is free
    (it passes the 10 m at which the chapter III tasks end "lost") and the episode
    runs to the horizon."""
    r = runs[chapter2.LABELS[switching]]
    assert not r.terminated[0] and r.length[0] == 2000
    late = r.time >= 2.0
    theta, theta_dot = r.state[0, late, 0], r.state[0, late, 1]
    assert np.max(np.abs(theta)) < 0.02
    assert np.max(np.abs(theta_dot)) < (0.35 if switching == "sign" else 0.02)
    assert np.max(np.abs(r.state[0, :, 2])) > 10.0


def test_sat_boundary_layer_residual_matches_the_hand_worked_band(runs) -> None:
    """Inside the layer S g1 decays at g1^2 K_hat / phi against d: |S| settles within
    phi D / (g1(0)^2 K_hat(0)) = 0.5 * 0.8 / (1.4634^2 * 10) = 0.0187, and theta
    (following S / c at the sine's 1 rad/s << c) within 0.0187 / 5 = 0.0037 rad."""
    r = runs[chapter2.LABELS["sat"]]
    band = PHI * D_BOUND / (g1_thesis(0.0) ** 2 * chapter2.K_HAT0)
    assert band == pytest.approx(0.01868, abs=1e-4)
    late = r.time[:-1] >= 3.0
    S_late = np.abs(r.diagnostics["S1"][0][late])
    assert np.max(S_late) <= 1.05 * band
    assert np.max(S_late) >= 0.5 * band  # the disturbance does push S to the band's order
    assert np.max(np.abs(r.state[0, r.time >= 3.0, 0])) <= 1.05 * band / C


def test_sign_chatters_sat_is_smooth(runs) -> None:
    """II.13 (sign: "a high control signal at each instant") against II.19 (sat: "a continuous
    control"). A sign law switching +-K_hat at nearly every 100 Hz period varies by about
    2 K_hat / dt ~ 2000-3000 N/s; the sat law only follows the sine, u ~ -d / g1(0) = -0.547 sin t."""
    sign, sat = (runs[chapter2.LABELS[s]] for s in ("sign", "sat"))

    def variation_per_second(r, t0=2.0):
        u = r.force[0][r.time[:-1] >= t0]
        return float(np.sum(np.abs(np.diff(u)))) / (r.time[-1] - t0)

    tv_sign, tv_sat = variation_per_second(sign), variation_per_second(sat)
    K_sign = sign.diagnostics["K"][0]
    assert tv_sign >= 0.8 * 2 * K_sign[0] / sign.dt  # switches at (nearly) every period
    sine_following = 4.0 * (D_BOUND / g1_thesis(0.0)) / (2.0 * math.pi)  # TV per second of 0.547 sin t: 0.348 N/s
    assert sine_following == pytest.approx(0.348, abs=1e-3)
    assert tv_sat <= 1.5 * sine_following
    assert tv_sign / tv_sat > 1000
    # the sign law's switching term is +-K_hat exactly; the sat law's stays inside the layer's linear part
    switch = sign.diagnostics["u_switch"][0]
    np.testing.assert_allclose(np.abs(switch), K_sign)
    late = sat.time[:-1] >= 2.0
    assert np.all(np.abs(sat.diagnostics["u_switch"][0][late]) < sat.diagnostics["K"][0][late])


def test_adaptive_gain_grows_with_sign_and_levels_with_sat(runs) -> None:
    """II.17/II.24: K_hat starts at 10 and is not constant. (II.37) can only grow: with sign the
    chattering keeps |S g1| away from 0 and K_hat keeps growing; with sat |S g1| stays in the
    boundary-layer band, so the growth is at most eta * 0.0187 * 1.4634 = 0.055 N/s."""
    sign, sat = (runs[chapter2.LABELS[s]].diagnostics["K"][0] for s in ("sign", "sat"))
    dt = 0.01
    for K in (sign, sat):
        assert K[0] == chapter2.K_HAT0
        assert np.all(np.diff(K) >= 0.0) and K[-1] > K[0]
    half = int(10.0 / dt)
    growth_sign, growth_sat = sign[-1] - sign[half], sat[-1] - sat[half]
    eta = 2.0
    assert growth_sat <= 10.0 * eta * PHI * D_BOUND / (g1_thesis(0.0) * chapter2.K_HAT0)  # 0.55 N over 10 s
    assert growth_sign > 1.0 and growth_sign > 5 * growth_sat


def test_chapter2_controllers_are_the_thesis_laws(runs) -> None:
    env = gym.make("SmcCartPole-balance-v0")
    for switching in ("sign", "sat"):
        policy = chapter2.controller(env, switching)
        assert (policy.switching, policy.adaptation, policy.K_hat0) == (switching, "thesis", 10.0)
    with pytest.raises(ValueError, match="switching"):
        chapter2.controller(env, "tanh")
    r = runs[chapter2.LABELS["sign"]]
    assert r.scenario == "thesis-II.9" and r.task == "balance"
    np.testing.assert_allclose(r.state[0, 0], chapter2.INITIAL_STATE)
    np.testing.assert_allclose(r.disturbance[0], 0.8 * np.sin(r.time[:-1]), atol=1e-12)


# ------------------------------------------------------------------ figures

plotting = pytest.importorskip("smc_gym.plotting")

EXPECTED_NUMBERS = {
    "sign": {"states": "II.12", "control": "II.13", "errors": "II.14", "phase": "II.15", "surface": "II.16",
             "gain": "II.17"},
    "sat": {"states": "II.18", "control": "II.19", "errors": "II.20, II.21", "phase": "II.22", "surface": "II.23",
            "gain": "II.24"},
}


@pytest.mark.slow
def test_figures_carry_the_thesis_numbers_and_draw_the_data(runs) -> None:
    for switching, numbers in EXPECTED_NUMBERS.items():
        r = runs[chapter2.LABELS[switching]]
        figs = plotting.chapter2_figures(r, switching)
        assert set(figs) == set(numbers)
        for key, number in numbers.items():
            assert figs[key].get_suptitle().startswith(f"Thesis Fig. {number}:"), (switching, key)
        np.testing.assert_array_equal(figs["states"].axes[0].lines[0].get_ydata(), r.state[0, :, 0])
        np.testing.assert_array_equal(figs["states"].axes[1].lines[0].get_ydata(), r.state[0, :, 1])
        np.testing.assert_array_equal(figs["surface"].axes[0].lines[0].get_ydata(), r.diagnostics["S1"][0])
        np.testing.assert_array_equal(figs["gain"].axes[0].lines[0].get_ydata(), r.diagnostics["K"][0])
        line = figs["phase"].axes[0].lines[2]  # the sliding line theta_dot = -c theta
        x, y = line.get_xdata(), line.get_ydata()
        assert y[1] - y[0] == pytest.approx(-C * (x[1] - x[0]))
    panels = plotting.chapter2_figures(runs[chapter2.LABELS["sat"]], "sat")["errors"].axes
    assert [a.get_title().split(":")[0] for a in panels] == ["Thesis Fig. II.20", "Thesis Fig. II.21"]
    with pytest.raises(ValueError, match="switching"):
        plotting.chapter2_figures(runs[chapter2.LABELS["sat"]], "tanh")


@pytest.mark.slow
def test_evaluate_writes_the_chapter2_figures(tmp_path) -> None:
    """baselines/evaluate.py with the balance task writes thesis_balance_<sign|sat>_<key>.png."""
    from smc_gym.commands import evaluate as module

    assert "balance" in module.parse_args([]).tasks  # in the default run
    code = module.main(["--tasks", "balance", "--policies", "pendulum-smc", "--scenarios", "none", "--episodes", "1",
                        "--jobs", "1", "--out", str(tmp_path)])
    assert code == 0
    written = {p.name for p in (tmp_path / "figures").glob("thesis_balance_*.png")}
    assert written == {f"thesis_balance_{s}_{key}.png" for s, numbers in EXPECTED_NUMBERS.items() for key in numbers}
    for name in written:
        assert (tmp_path / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_balance_observations_stay_inside_their_space_while_the_cart_drifts(runs) -> None:
    # The thesis case's cart drifts ~40 m in 20 s: the chapter III tasks' 20 m
    # bound on x - x_d would put the observations outside the space.
    env = gym.make("SmcCartPole-balance-v0")
    space = env.observation_space
    for r in runs.values():
        errors = r.state[0, :, 2] - r.reference[0, :, 0]
        assert np.nanmax(np.abs(errors)) > 20.0
        assert np.nanmax(np.abs(errors)) < space.high[2]
    assert gym.make("SmcCartPole-stabilise-v0").observation_space.high[2] == 20.0
    vec = gym.make_vec("SmcCartPole-balance-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.single_observation_space == space
