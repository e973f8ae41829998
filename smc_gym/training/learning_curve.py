"""Learning-curve figure of a training folder, with the SMC baselines on the same episodes.

Usage::

    python train/learning_curve.py models/ppo/stabilise/seed0   # writes .../learning_curve.png
    python train/learning_curve.py --task square    # train/figures/learning_curve_square.png: every
                                                    # algorithm of smc_gym/pretrained/, mean over seeds

The curve is the EvalCallback's mean return (with the min-max band over its
episodes) against training steps, read from ``evaluations.npz``. Each baseline
of ``smc_gym.controllers.DEFAULT_BASELINES`` is a horizontal line at its mean return on
*the same episodes*: the same eval envs (``make_eval_env``: one env per
episode, env ``i`` seeded ``10_000 + i``, the config's ``eval_env_kwargs``),
played by the same SB3 ``evaluate_policy`` call the EvalCallback makes, only
with the baseline's ``predict`` on raw observations instead of the agent's.

``--task`` draws, for every algorithm under ``--root``, the mean over its
training seeds of each seed's mean evaluation return, with the min-max band
over seeds (at the evaluation steps all seeds have), and the same baseline
lines: all seeds of all algorithms of a task are evaluated on the same
episodes (their configs share ``eval.n_episodes`` and ``eval_env_kwargs``;
checked).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym.checkpoints import MODEL_FILE, MODEL_INFO_FILE, SHIPPED_ROOT, read_model_info
from smc_gym.commands.common import entry_point
from smc_gym.extras import require
from smc_gym.io import atomic_write
from smc_gym.training.envs import EVAL_SEED, evaluation_episode_returns

# The shipped checkpoints, in the package (a checkout's or an installed wheel's).
DEFAULT_ROOT = SHIPPED_ROOT
# Relative to the current folder (the repository root, where the README's commands run).
FIGURES = Path("train") / "figures"


def baseline_returns(env_id: str, n_episodes: int, env_kwargs: dict[str, Any]) -> dict[str, np.ndarray]:
    """Episode returns of every default baseline (``smc_gym.controllers.DEFAULT_BASELINES``) on the
    evaluation episodes."""
    import gymnasium as gym

    from smc_gym.controllers import BASELINES, DEFAULT_BASELINES

    out = {}
    for name in DEFAULT_BASELINES:
        policy = BASELINES[name](gym.make(env_id, **env_kwargs))
        out[name] = evaluation_episode_returns(policy, env_id, n_episodes, env_kwargs)
    return out


def plot_learning_curve(folder: str | Path, baselines: dict[str, np.ndarray] | None = None) -> Path:
    """Draw ``<folder>/learning_curve.png`` from ``evaluations.npz`` and ``config.yaml``.

    Args:
        folder: a training output folder (``models/<algo>/<task>/seed<k>``).
        baselines: precomputed baseline returns by name; default: run them now
            (:func:`baseline_returns`).

    Returns:
        The path of the written figure.
    """
    with require("study", "the learning-curve figures"):
        import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml

    folder = Path(folder)
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    with np.load(folder / "evaluations.npz") as f:
        steps, results = f["timesteps"], f["results"]
    n_episodes = results.shape[1]
    label = str(cfg.get("algo", "ppo")).upper()
    if baselines is None:
        baselines = baseline_returns(cfg["env_id"], n_episodes, cfg.get("eval_env_kwargs") or {})

    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.fill_between(steps, results.min(axis=1), results.max(axis=1), color="C0", alpha=0.2,
                    label=f"{label} min-max over episodes")
    ax.plot(steps, results.mean(axis=1), "o-", color="C0", ms=3, label=f"{label} mean return")
    if (folder / MODEL_INFO_FILE).is_file():
        # Mark the evaluation of the model that model.zip holds (config key `keep`).
        chosen = read_model_info(folder)
        hit = np.flatnonzero(steps == chosen.get("num_timesteps"))
        if hit.size:
            ax.plot(steps[hit[0]], results[hit[0]].mean(), "*", color="k", ms=11, zorder=5,
                    label=f"{MODEL_FILE} ({chosen['selected']}, {int(steps[hit[0]])} steps)")
    for i, (name, rets) in enumerate(baselines.items()):
        ax.axhline(float(np.mean(rets)), color=f"C{i + 1}", ls="--", lw=1.2, label=f"{name} (mean)")
    ax.set_xlabel("training steps")
    ax.set_ylabel("episode return (sum of rewards)")
    ax.set_title(f"{cfg['env_id']}: evaluation on {n_episodes} episodes "
                 f"(seeds {EVAL_SEED}..{EVAL_SEED + n_episodes - 1})")
    fig.legend(fontsize=7, loc="outside lower center", ncol=4)
    ax.grid(alpha=0.3)
    path = atomic_write(folder / "learning_curve.png", lambda f: fig.savefig(f, format="png", dpi=110),
                        binary=True)
    plt.close(fig)
    return path


def seed_curves(task_dir: Path) -> tuple[np.ndarray, np.ndarray, dict[str, Any]] | None:
    """One algorithm's evaluations on one task, over its finished seed folders ``task_dir/seed<k>/``.

    Returns:
        ``(steps, per_seed_mean, cfg)``: the evaluation steps every seed has, the
        ``(n_seeds, n_steps)`` mean evaluation return of each seed there, and one
        seed's ``config.yaml``; ``None`` when no seed folder has evaluations.

    Raises:
        ValueError: the seeds were evaluated on different episodes (``eval`` or ``eval_env_kwargs``).
    """
    import yaml

    runs = []
    for folder in sorted(task_dir.glob("seed*")):
        # model.yaml is written when a run ends: a run still training is left out.
        if all((folder / name).is_file() for name in ("evaluations.npz", "config.yaml", MODEL_INFO_FILE)):
            with np.load(folder / "evaluations.npz") as f:
                runs.append((f["timesteps"], f["results"], yaml.safe_load((folder / "config.yaml").read_text())))
    if not runs:
        return None
    episodes = {(r.shape[1], repr(c.get("eval_env_kwargs") or {})) for _, r, c in runs}
    if len(episodes) != 1:
        raise ValueError(f"{task_dir}: the seeds were evaluated on different episodes: {sorted(episodes)}")
    steps = runs[0][0]
    for t, _, _ in runs[1:]:
        steps = np.intersect1d(steps, t)
    means = np.array([r.mean(axis=1)[np.isin(t, steps)] for t, r, _ in runs])
    return steps, means, runs[0][2]


def plot_task_curves(root: str | Path, task: str, out: str | Path,
                     baselines: dict[str, np.ndarray] | None = None) -> Path:
    """Every algorithm's learning curve on ``task``: the mean over its seeds of each seed's mean
    evaluation return, with the min-max band over seeds, and the baselines on the same episodes.

    Args:
        root: a folder of ``<algo>/<task>/seed<k>/`` runs (``smc_gym/pretrained``, ``models``).
        task: the task name.
        out: the PNG to write.
        baselines: precomputed baseline returns by name; default: run them now.

    Raises:
        FileNotFoundError: no run of ``task`` under ``root`` has evaluations.
        ValueError: the algorithms were evaluated on different episodes.
    """
    with require("study", "the learning-curve figures"):
        import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(root)
    curves = {d.name: c for d in sorted(root.iterdir()) if d.is_dir()
              for c in [seed_curves(d / task)] if c is not None}
    if not curves:
        raise FileNotFoundError(f"no {root}/<algo>/{task}/seed<k>/evaluations.npz")
    episodes = {(c[2]["eval"]["n_episodes"], repr(c[2].get("eval_env_kwargs") or {}))
                for c in curves.values()}
    if len(episodes) != 1:
        raise ValueError(f"the algorithms on {task} were evaluated on different episodes: {sorted(episodes)}")
    cfg = next(iter(curves.values()))[2]
    n_episodes = int(cfg["eval"]["n_episodes"])
    if baselines is None:
        baselines = baseline_returns(cfg["env_id"], n_episodes, cfg.get("eval_env_kwargs") or {})
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    for i, (algo, (steps, means, _)) in enumerate(curves.items()):
        ax.fill_between(steps, means.min(axis=0), means.max(axis=0), color=f"C{i}", alpha=0.2)
        ax.plot(steps, means.mean(axis=0), "o-", color=f"C{i}", ms=2.5,
                label=f"{algo.upper()}: mean over {len(means)} seeds (band: min-max)")
    for j, (name, rets) in enumerate(baselines.items()):
        ax.axhline(float(np.mean(rets)), color=f"C{len(curves) + j}", ls="--", lw=1.1, label=f"{name} (mean)")
    ax.set_xscale("log")  # SAC learns in ~1e5 steps, PPO in ~1e6: both readable on one axis
    ax.set_xlabel("training steps (log scale)")
    ax.set_ylabel("mean evaluation return (sum of rewards)")
    ax.set_title(f"{cfg['env_id']}: evaluation on {n_episodes} episodes "
                 f"(seeds {EVAL_SEED}..{EVAL_SEED + n_episodes - 1})")
    fig.legend(fontsize=7, loc="outside lower center", ncol=3)
    ax.grid(alpha=0.3, which="both")
    path = atomic_write(out, lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
    plt.close(fig)
    return path


@entry_point("learning_curve.py")
def main(argv: list[str] | None, prog: str) -> int:
    """``learning_curve.py FOLDER`` or ``learning_curve.py --task T``; exit 2 with one line on missing files."""
    import argparse

    p = argparse.ArgumentParser(prog=prog,
                                description="Learning-curve figures with the baselines on the same episodes.")
    p.add_argument("folder", type=Path, nargs="?", help="one training folder: writes FOLDER/learning_curve.png")
    p.add_argument("--task", help="all algorithms and seeds of a task under --root (instead of FOLDER)")
    p.add_argument("--root", type=Path, default=DEFAULT_ROOT, help="folder of <algo>/<task>/seed<k>/ runs")
    p.add_argument("--out", type=Path, default=None, help="PNG (default train/figures/learning_curve_<task>.png)")
    args = p.parse_args(argv)
    if (args.folder is None) == (args.task is None):
        print(f"{prog}: error: give a FOLDER or --task, not both", file=sys.stderr)
        return 2
    if args.task is not None:
        try:
            print(plot_task_curves(args.root, args.task, args.out or FIGURES / f"learning_curve_{args.task}.png"))
        except (FileNotFoundError, ValueError) as e:
            print(f"{prog}: error: {e}", file=sys.stderr)
            return 2
        return 0
    for name in ("config.yaml", "evaluations.npz"):
        if not (args.folder / name).is_file():
            print(f"{prog}: error: {args.folder / name} does not exist", file=sys.stderr)
            return 2
    print(plot_learning_curve(args.folder))
    return 0


if __name__ == "__main__":
    sys.exit(main())
