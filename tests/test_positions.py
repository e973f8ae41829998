"""observe="positions" (the measured pole angle and cart error) in the three envs, and ppo-pos: PPO on that
observation with a history of frames (training, the loaded policy's per-env history, the shipped folders)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.config import EnvConfig
from smc_gym.vector_env import CartPoleVectorEnv

ROOT = Path(__file__).resolve().parent.parent
SHIPPED_POS = ROOT / "smc_gym" / "pretrained" / "ppo-pos"
N, STEPS = 3, 700


def _actions(k: int, n: int) -> np.ndarray:
    """Actions that push the pole over now and then, so some episodes end (and restart) mid-run."""
    return (0.9 * np.sin(0.05 * k + np.arange(n))[:, None]).astype(np.float32)


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


@pytest.mark.parametrize("noise", [0.0, 2.0])
def test_positions_are_the_full_observations_columns_0_and_2_in_every_env(noise):
    """Single, native vector and SB3 VecEnv, observe="positions" against observe="state", with autoresets
    (falls at different steps) and sensor noise: the same float32 bits, episode by episode."""
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    kwargs = {"task": "stabilise", "obs_noise": noise, "horizon": 3.0}
    singles = [[gym.make("SmcCartPole-stabilise-v0", observe=o, **kwargs) for _ in range(N)]
               for o in ("state", "positions")]
    vectors = [CartPoleVectorEnv(N, observe=o, autoreset_mode="SameStep", **kwargs) for o in ("state", "positions")]
    sb3 = [SmcSB3VecEnv("SmcCartPole-stabilise-v0", N, seed=10, env_kwargs={**kwargs, "observe": o})
           for o in ("state", "positions")]
    full_single = np.array([e.reset(seed=10 + i)[0] for i, e in enumerate(singles[0])])
    pos_single = np.array([e.reset(seed=10 + i)[0] for i, e in enumerate(singles[1])])
    full_vec, pos_vec = (v.reset(seed=10)[0] for v in vectors)
    full_sb3, pos_sb3 = (v.reset() for v in sb3)
    assert singles[1][0].observation_space.shape == (2,) and vectors[1].observation_space.shape == (N, 2)
    assert sb3[1].observation_space.shape == (2,)
    assert np.array_equal(sb3[1].observation_space.high, singles[0][0].observation_space.high[[0, 2]])
    ends = 0
    for k in range(STEPS):
        for full, pos in ((full_single, pos_single), (full_vec, pos_vec), (full_sb3, pos_sb3)):
            assert pos.shape == (N, 2) and pos.dtype == np.float32
            assert np.array_equal(_bits(pos), _bits(full[:, [0, 2]])), k
        assert np.array_equal(_bits(pos_single), _bits(pos_vec)) and np.array_equal(_bits(pos_vec), _bits(pos_sb3))
        a = _actions(k, N)
        steps = [e.step(a[i]) for i, e in enumerate(singles[0])], [e.step(a[i]) for i, e in enumerate(singles[1])]
        for which, results in enumerate(steps):
            for i, (obs, _, terminated, truncated, _) in enumerate(results):
                if terminated or truncated:
                    obs = singles[which][i].reset()[0]  # the SameStep / SB3 order: the reset observation
                    ends += which == 0
                (full_single if which == 0 else pos_single)[i] = obs
        full_vec, pos_vec = (v.step(a)[0] for v in vectors)
        out_full, out_pos = (v.step(a) for v in sb3)
        full_sb3, pos_sb3 = out_full[0], out_pos[0]
        for i in np.flatnonzero(out_pos[2]):
            assert np.array_equal(_bits(out_pos[3][i]["terminal_observation"]),
                                  _bits(out_full[3][i]["terminal_observation"][[0, 2]]))
    assert ends >= 2 * N  # every env ended at least twice: the restarts were compared too


def test_unknown_observe_is_refused_naming_the_values():
    with pytest.raises(ValueError, match=r"observe must be one of \('state', 'positions'\), got 'velocity'"):
        EnvConfig(observe="velocity")
    with pytest.raises(ValueError, match="observe must be one of"):
        gym.make("SmcCartPole-track-v0", observe="position")
    with pytest.raises(ValueError, match="observe must be one of"):
        CartPoleVectorEnv(2, observe="")
    with pytest.raises(TypeError, match="observe must be one of"):
        EnvConfig(observe=2)
    assert EnvConfig().observe == "state" and EnvConfig(observe="positions").observed_columns == (0, 2)


def test_a_running_env_keeps_its_observe():
    env = gym.make("SmcCartPole-track-v0").unwrapped
    with pytest.raises(ValueError, match="config.observe must stay 'state'"):
        env.set_config(env.config.replace(observe="positions"))
    venv = CartPoleVectorEnv(2, observe="positions")
    with pytest.raises(ValueError, match="config.observe must stay 'positions'"):
        venv.set_config(venv.config.replace(observe="state"))
    venv.set_config(venv.config.replace(obs_noise=1.0))  # another field still changes
    assert venv.observation_space.shape == (2, 2)


def test_full_state_controllers_refuse_a_positions_env():
    from smc_gym.controllers import LQR, AdaptiveDecoupledSMC, DecoupledSMC
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    envs = (gym.make("SmcCartPole-track-v0", observe="positions"), CartPoleVectorEnv(2, observe="positions"),
            SmcSB3VecEnv("SmcCartPole-track-v0", 2, env_kwargs={"observe": "positions"}))
    for env in envs:
        for cls in (LQR, DecoupledSMC, AdaptiveDecoupledSMC):
            with pytest.raises(ValueError, match=f"{cls.__name__}.from_env: the env observes 'positions'"):
                cls.from_env(env)
    assert LQR.from_env(gym.make("SmcCartPole-track-v0")).predict(np.zeros(4))[0].shape == (1,)


# ----------------------------------------------------------------- the policy's history


class _Recorder:
    """A stand-in network that returns the sum of each input row, and keeps the rows it was given:
    the history a frame-stacked policy builds is what is checked, not a network."""

    def __init__(self, width: int) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (width,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.inputs: list[np.ndarray] = []

    def predict(self, obs, deterministic=True):
        self.inputs.append(np.array(obs))
        return np.zeros((1,) if np.ndim(obs) == 1 else (np.shape(obs)[0], 1), dtype=np.float32), None


def test_history_is_per_env_reset_where_an_episode_starts_and_reads_columns_0_and_2():
    from smc_gym.controllers.trained import TrainedPolicy

    net = _Recorder(3 * 2)
    policy = TrainedPolicy(net, np.array([1.0, -1.0]), np.array([4.0, 1.0]), epsilon=0.0, observe="positions",
                           frame_stack=3)
    full = np.array([[3.0, 99.0, 0.0, 99.0], [5.0, 99.0, 1.0, 99.0]])  # columns 1 and 3 never read
    _, state = policy.predict(full, episode_start=np.array([True, True]))
    assert np.array_equal(state, [[0, 0, 0, 0, 1, 1], [0, 0, 0, 0, 2, 2]])  # zeros, then (obs - mean) / std
    _, state2 = policy.predict(full[:, [0, 2]] + 2.0, state=state, episode_start=np.array([False, True]))
    assert np.array_equal(state2, [[0, 0, 1, 1, 2, 3], [0, 0, 0, 0, 3, 4]])  # env 1 started again
    assert np.array_equal(state, [[0, 0, 0, 0, 1, 1], [0, 0, 0, 0, 2, 2]])  # the caller's state is not written
    assert state2.dtype == np.float32 and np.array_equal(net.inputs[-1], state2)
    with pytest.raises(ValueError, match=r"d = 2 or 4 \(this policy observes 'positions'\)"):
        policy.predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="state must be this policy's history of shape"):
        policy.predict(full, state=np.zeros((2, 4)))
    single, _ = TrainedPolicy(_Recorder(2), observe="positions").predict(np.array([0.5, 7.0, -0.25, 7.0]))
    assert single.shape == (1,)


TINY = {
    "n_timesteps": 2048, "n_envs": 4, "policy": "MlpPolicy", "policy_kwargs": {"net_arch": [16, 16]},
    "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 2, "gamma": 0.99},
    "normalize": {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0},
    "env_kwargs": {"observe": "positions"}, "eval_env_kwargs": {"observe": "positions", "horizon": 1.0},
    "eval": {"n_episodes": 2, "freq": 1024}, "checkpoint_freq": 2048, "frame_stack": 4,
}


@pytest.fixture(scope="module")
def tiny_pos_run(tmp_path_factory) -> Path:
    from smc_gym.training import train as train_script

    tmp = tmp_path_factory.mktemp("pos")
    (tmp / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    args = ["--algo", "ppo-pos", "--task", "stabilise", "--out", str(tmp / "run"), "--config", str(tmp / "tiny.yaml"),
            "--seed", "1", "--no-progress", "--no-plot"]
    assert train_script.train(args) == 0
    return tmp / "run"


@pytest.mark.slow
def test_loaded_ppo_pos_acts_as_sb3s_frame_stack_over_its_normalisation(tiny_pos_run):
    """The folder loads without unpickling, and its policy on raw positions gives, step for step and through
    each env's restarts, the actions of SB3's own chain: the model on VecFrameStack(VecNormalize(envs))."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecFrameStack

    from smc_gym.checkpoints import load
    from smc_gym.safe_checkpoint import restore_vec_normalize
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    info = yaml.safe_load((tiny_pos_run / "model.yaml").read_text())
    assert (info["algo"], info["observe"], info["frame_stack"]) == ("ppo-pos", "positions", 4)
    assert not (tiny_pos_run / "vecnormalize.pkl").exists()
    policy = load(tiny_pos_run)
    assert (policy.observe, policy.frame_stack, policy.obs_dim) == ("positions", 4, 2)
    kwargs = {"observe": "positions", "horizon": 1.5}
    normalized = restore_vec_normalize(tiny_pos_run / "vecnormalize.npz",
                                       SmcSB3VecEnv("SmcCartPole-stabilise-v0", N, seed=5, env_kwargs=kwargs))
    normalized.training, normalized.norm_reward = False, False
    chain = VecFrameStack(normalized, 4)
    model = PPO.load(tiny_pos_run / "model.zip", device="cpu")
    raw = SmcSB3VecEnv("SmcCartPole-stabilise-v0", N, seed=5, env_kwargs={**kwargs, "observe": "state"})
    stacked, obs = chain.reset(), raw.reset()
    state, start, restarts = None, np.ones(N, dtype=bool), 0
    for _ in range(400):
        expected, _ = model.predict(stacked, deterministic=True)
        action, state = policy.predict(obs, state=state, episode_start=start)  # the full observation, sliced
        assert np.array_equal(action, np.clip(expected, -1, 1))
        stacked, _, done, _ = chain.step(expected)
        obs, _, start, _ = raw.step(action)
        assert np.array_equal(done, start)
        restarts += int(done.sum())
    assert restarts >= N


