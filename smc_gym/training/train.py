"""Train a Stable-Baselines3 agent (PPO, SAC, or domain-randomised PPO) on one smc-gym task.

Usage::

    python train/train.py --algo ppo --task stabilise --seed 0
    python train/train.py --algo sac --task square --seeds 0 1 2     # three runs, one after the other
    python train/train.py --algo sac --task square --seeds 0 1 --jobs 2            # two at once, here
    python train/train.py --algo sac --task square --seeds 0 1 2 --backend ray     # on Ray (--address)
    python train/train.py --algo ppo-dr --task track --out runs/dr   # writes runs/dr/
    python train/train.py --algo ppo --task square --resume          # continue up to --timesteps

Hyperparameters live in ``smc_gym/training/configs/<algo>/<task>.yaml`` (every value
commented there; ``--config`` takes another file; see :mod:`smc_gym.training.config`).
``ppo-dr`` is PPO on perturbed plants and random bounded disturbances: a
config, not code. A run's folder (default ``models/<algo>/<task>/seed<k>/``;
``--out DIR`` for one seed, ``DIR/seed<k>`` for several) receives:

* ``model.zip``         the model (SB3 format; an off-policy model without its replay buffer)
* ``vecnormalize.npz``  the observation/reward normalisation statistics, as arrays (if the config normalises)
* ``model.yaml``        what the folder holds: algorithm, task, seed, which model of the run
  ``model.zip`` is (``keep: last``: the final one; ``keep: best``: the best mean evaluation
  return), its step count and why it was chosen, the run's wall time, and the sha256 of
  ``model.zip`` and ``vecnormalize.npz`` (checked when the folder loads)
* ``config.yaml``       the resolved configuration (file + command-line overrides)
* ``command.txt``       the exact command(s) that produced the folder (one line per run)
* ``evaluations.npz``   evaluation results (``timesteps``, ``results``, ``ep_lengths``)
* ``learning_curve.png`` (unless ``--no-plot``) evaluation returns with the baselines' lines
* ``checkpoints/``      periodic checkpoints, ``best/`` and ``last/``; never shipped

Evaluations run every ``eval.freq`` *total* steps, so a resumed run keeps the
schedule (:mod:`smc_gym.training.callbacks`). Ctrl-C saves the model and exits with
status 130. ``--resume`` loads the last model and statistics
(``checkpoints/last/``, or ``model.zip`` and ``vecnormalize.npz`` when that
folder is absent; SB3's own load, which unpickles ``model.zip``'s fields: resume
your own runs only) and trains until the model's step count reaches
``--timesteps`` (the count and the learning-rate schedule go on). Torch runs
on ``--threads`` threads (default 1: the nets are small, and several runs
share the machine's cores).

Several seeds: each is its own job (``smc_gym.runner.training_jobs``) with
its own folder and ``--threads`` torch threads. ``--backend local`` (the
default) with ``--jobs 1`` (the default) trains them one after the other in
this process; ``--jobs N`` up to N at once, each in its own worker process;
``--backend ray`` as Ray tasks asking for ``--threads`` CPUs each
(``--address``; ``--jobs`` caps how many run at once). What a seed's folder
holds does not depend on where it trained. Several at once: SB3's progress bar
gives way to one over the seeds; a run that raises stops the command with
exit status 1 and a message naming its seed.

Bad arguments, missing files or an output folder that cannot be written: a
one-line message and exit status 2, before any work.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from smc_gym.commands.common import INTERRUPTED, interrupted
from smc_gym.extras import require

with require("rl", "smc-gym train"):
    import yaml

from smc_gym.checkpoints import MODEL_FILE, MODEL_INFO_FILE, STATISTICS_FILE, USER_MODELS, seed_folder
from smc_gym.io import atomic_write, atomic_write_text, prepare_output_dir
from smc_gym.runner import JobError, add_backend_flags, check_backend_flags, run_jobs, training_jobs
from smc_gym.safe_checkpoint import CONVERT_COMMAND
from smc_gym.training.config import (
    ALGORITHMS,
    Algorithm,
    UsageError,
    algorithm_kwargs,
    config_path,
    load_config,
)
from smc_gym.training.envs import DEFAULT_VEC, VEC_CHOICES

CHECKPOINTS = "checkpoints"
# Best model so far by mean evaluation return (model.zip, vecnormalize.npz, info.yaml).
BEST_DIR = Path(CHECKPOINTS) / "best"
# The model at the end of the last run (what --resume continues when present).
LAST_DIR = Path(CHECKPOINTS) / "last"


@dataclass
class Run:
    """One training run's settings, resolved from the command line and its config file."""

    algo: Algorithm
    task: str
    seed: int
    out: Path
    cfg: dict[str, Any]
    config_file: Path
    vec: str
    resume: bool
    tensorboard: bool
    progress: bool
    plot: bool
    command: str

    @property
    def env_id(self) -> str:
        from smc_gym.tasks import env_id

        return env_id(self.task)


