"""The training entry point train/train.py: every algorithm, every shipped config, resume, bad output folders,
several seeds on the local and Ray backends (the same folders)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from smc_gym.training import train as train_script  # noqa: E402
from smc_gym.training.config import ALGORITHMS, algorithm_kwargs, config_path, load_config  # noqa: E402

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
TASK_NAMES = ("stabilise", "track", "square")
# A few-thousand-step configuration: 4 envs, an evaluation every 2048 total steps on 2 one-second episodes.
TINY = {
    "n_timesteps": 4096,
    "n_envs": 4,
    "policy": "MlpPolicy",
    "policy_kwargs": {"net_arch": [16, 16]},
    "normalize": {"norm_obs": True, "norm_reward": False, "clip_obs": 10.0},
    "env_kwargs": {"horizon": 2.0},
    "eval_env_kwargs": {"horizon": 1.0},
    "eval": {"n_episodes": 2, "freq": 2048},
    "checkpoint_freq": 2048,
}
SECTIONS = {
    "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 2, "gamma": 0.99},
    "sac": {"learning_starts": 512, "batch_size": 64, "train_freq": 8, "gradient_steps": 2, "buffer_size": 8192},
}


def tiny_config(tmp_path: Path, algo: str, **changes) -> Path:
    section = ALGORITHMS[algo].section
    path = tmp_path / f"{algo}.yaml"
    path.write_text(yaml.safe_dump({**TINY, section: SECTIONS[section], **changes}))
    return path


def tiny_args(algo: str, out: Path, config: Path, *extra: str) -> list[str]:
    return ["--algo", algo, "--task", "stabilise", "--out", str(out), "--config", str(config), "--no-progress",
            "--no-plot", *extra]


@pytest.mark.parametrize("algo", ["ppo", "sac", "ppo-dr"])
def test_each_algorithm_trains_through_the_entry_point(algo, tmp_path):
    """A few thousand steps: the folder says what it holds, the loader gives the model's own actions."""
    import stable_baselines3

    from smc_gym.checkpoints import load

    out = tmp_path / "run"
    assert train_script.train(tiny_args(algo, out, tiny_config(tmp_path, algo), "--seed", "2")) == 0
    info = yaml.safe_load((out / "model.yaml").read_text())
    sb3_class = ALGORITHMS[algo].sb3_class
    assert (info["algo"], info["sb3_class"], info["seed"], info["num_timesteps"]) == (algo, sb3_class, 2, 4096)
    assert info["wall_seconds"] > 0 and info["segments"][0]["to_steps"] == 4096
    assert list(np.load(out / "evaluations.npz")["timesteps"]) == [2048, 4096]
    model = getattr(stable_baselines3, sb3_class).load(out / "model.zip")
    assert model.num_timesteps == 4096
    policy = load(out)
    assert policy.name == algo.upper() and isinstance(policy.network, type(model.policy))
    obs = np.random.default_rng(0).normal(size=(8, 4)).astype(np.float32)
    normalised = np.clip((obs - policy.obs_mean) / np.sqrt(policy.obs_var + 1e-8), -10, 10)
    np.testing.assert_allclose(policy.predict(obs)[0], np.clip(model.predict(normalised, deterministic=True)[0],
                                                                 -1, 1), atol=1e-6)


