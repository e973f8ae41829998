"""Train Stable-Baselines3 PPO on one smc-gym task.

Usage::

    python train/ppo.py --task stabilise --timesteps 400000 --seed 0
    python train/ppo.py --task square --resume          # continue models/square/ up to --timesteps
    python train/ppo.py --task track --out runs/track --vec subproc --tensorboard

Hyperparameters live in ``train/configs/<task>.yaml`` (one file per task, RL
Zoo style, each key commented there; ``--config`` takes another file). The
output folder (default ``models/<task>/``) receives:

* ``model.zip``         the PPO model (SB3 format)
* ``vecnormalize.pkl``  the observation/reward normalisation statistics
* ``model.yaml``        which model of the run ``model.zip`` is (``keep: last``: the
  final one; ``keep: best``: the one with the best mean evaluation return) and its step count
* ``config.yaml``       the resolved configuration (file + command-line overrides)
* ``command.txt``       the exact command(s) that produced the folder (one line per run)
* ``evaluations.npz``   EvalCallback results (``timesteps``, ``results``, ``ep_lengths``)
* ``learning_curve.png`` evaluation return against training steps, with the
  SMC baselines' returns on the same evaluation episodes as horizontal lines
* ``checkpoints/``      not committed: periodic checkpoints, ``best/`` (best
  evaluation so far) and ``last/`` (the model at the end of the run)

Seeds: training env ``i`` is seeded ``seed + i``; evaluation env ``i`` is seeded
``10_000 + i`` before every evaluation, so every evaluation (and every baseline
line in the figure) plays the same episodes.

Ctrl-C saves the model (and statistics) and exits with status 130. ``--resume``
loads the last model and statistics (``checkpoints/last/``, or ``model.zip``
and ``vecnormalize.pkl`` when that folder is absent) and trains until the
model's step count reaches ``--timesteps`` (the count and the learning-rate
schedule go on, ``reset_num_timesteps=False``). Bad arguments or missing
files: a one-line message and exit status 2.
"""

from __future__ import annotations

import argparse
import io
import os
import pickle
import shlex
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from smc_gym.io import atomic_write, atomic_write_text

sys.path.insert(0, str(Path(__file__).resolve().parent))
from learning_curve import EVAL_SEED, _EnvFactory, make_eval_env, plot_learning_curve  # noqa: E402,I001

ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
VEC_CHOICES = ("dummy", "subproc", "native")
# Keys a config file must have (the rest are optional with the defaults below).
REQUIRED_KEYS = ("n_timesteps", "n_envs", "policy", "ppo")
OPTIONAL_DEFAULTS: dict[str, Any] = {
    "policy_kwargs": {},
    "normalize": None,
    "env_kwargs": {},
    "eval_env_kwargs": {},
    "eval": {"n_episodes": 10, "freq": 20000},
    "checkpoint_freq": 100000,
    "keep": "last",
}
KEEP_CHOICES = ("last", "best")
# Best model so far by mean evaluation return (model.zip, vecnormalize.pkl, info.yaml).
BEST_DIR = Path("checkpoints") / "best"
# The model at the end of the last run (what --resume continues when present).
LAST_DIR = Path("checkpoints") / "last"


class UsageError(Exception):
    """A bad argument or a missing file: reported in one line, exit status 2."""


# ----------------------------------------------------------------- file helpers

