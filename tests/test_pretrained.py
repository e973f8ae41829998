"""The checkpoint loader on every folder layout (smc_gym.checkpoints.load), the shipped checkpoints, and their
travel in the wheel."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
PRETRAINED = ROOT / "smc_gym" / "pretrained"
SHIPPED = sorted(PRETRAINED.glob("*/*/seed*/model.zip"))
OBS = np.random.default_rng(7).normal(size=(6, 4)).astype(np.float32)


def _save(model, folder: Path, vec_normalize=None, info: dict | None = None) -> Path:
    """A folder as ``smc-gym train`` saves it: the statistics as data (``vecnormalize.npz``)."""
    from smc_gym.safe_checkpoint import write_statistics

    folder.mkdir(parents=True)
    model.save(folder / "model.zip")
    if vec_normalize is not None:
        write_statistics(folder / "vecnormalize.npz", vec_normalize)
    if info is not None:
        (folder / "model.yaml").write_text(yaml.safe_dump(info))
    return folder


@pytest.fixture(scope="module")
def sac_parts():
    """An (untrained) SAC with VecNormalize statistics of a few hundred random steps."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    env = VecNormalize(SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0), norm_reward=False)
    env.reset()
    for _ in range(300):
        env.step(np.random.default_rng(0).uniform(-1, 1, size=(2, 1)).astype(np.float32))
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [8, 8]}, seed=0, device="cpu")
    return model, env


@pytest.mark.slow
def test_every_shipped_checkpoint_loads_with_its_files_and_size():
    from smc_gym.checkpoints import load

    assert len(SHIPPED) >= 3
    for zip_path in SHIPPED:
        folder = zip_path.parent
        info = yaml.safe_load((folder / "model.yaml").read_text())
        algo, task = folder.parent.parent.name, folder.parent.name
        assert (info["algo"], info["task"], f"seed{info['seed']}") == (algo, task, folder.name)
        statistics = ("vecnormalize.npz",) if info["normalized"] else ()
        for name in ("config.yaml", "command.txt", "evaluations.npz") + statistics:
            assert (folder / name).is_file(), folder / name
        # No pickle is shipped; what loading reads carries its checksum (checked by the load below).
        assert not (folder / "vecnormalize.pkl").exists()
        assert sorted(info["sha256"]) == sorted(("model.zip",) + statistics)
        # checkpoints/ is the run's scratch (gitignored, removed by the queue after its check), never shipped.
        shipped = [p for p in folder.rglob("*") if p.is_file() and "checkpoints" not in p.relative_to(folder).parts]
        assert sum(p.stat().st_size for p in shipped) <= 1_000_000, folder
        policy = load(folder)
        assert policy.name == algo.upper()
        if info.get("frame_stack", 1) > 1:  # a history policy: its state is each env's last observations
            actions, state = policy.predict(OBS, episode_start=np.ones(6, dtype=bool))
            assert state.shape == (6, info["frame_stack"] * policy.obs_dim)
            with pytest.raises(ValueError, match="state must be this policy's history"):
                policy.predict(OBS, state="s")
        else:
            actions, state = policy.predict(OBS, state="s")
            assert state == "s"
        assert actions.shape == (6, 1) and actions.dtype == np.float32
        assert np.all(np.abs(actions) <= 1)


