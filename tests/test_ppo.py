"""PPO training (``train.py --algo ppo``), the loaded policy on raw observations, and the shipped PPO checkpoints."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
TASK_NAMES = ("stabilise", "track", "square")


from smc_gym.training import check_horizon, learning_curve  # noqa: E402
from smc_gym.training import envs as train_envs  # noqa: E402
from smc_gym.training import train as train_script  # noqa: E402

pytestmark = pytest.mark.slow

# A few-thousand-step configuration: 4 envs x 256 steps = 1024 samples per update.
TINY_CONFIG = {
    "n_timesteps": 4096,
    "n_envs": 4,
    "policy": "MlpPolicy",
    "policy_kwargs": {"net_arch": [16, 16]},
    "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 2, "gamma": 0.99},
    "normalize": {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0},
    "env_kwargs": {},
    "eval_env_kwargs": {"horizon": 1.0},
    "eval": {"n_episodes": 2, "freq": 2048},
    "checkpoint_freq": 2048,
}


def _write_config(path: Path, **changes) -> Path:
    cfg = {**TINY_CONFIG, **changes}
    path.write_text(yaml.safe_dump(cfg))
    return path


def _tiny_args(out: Path, config: Path, *extra: str) -> list[str]:
    return ["--algo", "ppo", "--task", "stabilise", "--out", str(out), "--config", str(config), "--vec", "dummy",
            "--no-progress", "--no-plot", *extra]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """One tiny training (4096 steps) shared by the tests that only read its folder."""
    tmp = tmp_path_factory.mktemp("tiny")
    out = tmp / "run"
    args = _tiny_args(out, _write_config(tmp / "tiny.yaml"), "--timesteps", "4096", "--seed", "3")
    assert train_script.train(args) == 0
    return out


def test_tiny_training_writes_a_model_that_loads_and_acts(tiny_run):
    from stable_baselines3 import PPO

    from smc_gym.checkpoints import load

    for name in ("model.zip", "vecnormalize.npz", "config.yaml", "command.txt", "evaluations.npz", "model.yaml"):
        assert (tiny_run / name).is_file(), name
    assert not (tiny_run / "vecnormalize.pkl").exists()  # the statistics as data: the folder loads safely
    assert list((tiny_run / "checkpoints").glob("ppo_*_steps.zip")), "no periodic checkpoint"
    assert PPO.load(tiny_run / "model.zip").num_timesteps == 4096
    info = yaml.safe_load((tiny_run / "model.yaml").read_text())
    assert {k: info[k] for k in ("selected", "num_timesteps")} == {"selected": "last", "num_timesteps": 4096}
    assert (info["algo"], info["sb3_class"], info["seed"], info["trained_timesteps"]) == ("ppo", "PPO", 3, 4096)
    assert sorted(info["sha256"]) == ["model.zip", "vecnormalize.npz"]
    cfg = yaml.safe_load((tiny_run / "config.yaml").read_text())
    assert (cfg["task"], cfg["seed"], cfg["n_timesteps"], cfg["env_id"]) == ("stabilise", 3, 4096,
                                                                               "SmcCartPole-stabilise-v0")
    assert "--timesteps 4096 --seed 3" in (tiny_run / "command.txt").read_text()
    evaluations = np.load(tiny_run / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [2048, 4096]
    assert evaluations["results"].shape == (2, 2)

    policy = load(tiny_run)
    assert policy.name == "PPO"
    action, state = policy.predict(np.zeros(4, dtype=np.float32))
    assert action.shape == (1,) and action.dtype == np.float32 and state is None
    obs = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    actions, state = policy.predict(obs, state="kept", episode_start=np.ones(5, dtype=bool))
    assert actions.shape == (5, 1) and actions.dtype == np.float32 and state == "kept"
    assert np.all(np.abs(actions) <= 1.0)
    # The (4,) and the (n, 4) paths agree (up to float32 batching), and the loaded zip path works too.
    np.testing.assert_allclose(load(tiny_run / "model.zip").predict(obs[2])[0], actions[2], atol=1e-6)
    with pytest.raises(ValueError, match="observation must have shape"):
        policy.predict(np.zeros(3))


def test_adapter_equals_model_predict_on_vecnormalize_observations(tiny_run):
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from smc_gym.checkpoints import load
    from smc_gym.safe_checkpoint import restore_vec_normalize

    model = PPO.load(tiny_run / "model.zip")
    # SB3's VecNormalize, with the statistics the run saved as data.
    vec = restore_vec_normalize(tiny_run / "vecnormalize.npz", make_vec_env("SmcCartPole-stabilise-v0", 1))
    assert isinstance(vec, VecNormalize)
    vec.training = False
    rng = np.random.default_rng(1)
    # Some observations far outside the training data, so VecNormalize's clipping is exercised.
    obs = (rng.normal(size=(64, 4)) * np.array([0.5, 2.0, 3.0, 30.0])).astype(np.float32)
    normalised = vec.normalize_obs(obs)
    assert np.abs(normalised).max() == pytest.approx(10.0), "no observation reached clip_obs"
    expected, _ = model.predict(normalised, deterministic=True)
    actions, _ = load(tiny_run).predict(obs)
    np.testing.assert_array_equal(actions, expected.astype(np.float32))
    # Normalisation matters: the raw observations would give other actions.
    assert not np.array_equal(model.predict(obs, deterministic=True)[0], expected)


def test_resume_continues_step_count_and_statistics(tiny_run, tmp_path):
    from stable_baselines3 import PPO

    out = tmp_path / "run"
    shutil.copytree(tiny_run, out)
    count_before = float(np.load(out / "vecnormalize.npz")["count"])
    config = _write_config(tmp_path / "tiny.yaml")
    assert train_script.train(_tiny_args(out, config, "--timesteps", "6144", "--seed", "3", "--resume")) == 0
    assert PPO.load(out / "model.zip").num_timesteps == 6144
    count_after = float(np.load(out / "vecnormalize.npz")["count"])
    # Statistics went on from the saved ones (a fresh VecNormalize would hold ~2048 samples):
    # 2048 steps plus the 4 reset observations at the start of learn().
    assert count_after == pytest.approx(count_before + 2048 + 4)
    evaluations = np.load(out / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [2048, 4096, 6144]
    assert np.array_equal(evaluations["results"][:2], np.load(tiny_run / "evaluations.npz")["results"])
    assert (out / "command.txt").read_text().count("\n") == 2  # the first command and the resume


def test_interrupted_run_leaves_a_loadable_model(tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    from smc_gym.checkpoints import load

    class Interrupt(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 1500:
                raise KeyboardInterrupt
            return True

    out = tmp_path / "run"
    status = train_script.train(_tiny_args(out, _write_config(tmp_path / "tiny.yaml"), "--timesteps", "8192",
                                         "--vec", "native"), extra_callbacks=[Interrupt()])
    assert status == 130
    policy = load(out)
    from smc_gym.safe_checkpoint import read_zip_data

    assert 1500 <= read_zip_data(out / "model.zip")["num_timesteps"] < 8192
    assert policy.obs_mean is not None
    assert policy.predict(np.zeros((2, 4), dtype=np.float32))[0].shape == (2, 1)


def test_every_evaluation_plays_the_same_episodes_as_the_baseline_lines(tmp_path):
    """With learning rate 0 and no normalisation the policy never changes, so every
    evaluation must give the same returns, equal to an independent replay of
    seeds 10000 + i and to learning_curve's evaluation of the same policy."""
    from smc_gym.checkpoints import load

    config = _write_config(tmp_path / "frozen.yaml", normalize=None, eval_env_kwargs={"horizon": 2.0},
                           ppo={**TINY_CONFIG["ppo"], "learning_rate": 0.0}, keep="best")
    out = tmp_path / "run"
    assert train_script.train(_tiny_args(out, config, "--timesteps", "4096")) == 0
    results = np.load(out / "evaluations.npz")["results"]
    assert results.shape == (2, 2)
    np.testing.assert_allclose(results[0], results[1])
    # keep: best ships the first evaluation's model (later ones only tie, never beat it).
    assert yaml.safe_load((out / "model.yaml").read_text())["num_timesteps"] == 2048
    policy = load(out)
    assert policy.obs_mean is None  # trained without VecNormalize
    replay = check_horizon.lockstep_rollouts(policy, "SmcCartPole-stabilise-v0", [10_000, 10_001],
                                             {"horizon": 2.0})[2]
    # evaluate_policy lists returns in the order the episodes end: compare as sets.
    np.testing.assert_allclose(np.sort(results[-1]), np.sort(replay), rtol=1e-5)
    again = train_envs.evaluation_episode_returns(policy, "SmcCartPole-stabilise-v0", 2, {"horizon": 2.0})
    np.testing.assert_allclose(np.sort(again), np.sort(replay), rtol=1e-5)
    # The episodes differ between eval envs (different seeds), so the comparison is not vacuous.
    assert replay[0] != replay[1]


