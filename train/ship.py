"""``python train/ship.py``: the queue that trains the shipped checkpoints.

Runs :mod:`smc_gym.training.ship` (also ``smc-gym ship``), so the documented command keeps working.
"""

import sys

from smc_gym.training.ship import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
