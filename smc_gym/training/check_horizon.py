"""How often a trained agent reaches the horizon on held-out seeds (nominal env).

Usage::

    python train/check_horizon.py smc_gym/pretrained/sac/square/seed0            # seeds 1000..1049
    python train/check_horizon.py models/ppo/track/seed1 --base-seed 2000 --episodes 200
    python train/check_horizon.py FOLDER --write     # also writes FOLDER/horizon_check.yaml

Loads the folder with :func:`smc_gym.checkpoints.load` (any algorithm)
and plays ``--episodes`` episodes of its task in lockstep (episode ``i`` on
its own env reset with seed ``base_seed + i``; the default env, i.e. the
nominal scenario: sine disturbance ``0.4 sin t``, nominal plant, whatever the
training envs were), one batched ``predict`` per step, and prints how many
reached the horizon and how the others failed. A shipped checkpoint must
reach it on at least :data:`REQUIRED_FRACTION` of seeds 1000..1049. A quick
self-check; the project's metrics come from ``baselines/evaluate.py``.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym.checkpoints import MODEL_FILE, TRUST_HELP, CheckpointError
from smc_gym.commands.common import entry_point

# A shipped checkpoint reaches the horizon on at least this fraction of the held-out seeds.
REQUIRED_FRACTION = 0.95
RESULT_FILE = "horizon_check.yaml"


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


def check_folder(folder: Path, base_seed: int = 1000, episodes: int = 50, trust: bool = False) -> dict[str, Any]:
    """Play the held-out episodes with the folder's model (:func:`smc_gym.checkpoints.load` with
    ``trust``); the result as a dict (``horizon_check.yaml``)."""
    import yaml

    from smc_gym.checkpoints import load

    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    seeds = list(range(base_seed, base_seed + episodes))
    ok, failures, returns = lockstep_rollouts(load(folder, trust=trust), cfg["env_id"], seeds)
    reached = int(ok.sum())
    return {"env_id": cfg["env_id"], "seeds": f"{seeds[0]}..{seeds[-1]}", "episodes": len(seeds),
            "reached_horizon": reached, "fraction": reached / len(seeds),
            "required_fraction": REQUIRED_FRACTION, "passed": reached >= REQUIRED_FRACTION * len(seeds),
            "mean_return": float(returns.mean()),
            "failures": {str(k): int(v) for k, v in Counter(f for f in failures if f is not None).items()}}


@entry_point("check_horizon.py")
def main(argv: list[str] | None, prog: str) -> int:
    """Command line; exit 2 with one line on a missing model, bad counts, or a checkpoint that is
    damaged or refused without ``--trust-checkpoints``."""
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    p.add_argument("folder", type=Path, help=f"checkpoint folder (holding {MODEL_FILE} and config.yaml)")
    p.add_argument("--base-seed", type=int, default=1000)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--write", action="store_true", help=f"write the result to FOLDER/{RESULT_FILE}")
    p.add_argument("--trust-checkpoints", action="store_true", help=TRUST_HELP)
    args = p.parse_args(argv)
    if not (args.folder / MODEL_FILE).is_file() or not (args.folder / "config.yaml").is_file():
        print(f"{prog}: error: {args.folder} lacks {MODEL_FILE} or config.yaml", file=sys.stderr)
        return 2
    if args.episodes < 1 or args.base_seed < 0:
        print(f"{prog}: error: --episodes must be >= 1 and --base-seed >= 0, got {args.episodes} "
              f"and {args.base_seed}", file=sys.stderr)
        return 2
    try:
        result = check_folder(args.folder, args.base_seed, args.episodes, args.trust_checkpoints)
    except CheckpointError as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return 2
    print(f"{result['env_id']}: horizon reached on {result['reached_horizon']}/{result['episodes']} seeds "
          f"{result['seeds']} ({100 * result['fraction']:.0f} %), mean return {result['mean_return']:.1f}; "
          f"failures {result['failures']}")
    if args.write:
        import yaml

        from smc_gym.io import atomic_write_text

        atomic_write_text(args.folder / RESULT_FILE, "# python train/check_horizon.py on held-out seeds "
                          "(nominal env).\n" + yaml.safe_dump(result, sort_keys=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
