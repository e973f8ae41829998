"""``python baselines/report.py``: one self-contained HTML report of the evaluation, the robustness study
and an animation.

Runs :mod:`smc_gym.commands.report` (also ``smc-gym report``).
"""

import sys

from smc_gym.commands.report import main

if __name__ == "__main__":  # the local runner's worker processes re-import this file
    sys.exit(main())