def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (:func:`smc_gym.io.atomic_write`)."""
    atomic_write(path, lambda f: f.write(data), binary=True)


def save_model(model: Any, vec_normalize: Any, out: Path) -> None:
    """Save ``model.zip`` and (if normalising) ``vecnormalize.pkl`` into ``out``, atomically."""
    buf = io.BytesIO()
    model.save(buf)
    atomic_write_bytes(out / "model.zip", buf.getvalue())
    if vec_normalize is not None:
        # VecNormalize.__getstate__ drops the wrapped envs: only the statistics are pickled.
        atomic_write_bytes(out / "vecnormalize.pkl", pickle.dumps(vec_normalize))


# ----------------------------------------------------------------------- config

def load_config(path: Path) -> dict[str, Any]:
    """Read a task's hyperparameter file and fill the optional keys.

    Args:
        path: a YAML file with at least ``n_timesteps``, ``n_envs``, ``policy``, ``ppo``.

    Raises:
        UsageError: the file is missing, not a mapping, or lacks a required key.
    """
    if not path.is_file():
        raise UsageError(f"config file not found: {path}")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise UsageError(f"config file {path} is not valid YAML: {e}".replace("\n", " ")) from None
    if not isinstance(cfg, dict):
        raise UsageError(f"config file {path} must hold a mapping, got {type(cfg).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in cfg]
    if missing:
        raise UsageError(f"config file {path} lacks the keys {missing}")
    unknown = set(cfg) - set(REQUIRED_KEYS) - set(OPTIONAL_DEFAULTS)
    if unknown:
        raise UsageError(f"config file {path} has unknown keys {sorted(unknown)}")
    for key, default in OPTIONAL_DEFAULTS.items():
        cfg.setdefault(key, default)
    cfg["eval"] = {**OPTIONAL_DEFAULTS["eval"], **(cfg["eval"] or {})}
    if cfg["keep"] not in KEEP_CHOICES:
        raise UsageError(f"config file {path}: keep must be one of {KEEP_CHOICES}, got {cfg['keep']!r}")
    return cfg


def ppo_kwargs(ppo: dict[str, Any]) -> dict[str, Any]:
    """The config's ``ppo`` section as ``PPO`` keyword arguments.

    ``learning_rate`` and ``clip_range`` may be ``"lin_<value>"`` (RL Zoo
    notation): a linear decay from ``value`` at the start to 0 at the end of
    training (SB3's ``LinearSchedule``, of the progress over the total step
    count, so a resumed run continues the same schedule).
    """
    from stable_baselines3.common.utils import LinearSchedule

    out = dict(ppo)
    for key in ("learning_rate", "clip_range"):
        value = out.get(key)
        if isinstance(value, str):
            try:
                if not value.startswith("lin_"):
                    raise ValueError
                start = float(value[4:])
            except ValueError:
                raise UsageError(f"ppo.{key} must be a number or 'lin_<number>', got {value!r}") from None
            out[key] = LinearSchedule(start, 0.0, 1.0)
    return out


# The fastest vectorisation here: the native batched env (the env steps in ~10 us;
# subprocesses cost more in pickling than they save on 2 cores).
DEFAULT_VEC = "native"


# ------------------------------------------------------------------------- envs

def make_train_env(env_id: str, n_envs: int, seed: int, vec: str, env_kwargs: dict[str, Any]) -> Any:
    """``n_envs`` training envs seeded ``seed .. seed + n_envs - 1``, under one ``VecMonitor``.

    The wrapper chain (``VecMonitor`` over the base VecEnv) is the evaluation
    env's too (:func:`make_eval_env`), as SB3's normalisation sync requires.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if vec == "native":
        from smc_gym.sb3_vec_env import SmcSB3VecEnv

        return VecMonitor(SmcSB3VecEnv(env_id, n_envs, seed=seed, env_kwargs=env_kwargs))
    cls = SubprocVecEnv if vec == "subproc" else DummyVecEnv
    env = VecMonitor(cls([_EnvFactory(env_id, env_kwargs)] * n_envs))
    env.seed(seed)  # env i: seed + i at its first reset, as make_vec_env does
    return env


# -------------------------------------------------------------------- callbacks

