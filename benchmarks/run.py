"""``python benchmarks/run.py``: throughput ratios against peers measured in the same run.

Runs :mod:`smc_gym.commands.benchmark` (also ``smc-gym benchmark``), so the documented command keeps working.
"""

import sys

from smc_gym.commands.benchmark import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
