"""``python baselines/robustness.py``: the robustness sweeps.

Runs :mod:`smc_gym.commands.robustness` (also ``smc-gym robustness``), so the documented command keeps working.
"""

import sys

from smc_gym.commands.robustness import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