# --------------------------------------------------------------------- arguments

def parse_args(argv: list[str] | None, prog: str = "train.py") -> argparse.Namespace:
    """The command line, checked; ``UsageError`` (one line) on anything wrong."""
    from smc_gym.tasks import TASKS

    class _Parser(argparse.ArgumentParser):
        def error(self, message: str) -> None:  # one line, exit 2
            raise UsageError(message)

    p = _Parser(prog=prog, description="Train an SB3 agent on an smc-gym task.")
    p.add_argument("--algo", choices=tuple(ALGORITHMS), required=True,
                   help="; ".join(f"{a.name}: {a.description}" for a in ALGORITHMS.values()))
    p.add_argument("--task", required=True, choices=tuple(TASKS), help="task name")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=None, help="seed of training env 0 (env i: seed + i) and of "
                       "the algorithm (default 0)")
    seeds.add_argument("--seeds", type=int, nargs="+", default=None, help="several seeds, one run each")
    p.add_argument("--timesteps", type=int, default=None,
                   help="total training steps (default: the config's n_timesteps); with --resume the target total")
    p.add_argument("--config", type=Path, default=None,
                   help="hyperparameter file (default smc_gym/training/configs/<algo>/<task>.yaml)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default models/<algo>/<task>/seed<k> under the current folder; "
                   "with --seeds: <out>/seed<k>)")
    p.add_argument("--vec", choices=VEC_CHOICES, default=DEFAULT_VEC, help="vectorisation of the training envs")
    p.add_argument("--n-envs", type=int, default=None, help="override the config's n_envs")
    p.add_argument("--threads", type=int, default=1, help="torch threads per run (default 1)")
    p.add_argument("--jobs", type=int, default=None,
                   help="local: seeds trained at once, each in its own process (default 1: one after the other, "
                        "in this process); ray: at most this many seeds at once (default: all); the folders do "
                        "not depend on it")
    add_backend_flags(p, "seeds")
    p.add_argument("--resume", action="store_true", help="continue the model in the output folder")
    p.add_argument("--tensorboard", action="store_true", help="write TensorBoard logs to <out>/tensorboard")
    p.add_argument("--no-progress", action="store_true", help="hide SB3's progress bar")
    p.add_argument("--no-plot", action="store_true", help="skip the learning-curve figure at the end")
    args = p.parse_args(argv)
    for name in ("timesteps", "n_envs", "threads"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    try:
        check_backend_flags(args.backend, args.address, args.jobs)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if args.jobs is None and args.backend == "local":
        args.jobs = 1
    args.seeds = args.seeds if args.seeds is not None else [0 if args.seed is None else args.seed]
    if min(args.seeds) < 0:
        raise UsageError(f"seeds must be >= 0, got {args.seeds}")
    if len(set(args.seeds)) != len(args.seeds):
        raise UsageError(f"--seeds must be distinct, got {args.seeds}")
    return args


def resolve_runs(args: argparse.Namespace, argv: list[str], script: str) -> list[Run]:
    """One :class:`Run` per seed; checks the config, the resume sources and the output folders."""
    algo = ALGORITHMS[args.algo]
    config_file = args.config if args.config is not None else config_path(algo.name, args.task)
    if algo.adversarial and args.resume:
        raise UsageError(f"--resume is not available for --algo {algo.name} (its two players train in turn; "
                         f"start the run again)")
    if algo.adversarial and args.vec != DEFAULT_VEC:
        raise UsageError(f"--vec {args.vec}: --algo {algo.name} trains on the native vector env only "
                         f"(--vec {DEFAULT_VEC}); its disturbance is set by the adversary at each step")
    runs = []
    for seed in args.seeds:
        cfg = load_config(config_file, algo)
        if args.n_envs is not None:
            cfg["n_envs"] = args.n_envs
        if args.timesteps is not None:
            cfg["n_timesteps"] = args.timesteps
        if args.out is None:
            out = seed_folder(USER_MODELS, algo.name, args.task, seed)
        else:
            out = args.out / f"seed{seed}" if len(args.seeds) > 1 else args.out
        if args.resume:
            source = resume_source(out)
            for name in (MODEL_FILE,) + ((STATISTICS_FILE,) if cfg["normalize"] is not None else ()):
                if not (source / name).is_file():
                    pickled = (source / "vecnormalize.pkl").is_file() and name == STATISTICS_FILE
                    hint = f" (convert its vecnormalize.pkl once: {CONVERT_COMMAND} {source})" if pickled else ""
                    raise UsageError(f"--resume needs {source / name}, which does not exist{hint}")
        runs.append(Run(algo, args.task, seed, out, cfg, config_file, args.vec, args.resume, args.tensorboard,
                        not args.no_progress, not args.no_plot, shlex.join(["python", script, *argv])))
    for run in runs:
        try:
            prepare_output_dir(run.out, "--out")
        except ValueError as e:
            raise UsageError(str(e)) from None
    return runs


def resume_source(out: Path) -> Path:
    """Where ``--resume`` reads the model: the last model of the previous run, else ``model.zip``
    (a folder without checkpoints, e.g. a fresh clone: checkpoints are never committed)."""
    return out / LAST_DIR if (out / LAST_DIR / MODEL_FILE).is_file() else out


# ------------------------------------------------------------------------ model

def build(run: Run) -> tuple[Any, Any, Any]:
    """The training env, its ``VecNormalize`` (or ``None``) and the model: new, or loaded for ``--resume``."""
    with require("rl", "smc-gym train"):
        import stable_baselines3
        from stable_baselines3.common.vec_env import VecNormalize

    from smc_gym.safe_checkpoint import restore_vec_normalize
    from smc_gym.training.envs import make_train_env

    cls = getattr(stable_baselines3, run.algo.sb3_class)
    env = make_train_env(run.env_id, int(run.cfg["n_envs"]), run.seed, run.vec, run.cfg["env_kwargs"])
    tensorboard = str(run.out / "tensorboard") if run.tensorboard else None
    vec_normalize = None
    if run.resume:
        source = resume_source(run.out)
        if run.cfg["normalize"] is not None:
            env = vec_normalize = restore_vec_normalize(source / STATISTICS_FILE, env)
            vec_normalize.training = True
        env = stack_frames(env, run.cfg)
        model = cls.load(source / MODEL_FILE, env=env, device="cpu", tensorboard_log=tensorboard)
        return env, vec_normalize, model
    if run.cfg["normalize"] is not None:
        env = vec_normalize = VecNormalize(env, **run.cfg["normalize"])
    env = stack_frames(env, run.cfg)
    model = cls(run.cfg["policy"], env, seed=run.seed, device="cpu", verbose=0,
                policy_kwargs=dict(run.cfg["policy_kwargs"]), tensorboard_log=tensorboard,
                **algorithm_kwargs(run.cfg, run.algo))
    return env, vec_normalize, model


def build_adversarial(run: Run) -> Any:
    """Both players of a ``ppo-rarl`` run (:func:`smc_gym.training.adversarial.build_players`)."""
    with require("rl", "smc-gym train"):
        import stable_baselines3

    from smc_gym.training.adversarial import build_players

    tensorboard = str(run.out / "tensorboard") if run.tensorboard else None
    return build_players(run.env_id, run.seed, run.cfg, getattr(stable_baselines3, run.algo.sb3_class),
                         algorithm_kwargs(run.cfg, run.algo),
                         algorithm_kwargs({run.algo.section: run.cfg["adversary"]["ppo"]}, run.algo), tensorboard)


def stack_frames(env: Any, cfg: dict[str, Any]) -> Any:
    """``env`` under ``VecFrameStack`` of the config's ``frame_stack`` (``env`` itself for 1).

    The stack sits outside ``VecNormalize``: the statistics are those of single
    observations, and the policy's history is of normalised observations, which
    is what the loaded policy rebuilds (:class:`smc_gym.controllers.trained.TrainedPolicy`)."""
    if int(cfg["frame_stack"]) == 1:
        return env
    from stable_baselines3.common.vec_env import VecFrameStack

    return VecFrameStack(env, n_stack=int(cfg["frame_stack"]))


def callbacks(run: Run) -> tuple[Any, Any, list[Any]]:
    """The evaluation env, the evaluation callback and all callbacks of a run."""
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from smc_gym.training.callbacks import SeededEvaluation, read_evaluations
    from smc_gym.training.envs import make_eval_env

    n_eval = int(run.cfg["eval"]["n_episodes"])
    eval_env = make_eval_env(run.env_id, n_eval, run.cfg["eval_env_kwargs"])
    if run.cfg["normalize"] is not None:
        # Statistics are synced from the training env at every evaluation; rewards stay raw.
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False,
                                **{k: v for k, v in run.cfg["normalize"].items() if k != "norm_reward"})
    eval_env = stack_frames(eval_env, run.cfg)  # the training env's wrapper chain, as the statistics' sync needs
    previous = read_evaluations(run.out / "evaluations.npz") if run.resume else None
    evaluation = SeededEvaluation(eval_env, n_eval, int(run.cfg["eval"]["freq"]), run.out / "evaluations.npz",
                                  run.out / BEST_DIR, previous)
    n_envs = int(run.cfg["n_envs"])
    checkpoint = CheckpointCallback(save_freq=max(int(run.cfg["checkpoint_freq"]) // n_envs, 1),
                                    save_path=str(run.out / CHECKPOINTS), name_prefix=run.algo.name,
                                    save_vecnormalize=run.cfg["normalize"] is not None)
    return eval_env, evaluation, [evaluation, checkpoint]


def write_metadata(run: Run) -> None:
    """``config.yaml`` (resolved settings) and ``command.txt`` (one line per run, resumes appended)."""
    resolved = {"algo": run.algo.name, "task": run.task, "env_id": run.env_id, "seed": run.seed, "vec": run.vec,
                **run.cfg}
    atomic_write_text(run.out / "config.yaml", f"# Resolved configuration of the run in this folder (from "
                                               f"{run.config_file.name} and the command line).\n"
                      + yaml.safe_dump(resolved, sort_keys=False))
    previous = (run.out / "command.txt").read_text() if run.resume and (run.out / "command.txt").is_file() else ""
    atomic_write_text(run.out / "command.txt", previous + run.command + "\n")


# --------------------------------------------------------------------- training

def select_model(run: Run, model: Any, vec_normalize: Any, evaluation: Any, completed: bool) -> dict[str, Any]:
    """Put the model the config's ``keep`` asks for into ``model.zip``; returns what was chosen and why."""
    from smc_gym.training.callbacks import BEST_INFO, save_model

    best = run.out / BEST_DIR
    trained = int(model.num_timesteps)
    if completed and run.cfg["keep"] == "best" and (best / MODEL_FILE).is_file():
        for name in (MODEL_FILE, STATISTICS_FILE):
            if (best / name).is_file():
                data = (best / name).read_bytes()
                atomic_write(run.out / name, lambda f, d=data: f.write(d), binary=True)
        info = yaml.safe_load((best / BEST_INFO).read_text())
        return {"selected": "best", "num_timesteps": int(info["num_timesteps"]),
                "mean_eval_return": float(info["mean_eval_return"]),
                "reason": f"keep: best; the best mean evaluation return of the run's "
                          f"{len(evaluation.timesteps)} evaluations (trained to {trained} steps)"}
    save_model(model, vec_normalize, run.out)
    if not completed:
        reason = f"interrupted at {trained} steps: the model at that moment"
    elif run.cfg["keep"] == "best" and not evaluation.timesteps:
        reason = "keep: best, but no evaluation ran: the final model"
    elif run.cfg["keep"] == "best":
        reason = (f"keep: best, but the best evaluation's model is not in {BEST_DIR} (a resumed folder without "
                  f"its checkpoints) and this run did not beat it: the final model")
    else:
        reason = "keep: last; the final model of the run"
    info: dict[str, Any] = {"selected": "last", "num_timesteps": trained, "reason": reason}
    if evaluation.timesteps and evaluation.timesteps[-1] == trained:
        info["mean_eval_return"] = float(sum(evaluation.results[-1]) / len(evaluation.results[-1]))
    return info


def write_model_info(run: Run, chosen: dict[str, Any], trained: int, start_steps: int, wall: float) -> None:
    """``model.yaml``: what the folder holds (the loader reads ``algo``, ``sb3_class``, ``env_id`` and the
    ``sha256`` of the files it loads), and the wall time."""
    from smc_gym.safe_checkpoint import CHECKSUMS_KEY, checksums

    previous = {}
    if run.resume and (run.out / MODEL_INFO_FILE).is_file():
        previous = yaml.safe_load((run.out / MODEL_INFO_FILE).read_text()) or {}
    segments = list(previous.get("segments", [])) + [
        {"from_steps": start_steps, "to_steps": trained, "wall_seconds": round(wall, 1)}]
    info = {"algo": run.algo.name, "sb3_class": run.algo.sb3_class, "task": run.task, "env_id": run.env_id,
            "seed": run.seed, "normalized": run.cfg["normalize"] is not None,
            **observation_info(run.cfg), **chosen,
            "trained_timesteps": trained, "wall_seconds": round(sum(s["wall_seconds"] for s in segments), 1),
            "segments": segments, CHECKSUMS_KEY: checksums(run.out, (MODEL_FILE, STATISTICS_FILE))}
    atomic_write_text(run.out / MODEL_INFO_FILE, "# What this folder holds: the algorithm, and which model of the run "
                      "model.zip is (config key `keep`) and why;\n# wall time of each training segment "
                      "(set-up, learning, saving);\n# the sha256 of the files loading reads.\n"
                      + yaml.safe_dump(info, sort_keys=False))


def observation_info(cfg: dict[str, Any]) -> dict[str, Any]:
    """What the policy observes, for ``model.yaml`` (the loader rebuilds it): ``observe`` (the evaluation
    envs' ``observe``) unless ``"state"``, ``frame_stack`` unless 1; nothing for a full-state policy."""
    info: dict[str, Any] = {}
    observe = cfg["eval_env_kwargs"].get("observe", "state")
    if observe != "state":
        info["observe"] = observe
    if int(cfg["frame_stack"]) > 1:
        info["frame_stack"] = int(cfg["frame_stack"])
    return info


def train_one(run: Run, threads: int | None = 1, extra_callbacks: list[Any] | None = None) -> int:
    """Train one run into its folder; returns 0, or 130 after Ctrl-C (the model is saved either way).

    ``threads``: torch threads; ``None`` keeps torch's setting (a runner job has set it)."""
    import torch

    from smc_gym.training.callbacks import save_model

    if threads is not None:
        torch.set_num_threads(threads)
    start = time.perf_counter()
    players = build_adversarial(run) if run.algo.adversarial else None
    if players is not None:
        env, vec_normalize, model = players.protagonist_env, players.protagonist_normalize, players.protagonist
    else:
        env, vec_normalize, model = build(run)
    write_metadata(run)
    eval_env, evaluation, cbs = callbacks(run)
    start_steps = int(model.num_timesteps)
    remaining = int(run.cfg["n_timesteps"]) - start_steps
    status = 0
    try:
        if remaining <= 0:
            print(f"{run.out}: the model already has {start_steps} >= {run.cfg['n_timesteps']} steps; "
                  f"nothing to train")
        elif players is not None:
            from smc_gym.training.adversarial import Schedule, learn_alternating

            learn_alternating(model, players.adversary, Schedule.of(run.cfg["adversary"], remaining),
                              cbs + list(extra_callbacks or []), run.progress)
        else:
            model.learn(total_timesteps=remaining, callback=cbs + list(extra_callbacks or []),
                        reset_num_timesteps=not run.resume, progress_bar=run.progress, tb_log_name=run.algo.name)
    except KeyboardInterrupt:
        status = 130
        print(f"\ninterrupted at {model.num_timesteps} steps; saving the model", file=sys.stderr)
    finally:
        save_model(model, vec_normalize, run.out / LAST_DIR)
        chosen = select_model(run, model, vec_normalize, evaluation, completed=status == 0)
        if players is not None:
            from smc_gym.training.adversarial import ADVERSARY_DIR

            save_model(players.adversary, players.adversary_normalize, run.out / ADVERSARY_DIR)
            chosen["adversary"] = {"bound": players.bound, "trained_timesteps": int(players.adversary.num_timesteps),
                                   "folder": ADVERSARY_DIR}
            players.close()
        else:
            env.close()
        wall = time.perf_counter() - start
        write_model_info(run, chosen, int(model.num_timesteps), start_steps, wall)
        eval_env.close()
    print(describe(run, chosen, int(model.num_timesteps), wall))
    if status == 0 and run.plot and (run.out / "evaluations.npz").is_file():
        from smc_gym.training.learning_curve import plot_learning_curve

        plot_learning_curve(run.out)
    return status


def describe(run: Run, chosen: dict[str, Any], trained: int, wall: float) -> str:
    """The final message: which model ``model.zip`` holds (its steps, why it was chosen), and the run."""
    score = f", mean evaluation return {chosen['mean_eval_return']:.1f}" if "mean_eval_return" in chosen else ""
    return (f"{run.out / MODEL_FILE}: {run.algo.name} model at {chosen['num_timesteps']} steps "
            f"({chosen['selected']}{score}; {chosen['reason']}); {wall:.0f} s wall this run")


def train(argv: list[str] | None = None, extra_callbacks: list[Any] | None = None, script: str = "train/train.py",
          prog: str | None = None) -> int:
    """Run the command line's trainings (one per seed); returns the exit status (0, or 130 after Ctrl-C).

    Args:
        argv: command-line arguments (default ``sys.argv[1:]``).
        extra_callbacks: SB3 callbacks added to the standard ones (tests use it to interrupt a run).
        script: the script named in ``command.txt``.
        prog: the command as typed, the first word of its messages (default: the script's name).

    Raises:
        UsageError: bad arguments, missing files, an output folder that cannot be written.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    prog = prog or Path(script).name
    args = parse_args(argv, prog=prog)
    runs = resolve_runs(args, argv, script)
    if args.backend == "local" and args.jobs == 1:
        for run in runs:  # here, one after the other: what a single run has always done
            status = train_one(run, threads=args.threads, extra_callbacks=extra_callbacks)
            if status != 0:
                return status
        return 0
    # Several at once: one progress bar over the seeds instead of a bar per run fighting over the terminal.
    runs = [replace(run, progress=False) for run in runs]
    jobs = training_jobs(train_seed, [run.seed for run in runs], threads=args.threads,
                         label=f"algo={args.algo} task={args.task}", runs={run.seed: run for run in runs},
                         extra_callbacks=extra_callbacks)
    try:
        statuses = run_jobs(jobs, backend=args.backend, workers=args.jobs, address=args.address, progress=True,
                            desc="seeds")
    except JobError as e:  # the other seeds' folders hold what they trained; this one is named
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        interrupted(prog)
        return INTERRUPTED
    return next((status for status in statuses if status != 0), 0)


def train_seed(seed: int, runs: Mapping[int, Run], extra_callbacks: list[Any] | None = None) -> int:
    """One job of a multi-seed command: :func:`train_one` on the run of ``seed``, with the torch
    threads the job has set (a module-level function, so that worker processes and Ray import it
    by reference)."""
    return train_one(runs[seed], threads=None, extra_callbacks=extra_callbacks)


def main(argv: list[str] | None = None, script: str = "train/train.py", prog: str | None = None) -> int:
    """Command-line entry: :func:`train` with ``UsageError`` turned into one line and status 2, and
    Ctrl-C outside a training (which saves its model and returns 130 itself) into one line and 130;
    ``prog``: the command as typed (default: the script's name)."""
    prog = prog or Path(script).name
    try:
        return train(argv, script=script, prog=prog)
    except UsageError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        interrupted(prog)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
