"""``python train/check_horizon.py FOLDER``: held-out horizon check of a checkpoint folder.

Runs :mod:`smc_gym.training.check_horizon` (also ``smc-gym check-horizon``), so the documented command keeps working.
"""

import sys

from smc_gym.training.check_horizon import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