@pytest.mark.parametrize("algo", list(ALGORITHMS))
@pytest.mark.parametrize("task", TASK_NAMES)
def test_every_shipped_config_builds_its_model(algo, task):
    """Each smc_gym/training/configs/<algo>/<task>.yaml loads; its section is valid kwargs of its SB3 class."""
    import stable_baselines3

    from smc_gym.training.envs import make_train_env

    a = ALGORITHMS[algo]
    cfg = load_config(config_path(algo, task), a)
    env = make_train_env(f"SmcCartPole-{task}-v0", 2, 0, "native", cfg["env_kwargs"])
    model = getattr(stable_baselines3, a.sb3_class)(cfg["policy"], env, policy_kwargs=cfg["policy_kwargs"],
                                                    device="cpu", **algorithm_kwargs(cfg, a))
    assert model.gamma == cfg[a.section]["gamma"]
    if algo == "ppo-dr":
        # Domain randomisation is config: the PPO file plus randomised training envs, the nominal evaluation.
        ppo = load_config(config_path("ppo", task), ALGORITHMS["ppo"])
        assert cfg["ppo"] == ppo["ppo"] and cfg["eval_env_kwargs"] == {}
        assert (cfg["env_kwargs"]["param_noise"], cfg["env_kwargs"]["disturbance"]) == (0.3, "noise")
        assert {k: v for k, v in cfg["env_kwargs"].items() if k not in ("param_noise", "disturbance")} \
            == ppo["env_kwargs"]
    if algo == "ppo-pos":
        # The PPO file on the positions only, with a history; both env sets observe the positions.
        ppo = load_config(config_path("ppo", task), ALGORITHMS["ppo"])
        assert cfg["ppo"] == ppo["ppo"] and cfg["normalize"] == ppo["normalize"] and cfg["frame_stack"] == 8
        assert cfg["eval_env_kwargs"] == {"observe": "positions"} and env.observation_space.shape == (2,)
        assert {k: v for k, v in cfg["env_kwargs"].items() if k != "observe"} == ppo["env_kwargs"]
    else:
        assert cfg["frame_stack"] == 1 and env.observation_space.shape == (4,)
    if algo == "ppo-rarl":
        # The PPO file with a constant learning rate (the players alternate learn() calls) and an adversary
        # whose rounds are whole PPO rollouts of both players (8 or 16 envs x 512 steps).
        ppo = load_config(config_path("ppo", task), ALGORITHMS["ppo"])
        assert cfg["env_kwargs"] == ppo["env_kwargs"] and "disturbance" not in cfg["env_kwargs"]
        assert {k: v for k, v in cfg["ppo"].items() if k != "learning_rate"} == \
            {k: v for k, v in ppo["ppo"].items() if k != "learning_rate"}
        assert cfg["ppo"]["learning_rate"] == 3.0e-4 and cfg["adversary"]["ppo"] == cfg["ppo"]
        rollout = cfg["n_envs"] * cfg["ppo"]["n_steps"]
        section = cfg["adversary"]
        assert section["bound"] is None and section["protagonist_steps"] % rollout == 0
        assert section["adversary_steps"] % rollout == 0 and cfg["n_timesteps"] % section["protagonist_steps"] == 0
    else:
        assert cfg["adversary"] is None
    env.close()


