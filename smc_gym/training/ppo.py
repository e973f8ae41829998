"""``python train/ppo.py ...`` = ``python train/train.py --algo ppo ...`` (kept for the old commands).

The shipped PPO seed-0 checkpoints were made with ``python train/ppo.py --task <task> --seed 0``;
see :mod:`smc_gym.training.train` for the options and the output folder.
"""

from __future__ import annotations

import sys

from smc_gym.training.train import main as _main
from smc_gym.training.train import train as _train


def train(argv: list[str] | None = None, extra_callbacks: list | None = None) -> int:
    """:func:`smc_gym.training.train.train` with ``--algo ppo`` as the default."""
    return _train(argv, extra_callbacks=extra_callbacks, script="train/ppo.py", default_algo="ppo")


def main(argv: list[str] | None = None) -> int:
    """:func:`smc_gym.training.train.main` with ``--algo ppo`` as the default."""
    return _main(argv, script="train/ppo.py", default_algo="ppo")


if __name__ == "__main__":
    sys.exit(main())
