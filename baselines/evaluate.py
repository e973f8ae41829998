"""``python baselines/evaluate.py``: the baseline evaluation (every controller, task and scenario).

Runs :mod:`smc_gym.commands.evaluate` (also ``smc-gym evaluate``), so the documented command keeps working.
"""

import sys

from smc_gym.commands.evaluate import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
