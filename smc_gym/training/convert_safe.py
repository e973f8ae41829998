"""Convert checkpoint folders to the safe form: statistics as data, checksums in ``model.yaml``.

Usage (``python -m smc_gym.training.convert_safe`` where the package is installed)::

    python train/convert_safe.py                      # the shipped folders, smc_gym/pretrained/*/*/seed*/
    python train/convert_safe.py FOLDER [FOLDER ...]  # your own folders (you trust them: see below)
    python train/convert_safe.py --reference tests/data/shipped_actions.npz   # the reference, before converting

A folder's ``vecnormalize.pkl`` (a pickled ``VecNormalize``) is unpickled here, once, and
written as ``vecnormalize.npz`` (:func:`smc_gym.safe_checkpoint.write_statistics`); the
``.pkl`` is then removed (``--keep-pkl`` keeps it). ``model.zip`` stays as it is: the safe
loader reads its ``data`` JSON and ``policy.pth`` only. ``model.yaml`` gets the sha256 of the
files loading reads. Unpickling runs whatever the pickle says, so convert only folders you
trust; the converted folder then loads without ``trust=True``. Each converted folder is
loaded both ways (SB3's own load with the unpickled statistics, and the safe load) and
must give the same actions bit for bit on :func:`reference_observations`.

``--reference PATH`` writes, before any conversion, the actions of Stable-Baselines3's own
load for every shipped folder on :func:`reference_observations`
(:func:`sb3_actions`: ``cls.load(model.zip)``, the unpickled ``VecNormalize``'s
``normalize_obs``, ``predict(deterministic=True)``, clipped to [-1, 1]).
``tests/test_safe_checkpoint.py`` checks that the converted folders give these bits. It
needs the ``.pkl`` files, so it ran on the checkout before the conversion.

Exit status 2 with one line on a folder that is not a checkpoint or whose actions differ.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path
from typing import Any

import numpy as np

from smc_gym.extras import require

with require("rl", "converting checkpoints"):
    import yaml

from smc_gym import checkpoints, safe_checkpoint
from smc_gym.io import atomic_write, atomic_write_text

PROG = "convert_safe.py"
# The files of a folder whose checksums model.yaml records: what loading reads.
CHECKED_FILES = (checkpoints.MODEL_FILE, safe_checkpoint.STATISTICS_FILE)
_CHECKSUM_COMMENT = "# sha256 of the files loading reads, checked at every load (smc_gym.checkpoints.load)."


def reference_observations() -> np.ndarray:
    """The observations the actions are compared on, float32 ``(320, 4)``: near the upright
    reference, and wide ones that saturate the action clip and SAC's tanh."""
    rng = np.random.default_rng(2024)
    near = rng.normal(scale=(0.05, 0.2, 0.2, 0.2), size=(64, 4))
    wide = rng.normal(scale=(1.0, 5.0, 5.0, 5.0), size=(256, 4))
    return np.concatenate([near, wide]).astype(np.float32)


def shipped_folders() -> list[Path]:
    """Every shipped checkpoint folder, sorted."""
    return sorted(p.parent for p in checkpoints.SHIPPED_ROOT.glob(f"*/*/seed*/{checkpoints.MODEL_FILE}"))


def sb3_actions(folder: Path, obs: np.ndarray) -> np.ndarray:
    """The actions of Stable-Baselines3's own load of ``folder`` (it unpickles: trusted folders only)."""
    import stable_baselines3

    info = checkpoints.read_model_info(folder)
    model = getattr(stable_baselines3, str(info["sb3_class"])).load(folder / checkpoints.MODEL_FILE, device="cpu")
    pkl = folder / checkpoints.VECNORMALIZE_FILE
    npz = folder / safe_checkpoint.STATISTICS_FILE
    if pkl.is_file():
        with pkl.open("rb") as f:
            obs = pickle.load(f).normalize_obs(obs)
    elif npz.is_file():  # a converted folder: VecNormalize.normalize_obs's formula on the statistics as data
        s = safe_checkpoint.read_statistics(npz)
        obs = np.clip((obs - s.mean) / np.sqrt(s.var + s.epsilon), -s.clip_obs, s.clip_obs).astype(np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    return np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)


