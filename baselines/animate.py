"""``python baselines/animate.py``: side-by-side GIF of controllers on one episode.

Runs :mod:`smc_gym.commands.animate` (also ``smc-gym animate``), so the documented command keeps working.
"""

import sys

from smc_gym.commands.animate import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