@pytest.mark.slow
def test_folder_without_metadata_is_read_by_the_policy_class_in_the_zip(tmp_path, sac_parts):
    """A model.yaml without algo/sb3_class; a hand-saved SAC has no model.yaml at all."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    from smc_gym.checkpoints import load

    shipped = PRETRAINED / "ppo" / "square" / "seed0"
    bare = tmp_path / "bare"
    shutil.copytree(shipped, bare)
    (bare / "model.yaml").write_text(yaml.safe_dump({"selected": "best", "num_timesteps": 350000}))
    old, new = load(bare), load(shipped)
    assert isinstance(old.network, ActorCriticPolicy) and old.name == "PPO"
    np.testing.assert_array_equal(old.predict(OBS)[0], new.predict(OBS)[0])

    model, env = sac_parts
    folder = _save(model, tmp_path / "sac", env)
    policy = load(folder)
    assert isinstance(policy.network, SACPolicy) and policy.name == "SAC"
    expected, _ = model.predict(env.normalize_obs(OBS), deterministic=True)
    np.testing.assert_allclose(policy.predict(OBS)[0], expected, atol=1e-6)


def test_zip_path_and_folder_without_normalisation(tmp_path, sac_parts):
    from smc_gym.checkpoints import load

    model, env = sac_parts
    folder = _save(model, tmp_path / "raw", info={"algo": "sac", "sb3_class": "SAC"})
    policy = load(folder / "model.zip")
    assert policy.obs_mean is None
    # No statistics beside the model: raw observations go to the network.
    np.testing.assert_allclose(policy.predict(OBS)[0], model.predict(OBS, deterministic=True)[0], atol=1e-6)
    assert not np.allclose(policy.predict(OBS)[0], model.predict(env.normalize_obs(OBS), deterministic=True)[0])


def test_loader_errors_name_the_problem(tmp_path, sac_parts):
    from smc_gym.checkpoints import load

    folder = _save(sac_parts[0], tmp_path / "bad", info={"sb3_class": "DQN-ish"})
    with pytest.raises(ValueError, match="sb3_class must be one of"):
        load(folder)


def test_pretrained_one_liner_is_the_shipped_folder():
    from smc_gym.checkpoints import load, pretrained

    policy = pretrained("square", algo="ppo", seed=0)
    assert policy is load(PRETRAINED / "ppo" / "square" / "seed0")  # the same folder, loaded once
    with pytest.raises(ValueError, match="algo must be one of"):
        pretrained("square", algo="dqn")
    with pytest.raises(ValueError, match="task must be one of"):
        pretrained("swing-up")
    with pytest.raises(TypeError, match="seed must be an int"):
        pretrained("square", seed=True)
    with pytest.raises(FileNotFoundError, match=r"seed 7 \(shipped: \['seed0'"):
        pretrained("square", seed=7)


@pytest.mark.slow
def test_loader_module_imports_no_torch():
    code = ("import sys, smc_gym.controllers.trained, smc_gym.checkpoints; "
            "heavy = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; print(heavy); "
            "sys.exit(1 if heavy else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr


def test_wheel_carries_the_checkpoints_and_loads_them_outside_the_repository(tmp_path, wheel):
    """Unpack the wheel outside the repository and, with no site-packages .pth processing (so no
    editable install of the checkout), load a shipped checkpoint by pretrained() and play an episode."""
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        z.extractall(tmp_path / "site")
    for zip_path in SHIPPED:
        rel = zip_path.parent.relative_to(ROOT).as_posix()
        needed = {"model.zip", "model.yaml", "config.yaml", "command.txt"} | (
            {"vecnormalize.npz"} if (zip_path.parent / "vecnormalize.npz").is_file() else set())
        assert {f"{rel}/{n}" for n in needed} <= names, rel
    assert not [n for n in names if n.endswith((".png", ".pkl", "evaluations.npz")) or "/checkpoints/" in n]
    import sysconfig

    deps = sysconfig.get_paths()["purelib"]
    script = tmp_path / "use_wheel.py"
    script.write_text(textwrap.dedent(f"""
        import smc_gym, gymnasium as gym
        from smc_gym.checkpoints import pretrained
        assert smc_gym.__file__.startswith({str(tmp_path / "site")!r}), smc_gym.__file__
        policy = pretrained("stabilise")
        env = gym.make("SmcCartPole-stabilise-v0", horizon=1.0)
        obs, _ = env.reset(seed=1000)
        done, n = False, 0
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.predict(obs)[0])
            done, n = terminated or truncated, n + 1
        print(n, terminated)
    """))
    result = subprocess.run([sys.executable, "-S", str(script)], capture_output=True, text=True, timeout=120,
                            cwd=tmp_path, env={"PYTHONPATH": f"{tmp_path / 'site'}:{deps}", "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["100", "False"]  # 1 s at dt = 0.01 s, upright to the end
    _installed_console_script_runs(wheel, tmp_path, deps)


def _installed_console_script_runs(wheel: Path, tmp_path: Path, deps: str) -> None:
    """pip installs the wheel (no dependencies) under a fresh prefix: its `smc-gym` launcher, run with no
    site-packages processing, lists the commands from the installed package, finds the training configs
    shipped as package data, and its entry point is in the installed metadata."""
    import sysconfig

    prefix = tmp_path / "prefix"
    # --ignore-installed: the build leaves smc_gym.egg-info in the checkout, which pip would take as installed.
    pip = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--ignore-installed", "--no-compile"]
    subprocess.run([*pip, "-q", "--prefix", str(prefix), str(wheel)], check=True, capture_output=True, timeout=300)
    site = sysconfig.get_path("purelib", vars={"base": str(prefix), "platbase": str(prefix)})
    env = {"PYTHONPATH": f"{site}:{deps}", "PATH": "/usr/bin:/bin"}
    launcher = prefix / "bin" / "smc-gym"
    result = subprocess.run([sys.executable, "-S", str(launcher), "--help"], capture_output=True, text=True,
                            timeout=60, cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stderr
    assert [c for c in ("evaluate", "robustness", "train", "benchmark", "animate") if f"\n  {c} " in result.stdout] \
        == ["evaluate", "robustness", "train", "benchmark", "animate"], result.stdout
    check = textwrap.dedent(f"""
        import importlib.metadata, smc_gym.cli
        from smc_gym.training.config import config_path
        assert smc_gym.cli.__file__.startswith({site!r}), smc_gym.cli.__file__
        assert config_path("sac", "square").is_file() and str(config_path("sac", "square")).startswith({site!r})
        (entry,) = importlib.metadata.entry_points(group="console_scripts", name="smc-gym")
        assert entry.value == "smc_gym.cli:main" and entry.load() is smc_gym.cli.main
    """)
    result = subprocess.run([sys.executable, "-S", "-c", check], capture_output=True, text=True, timeout=60,
                            cwd=tmp_path, env=env)
    assert result.returncode == 0, result.stderr


def test_find_lists_the_package_folders():
    from smc_gym.checkpoints import SHIPPED_ROOT, find
    from smc_gym.tasks import TASKS

    listed = sorted((algo, task, k) for task in TASKS for algo, seeds in find(task).items() for k in seeds)
    on_disk = sorted((p.parent.parent.parent.name, p.parent.parent.name, int(p.parent.name[4:])) for p in SHIPPED)
    assert listed == on_disk and ("ppo", "square", 0) in listed
    assert all(c.shipped and c.folder == SHIPPED_ROOT / algo / "track" / f"seed{k}"
               for algo, seeds in find("track").items() for k, c in seeds.items())
    with pytest.raises(ValueError, match="task must be one of"):
        find("no-such-task")


def test_the_package_one_liner_is_the_loader():
    import smc_gym
    from smc_gym.checkpoints import pretrained

    assert smc_gym.pretrained is pretrained and "pretrained" in smc_gym.__all__
    with pytest.raises(AttributeError, match="no attribute 'pretrianed'"):
        smc_gym.pretrianed  # noqa: B018
