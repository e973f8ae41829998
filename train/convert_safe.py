"""Convert checkpoint folders to the safe form: statistics as data, checksums in model.yaml.

Usage::

    python train/convert_safe.py                      # the shipped folders, smc_gym/pretrained/*/*/seed*/
    python train/convert_safe.py FOLDER [FOLDER ...]  # your own folders (you trust them: see below)
    python train/convert_safe.py --reference tests/data/shipped_actions.npz   # before converting: the reference

A folder's ``vecnormalize.pkl`` (a pickled ``VecNormalize``) is unpickled here, once, and
written as ``vecnormalize.npz`` (:func:`smc_gym.safe_checkpoint.write_statistics`); the
``.pkl`` is then removed (``--keep-pkl`` keeps it). ``model.zip`` is left as it is: the safe
loader reads its ``data`` JSON and ``policy.pth`` only. ``model.yaml`` gets the sha256 of the
files loading reads. Unpickling runs whatever the pickle says, so convert only folders you
trust; the converted folder then loads without ``trust=True``.

``--reference PATH`` writes, before any conversion, the actions Stable-Baselines3's own load
gives on a fixed set of observations for every shipped folder (``cls.load(model.zip)``, the
unpickled ``VecNormalize``'s ``normalize_obs``, ``predict(deterministic=True)``, clipped to
[-1, 1] as the env does): ``tests/test_safe_checkpoint.py`` checks the converted folders give
these bits. It needs the ``.pkl`` files, so it runs on a checkout from before the conversion.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from smc_gym.training.convert_safe import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
