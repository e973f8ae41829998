"""Learning-curve figure of a PPO training folder, with the SMC baselines on the same episodes.

Usage::

    python train/learning_curve.py models/stabilise      # writes models/stabilise/learning_curve.png

The curve is the EvalCallback's mean return (with the min-max band over its
episodes) against training steps, read from ``evaluations.npz``. Each baseline
of ``smc_gym.controllers.BASELINES`` is a horizontal line at its mean return on
*the same episodes*: the same eval envs (``make_eval_env``: one env per
episode, env ``i`` seeded ``10_000 + i``, the config's ``eval_env_kwargs``),
played by the same SB3 ``evaluate_policy`` call the EvalCallback makes, only
with the baseline's ``predict`` on raw observations instead of PPO's.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym.io import atomic_write

# Seed of evaluation env 0 (env i gets EVAL_SEED + i); disjoint from training (0..) and the harness (1000..).
EVAL_SEED = 10_000


class _EnvFactory:
    """A picklable ``() -> gym.make(env_id, **env_kwargs)`` (SubprocVecEnv sends it to workers)."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any]) -> None:
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs)

    def __call__(self) -> Any:
        import gymnasium as gym

        import smc_gym  # noqa: F401  (registers the envs in a fresh worker)

        return gym.make(self.env_id, **self.env_kwargs)


def make_eval_env(env_id: str, n_episodes: int, env_kwargs: dict[str, Any]) -> Any:
    """The evaluation envs: ``VecMonitor(DummyVecEnv)`` of single ``gym.make`` envs, one per episode.

    Env ``i`` is seeded ``EVAL_SEED + i``; call ``.seed(EVAL_SEED)`` before each
    evaluation (the training's EvalCallback does) so every evaluation plays the
    same episodes.

    Args:
        env_id: registered env id.
        n_episodes: number of envs = episodes per evaluation.
        env_kwargs: keyword arguments of ``gym.make``.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    env = VecMonitor(DummyVecEnv([_EnvFactory(env_id, env_kwargs)] * n_episodes))
    env.seed(EVAL_SEED)
    return env


def evaluation_episode_returns(policy: Any, env_id: str, n_episodes: int, env_kwargs: dict[str, Any]
                               ) -> np.ndarray:
    """Returns of ``policy`` on the EvalCallback's episodes.

    Args:
        policy: anything with the SB3 ``predict`` contract on raw observations.
        env_id: registered env id.
        n_episodes: number of episodes (= eval envs, env ``i`` seeded ``10_000 + i``).
        env_kwargs: the config's ``eval_env_kwargs``.

    Returns:
        float array ``(n_episodes,)`` of undiscounted episode returns, in the order the
        episodes ended (``evaluate_policy``'s order, as in ``evaluations.npz``).
    """
    from stable_baselines3.common.evaluation import evaluate_policy

    env = make_eval_env(env_id, n_episodes, env_kwargs)
    env.seed(EVAL_SEED)
    returns, _ = evaluate_policy(policy, env, n_eval_episodes=n_episodes, deterministic=True,
                                 return_episode_rewards=True)
    env.close()
    return np.asarray(returns, dtype=np.float64)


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
    if baselines is None:
        baselines = baseline_returns(cfg["env_id"], n_episodes, cfg.get("eval_env_kwargs") or {})

    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.fill_between(steps, results.min(axis=1), results.max(axis=1), color="C0", alpha=0.2,
                    label="PPO min-max over episodes")
    ax.plot(steps, results.mean(axis=1), "o-", color="C0", ms=3, label="PPO mean return")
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
    ax.set_title(f"{cfg['env_id']}: evaluation on {n_episodes} episodes (seeds 10000..{10000 + n_episodes - 1})")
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
