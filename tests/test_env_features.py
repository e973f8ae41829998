"""The sensor and actuator keywords (``obs_noise``, ``action_delay``,
``actuator_limit``), the disturbance written as data, and the vector env whose
envs differ in their settings (``CartPoleVectorEnv.from_configs``).

Every feature is checked the same three ways: the single env against a
hand-worked case, the native vector env and the SB3 VecEnv against the single
envs bit for bit (``np.array_equal``), and the old seed streams unchanged.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import SyncVectorEnv
from stable_baselines3.common.env_util import make_vec_env

import smc_gym  # noqa: F401  (registers the ids)
from smc_gym.config import OBS_NOISE_SCALE, EnvConfig
from smc_gym.disturbances import BoundedNoise, Sine, make_disturbance
from smc_gym.dynamics import CartPoleParams
from smc_gym.env import CartPoleEnv, episode_streams
from smc_gym.sb3_vec_env import SmcSB3VecEnv
from smc_gym.vector_env import CartPoleVectorEnv

FEATURES = {
    "obs_noise": {"obs_noise": 1.5},
    "obs_noise_per_component": {"obs_noise": [0.02, 0.0, 0.05, 0.1]},
    "action_delay": {"action_delay": 3},
    "actuator_limit": {"actuator_limit": 7.5},
    "disturbance_data": {"disturbance": {"kind": "noise", "bound": 2.0, "bandwidth": 3.0}},
    "all": {"obs_noise": 0.7, "action_delay": 2, "actuator_limit": 12.0, "param_noise": 0.3,
            "disturbance": {"kind": "sine", "amplitude": 2.0, "frequency": 3.0}},
}


def _compare_vector_with_sync(ours: gym.vector.VectorEnv, theirs: SyncVectorEnv, seed: int, steps: int) -> int:
    """Step both with the same random actions (beyond the box); everything
    equal bit for bit. Returns the number of episodes that ended."""
    obs, info = ours.reset(seed=seed)
    obs_ref, info_ref = theirs.reset(seed=seed)
    assert np.array_equal(obs, obs_ref) and np.array_equal(info["state"], info_ref["state"])
    rng = np.random.default_rng(seed)
    ended = 0
    for _ in range(steps):
        action = rng.uniform(-1.3, 1.3, (ours.num_envs, 1)).astype(np.float32)
        got, want = ours.step(action), theirs.step(action)
        for a, b in zip(got[:4], want[:4]):
            assert np.array_equal(a, b)
        for key in ("state", "force", "disturbance", "time", "reference", "failure"):
            assert np.array_equal(got[4][key], want[4][key]), key
        ended += int((got[2] | got[3]).sum())
    return ended


@pytest.mark.parametrize("feature", FEATURES)
def test_vector_env_equals_single_envs_with_each_feature(feature: str) -> None:
    kwargs = {"horizon": 0.6, **FEATURES[feature]}
    ours = gym.make_vec("SmcCartPole-track-v0", num_envs=3, **kwargs)
    theirs = SyncVectorEnv([lambda: gym.make("SmcCartPole-track-v0", **kwargs) for _ in range(3)])
    assert _compare_vector_with_sync(ours, theirs, seed=11, steps=200) >= 6  # autoresets inside


@pytest.mark.parametrize("feature", ["obs_noise", "all"])
def test_sb3_vec_env_equals_dummy_vec_env_with_the_features(feature: str) -> None:
    kwargs = {"horizon": 0.5, **FEATURES[feature]}
    ours = SmcSB3VecEnv("SmcCartPole-square-v0", 3, seed=4, env_kwargs=kwargs)
    theirs = make_vec_env("SmcCartPole-square-v0", n_envs=3, seed=4, env_kwargs=kwargs)
    assert np.array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(1)
    for _ in range(160):
        actions = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
        obs, rewards, dones, infos = ours.step(actions)
        obs_ref, rewards_ref, dones_ref, infos_ref = theirs.step(actions)
        assert np.array_equal(obs, obs_ref) and np.array_equal(rewards, rewards_ref)
        assert np.array_equal(dones, dones_ref)
        for a, b in zip(infos, infos_ref):
            assert a["force"] == b["force"] and np.array_equal(a["state"], b["state"])
            if "terminal_observation" in b:
                assert np.array_equal(a["terminal_observation"], b["terminal_observation"])


def test_fourth_stream_leaves_the_first_three_as_they_were() -> None:
    for seed in (0, 7, 12345):
        four = [np.random.default_rng(s).random(5) for s in np.random.SeedSequence(seed).spawn(4)[:3]]
        three = [np.random.default_rng(s).random(5) for s in np.random.SeedSequence(seed).spawn(3)]
        assert all(np.array_equal(a, b) for a, b in zip(four, three))
        assert len(episode_streams(seed)) == 4


def test_standard_normals_drawn_in_blocks_equal_one_draw_per_observation() -> None:
    # The vector env draws the noise ahead in blocks; the single env one 4-vector at a time.
    block = np.random.default_rng(3).standard_normal((50, 4))
    one_by_one = np.random.default_rng(3)
    assert np.array_equal(block, np.array([one_by_one.standard_normal(4) for _ in range(50)]))


def _open_loop_episode(env: CartPoleEnv, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    obs, info = env.reset(seed=seed)
    observations, states, forces = [obs], [info["state"]], []
    for k in range(steps):
        action = np.array([0.8 * np.sin(0.05 * k)], dtype=np.float32)  # independent of the state
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        states.append(info["state"])
        forces.append(info["force"])
        if terminated or truncated:
            break
    return np.array(observations), np.array(states), np.array(forces)


def test_obs_noise_changes_the_observation_only() -> None:
    quiet = _open_loop_episode(CartPoleEnv(task="square", disturbance="noise", param_noise=0.2), 5, 300)
    noisy_env = CartPoleEnv(task="square", disturbance="noise", param_noise=0.2, obs_noise=2.0)
    noisy = _open_loop_episode(noisy_env, 5, 300)
    assert np.array_equal(quiet[1], noisy[1])  # the true states: the old streams are untouched
    assert np.array_equal(quiet[2], noisy[2])
    # The observation is float32(true error + std * z), z standard normals
    # of the seed's fourth stream, one 4-vector per observation in order.
    states = noisy[1]
    reference = np.array([noisy_env.reference(k * noisy_env.dt)[:2] for k in range(len(states))])
    errors = np.stack((states[:, 0], states[:, 1], states[:, 2] - reference[:, 0], states[:, 3] - reference[:, 1]),
                      axis=1)
    std = 2.0 * np.array(OBS_NOISE_SCALE)
    z = np.random.default_rng(np.random.SeedSequence(5).spawn(4)[3]).standard_normal((len(states), 4))
    assert np.array_equal(noisy[0], (errors + std * z).astype(np.float32))
    assert noisy_env.config.obs_noise == tuple(2.0 * s for s in OBS_NOISE_SCALE)


def test_default_keywords_keep_todays_episodes() -> None:
    # obs_noise=0, no delay, no limit: exactly the env without the keywords
    # (float32 of the true tracking error, the force max_force * a).
    env = CartPoleEnv(task="track", obs_noise=0.0, action_delay=0, actuator_limit=None)
    obs, states, forces = _open_loop_episode(env, 3, 200)
    reference = np.array([env.reference(k * env.dt)[:2] for k in range(len(states))])
    expected = np.stack((states[:, 0], states[:, 1], states[:, 2] - reference[:, 0],
                         states[:, 3] - reference[:, 1]), axis=1).astype(np.float32)
    assert np.array_equal(obs, expected)
    actions = np.array([0.8 * np.sin(0.05 * k) for k in range(len(forces))], dtype=np.float32)
    assert np.array_equal(forces, 50.0 * actions.astype(np.float64))


def test_action_delay_shifts_the_applied_force_by_k_periods() -> None:
    env = CartPoleEnv(disturbance="none", action_delay=2)
    env.reset(seed=0)
    commanded = [0.1, -0.2, 0.3, 0.4, -0.5]
    applied = [env.step(np.array([a], np.float32))[4]["force"] for a in commanded]
    # Hand-worked: the first two steps apply 0, then the commands of steps 0, 1, 2.
    assert applied == [0.0, 0.0, 50.0 * float(np.float32(0.1)), 50.0 * float(np.float32(-0.2)),
                       50.0 * float(np.float32(0.3))]
    env.reset(seed=0)  # a reset clears the forces in flight
    assert env.step(np.array([1.0], np.float32))[4]["force"] == 0.0


def test_action_delay_moves_the_plant_as_the_shifted_commands_would() -> None:
    delayed = CartPoleEnv(disturbance="none", action_delay=3)
    plain = CartPoleEnv(disturbance="none")
    delayed.reset(seed=1)
    plain.reset(seed=1)
    commands = np.random.default_rng(0).uniform(-1, 1, 20).astype(np.float32)
    for k, a in enumerate(commands):
        delayed.step(np.array([a]))
        plain.step(np.array([commands[k - 3] if k >= 3 else 0.0], np.float32))
    assert np.array_equal(delayed.state, plain.state)


def test_actuator_limit_saturates_the_force_not_the_action() -> None:
    env = CartPoleEnv(disturbance="none", actuator_limit=10.0)
    env.reset(seed=0)
    # 50 N * 0.1 = 5 N passes; 50 N * 0.5 = 25 N saturates at 10 N; -1 -> -10 N; 2 (clipped to 1) -> 10 N.
    forces = [env.step(np.array([a], np.float32))[4]["force"] for a in (0.1, 0.5, -1.0, 2.0)]
    assert forces == [50.0 * float(np.float32(0.1)), 10.0, -10.0, 10.0]
    weak, plain = CartPoleEnv(disturbance="none", actuator_limit=10.0), CartPoleEnv(disturbance="none")
    weak.reset(seed=2)
    plain.reset(seed=2)
    for a in (0.5, -0.9, 0.15):
        weak.step(np.array([a], np.float32))
        plain.step(np.array([max(-0.2, min(0.2, float(np.float32(a))))]))  # 10 N is a = 0.2
    assert np.array_equal(weak.state, plain.state)


@pytest.mark.parametrize(("kwargs", "error", "argument"), [
    ({"obs_noise": -0.1}, ValueError, "obs_noise"), ({"obs_noise": "high"}, TypeError, "obs_noise"),
    ({"obs_noise": [0.1, 0.1]}, ValueError, "obs_noise"), ({"obs_noise": [0.1, 0.1, np.nan, 0]}, ValueError,
                                                           r"obs_noise\[2\]"),
    ({"obs_noise": True}, TypeError, "obs_noise"),
    ({"action_delay": -1}, ValueError, "action_delay"), ({"action_delay": 1.5}, TypeError, "action_delay"),
    ({"actuator_limit": 0.0}, ValueError, "actuator_limit"), ({"actuator_limit": "50"}, TypeError, "actuator_limit"),
    ({"actuator_limit": np.inf}, ValueError, "actuator_limit"),
    ({"disturbance": {"amplitude": 2.0}}, ValueError, "kind"),
    ({"disturbance": {"kind": "wind"}}, ValueError, "kind"),
    ({"disturbance": {"kind": "sine", "bound": 2.0}}, ValueError, "bound"),
    ({"disturbance": {"kind": "sine", "amplitude": -1.0}}, ValueError, "amplitude"),
])
def test_bad_values_are_refused_naming_the_argument(kwargs, error, argument) -> None:
    with pytest.raises(error, match=argument):
        CartPoleEnv(**kwargs)
    with pytest.raises(error, match=argument):
        gym.make_vec("SmcCartPole-stabilise-v0", num_envs=2, **kwargs)


def test_disturbance_as_data_is_the_dataclass() -> None:
    assert make_disturbance({"kind": "sine", "amplitude": 2.0, "frequency": 3.0}) == Sine(2.0, 3.0)
    assert make_disturbance({"kind": "noise", "bound": 1.5}) == BoundedNoise(bound=1.5)
    config = EnvConfig(disturbance={"kind": "sine", "amplitude": 2.0})
    assert config == EnvConfig(disturbance=Sine(amplitude=2.0))
    env = gym.make("SmcCartPole-stabilise-v0", disturbance={"kind": "sine", "amplitude": 2.0, "frequency": 3.0})
    env.reset(seed=0)
    assert env.unwrapped.disturbance_at(0.5) == 2.0 * np.sin(1.5)


# ------------------------------------------------------ per-env settings


MIXED = [
    {},
    {"params": CartPoleParams().scaled(m_p=3.0, L=0.5)},
    {"disturbance": {"kind": "sine", "amplitude": 6.0, "frequency": 2.0}},
    {"disturbance": {"kind": "noise", "bound": 3.0}, "param_noise": 0.4},
    {"disturbance": "none", "obs_noise": 1.0},
    {"action_delay": 4, "actuator_limit": 8.0},
    {"disturbance": {"kind": "noise", "bound": 3.0}, "obs_noise": [0.0, 0.1, 0.0, 0.0], "action_delay": 1},
    {},
]


@pytest.mark.parametrize("autoreset_mode", ["NextStep", "SameStep"])
def test_from_configs_gives_each_env_its_single_envs_episodes(autoreset_mode: str) -> None:
    configs = [EnvConfig(task="square", horizon=0.7, **settings) for settings in MIXED]
    ours = CartPoleVectorEnv.from_configs(configs, autoreset_mode=autoreset_mode)
    theirs = SyncVectorEnv([lambda c=c: CartPoleEnv(config=c) for c in configs], autoreset_mode=autoreset_mode)
    assert _compare_vector_with_sync(ours, theirs, seed=21, steps=180) >= 16
    assert ours.configs == tuple(configs) and ours.config == configs[0]
    assert ours.params[1] == CartPoleParams().scaled(m_p=3.0, L=0.5)


def test_from_configs_tabulates_different_sines_side_by_side() -> None:
    configs = [EnvConfig(disturbance={"kind": "sine", "amplitude": a}, horizon=0.3) for a in (0.4, 2.0, 0.4, 8.0)]
    ours = CartPoleVectorEnv.from_configs(configs)
    assert ours.physics.dist.table is not None and ours.physics.dist.offset.tolist() == [0, 31, 0, 62]
    theirs = SyncVectorEnv([lambda c=c: CartPoleEnv(config=c) for c in configs])
    _compare_vector_with_sync(ours, theirs, seed=0, steps=70)


def test_from_configs_refuses_configs_that_must_be_shared() -> None:
    with pytest.raises(ValueError, match="share dt"):
        CartPoleVectorEnv.from_configs([EnvConfig(), EnvConfig(dt=0.02)])
    with pytest.raises(ValueError, match="share task"):
        CartPoleVectorEnv.from_configs([EnvConfig(), EnvConfig(task="track")])
    with pytest.raises(ValueError, match="share horizon"):
        CartPoleVectorEnv.from_configs([EnvConfig(), EnvConfig(horizon=3.0)])
    with pytest.raises(ValueError, match="share model"):
        CartPoleVectorEnv.from_configs([EnvConfig(), EnvConfig(model="thesis")])
    with pytest.raises(ValueError, match="params.g"):
        CartPoleVectorEnv.from_configs([EnvConfig(), EnvConfig(params=CartPoleParams(g=9.0))])
    with pytest.raises(TypeError, match="configs"):
        CartPoleVectorEnv.from_configs([{"dt": 0.01}])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="configs"):
        CartPoleVectorEnv.from_configs([])
    venv = CartPoleVectorEnv(2)
    with pytest.raises(ValueError, match="one EnvConfig per env"):
        venv.set_configs([EnvConfig()] * 3)


def test_set_configs_mid_episode_keeps_the_noise_stream_going() -> None:
    # Noise on, off, on again: each env's fourth stream goes on where it was,
    # as a single env's would (it draws only while it is noisy).
    noisy, quiet = EnvConfig(obs_noise=1.0, horizon=1.0), EnvConfig(horizon=1.0)
    ours = CartPoleVectorEnv(2, config=noisy)
    singles = [CartPoleEnv(config=noisy) for _ in range(2)]
    obs, _ = ours.reset(seed=8)
    assert np.array_equal(obs, np.array([e.reset(seed=8 + i)[0] for i, e in enumerate(singles)]))
    for config in (noisy, quiet, noisy):
        ours.set_config(config)
        for e in singles:
            e.set_config(config)
        for _ in range(5):
            obs = ours.step(np.full((2, 1), 0.1))[0]
            assert np.array_equal(obs, np.array([e.step(np.array([0.1]))[0] for e in singles]))
