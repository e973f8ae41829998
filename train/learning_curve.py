"""``python train/learning_curve.py``: learning-curve figures with the baselines on the same episodes.

Runs :mod:`smc_gym.training.learning_curve` (also ``smc-gym learning-curve``), so the documented command keeps working.
"""

import sys

from smc_gym.training.learning_curve import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
