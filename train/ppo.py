"""``python train/ppo.py ...`` = ``python train/train.py --algo ppo ...`` (kept for the old commands).

Runs :mod:`smc_gym.training.ppo` (also ``smc-gym train --algo ppo``), so the documented command keeps working.
"""

import sys

from smc_gym.training.ppo import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
