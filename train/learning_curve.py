"""Learning-curve figure of a training folder, with the SMC baselines on the same episodes.

Usage::

    python train/learning_curve.py models/ppo/stabilise/seed0   # writes .../learning_curve.png

The curve is the EvalCallback's mean return (with the min-max band over its
episodes) against training steps, read from ``evaluations.npz``. Each baseline
of ``smc_gym.controllers.BASELINES`` is a horizontal line at its mean return on
*the same episodes*: the same eval envs (``make_eval_env``: one env per
episode, env ``i`` seeded ``10_000 + i``, the config's ``eval_env_kwargs``),
played by the same SB3 ``evaluate_policy`` call the EvalCallback makes, only
with the baseline's ``predict`` on raw observations instead of the agent's.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:
    # Started as `python train/learning_curve.py`: sys.path[0] is train/, where `train` is train/train.py.
    sys.path[0] = str(Path(__file__).resolve().parent.parent)

from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from smc_gym.io import atomic_write  # noqa: E402
from train.envs import EVAL_SEED, evaluation_episode_returns  # noqa: E402


def baseline_returns(env_id: str, n_episodes: int, env_kwargs: dict[str, Any]) -> dict[str, np.ndarray]:
    """Episode returns of every ``smc_gym.controllers.BASELINES`` entry on the evaluation episodes."""
    import gymnasium as gym

    from smc_gym.controllers import BASELINES

    out = {}
    for name, factory in BASELINES.items():
        policy = factory(gym.make(env_id, **env_kwargs))
        out[name] = evaluation_episode_returns(policy, env_id, n_episodes, env_kwargs)
    return out


def plot_learning_curve(folder: str | Path, baselines: dict[str, np.ndarray] | None = None) -> Path:
    """Draw ``<folder>/learning_curve.png`` from ``evaluations.npz`` and ``config.yaml``.

    Args:
        folder: a training output folder (``models/<task>``).
        baselines: precomputed baseline returns by name; default: run them now
            (:func:`baseline_returns`).

    Returns:
        The path of the written figure.
    """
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
    if (folder / "model.yaml").is_file():
        # Mark the evaluation of the model that model.zip holds (config key `keep`).
        chosen = yaml.safe_load((folder / "model.yaml").read_text())
        hit = np.flatnonzero(steps == chosen.get("num_timesteps"))
        if hit.size:
            ax.plot(steps[hit[0]], results[hit[0]].mean(), "*", color="k", ms=11, zorder=5,
                    label=f"model.zip ({chosen['selected']}, {int(steps[hit[0]])} steps)")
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


def main(argv: list[str] | None = None) -> int:
    """``python train/learning_curve.py FOLDER``: exit 2 with one line if the folder lacks its files."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("learning_curve.py: error: usage: learning_curve.py FOLDER (a training output folder)",
              file=sys.stderr)
        return 2
    folder = Path(argv[0])
    for name in ("config.yaml", "evaluations.npz"):
        if not (folder / name).is_file():
            print(f"learning_curve.py: error: {folder / name} does not exist", file=sys.stderr)
            return 2
    print(plot_learning_curve(folder))
    return 0


if __name__ == "__main__":
    sys.exit(main())
