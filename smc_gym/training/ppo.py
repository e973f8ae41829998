"""``python train/ppo.py ...`` = ``python train/train.py --algo ppo ...`` (kept for the old commands).

The shipped PPO seed-0 checkpoints were made with ``python train/ppo.py --task <task> --seed 0``;
see :mod:`train.train` for the options and the output folder.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:
    # Started as `python train/ppo.py`: sys.path[0] is train/, where `train` is train/train.py, not the package.
    sys.path[0] = str(Path(__file__).resolve().parent.parent)

from train.train import main as _main  # noqa: E402
from train.train import train as _train  # noqa: E402


def train(argv: list[str] | None = None, extra_callbacks: list | None = None) -> int:
    """:func:`train.train.train` with ``--algo ppo`` as the default."""
    return _train(argv, extra_callbacks=extra_callbacks, script="train/ppo.py", default_algo="ppo")


def main(argv: list[str] | None = None) -> int:
    """:func:`train.train.main` with ``--algo ppo`` as the default."""
    return _main(argv, script="train/ppo.py", default_algo="ppo")


if __name__ == "__main__":
    sys.exit(main())
