"""The Gymnasium environment: checkers, accuracy against an independent ODE
solution, seeding, bad inputs, termination, reward, info and rendering."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import smc_gym
from smc_gym import BoundedNoise, CartPoleEnv, CartPoleParams

IDS = smc_gym.ENV_IDS


# ---------------------------------------------------------------- env checkers

@pytest.mark.slow
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_env_checker_passes_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id).unwrapped)
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_stable_baselines3_env_checker_passes_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id), warn=True)
    assert [str(w.message) for w in caught] == []


# ------------------------------------------ accuracy against an independent ODE

def lagrangian_rhs(lagrangian, params, force, disturbance):
    """The Lagrangian equations in mass-matrix form (tests/conftest.py, independent of dynamics.py)."""

    def rhs(t, y):
        theta, theta_dot, _, x_dot = y
        theta_ddot, x_ddot = lagrangian(theta, theta_dot, force, params)
        d = disturbance(t)
        return [theta_dot, theta_ddot + d, x_dot, x_ddot + d]

    return rhs


@pytest.mark.slow
@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("disturbance", ["none", "sine", "noise"])
@pytest.mark.parametrize("param_noise", [0.0, 0.2])
def test_trajectory_matches_a_high_accuracy_ode_solution(env_id, disturbance, param_noise, lagrangian):
    env = gym.make(env_id, disturbance=disturbance, param_noise=param_noise)
    _, info = env.reset(seed=11, options={"state": [0.05, -0.1, 0.3, 0.0]})
    plant = env.unwrapped
    rng = np.random.default_rng(5)
    y = info["state"]
    compared = 0
    for k in range(200):  # 2 s
        action = rng.uniform(-0.4, 0.4, 1).astype(np.float32)
        force = plant.max_force * float(action[0])
        t0 = k * plant.dt
        sol = solve_ivp(lagrangian_rhs(lagrangian, plant.params, force, plant.disturbance_at), (t0, t0 + plant.dt), y,
                        method="DOP853", rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
        _, _, terminated, truncated, info = env.step(action)
        assert info["force"] == pytest.approx(force, rel=1e-12)
        np.testing.assert_allclose(info["state"], y, rtol=0, atol=1e-6)
        compared += 1
        if terminated or truncated:
            break
    assert compared >= 100


def test_param_noise_changes_the_true_plant_but_not_the_nominal_one():
    env = gym.make("SmcCartPole-stabilise-v0", param_noise=0.2)
    seen = set()
    for seed in range(20):
        env.reset(seed=seed)
        p = env.unwrapped.params
        nominal = env.unwrapped.nominal_params
        assert nominal == CartPoleParams()
        for name in ("m_p", "m_c", "L"):
            ratio = getattr(p, name) / getattr(nominal, name)
            assert 0.8 <= ratio <= 1.2
        assert p.g == nominal.g
        seen.add(p.m_p)
    assert len(seen) == 20


# ------------------------------------------------------------------- seeding

def rollout_observations(env, seed, n=100):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out = [obs]
    for _ in range(n):
        obs, *_ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_observations_other_seed_differs(env_id):
    a = rollout_observations(gym.make(env_id, disturbance="noise", param_noise=0.1), 3)
    b = rollout_observations(gym.make(env_id, disturbance="noise", param_noise=0.1), 3)
    c = rollout_observations(gym.make(env_id, disturbance="noise", param_noise=0.1), 4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_disturbance_kind_and_param_noise_leave_the_initial_state_unchanged():
    states = []
    for kwargs in ({"disturbance": "none"}, {"disturbance": "sine"}, {"disturbance": "noise"},
                   {"disturbance": BoundedNoise(bound=1.0, bandwidth=2.0)}, {"param_noise": 0.3}):
        _, info = gym.make("SmcCartPole-stabilise-v0", **kwargs).reset(seed=42)
        states.append(info["state"])
    for s in states[1:]:
        assert np.array_equal(s, states[0])


def test_later_unseeded_resets_continue_the_seeded_streams():
    def initial_states():
        env = gym.make("SmcCartPole-stabilise-v0", disturbance="noise")
        env.reset(seed=9)
        return [env.reset()[1]["state"] for _ in range(3)]

    a, b = initial_states(), initial_states()
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], a[1])


def test_default_initial_box_and_state_option():
    env = gym.make("SmcCartPole-stabilise-v0")
    low = np.array([-0.5, -0.2, -1.0, -0.2])
    for seed in range(50):
        _, info = env.reset(seed=seed)
        assert np.all(np.abs(info["state"]) <= -low)
    obs, info = env.reset(seed=0, options={"state": [-0.5, 0.0, 0.5, 0.0]})
    assert np.array_equal(info["state"], [-0.5, 0.0, 0.5, 0.0])
    assert np.allclose(obs, [-0.5, 0.0, 0.5, 0.0])


def test_initial_box_kwargs():
    env = gym.make("SmcCartPole-stabilise-v0", initial_state_low=[0.1, 0, 2, 0], initial_state_high=[0.2, 0, 3, 0])
    for seed in range(10):
        s = env.reset(seed=seed)[1]["state"]
        assert 0.1 <= s[0] <= 0.2 and s[1] == 0.0 and 2 <= s[2] <= 3


# ---------------------------------------------------------------- bad inputs

@pytest.mark.parametrize("kwargs, argument", [
    ({"dt": 0.0}, "dt"), ({"dt": -0.01}, "dt"), ({"dt": float("nan")}, "dt"),
    ({"reference": "sawtooth"}, "reference"), ({"disturbance": "wind"}, "disturbance"),
    ({"max_force": 0}, "max_force"), ({"substeps": 0}, "substeps"),
    ({"param_noise": 1.0}, "param_noise"), ({"param_noise": -0.1}, "param_noise"),
    ({"model": "newton"}, "model"), ({"task": "swing-up"}, "task"), ({"render_mode": "ansi"}, "render_mode"),
    ({"initial_state_low": [0, 0, 0]}, "initial_state_low"),
    ({"initial_state_low": [1, 0, 0, 0], "initial_state_high": [0, 0, 0, 0]}, "initial_state_low"),
    ({"horizon": -1}, "horizon"),
])
def test_bad_constructor_arguments_raise_naming_the_argument(kwargs, argument):
    with pytest.raises(ValueError, match=argument):
        CartPoleEnv(**kwargs)


@pytest.mark.parametrize("kwargs, argument", [
    ({"params": CartPoleParams}, "params"), ({"substeps": 1.5}, "substeps"), ({"dt": "0.01"}, "dt"),
    ({"max_force": True}, "max_force"), ({"task": 3}, "task"), ({"model": None}, "model"),
    ({"disturbance": 3}, "disturbance"), ({"reference": 3.0}, "reference"), ({"param_noise": None}, "param_noise"),
])
def test_wrong_types_raise_type_errors_naming_the_argument(kwargs, argument):
    with pytest.raises(TypeError, match=argument):
        CartPoleEnv(**kwargs)


def test_unknown_keyword_raises_type_error():
    with pytest.raises(TypeError, match="obs_nosie"):
        CartPoleEnv(obs_nosie=0.1)


def test_step_before_reset_raises():
    env = CartPoleEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1, np.float32))


def test_negative_mass_raises_naming_the_field():
    with pytest.raises(ValueError, match="m_p"):
        gym.make("SmcCartPole-stabilise-v0", params=CartPoleParams(m_p=-0.1))


@pytest.mark.parametrize("action", [np.array([np.nan], np.float32), np.array([np.inf]), np.array([0.1, 0.2]),
                                    np.zeros((1, 1)), 0.5, "left", None])
def test_bad_actions_raise_naming_the_action(action):
    env = CartPoleEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_bad_reset_options_raise():
    env = CartPoleEnv()
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"state": [0, 0, 0]})
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"stat": [0, 0, 0, 0]})
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"state": [np.nan, 0, 0, 0]})


def test_out_of_box_actions_are_clipped():
    env = CartPoleEnv()
    env.reset(seed=0)
    assert env.step(np.array([3.0]))[4]["force"] == 50.0
    assert env.step(np.array([-7.0]))[4]["force"] == -50.0
    assert env.step(np.array([0.25]))[4]["force"] == 12.5


# ------------------------------------------------------ termination and reward

@pytest.mark.parametrize("state, failure", [
    ([1.5, 10.0, 0.0, 0.0], "fallen"),
    ([-1.5, -10.0, 0.0, 0.0], "fallen"),
    ([0.0, 0.0, 9.999, 5.0], "lost"),
    ([0.0, 0.0, -9.999, -5.0], "lost"),
    ([0.0, 1e30, 0.0, 0.0], "diverged"),
])
# The diverged case starts outside the observation box on purpose (within float32, as a state must).
@pytest.mark.filterwarnings("ignore:.*not within the observation space", "ignore:overflow encountered in cast")
def test_each_termination_case_names_its_failure(state, failure):
    env = gym.make("SmcCartPole-stabilise-v0", disturbance="none")
    env.reset(seed=0, options={"state": state})
    _, reward, terminated, truncated, info = env.step(np.zeros(1, np.float32))
    assert terminated and not truncated
    assert smc_gym.FAILURE_NAMES[info["failure"]] == failure
    assert type(info["failure"]) is np.int64 and info["failure"] == smc_gym.FAILURE_NAMES.index(failure)
    assert reward == 0.0


def test_lost_is_measured_against_the_reference():
    env = gym.make("SmcCartPole-square-v0", disturbance="none")  # x_d = +2 at t = 0
    env.reset(seed=0, options={"state": [0.0, 0.0, 11.0, 0.0]})
    assert env.step(np.zeros(1, np.float32))[4]["failure"] == 0
    env.reset(seed=0, options={"state": [0.0, 0.0, -8.5, -1.0]})
    assert smc_gym.FAILURE_NAMES[env.step(np.zeros(1, np.float32))[4]["failure"]] == "lost"


@pytest.mark.parametrize("env_id, steps", [(IDS[0], 2000), (IDS[1], 3000), (IDS[2], 6000)])
def test_truncation_at_the_horizon(env_id, steps):
    env = gym.make(env_id, disturbance="none", initial_state_low=[0] * 4, initial_state_high=[0] * 4)
    env.reset(seed=0)
    # Upright at rest on a constant reference stays there; on the ramp the cart
    # is left behind and the episode may be "lost" first, so only count here.
    n = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        n += 1
        if terminated or truncated:
            break
    if env_id == IDS[0]:
        assert truncated and n == steps and info["time"] == pytest.approx(20.0)
    else:
        assert n <= steps


def test_reward_is_one_upright_on_the_reference_and_in_unit_interval():
    env = gym.make("SmcCartPole-stabilise-v0", disturbance="none")
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0, 0.0]})
    assert env.step(np.zeros(1, np.float32))[1] == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    for seed in range(5):
        env.reset(seed=seed)
        for _ in range(300):
            _, r, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            assert 0.0 <= r <= 1.0
            if terminated or truncated:
                break


def test_reward_formula_hand_checked():
    """theta = 0.6, x - x_d = 0.5, a = 0.5:
    (1 + cos 0.6)/2 = 0.912668; 1/(1 + 0.25) = 0.8; 1 - 0.1 * 0.25 = 0.975."""
    task = smc_gym.TASKS["stabilise"]
    expected = 0.5 * (1 + math.cos(0.6)) * 0.8 * 0.975
    assert task.reward(0.6, 0.5, 0.5) == pytest.approx(expected, rel=1e-12)
    assert task.reward(0.6, -0.5, -0.5) == pytest.approx(expected, rel=1e-12)


# ---------------------------------------------------------------------- info

def test_info_at_every_step():
    env = gym.make("SmcCartPole-track-v0", disturbance="sine")
    obs, info = env.reset(seed=1)
    assert set(info) == {"time", "state", "reference", "disturbance", "force", "failure"}
    for k in range(1, 4):
        obs, _, _, _, info = env.step(np.array([0.2], np.float32))
        assert info["time"] == pytest.approx(k * 0.01)
        assert info["reference"] == pytest.approx((k * 0.01, 1.0))
        assert info["disturbance"] == pytest.approx(0.4 * math.sin((k - 1) * 0.01))
        assert info["force"] == pytest.approx(10.0)
        assert info["failure"] == 0 and smc_gym.FAILURE_NAMES[0] is None
        assert info["state"].dtype == np.float64
        assert info["reference"].dtype == np.float64 and info["reference"].shape == (2,)
        s = info["state"]
        expected_obs = [s[0], s[1], s[2] - info["reference"][0], s[3] - info["reference"][1]]
        assert obs.dtype == np.float32
        np.testing.assert_allclose(obs, expected_obs, rtol=1e-6, atol=1e-6)


def test_reference_kwarg_on_track():
    env = gym.make("SmcCartPole-track-v0", reference="square")
    env.reset(seed=0)
    assert tuple(env.step(np.zeros(1, np.float32))[4]["reference"]) == (2.0, 0.0)
    env = gym.make("SmcCartPole-track-v0", reference=lambda t: (3.0, 0.0, 0.0))
    env.reset(seed=0)
    assert tuple(env.step(np.zeros(1, np.float32))[4]["reference"]) == (3.0, 0.0)


def test_thesis_model_gives_a_different_trajectory():
    def final_state(model):
        env = gym.make("SmcCartPole-stabilise-v0", model=model, disturbance="none")
        env.reset(seed=0, options={"state": [0.3, 2.0, 0.0, 0.0]})
        for _ in range(20):
            _, _, _, _, info = env.step(np.zeros(1, np.float32))
        return info["state"]

    a, b = final_state("lagrangian"), final_state("thesis")
    assert a[0] == pytest.approx(b[0], abs=1e-2)   # theta's equation is the same
    assert abs(a[3] - b[3]) > 1e-3                 # the cart's is not


# ----------------------------------------------------------------- rendering

def test_rgb_array_frame_draws_the_pole_true_to_the_sign_convention():
    from smc_gym.rendering import CART, GROUND_Y, POLE

    env = gym.make("SmcCartPole-stabilise-v0", render_mode="rgb_array")
    for theta, side in ((0.5, -1), (-0.5, 1)):
        env.reset(seed=0, options={"state": [theta, 0.0, 0.0, 0.0]})
        frame = env.render()
        assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
        cart_cols = np.nonzero(np.all(frame == CART, axis=-1))[1]
        pole_rows, pole_cols = np.nonzero(np.all(frame == POLE, axis=-1))
        top_col = pole_cols[np.argmin(pole_rows)]
        # theta > 0 leans the top towards -x, which is left on screen
        assert np.sign(top_col - cart_cols.mean()) == side
        assert pole_rows.min() < GROUND_Y - 100


def test_rgb_array_frame_marks_the_reference_and_changes_with_time():
    from smc_gym.rendering import REFERENCE

    env = gym.make("SmcCartPole-square-v0", render_mode="rgb_array")
    env.reset(seed=0, options={"state": [0.0, 0.0, 1.0, 0.0]})
    first = env.render()
    ref_cols = np.nonzero(np.all(first[150:300] == REFERENCE, axis=-1))[1]
    assert abs(ref_cols.mean() - 300) < 3   # the camera centres on x_d
    env.step(np.zeros(1, np.float32))
    assert not np.array_equal(first, env.render())   # the time readout moved on


def test_docstring_has_gymnasium_sections():
    doc = CartPoleEnv.__doc__
    for section in ("Description", "Action Space", "Observation Space", "Rewards", "Starting State",
                    "Episode End", "Arguments", "Version History"):
        assert f"## {section}" in doc