def test_resume_keeps_the_evaluation_schedule_and_names_the_model_in_model_zip(tmp_path, capsys):
    """3072 steps, then --resume to 6144: evaluations at 2048, 4096, 6144 (total steps, not 3072 + 2048),
    and each final message names the steps of the model model.zip actually holds."""
    from stable_baselines3 import PPO

    out = tmp_path / "run"
    config = tiny_config(tmp_path, "ppo", keep="best")
    assert train_script.train(tiny_args("ppo", out, config, "--timesteps", "3072")) == 0
    first = capsys.readouterr().out
    assert list(np.load(out / "evaluations.npz")["timesteps"]) == [2048]
    # keep: best, one evaluation: model.zip is the 2048-step model although the run trained 3072 steps.
    assert PPO.load(out / "model.zip").num_timesteps == 2048
    assert "model at 2048 steps (best" in first and "trained to 3072 steps" in first

    assert train_script.train(tiny_args("ppo", out, config, "--timesteps", "6144", "--resume")) == 0
    second = capsys.readouterr().out
    evaluations = np.load(out / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [2048, 4096, 6144]
    info = yaml.safe_load((out / "model.yaml").read_text())
    steps = PPO.load(out / "model.zip").num_timesteps
    best = int(evaluations["timesteps"][np.argmax(evaluations["results"].mean(axis=1))])
    assert steps == info["num_timesteps"] == best
    assert f"model at {steps} steps (best" in second
    assert info["trained_timesteps"] == 6144 and [s["to_steps"] for s in info["segments"]] == [3072, 6144]
    assert (out / "command.txt").read_text().count("\n") == 2


def _model_entries(folder: Path) -> dict[str, bytes]:
    """The entries of model.zip that hold what the model computes: the weights, the optimiser state,
    the torch variables. (Its ``data`` entry also holds wall-clock fields, e.g. ``start_time``.)"""
    with zipfile.ZipFile(folder / "model.zip") as z:
        return {name: z.read(name) for name in z.namelist() if name.endswith(".pth")}


def test_seeds_run_one_folder_each_and_ray_trains_the_same_folders(tmp_path, ray_runtime):
    """--seeds 4 5 here, one after the other (--backend local --jobs 1), then as two Ray jobs (one torch
    thread each): byte-identical weights, optimiser state, evaluations and settings per seed."""
    out, on_ray = tmp_path / "runs", tmp_path / "ray"
    config = tiny_config(tmp_path, "ppo", n_timesteps=1024, eval={"n_episodes": 1, "freq": 1024})
    assert train_script.train(tiny_args("ppo", out, config, "--seeds", "4", "5", "--backend", "local",
                                        "--jobs", "1")) == 0
    for seed in (4, 5):
        assert yaml.safe_load((out / f"seed{seed}" / "config.yaml").read_text())["seed"] == seed
    # Different seeds, different training: the two models differ.
    a, b = (np.load(out / f"seed{s}" / "evaluations.npz")["results"] for s in (4, 5))
    assert (out / "seed4" / "model.zip").read_bytes() != (out / "seed5" / "model.zip").read_bytes()
    assert a.shape == b.shape == (1, 1)

    assert train_script.train(tiny_args("ppo", on_ray, config, "--seeds", "4", "5", "--backend", "ray")) == 0
    for seed in (4, 5):
        here, there = out / f"seed{seed}", on_ray / f"seed{seed}"
        entries = _model_entries(here)
        assert {"policy.pth", "policy.optimizer.pth"} <= set(entries)
        assert _model_entries(there) == entries, seed
        for name in ("evaluations.npz", "config.yaml"):
            assert (there / name).read_bytes() == (here / name).read_bytes(), (seed, name)
        with np.load(here / "vecnormalize.npz") as mine, np.load(there / "vecnormalize.npz") as theirs:
            assert sorted(mine.files) == sorted(theirs.files) and "ret_var" in mine.files
            assert all(np.array_equal(mine[k], theirs[k]) for k in mine.files)
        info = yaml.safe_load((there / "model.yaml").read_text())
        assert (info["seed"], info["num_timesteps"]) == (seed, 1024)
    assert _model_entries(on_ray / "seed4") != _model_entries(on_ray / "seed5")


def test_a_seed_that_raises_on_ray_exits_1_naming_it(tmp_path, ray_runtime, capsys):
    config = tiny_config(tmp_path, "ppo", env_kwargs={"horizon": -2.0})  # refused by the env, in the worker
    argv = tiny_args("ppo", tmp_path / "runs", config, "--seeds", "4", "5", "--backend", "ray")
    assert train_script.main(argv) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert re.fullmatch(r"train\.py: error: job \[algo=ppo task=stabilise seed=[45]\] failed: ValueError: "
                        r"horizon must be a finite number > 0, got -2\.0", last), last


@pytest.mark.parametrize("extra, message", [
    (["--backend", "dask"], "argument --backend: invalid choice: 'dask'"),
    (["--address", "auto"], "--address needs --backend ray, got --backend local"),
    (["--backend", "local", "--address", "10.0.0.1:6379"], "--address needs --backend ray"),
    (["--backend", "ray", "--address", ""], "--address must name a cluster"),
    (["--jobs", "0"], "--jobs must be >= 1, got 0"),
    (["--jobs", "two"], "argument --jobs: invalid int value: 'two'"),
])
def test_bad_backend_flags_exit_2_naming_the_flag(extra, message, capsys):
    assert train_script.main(["--algo", "ppo", "--task", "stabilise", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("train.py: error: ") and message in err[0], err


def test_backend_flags_parse_and_default_to_one_run_at_a_time_here():
    base = ["--algo", "ppo", "--task", "stabilise", "--seeds", "0", "1", "2"]
    local = train_script.parse_args(base)
    assert (local.backend, local.address, local.jobs, local.seeds) == ("local", None, 1, [0, 1, 2])
    assert train_script.parse_args([*base, "--jobs", "2"]).jobs == 2
    ray = train_script.parse_args([*base, "--backend", "ray", "--address", "auto", "--threads", "2"])
    assert (ray.backend, ray.address, ray.jobs, ray.threads) == ("ray", "auto", None, 2)


@pytest.mark.parametrize("make_out, message", [
    (lambda tmp: Path("/proc/smc-gym-test/out"), "--out /proc/smc-gym-test/out cannot be written to"),
    (lambda tmp: (tmp / "a-file").touch() or tmp / "a-file", "a-file is a file, not a folder"),
    (lambda tmp: tmp, "--algo: invalid choice"),
])
def test_bad_output_folder_exits_2_before_any_work(make_out, message, tmp_path):
    out = make_out(tmp_path)
    algo = "nope" if "invalid choice" in message else "sac"
    code = ("import sys, smc_gym.training.train as t; rc = t.main(sys.argv[1:]); "
            "heavy = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; "
            "print(heavy); sys.exit(rc)")
    result = subprocess.run([sys.executable, "-c", code, "--algo", algo, "--task", "stabilise", "--out", str(out)],
                            capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert result.stdout.strip() == "[]", "no work may start (torch loaded) before the check"


def test_script_runs_by_path_and_needs_an_algorithm(tmp_path):
    """`python train/train.py` runs from any folder (the package import works); --algo is required."""
    result = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), "--algo", "ppo", "--task", "stabilise",
                             "--timesteps", "0"], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 2 and "--timesteps must be >= 1, got 0" in result.stderr, result.stderr
    result = subprocess.run([sys.executable, str(ROOT / "train" / "train.py"), "--task", "stabilise"],
                            capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 2 and "--algo" in result.stderr, result.stderr


def test_rlzoo_files_are_the_ones_the_configs_generate():
    """smc_gym/training/rlzoo/<algo>.yml is generated from smc_gym/training/configs (one source of truth):
    committed == regenerated."""
    from smc_gym.training import rlzoo

    assert set(ALGORITHMS) - set(rlzoo.RLZOO_ALGORITHMS) == {"ppo-rarl"}  # two players: no RL Zoo file
    for algo in rlzoo.RLZOO_ALGORITHMS:
        committed = yaml.safe_load((ROOT / "smc_gym" / "training" / "rlzoo" / f"{algo}.yml").read_text())
        assert (ROOT / "smc_gym" / "training" / "rlzoo" / f"{algo}.yml").read_text() == rlzoo.render(algo)
        for task in TASK_NAMES:
            cfg = load_config(config_path(algo, task), ALGORITHMS[algo])
            entry = committed[f"SmcCartPole-{task}-v0"]
            assert entry["n_envs"] == cfg["n_envs"] and entry["env_kwargs"] == cfg["env_kwargs"]
            assert {k: entry[k] for k in cfg[ALGORITHMS[algo].section]} == cfg[ALGORITHMS[algo].section]
    assert rlzoo.main(["--check"]) == 0


def test_rl_zoo_trains_with_the_generated_file(tmp_path):
    """rl_zoo3 itself, a few thousand steps: it reads our hyperparameters, and the checkpoint loader reads its run."""
    pytest.importorskip("rl_zoo3")
    from stable_baselines3 import PPO

    from smc_gym.checkpoints import UntrustedCheckpointError, load

    result = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "SmcCartPole-track-v0", "--gym-packages",
         "smc_gym", "--conf-file", str(ROOT / "smc_gym" / "training" / "rlzoo" / "ppo.yml"), "-n", "2048",
         "--eval-freq", "-1",
         "--eval-env-kwargs", "horizon:None", "-f", str(tmp_path / "logs"), "--seed", "3", "--log-interval", "-1"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert result.returncode == 0, result.stderr[-2000:]
    run = tmp_path / "logs" / "ppo" / "SmcCartPole-track-v0_1"
    # RL Zoo writes its resolved hyperparameters as an OrderedDict (a python tag): read our own run's file.
    saved = dict(yaml.unsafe_load((run / "SmcCartPole-track-v0" / "config.yml").read_text()))
    cfg = load_config(config_path("ppo", "track"), ALGORITHMS["ppo"])
    for key in ("n_steps", "batch_size", "gae_lambda", "n_envs"):
        assert saved[key] == cfg["ppo"].get(key, cfg.get(key)), key
    model = PPO.load(run / "SmcCartPole-track-v0.zip")
    # One rollout of 16 envs x 512 steps, the least PPO collects: more than the 2048 asked.
    assert (model.n_envs, model.n_steps, model.num_timesteps) == (16, 512, 8192)
    # RL Zoo's vecnormalize.pkl, found in <run>/<env_id>/: a pickle, loaded only when trusted.
    with pytest.raises(UntrustedCheckpointError, match="vecnormalize.pkl: a pickled VecNormalize"):
        load(run / "SmcCartPole-track-v0.zip")
    assert load(run / "SmcCartPole-track-v0.zip", trust=True).obs_mean is not None


def _fake_run(folder: Path, timesteps, results, n_episodes=2, eval_env_kwargs=None) -> None:
    folder.mkdir(parents=True)
    np.savez(folder / "evaluations.npz", timesteps=np.array(timesteps), results=np.array(results, dtype=float),
             ep_lengths=np.ones_like(np.array(results)))
    (folder / "config.yaml").write_text(yaml.safe_dump({
        "env_id": "SmcCartPole-stabilise-v0", "eval": {"n_episodes": n_episodes, "freq": 10},
        "eval_env_kwargs": eval_env_kwargs or {}}))
    (folder / "model.yaml").write_text("selected: last\n")


def test_task_curves_average_the_seeds_at_their_common_steps(tmp_path):
    from smc_gym.training.learning_curve import plot_task_curves, seed_curves

    _fake_run(tmp_path / "sac" / "stabilise" / "seed0", [10, 20, 30], [[1, 3], [2, 4], [5, 5]])
    _fake_run(tmp_path / "sac" / "stabilise" / "seed1", [10, 20], [[3, 3], [0, 0]])
    steps, means, _ = seed_curves(tmp_path / "sac" / "stabilise")
    # Per seed, the mean over its 2 episodes, at the steps both seeds have (30 only seed 0 has).
    np.testing.assert_array_equal(steps, [10, 20])
    np.testing.assert_array_equal(means, [[2.0, 3.0], [3.0, 0.0]])
    _fake_run(tmp_path / "sac" / "stabilise" / "seed2", [10], [[9, 9]])
    (tmp_path / "sac" / "stabilise" / "seed2" / "model.yaml").unlink()  # still training: left out
    assert np.array_equal(seed_curves(tmp_path / "sac" / "stabilise")[1], means)
    _fake_run(tmp_path / "ppo" / "stabilise" / "seed0", [10], [[1, 1]])
    path = plot_task_curves(tmp_path, "stabilise", tmp_path / "fig.png", baselines={"smc": np.array([4.0, 4.0])})
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _fake_run(tmp_path / "ppo-dr" / "stabilise" / "seed0", [10], [[1, 1, 1]], n_episodes=3)
    with pytest.raises(ValueError, match="evaluated on different episodes"):
        plot_task_curves(tmp_path, "stabilise", tmp_path / "fig.png", baselines={})
    _fake_run(tmp_path / "x" / "stabilise" / "seed0", [10], [[1, 1]], eval_env_kwargs={"horizon": 1.0})
    _fake_run(tmp_path / "x" / "stabilise" / "seed1", [10], [[1, 1]])
    with pytest.raises(ValueError, match="seeds were evaluated on different episodes"):
        seed_curves(tmp_path / "x" / "stabilise")


def test_ship_queue_order_and_what_it_skips(tmp_path, capsys):
    """SAC first, domain randomisation last; a checked folder is skipped, a trained one only checked."""
    from smc_gym.training import ship

    order = ship.jobs(("ppo", "sac", "ppo-dr"))
    assert len(order) == 27 and len(set(order)) == 27
    assert [j.algo for j in order] == ["sac"] * 9 + ["ppo"] * 9 + ["ppo-dr"] * 9
    assert order[0].train_command()[:8] == ["python", "train/train.py", "--algo", "sac", "--task", "stabilise",
                                            "--seed", "0"]
    checked = tmp_path / "smc_gym" / "pretrained" / "sac" / "stabilise" / "seed0"
    trained = tmp_path / "smc_gym" / "pretrained" / "sac" / "track" / "seed0"
    for folder in (checked, trained):
        folder.mkdir(parents=True)
        (folder / "model.zip").write_bytes(b"")
    (checked / "horizon_check.yaml").write_text("passed: true\n")
    assert ship.main(["--algos", "sac", "--into", str(tmp_path), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 8
    assert lines[0] == "(trained) python train/check_horizon.py smc_gym/pretrained/sac/track/seed0 --write"
    assert lines[1].startswith("python train/train.py --algo sac --task square --seed 0 --out "
                               "smc_gym/pretrained/sac/square/seed0")
    assert ship.main(["--into", str(tmp_path / "nowhere"), "--dry-run"]) == 2
