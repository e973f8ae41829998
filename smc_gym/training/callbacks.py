"""Callbacks of a training run: the seeded evaluation on a total-step schedule, and saving.

:class:`SeededEvaluation` evaluates whenever the model's *total* step count
(``num_timesteps``, which a resumed run continues) passes a multiple of the
evaluation frequency, so a run resumed from 20k steps to 40k evaluates at
the same steps as one uninterrupted run. (SB3's ``EvalCallback`` counts the
calls of the current ``learn`` instead and so restarts its schedule at every
resume.) The evaluation envs are re-seeded before each evaluation, so every
evaluation plays the same episodes. The record of all evaluations, the
previous segments' included, is written atomically to ``evaluations.npz``
after each one; a new best mean return saves the model to ``best_dir``.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym.extras import require

with require("rl", "smc_gym.training"):
    import yaml
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

from smc_gym.checkpoints import MODEL_FILE, STATISTICS_FILE
from smc_gym.io import atomic_write, atomic_write_text
from smc_gym.safe_checkpoint import write_statistics

from .envs import EVAL_SEED

EVALUATION_KEYS = ("timesteps", "results", "ep_lengths")
BEST_INFO = "info.yaml"


def save_model(model: Any, vec_normalize: Any, out: Path) -> None:
    """Save ``model.zip`` and (if normalising) ``vecnormalize.npz`` into ``out``, atomically.

    The statistics are saved as arrays (:func:`smc_gym.safe_checkpoint.write_statistics`), not
    as SB3's pickle, so the folder loads without ``trust=True``.

    Off-policy models are saved without their replay buffer (SB3 keeps it out of
    ``model.zip``; ``save_replay_buffer`` is never called), so a checkpoint stays small.
    """
    buf = io.BytesIO()
    model.save(buf)
    atomic_write(out / MODEL_FILE, lambda f: f.write(buf.getvalue()), binary=True)
    if vec_normalize is not None:
        write_statistics(out / STATISTICS_FILE, vec_normalize)


def read_evaluations(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of an ``evaluations.npz`` (``None`` if there is none)."""
    if not path.is_file():
        return None
    with np.load(path) as f:
        return {k: f[k] for k in EVALUATION_KEYS}


class SeededEvaluation(BaseCallback):
    """Evaluate every ``freq`` total steps on the same seeded episodes; keep the best model.

    Args:
        eval_env: the evaluation VecEnv (``envs.make_eval_env``, under ``VecNormalize``
            with ``training=False`` when the training env normalises).
        n_episodes: episodes per evaluation (one per eval env).
        freq: total training steps between evaluations.
        log_file: where ``evaluations.npz`` is written.
        best_dir: where the best model so far goes (``model.zip``, ``vecnormalize.npz``, ``info.yaml``).
        previous: the ``evaluations.npz`` arrays of the segments before a resume, or ``None``.
    """

    def __init__(self, eval_env: Any, n_episodes: int, freq: int, log_file: Path, best_dir: Path,
                 previous: dict[str, np.ndarray] | None = None) -> None:
        super().__init__(verbose=0)
        if freq < 1:
            raise ValueError(f"freq must be >= 1, got {freq}")
        self.eval_env, self.n_episodes, self.freq = eval_env, int(n_episodes), int(freq)
        self.log_file, self.best_dir = log_file, best_dir
        self.timesteps: list[int] = []
        self.results: list[list[float]] = []
        self.lengths: list[list[int]] = []
        self.best_mean = -np.inf
        self.best_this_segment = False
        if previous is not None:
            self.timesteps = [int(t) for t in previous["timesteps"]]
            self.results = [list(map(float, r)) for r in previous["results"]]
            self.lengths = [list(map(int, r)) for r in previous["ep_lengths"]]
            if self.results:
                self.best_mean = float(np.max(np.mean(self.results, axis=1)))

    def _init_callback(self) -> None:
        # The next multiple of freq after the steps already done (0 for a fresh run).
        self.next_eval = (self.model.num_timesteps // self.freq + 1) * self.freq

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.evaluate()
            self.next_eval = (self.num_timesteps // self.freq + 1) * self.freq
        return True

    def evaluate(self) -> float:
        """One evaluation now: record it, write ``evaluations.npz``, save a new best. Returns the mean."""
        if self.model.get_vec_normalize_env() is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        self.eval_env.seed(EVAL_SEED)
        returns, lengths = evaluate_policy(self.model, self.eval_env, n_eval_episodes=self.n_episodes,
                                           deterministic=True, return_episode_rewards=True)
        self.timesteps.append(int(self.num_timesteps))
        self.results.append([float(r) for r in returns])
        self.lengths.append([int(n) for n in lengths])
        arrays = {"timesteps": np.asarray(self.timesteps), "results": np.asarray(self.results),
                  "ep_lengths": np.asarray(self.lengths)}
        atomic_write(self.log_file, lambda f: np.savez(f, **arrays), binary=True)
        mean = float(np.mean(returns))
        self.logger.record("eval/mean_reward", mean)
        if mean > self.best_mean:
            self.best_mean, self.best_this_segment = mean, True
            save_model(self.model, self.model.get_vec_normalize_env(), self.best_dir)
            atomic_write_text(self.best_dir / BEST_INFO, yaml.safe_dump(
                {"num_timesteps": int(self.num_timesteps), "mean_eval_return": mean}))
        return mean