def _callbacks(out: Path, cfg: dict[str, Any], env_id: str, n_envs: int, previous: dict[str, np.ndarray] | None
               ) -> tuple[Any, list[Any]]:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    class SaveBest(BaseCallback):
        """On a new best mean evaluation return: save model and statistics to ``checkpoints/best``."""

        def _on_step(self) -> bool:
            best = out / BEST_DIR
            save_model(self.model, self.model.get_vec_normalize_env(), best)
            atomic_write_text(best / "info.yaml", yaml.safe_dump(
                {"num_timesteps": int(self.model.num_timesteps),
                 "mean_eval_return": float(self.parent.best_mean_reward)}))
            return True

    class SeededEvalCallback(EvalCallback):
        """EvalCallback that re-seeds its envs before every evaluation (same episodes each time),
        keeps the results of a resumed run, and writes ``evaluations.npz`` atomically."""

        def __init__(self, eval_env: Any, final_path: Path, **kwargs: Any) -> None:
            # SB3 writes evaluations.npz here; _on_step moves it into place (an atomic os.replace).
            self._tmp_dir = final_path.parent / "checkpoints" / ".eval-tmp"
            self._tmp_dir.mkdir(parents=True, exist_ok=True)
            super().__init__(eval_env, log_path=str(self._tmp_dir), **kwargs)
            self.final_path = final_path

        def _init_callback(self) -> None:
            super()._init_callback()
            if previous is not None:
                self.evaluations_timesteps = list(previous["timesteps"])
                self.evaluations_results = [list(r) for r in previous["results"]]
                self.evaluations_length = [list(r) for r in previous["ep_lengths"]]
                if len(previous["results"]):
                    self.best_mean_reward = float(np.max(np.mean(previous["results"], axis=1)))

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(EVAL_SEED)
            keep_going = super()._on_step()
            written = self._tmp_dir / "evaluations.npz"
            if written.exists():
                os.replace(written, self.final_path)
            return keep_going

    eval_cfg = cfg["eval"]
    n_eval = int(eval_cfg["n_episodes"])
    eval_env = make_eval_env(env_id, n_eval, cfg["eval_env_kwargs"])
    if cfg["normalize"] is not None:
        # Statistics are synced from the training env at every evaluation; rewards stay raw.
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False,
                                **{k: v for k, v in cfg["normalize"].items() if k not in ("norm_reward",)})
    eval_cb = SeededEvalCallback(eval_env, out / "evaluations.npz", n_eval_episodes=n_eval,
                                 eval_freq=max(int(eval_cfg["freq"]) // n_envs, 1), deterministic=True,
                                 verbose=0, callback_on_new_best=SaveBest())
    ckpt_cb = CheckpointCallback(save_freq=max(int(cfg["checkpoint_freq"]) // n_envs, 1),
                                 save_path=str(out / "checkpoints"), name_prefix="ppo",
                                 save_vecnormalize=cfg["normalize"] is not None)
    return eval_env, [eval_cb, ckpt_cb]


# --------------------------------------------------------------------- training

def parse_args(argv: list[str] | None) -> argparse.Namespace:
    from smc_gym.tasks import TASKS

    class _Parser(argparse.ArgumentParser):
        def error(self, message: str) -> None:  # one line, exit 2
            raise UsageError(message)

    p = _Parser(description="Train SB3 PPO on an smc-gym task.")
    p.add_argument("--task", required=True, choices=tuple(TASKS), help="task name")
    p.add_argument("--timesteps", type=int, default=None,
                   help="total training steps (default: the config's n_timesteps); with --resume the target total")
    p.add_argument("--seed", type=int, default=0, help="seed of training env 0 (env i gets seed + i) and of PPO")
    p.add_argument("--config", type=Path, default=None, help="hyperparameter file (default train/configs/<task>.yaml)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default models/<task>)")
    p.add_argument("--vec", choices=VEC_CHOICES, default=None,
                   help="vectorisation of the training envs (default: native if available, else dummy)")
    p.add_argument("--n-envs", type=int, default=None, help="override the config's n_envs")
    p.add_argument("--resume", action="store_true", help="continue the model in the output folder")
    p.add_argument("--tensorboard", action="store_true", help="write TensorBoard logs to <out>/tensorboard")
    p.add_argument("--no-progress", action="store_true", help="hide SB3's progress bar")
    p.add_argument("--no-plot", action="store_true", help="skip the learning-curve figure at the end")
    args = p.parse_args(argv)
    if args.timesteps is not None and args.timesteps < 1:
        raise UsageError(f"--timesteps must be >= 1, got {args.timesteps}")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    if args.n_envs is not None and args.n_envs < 1:
        raise UsageError(f"--n-envs must be >= 1, got {args.n_envs}")
    return args


def train(argv: list[str] | None = None, extra_callbacks: list[Any] | None = None) -> int:
    """Run a training (the command line's body); returns the exit status (0, or 130 after Ctrl-C).

    Args:
        argv: command-line arguments (default ``sys.argv[1:]``).
        extra_callbacks: SB3 callbacks added to the standard ones (tests use it to interrupt a run).

    Raises:
        UsageError: bad arguments or missing files.
    """
    args = parse_args(argv)
    from smc_gym.tasks import env_id as task_env_id

    config_path = args.config if args.config is not None else CONFIG_DIR / f"{args.task}.yaml"
    cfg = load_config(config_path)
    out = args.out if args.out is not None else ROOT / "models" / args.task
    vec = args.vec if args.vec is not None else DEFAULT_VEC
    if args.n_envs is not None:
        cfg["n_envs"] = args.n_envs
    if args.timesteps is not None:
        cfg["n_timesteps"] = args.timesteps
    n_envs, total = int(cfg["n_envs"]), int(cfg["n_timesteps"])
    env_id = task_env_id(args.task)
    # --resume continues the last model of the previous run (checkpoints/last), or model.zip in a
    # folder without it (a fresh clone: checkpoints are not committed).
    source = out / LAST_DIR if (out / LAST_DIR / "model.zip").is_file() else out
    if args.resume:
        for name in ("model.zip",) + (("vecnormalize.pkl",) if cfg["normalize"] is not None else ()):
            if not (source / name).is_file():
                raise UsageError(f"--resume needs {source / name}, which does not exist")
    out.mkdir(parents=True, exist_ok=True)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    # Small nets: one thread is faster than several fighting over 2 shared cores.
    torch.set_num_threads(1)
    env = make_train_env(env_id, n_envs, args.seed, vec, cfg["env_kwargs"])
    vec_normalize = None
    previous = None
    if args.resume:
        if cfg["normalize"] is not None:
            env = vec_normalize = VecNormalize.load(str(source / "vecnormalize.pkl"), env)
            vec_normalize.training = True
        model = PPO.load(source / "model.zip", env=env, device="cpu",
                         tensorboard_log=str(out / "tensorboard") if args.tensorboard else None)
        if (out / "evaluations.npz").is_file():
            with np.load(out / "evaluations.npz") as f:
                previous = {k: f[k] for k in ("timesteps", "results", "ep_lengths")}
    else:
        if cfg["normalize"] is not None:
            env = vec_normalize = VecNormalize(env, **cfg["normalize"])
        model = PPO(cfg["policy"], env, seed=args.seed, device="cpu", verbose=0,
                    policy_kwargs=dict(cfg["policy_kwargs"]),
                    tensorboard_log=str(out / "tensorboard") if args.tensorboard else None, **ppo_kwargs(cfg["ppo"]))

    resolved = {"task": args.task, "env_id": env_id, "seed": args.seed, "vec": vec, **cfg}
    atomic_write_text(out / "config.yaml", f"# Resolved configuration of the run in this folder (from "
                                           f"{config_path.name} and the command line).\n"
                                           + yaml.safe_dump(resolved, sort_keys=False))
    command = shlex.join(["python", "train/ppo.py", *(sys.argv[1:] if argv is None else argv)])
    mode = "a" if args.resume and (out / "command.txt").is_file() else "w"
    text = ((out / "command.txt").read_text() if mode == "a" else "") + command + "\n"
    atomic_write_text(out / "command.txt", text)

    eval_env, callbacks = _callbacks(out, cfg, env_id, n_envs, previous)
    remaining = total - model.num_timesteps
    status = 0
    start = time.perf_counter()
    if remaining <= 0:
        print(f"model already has {model.num_timesteps} >= {total} steps; nothing to train")
    else:
        try:
            model.learn(total_timesteps=remaining, callback=callbacks + list(extra_callbacks or []),
                        reset_num_timesteps=not args.resume, progress_bar=not args.no_progress,
                        tb_log_name="ppo")
        except KeyboardInterrupt:
            status = 130
            print(f"\ninterrupted at {model.num_timesteps} steps; saving the model", file=sys.stderr)
        finally:
            save_model(model, vec_normalize, out / LAST_DIR)
            best = out / BEST_DIR
            if status == 0 and cfg["keep"] == "best" and (best / "model.zip").is_file():
                for name in ("model.zip", "vecnormalize.pkl"):
                    if (best / name).is_file():
                        atomic_write_bytes(out / name, (best / name).read_bytes())
                info = {"selected": "best", **yaml.safe_load((best / "info.yaml").read_text())}
            else:
                save_model(model, vec_normalize, out)
                info = {"selected": "last", "num_timesteps": int(model.num_timesteps)}
            atomic_write_text(out / "model.yaml", "# Which model of the run model.zip is (config key `keep`).\n"
                              + yaml.safe_dump(info, sort_keys=False))
            env.close()
            eval_env.close()
            shutil.rmtree(out / "checkpoints" / ".eval-tmp", ignore_errors=True)
    wall = time.perf_counter() - start
    print(f"{out / 'model.zip'}: {model.num_timesteps} steps, {wall:.0f} s wall this run")
    if status == 0 and not args.no_plot and (out / "evaluations.npz").is_file():
        plot_learning_curve(out)
    return status


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: :func:`train` with ``UsageError`` turned into one line and status 2."""
    try:
        return train(argv)
    except UsageError as e:
        print(f"ppo.py: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
