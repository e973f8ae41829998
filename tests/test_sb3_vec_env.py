"""The SB3 VecEnv on the batched physics against SB3's DummyVecEnv of single envs.

SB3 has no checker for a ``VecEnv`` (``check_env`` takes a ``gym.Env``; see
DLR-RM/stable-baselines3#1251), so the checks here are SB3's own tools used on
it: ``check_env`` on the env it batches, ``VecCheckNan``, ``VecNormalize``,
``VecMonitor`` + ``evaluate_policy``, ``check_for_correct_spaces``, and PPO
itself, each compared with the same thing on ``DummyVecEnv``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import check_for_correct_spaces
from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan, VecMonitor, VecNormalize

import smc_gym
from smc_gym.controllers import AdaptiveDecoupledSMC
from smc_gym.sb3_vec_env import SmcSB3VecEnv


def _dummy(env_id: str, n: int, seed: int, **kwargs) -> DummyVecEnv:
    venv = DummyVecEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)])
    venv.seed(seed)
    return venv


def _assert_same_info(ours: dict, theirs: dict) -> None:
    theirs = {k: v for k, v in theirs.items() if k != "episode"}  # Monitor's wall-clock statistics
    assert set(ours) == set(theirs)
    for key, value in theirs.items():
        assert type(ours[key]) is type(value), key
        if isinstance(value, np.ndarray):
            assert value.dtype == ours[key].dtype and np.array_equal(ours[key], value), key
        else:
            assert ours[key] == value, key


@pytest.mark.parametrize("env_id", smc_gym.ENV_IDS)
@pytest.mark.parametrize("disturbance", ["noise", "sine"])
def test_same_transitions_as_dummy_vec_env(env_id: str, disturbance: str) -> None:
    kwargs = dict(disturbance=disturbance, param_noise=0.2, horizon=1.0)
    ours = SmcSB3VecEnv(env_id, 4, seed=3, env_kwargs=kwargs)
    theirs = make_vec_env(env_id, n_envs=4, seed=3, env_kwargs=kwargs)  # Monitor-wrapped, as PPO gets it
    assert np.array_equal(ours.reset(), theirs.reset())
    for a, b in zip(ours.reset_infos, theirs.reset_infos):
        _assert_same_info(a, b)
    rng = np.random.default_rng(0)
    ends = {"terminal": 0, "truncated": 0}
    for _ in range(350):
        actions = rng.uniform(-1, 1, (4, 1)).astype(np.float32)
        obs, rewards, dones, infos = ours.step(actions)
        obs_ref, rewards_ref, dones_ref, infos_ref = theirs.step(actions)
        for got, want in ((obs, obs_ref), (rewards, rewards_ref), (dones, dones_ref)):
            assert got.dtype == want.dtype and got.shape == want.shape and np.array_equal(got, want)
        for a, b in zip(infos, infos_ref):
            _assert_same_info(a, b)
        for a, b in zip(ours.reset_infos, theirs.reset_infos):
            _assert_same_info(a, b)
        ends["terminal"] += sum("terminal_observation" in i for i in infos)
        ends["truncated"] += sum(i["TimeLimit.truncated"] for i in infos)
    assert ends["truncated"] > 0 and ends["terminal"] > ends["truncated"]  # falls and truncations both


def test_sb3_checks_pass() -> None:
    for env_id in smc_gym.ENV_IDS:
        check_env(gym.make(env_id).unwrapped)  # SB3's checker on the env being batched
    venv = SmcSB3VecEnv("SmcCartPole-track-v0", 3, seed=0, env_kwargs={"disturbance": "noise"})
    check_for_correct_spaces(venv, gym.make("SmcCartPole-track-v0").observation_space,
                             gym.make("SmcCartPole-track-v0").action_space)
    checked = VecCheckNan(venv, raise_exception=True)
    checked.reset()
    for _ in range(200):
        checked.step(np.array([venv.action_space.sample() for _ in range(3)]))
    with pytest.raises(ValueError, match="found nan in actions"):
        checked.step(np.full((3, 1), np.nan, np.float32))
    with pytest.raises(ValueError, match="finite"):  # and our own check behind it
        venv.step(np.array([[0.0], [np.inf], [0.0]], np.float32))


def test_attributes_and_unsupported_calls() -> None:
    ours = SmcSB3VecEnv("SmcCartPole-stabilise-v0", 3, seed=0, env_kwargs={"param_noise": 0.2})
    theirs = _dummy("SmcCartPole-stabilise-v0", 3, 0, param_noise=0.2)
    ours.reset()
    theirs.reset()
    for name in ("nominal_params", "params", "dt", "max_force", "render_mode"):
        assert ours.get_attr(name) == theirs.get_attr(name), name
    assert ours.get_attr("params", indices=[2]) == theirs.get_attr("params", indices=[2])
    assert ours.env_is_wrapped(Monitor) == [False] * 3
    ours.set_attr("max_force", 40.0)
    assert ours.get_attr("max_force") == [40.0] * 3
    with pytest.raises(ValueError, match="all envs"):
        ours.set_attr("max_force", 30.0, indices=[0])
    with pytest.raises(NotImplementedError):
        ours.env_method("reset")
    for bad in ("CartPole-v1", "NoSuchEnv-v0"):
        with pytest.raises(ValueError, match="env_id"):
            SmcSB3VecEnv(bad, 2)
    with pytest.raises(TypeError, match="env_id"):  # a wrong type
        SmcSB3VecEnv(3, 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="num_envs"):
        SmcSB3VecEnv("SmcCartPole-stabilise-v0", 0)
    with pytest.raises(ValueError, match="max_force"):
        SmcSB3VecEnv("SmcCartPole-stabilise-v0", 2, env_kwargs={"max_force": -1.0})


def test_vec_normalize_on_it_matches_dummy_vec_env() -> None:
    kwargs = dict(disturbance="noise", horizon=0.5)
    ours = VecNormalize(SmcSB3VecEnv("SmcCartPole-track-v0", 4, seed=1, env_kwargs=kwargs))
    theirs = VecNormalize(_dummy("SmcCartPole-track-v0", 4, 1, **kwargs))
    assert np.array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(1)
    for _ in range(150):
        actions = rng.uniform(-1, 1, (4, 1)).astype(np.float32)
        obs, rewards, dones, _ = ours.step(actions)
        obs_ref, rewards_ref, dones_ref, _ = theirs.step(actions)
        assert np.array_equal(obs, obs_ref) and np.array_equal(rewards, rewards_ref)
        assert np.array_equal(dones, dones_ref)
    assert np.array_equal(ours.obs_rms.mean, theirs.obs_rms.mean) and ours.obs_rms.count > 100
    assert np.abs(obs).max() <= ours.clip_obs


def test_evaluate_policy_gives_the_dummy_vec_env_episodes() -> None:
    kwargs = dict(disturbance="noise", param_noise=0.1, horizon=2.0)
    ours = VecMonitor(SmcSB3VecEnv("SmcCartPole-stabilise-v0", 3, seed=20, env_kwargs=kwargs))
    # VecMonitor on both (Monitor inside DummyVecEnv sums float64 rewards, VecMonitor the float32 ones).
    theirs = VecMonitor(_dummy("SmcCartPole-stabilise-v0", 3, 20, **kwargs))
    policy = AdaptiveDecoupledSMC.from_env(ours)
    rewards, lengths = evaluate_policy(policy, ours, n_eval_episodes=6, return_episode_rewards=True)
    rewards_ref, lengths_ref = evaluate_policy(policy, theirs, n_eval_episodes=6, return_episode_rewards=True)
    assert lengths == lengths_ref and rewards == rewards_ref
    assert lengths == [200] * 6  # the controller keeps every episode up to the horizon
    assert min(rewards) > 50.0  # of at most 200 (one per step)


def test_ppo_learns_the_same_on_it_as_on_dummy_vec_env() -> None:
    """Same transitions and seeds: PPO's parameters after two updates are identical."""
    kwargs = dict(disturbance="noise", param_noise=0.1, horizon=0.4)
    torch.set_num_threads(1)
    params = []
    for venv in (SmcSB3VecEnv("SmcCartPole-square-v0", 4, env_kwargs=kwargs),
                 DummyVecEnv([lambda: gym.make("SmcCartPole-square-v0", **kwargs) for _ in range(4)])):
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=5, device="cpu",
                    policy_kwargs={"net_arch": [16]})
        model.learn(total_timesteps=256)
        params.append([p.detach().clone() for p in model.policy.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*params))
    assert any(not torch.equal(a, b) for a, b in zip(params[0], PPO("MlpPolicy", SmcSB3VecEnv(
        "SmcCartPole-square-v0", 4, env_kwargs=kwargs), seed=5, policy_kwargs={"net_arch": [16]},
        device="cpu").policy.parameters()))  # and it did learn something


def test_render_tiles_the_envs_frames() -> None:
    venv = SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0, env_kwargs={"render_mode": "rgb_array"})
    venv.reset()
    frames = venv.get_images()
    assert len(frames) == 2 and all(f.shape == (400, 600, 3) for f in frames)
    tiled = venv.render(mode="rgb_array")
    assert tiled.shape == (800, 600, 3)  # SB3's tile_images: two frames one above the other
    assert np.array_equal(tiled[:400], frames[0]) and np.array_equal(tiled[400:], frames[1])
