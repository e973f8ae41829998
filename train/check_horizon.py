"""How often a trained PPO reaches the horizon on held-out seeds (nominal env).

Usage::

    python train/check_horizon.py models/stabilise                 # seeds 1000..1049
    python train/check_horizon.py models/square --base-seed 1000 --episodes 50

Plays ``--episodes`` episodes of the folder's task in lockstep (episode ``i``
on its own env reset with seed ``base_seed + i``; the default env, i.e. the
nominal scenario: sine disturbance ``0.4 sin t``, nominal plant), one batched
``predict`` per step, and prints how many reached the horizon and how the
others failed. A quick self-check; the project's metrics come from
``baselines/evaluate.py``.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np


def lockstep_rollouts(policy: Any, env_id: str, seeds: list[int], env_kwargs: dict[str, Any] | None = None
                      ) -> tuple[np.ndarray, list[str | None], np.ndarray]:
    """Run one episode per seed, all envs stepped together with one ``policy.predict`` per step
    (the evaluation harness's :func:`~smc_gym.evaluation.rollout` on a ``SyncVectorEnv`` of them).

    Args:
        policy: SB3 ``predict`` contract on raw observations.
        env_id: registered env id.
        seeds: reset seed of each episode.
        env_kwargs: ``gym.make`` keyword arguments.

    Returns:
        ``(truncated, failures, returns)``: whether each episode reached the
        horizon, its ``info["failure"]`` (``None`` if it did), its return.
    """
    import gymnasium as gym

    import smc_gym  # noqa: F401  (registers the envs)
    from smc_gym.evaluation import rollout

    envs = [gym.make(env_id, **(env_kwargs or {})).unwrapped for _ in seeds]
    r = rollout(policy, envs, seeds, record_diagnostics=False)
    failures = [name or None for name in r.failure.tolist()]
    return ~r.terminated, failures, np.nansum(r.reward, axis=1)


def main(argv: list[str] | None = None) -> int:
    """Command line; exit 2 with one line on a missing model."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("folder", type=Path, help="training output folder (models/<task>)")
    p.add_argument("--base-seed", type=int, default=1000)
    p.add_argument("--episodes", type=int, default=50)
    args = p.parse_args(argv)
    if not (args.folder / "model.zip").is_file() or not (args.folder / "config.yaml").is_file():
        print(f"check_horizon.py: error: {args.folder} lacks model.zip or config.yaml", file=sys.stderr)
        return 2
    import yaml

    from smc_gym.controllers.ppo import load_ppo

    cfg = yaml.safe_load((args.folder / "config.yaml").read_text())
    seeds = list(range(args.base_seed, args.base_seed + args.episodes))
    ok, failures, returns = lockstep_rollouts(load_ppo(args.folder), cfg["env_id"], seeds)
    print(f"{cfg['env_id']}: horizon reached on {int(ok.sum())}/{len(seeds)} seeds "
          f"{seeds[0]}..{seeds[-1]} ({100 * ok.mean():.0f} %), mean return {returns.mean():.1f}; "
          f"failures {dict(Counter(f for f in failures if f is not None))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