def write_reference(path: Path) -> None:
    """``path``: the observations and, per shipped folder (``<algo>/<task>/seed<k>``), SB3's actions."""
    obs = reference_observations()
    arrays: dict[str, Any] = {"observations": obs}
    for folder in shipped_folders():
        arrays[folder.relative_to(checkpoints.SHIPPED_ROOT).as_posix()] = sb3_actions(folder, obs)
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays), binary=True)
    print(f"{path}: the actions of SB3's own load of {len(arrays) - 1} shipped folders on {len(obs)} observations")


def record_checksums(folder: Path) -> None:
    """Put the sha256 of :data:`CHECKED_FILES` into ``folder/model.yaml``, keeping its text and comments."""
    path = folder / checkpoints.MODEL_INFO_FILE
    text = path.read_text() if path.is_file() else ""
    kept = text.split(_CHECKSUM_COMMENT)[0].rstrip("\n")
    info = yaml.safe_load(kept) if kept.strip() else {}
    if isinstance(info, dict) and safe_checkpoint.CHECKSUMS_KEY in info:
        raise ValueError(f"{path}: its {safe_checkpoint.CHECKSUMS_KEY} is not the block this script writes")
    block = yaml.safe_dump({safe_checkpoint.CHECKSUMS_KEY: safe_checkpoint.checksums(folder, CHECKED_FILES)},
                           sort_keys=False)
    atomic_write_text(path, (kept + "\n" if kept else "") + _CHECKSUM_COMMENT + "\n" + block)


def convert(folder: Path, keep_pkl: bool = False) -> str:
    """Convert one folder (see the module's docstring); returns what was done, one line."""
    if not (folder / checkpoints.MODEL_FILE).is_file():
        raise ValueError(f"{folder} is not a checkpoint folder: it holds no {checkpoints.MODEL_FILE}")
    obs = reference_observations()
    pkl = folder / checkpoints.VECNORMALIZE_FILE
    trusted = sb3_actions(folder, obs) if (folder / checkpoints.MODEL_INFO_FILE).is_file() else None
    if pkl.is_file():
        with pkl.open("rb") as f:
            safe_checkpoint.write_statistics(folder / safe_checkpoint.STATISTICS_FILE, pickle.load(f))
    record_checksums(folder)
    safe = checkpoints.load(folder).predict(obs)[0]
    if trusted is not None and not np.array_equal(safe, trusted):
        raise ValueError(f"{folder}: the safe load's actions differ from SB3's own load's; the .pkl is kept")
    if pkl.is_file() and not keep_pkl:
        pkl.unlink()
    statistics = "statistics to vecnormalize.npz, " if (folder / safe_checkpoint.STATISTICS_FILE).is_file() else ""
    same = "the same actions as SB3's own load" if trusted is not None else "loaded safely"
    return f"{folder}: {statistics}checksums in model.yaml; {same}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description="Convert checkpoint folders to the safe form "
                                     "(vecnormalize.npz, checksums in model.yaml). Unpickles vecnormalize.pkl: "
                                     "convert only folders you trust.")
    parser.add_argument("folders", nargs="*", type=Path, help="checkpoint folders (default: the shipped ones)")
    parser.add_argument("--keep-pkl", action="store_true", help="keep vecnormalize.pkl beside vecnormalize.npz")
    parser.add_argument("--reference", type=Path, default=None,
                        help="write SB3's actions of the shipped folders to this .npz and convert nothing")
    args = parser.parse_args(argv)
    try:
        if args.reference is not None:
            write_reference(args.reference)
            return 0
        for folder in args.folders or shipped_folders():
            print(convert(folder, args.keep_pkl))
    except (ValueError, OSError) as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
