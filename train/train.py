"""``python train/train.py --algo ppo|sac|ppo-dr --task T --seed K``: train an SB3 agent.

Runs :mod:`smc_gym.training.train` (also ``smc-gym train``), so the documented command keeps working.
"""

import sys

from smc_gym.training.train import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
