"""``python train/convert_safe.py [FOLDER ...]``: convert checkpoint folders to the safe form.

Runs :mod:`smc_gym.training.convert_safe` (also ``python -m smc_gym.training.convert_safe``), which
says what the conversion writes and why it unpickles (only folders you trust).
"""

import sys

from smc_gym.training.convert_safe import main

if __name__ == "__main__":
    sys.exit(main())