@pytest.mark.slow
def test_the_evaluation_cuts_a_frame_stacked_policys_rows_as_it_runs_alone(tiny_pos_run):
    """Beside an LQR in one vector env (full observations, envs ending at different steps, whose rows the loop
    cuts from the policy's history), the positions policy's episodes are those it plays on its own env."""
    from smc_gym.checkpoints import load
    from smc_gym.controllers import LQR
    from smc_gym.evaluation import rollout

    policy = load(tiny_pos_run)
    seeds = list(range(1000, 1006))
    alone = rollout(policy, CartPoleVectorEnv(6, task="stabilise", observe="positions"), seeds)
    full = CartPoleVectorEnv(6, task="stabilise")
    together = rollout(policy, full, seeds)
    assert len(set(alone.length.tolist())) > 1  # episodes of different lengths: rows were cut
    assert np.array_equal(alone.action, together.action, equal_nan=True)
    assert np.array_equal(alone.length, together.length)
    assert LQR.from_env(full) is not None


def _shipped_folders() -> list[Path]:
    return sorted(p.parent for p in SHIPPED_POS.glob("*/seed*/model.zip"))


@pytest.mark.skipif(not _shipped_folders(), reason="no ppo-pos checkpoint shipped")
def test_shipped_ppo_pos_loads_as_data_and_plays_an_episode_on_positions():
    from smc_gym.checkpoints import check, load
    from smc_gym.evaluation import rollout

    for folder in _shipped_folders():
        assert not (folder / "vecnormalize.pkl").exists() and (folder / "vecnormalize.npz").is_file()
        info = yaml.safe_load((folder / "model.yaml").read_text())
        assert sorted(info["sha256"]) == ["model.zip", "vecnormalize.npz"] and info["observe"] == "positions"
        check(folder)
    folder = _shipped_folders()[0]
    task = folder.parent.name
    policy = load(folder)
    assert policy.observe == "positions" and policy.frame_stack > 1
    env = CartPoleVectorEnv(2, task=task, observe="positions", horizon=2.0)
    positions = rollout(policy, env, [1000, 1001])
    state_env = rollout(policy, CartPoleVectorEnv(2, task=task, horizon=2.0), [1000, 1001])
    assert np.array_equal(positions.action, state_env.action, equal_nan=True)
    assert np.unique(positions.action[np.isfinite(positions.action)]).size > 50  # the history moves the action
