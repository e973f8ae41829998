"""ppo-rarl's two-player envs and training (smc_gym.training.adversarial): the adversary's disturbance is the
study's disturbance (it enters both accelerations, within the bound), the adversary's reward is the protagonist's
negated, a run trains both players in turn and ships the protagonist as data."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from smc_gym.disturbances import FunctionDisturbance
from smc_gym.training import train as train_script
from smc_gym.training.adversarial import AdversaryDisturbance, TwoPlayerVecEnv, task_bound
from smc_gym.training.config import UsageError

STILL = [0.0, 0.0, 0.0, 0.0]


def player(role: str, n: int, bound: float = 0.4, **env_kwargs) -> TwoPlayerVecEnv:
    env = TwoPlayerVecEnv("SmcCartPole-stabilise-v0", n, 0, env_kwargs, role, bound)
    env.set_options({"state": STILL})
    return env


def test_the_channel_holds_its_bound_whatever_it_is_asked():
    channel = AdversaryDisturbance(0.4, 3)
    channel.set(np.array([7.0, -0.1, -np.inf]))
    assert channel.values.tolist() == [0.4, -0.1, -0.4]
    with pytest.raises(ValueError, match="bound"):
        AdversaryDisturbance(math.inf, 3)
    with pytest.raises(ValueError, match="serves 3 envs"):
        channel.batch(4)


def test_the_adversary_pushes_both_accelerations_by_d_as_the_model_says():
    """From rest upright with no force, one 10 ms period of a constant d moves theta and x by ~d dt^2 / 2 each
    (the model's theta_ddot = f1 + g1 u + d and x_ddot = f2 + g2 u + d with f1 = f2 = 0 at rest): the
    opponent's 5.0 is clipped to the bound 0.4, -0.5 gives -0.2."""
    env = player("protagonist", 2)
    env.opponent = lambda obs: np.array([[5.0], [-0.5]])
    env.reset()
    obs, _, _, infos = env.step(np.zeros((2, 1)))
    d = np.array([0.4, -0.2])
    assert [info["disturbance"] for info in infos] == pytest.approx(d.tolist())
    expected = d * 0.01 ** 2 / 2
    np.testing.assert_allclose(obs[:, 0], expected, rtol=2e-3)  # the pole's gravity term adds ~ (g/L) dt^2 / 12
    np.testing.assert_allclose(obs[:, 2], expected, rtol=2e-3)


def test_a_constant_adversary_plays_the_same_episode_as_a_constant_disturbance():
    """The single env with FunctionDisturbance(d = 0.3) and the same force sequence: the same trajectory."""
    env = player("protagonist", 1)
    env.opponent = lambda obs: np.array([[0.75]])  # 0.75 * 0.4 = 0.3
    single = gym.make("SmcCartPole-stabilise-v0", disturbance=FunctionDisturbance(lambda t: 0.3, bound=0.3))
    obs = env.reset()
    single_obs, _ = single.reset(seed=0, options={"state": STILL})
    np.testing.assert_array_equal(obs[0], single_obs)
    rng = np.random.default_rng(1)
    for _ in range(100):  # 1 s: the pole leans but stays up (an autoreset would start another episode)
        action = rng.uniform(-0.05, 0.05, (1, 1)).astype(np.float32)
        obs, reward, done, _ = env.step(action)
        assert not done[0]
        single_obs, single_reward, *_ = single.step(action[0])
        np.testing.assert_allclose(obs[0], single_obs, rtol=1e-6, atol=1e-7)
        assert reward[0] == pytest.approx(single_reward, rel=1e-6)


def test_the_adversary_is_paid_what_the_protagonist_loses():
    """The adversary's env with the protagonist's force as opponent: its rewards are the protagonist env's
    rewards negated, on the same transitions."""
    force = np.array([[0.1], [-0.3]])
    protagonist, adversary = player("protagonist", 2), player("adversary", 2)
    protagonist.opponent = lambda obs: np.array([[1.0], [-1.0]])
    adversary.opponent = lambda obs: force
    p_obs, a_obs = protagonist.reset(), adversary.reset()
    for _ in range(50):
        p_obs, p_reward, _, p_infos = protagonist.step(force)
        a_obs, a_reward, _, a_infos = adversary.step(np.array([[1.0], [-1.0]]))
        np.testing.assert_array_equal(p_obs, a_obs)
        np.testing.assert_array_equal(a_reward, -p_reward)
        assert [i["disturbance"] for i in a_infos] == [0.4, -0.4]


def test_the_default_bound_is_the_tasks_own():
    assert task_bound("SmcCartPole-square-v0", {}) == 0.4
    with pytest.raises(ValueError, match="must not set 'disturbance'"):
        TwoPlayerVecEnv("SmcCartPole-square-v0", 2, 0, {"disturbance": "noise"}, "protagonist", 0.4)
    with pytest.raises(ValueError, match="role must be one of"):
        TwoPlayerVecEnv("SmcCartPole-square-v0", 2, 0, {}, "referee", 0.4)


TINY = {
    "n_timesteps": 1024, "n_envs": 2, "policy": "MlpPolicy", "policy_kwargs": {"net_arch": [8, 8]},
    "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 1, "learning_rate": 3.0e-4},
    "normalize": {"norm_obs": True, "norm_reward": True}, "env_kwargs": {"horizon": 2.0},
    "eval_env_kwargs": {"horizon": 1.0}, "eval": {"n_episodes": 2, "freq": 512}, "checkpoint_freq": 4096,
    "keep": "last",
    "adversary": {"bound": 0.4, "protagonist_steps": 512, "adversary_steps": 512},
}


def tiny(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "rarl.yaml"
    path.write_text(yaml.safe_dump({**TINY, **changes}))
    return path


def run(tmp_path: Path, *extra: str, config: Path | None = None) -> int:
    return train_script.train(["--algo", "ppo-rarl", "--task", "stabilise", "--out", str(tmp_path / "run"),
                               "--config", str(config or tiny(tmp_path)), "--no-progress", "--no-plot", *extra])


@pytest.mark.slow
def test_a_run_trains_both_players_in_turn_and_ships_the_protagonist_as_data(tmp_path):
    """Two rounds of 512 steps each: the protagonist at 1024 steps in model.zip (loadable without trust), the
    adversary at 1024 in adversary/, evaluations at the protagonist's 512 and 1024."""
    from smc_gym.checkpoints import load

    assert run(tmp_path) == 0
    out = tmp_path / "run"
    info = yaml.safe_load((out / "model.yaml").read_text())
    assert (info["algo"], info["trained_timesteps"]) == ("ppo-rarl", 1024)
    assert info["adversary"] == {"bound": 0.4, "trained_timesteps": 1024, "folder": "adversary"}
    assert (out / "adversary" / "model.zip").is_file() and (out / "adversary" / "vecnormalize.npz").is_file()
    with np.load(out / "evaluations.npz") as f:
        assert f["timesteps"].tolist() == [512, 1024]
    policy = load(out)
    env = gym.make("SmcCartPole-stabilise-v0")
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, deterministic=True)
    assert action.shape == (1,) and -1 <= action[0] <= 1


def test_a_run_refuses_what_it_cannot_do(tmp_path):
    with pytest.raises(UsageError, match="--resume is not available for --algo ppo-rarl"):
        run(tmp_path, "--resume")
    with pytest.raises(UsageError, match="--vec dummy: --algo ppo-rarl trains on the native vector env only"):
        run(tmp_path, "--vec", "dummy")
    with pytest.raises(UsageError, match="needs an adversary section"):
        run(tmp_path, config=tiny(tmp_path, adversary=None))
    with pytest.raises(UsageError, match="adversary.protagonist_steps must be an integer >= 1"):
        run(tmp_path, config=tiny(tmp_path, adversary={"protagonist_steps": 0, "adversary_steps": 512}))
    with pytest.raises(UsageError, match="adversary has unknown keys"):
        run(tmp_path, config=tiny(tmp_path, adversary={"protagonist_steps": 5, "adversary_steps": 5, "bond": 1}))
