"""``python train/rlzoo.py``: RL Zoo hyperparameter files generated from the configs.

Runs :mod:`smc_gym.training.rlzoo` (also ``smc-gym rlzoo``), so the documented command keeps working.
"""

import sys

from smc_gym.training.rlzoo import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