@pytest.mark.parametrize("argv, message", [
    (["--task", "nope"], "invalid choice"),
    (["--task", "stabilise", "--timesteps", "0"], "--timesteps must be >= 1"),
    (["--task", "stabilise", "--config", "/nonexistent.yaml"], "config file not found"),
    (["--task", "stabilise", "--out", "/nonexistent/dir", "--resume"], "--resume needs"),
])
def test_bad_arguments_exit_2_with_one_line(argv, message):
    result = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), "--algo", "ppo", *argv],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr


def test_learning_curve_script_exits_2_on_a_folder_without_results(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / "train" / "learning_curve.py"), str(tmp_path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "config.yaml does not exist" in result.stderr


def test_learning_curve_baselines_play_the_evaluation_episodes(tiny_run):
    import gymnasium as gym

    from smc_gym.controllers import BASELINES, DEFAULT_BASELINES

    kwargs = {"horizon": 1.0}  # the tiny config's eval_env_kwargs
    baselines = learning_curve.baseline_returns("SmcCartPole-stabilise-v0", 2, kwargs)
    assert list(baselines) == list(DEFAULT_BASELINES)
    for name in ("smc", "lqr"):
        policy = BASELINES[name](gym.make("SmcCartPole-stabilise-v0", **kwargs))
        replay = check_horizon.lockstep_rollouts(policy, "SmcCartPole-stabilise-v0", [10_000, 10_001], kwargs)[2]
        np.testing.assert_allclose(np.sort(baselines[name]), np.sort(replay), rtol=1e-5)
    path = learning_curve.plot_learning_curve(tiny_run, baselines=baselines)
    assert path == tiny_run / "learning_curve.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_controllers_and_checkpoints_import_does_not_load_torch():
    code = ("import sys, smc_gym.controllers, smc_gym.checkpoints as c; assert callable(c.load); "
            "heavy = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; "
            "print(heavy); sys.exit(1 if heavy else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.parametrize("task", TASK_NAMES)
def test_shipped_checkpoint_reaches_the_horizon_on_five_seeds(task):
    from smc_gym.checkpoints import load
    from smc_gym.tasks import env_id

    folder = ROOT / "smc_gym" / "pretrained" / "ppo" / task / "seed0"
    policy = load(folder)
    assert (folder / "model.zip").stat().st_size < 1_000_000
    reached, failures, _ = check_horizon.lockstep_rollouts(policy, env_id(task), [5000, 5001, 5002, 5003, 5004])
    assert reached.all(), failures
