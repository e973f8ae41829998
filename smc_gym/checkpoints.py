"""Trained agents on disk: where they are (:func:`find`), what they are called
(:func:`user_label`, :attr:`Checkpoint.name`) and how they load (:func:`load`).

This is the one module that knows how a checkpoint is laid out; every command
(the evaluation, the robustness study, the animation, the training tools)
finds and loads trained agents through it.

**A checkpoint folder** holds :data:`MODEL_FILE` (``model.zip``, the SB3
model), :data:`STATISTICS_FILE` (``vecnormalize.npz``, the observation
normalisation as arrays, when the agent was trained with it) and
:data:`MODEL_INFO_FILE` (``model.yaml``, what the folder holds; ``train/train.py``
writes it, the loader reads its ``algo``, ``sb3_class``, ``env_id`` and
``sha256``, the checksums of the files it reads). A folder without those keys
(a model saved by hand, an RL Zoo run) is read by the policy class recorded in
the zip. A folder may hold :data:`VECNORMALIZE_FILE` (``vecnormalize.pkl``, a
pickled ``VecNormalize``, what SB3 and RL Zoo save) instead of the ``.npz``:
it loads only with ``trust=True`` (``python train/convert_safe.py FOLDER``
converts it once). :func:`load` also takes the ``.zip`` itself: then the
statistics are looked for beside it and where RL Zoo puts them
(``<run>/<env_id>/`` for ``<run>/<env_id>.zip``).

**Where checkpoints are** (:func:`seed_folder`): ``<root>/<name>/<task>/seed<k>/``,
``k`` the training seed (digits, read as an integer), for

* the checkpoints shipped in the package (package data, :data:`SHIPPED_ROOT`
  = ``smc_gym/pretrained/``; ``<name>`` one of :data:`SHIPPED_ALGORITHMS`);
* a user's folder: ``models/`` of the current folder (:data:`USER_MODELS`,
  where ``train/train.py`` writes by default), or the folder of a command's
  ``--models``; ``<name>`` any folder name (``ppo``, ``myppo``, ...) without
  :data:`SOURCE_MARK`.

A ``seed<k>`` folder without ``model.zip`` is not a checkpoint; :func:`unused`
lists it, and everything else under a user's folder that is not in the layout,
for the commands' warnings.

**Labels never lie.** A shipped checkpoint is labelled by its algorithm
(``ppo``); a user's by its folder's name and the user's folder it came from,
``<name>@<folder>`` (:func:`user_label`: ``ppo@models``, ``myppo@/data/agents``),
so a user's checkpoint never takes a shipped label, whatever its folder is
called. :func:`find` keys its result by these labels, the shipped ones first
(in :data:`ALGORITHMS` order), then the user's by name. The evaluation names an
algorithm's pooled row by the label and each training seed's row with the seed
before the mark (``ppo/seed1``, ``ppo/seed1@models``,
:func:`smc_gym.tables.seed_label`); the robustness study names each checkpoint
``<name>-seed<k>`` with the same mark (:attr:`Checkpoint.name`: ``ppo-seed1``,
``ppo-seed1@models``), in :func:`search_order`. A command given a bare name
that only a user's folder has (``--policies myppo``) takes that folder's
(:func:`resolve_label`); a bare shipped name is always the shipped checkpoint.

**Loading** (:func:`load`) runs no code from the folder
(:mod:`smc_gym.safe_checkpoint`): the network is rebuilt from the plain fields
of ``model.zip``'s ``data`` JSON (its ``:serialized:`` pickles are never
unpickled) and its ``policy.pth`` loaded with ``torch.load(weights_only=True)``;
the statistics come from the ``.npz``; the files ``model.yaml`` lists under
``sha256`` are checked first (a damaged file: :class:`CheckpointError`, one
line naming it). What only unpickling reads (a ``vecnormalize.pkl``, a custom
policy class, a ``policy_kwargs`` object) raises
:class:`UntrustedCheckpointError`, naming the file and the opt-in, unless
``trust=True`` (the commands' ``--trust-checkpoints``); even then, only what
the safe path cannot read is unpickled. Loading is cached: a folder whose
files (their size and modification time) have not changed since it was
loaded returns the same policy object, without reading the files again. A
loaded MLP policy is stateless (its ``predict`` reads the weights only), so
sharing it changes no number.

This module imports only the standard library and numpy at import time;
PyYAML loads when a ``model.yaml`` is read (with YAML's safe loader), torch
and Stable-Baselines3 when a checkpoint loads.
"""

from __future__ import annotations

import functools
import os
import pickle
import zipfile
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np

from .config import OBSERVED_COLUMNS
from .controllers.trained import TrainedPolicy
from .extras import require
from .safe_checkpoint import (
    STATISTICS_FILE,
    CheckpointError,
    Statistics,
    UntrustedCheckpointError,
    build_policy,
    damaged,
    policy_spec,
    read_statistics,
    read_zip_data,
    refusal,
    verify_checksums,
)
from .tasks import TASKS
from .validation import did_you_mean

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
"""SB3's pickled ``VecNormalize``: read only by a trusted load (``trust=True``)."""
MODEL_INFO_FILE = "model.yaml"

SHIPPED_ALGORITHMS: dict[str, str] = {"ppo": "PPO", "sac": "SAC", "ppo-dr": "PPO", "ppo-pos": "PPO",
                                      "ppo-rarl": "PPO"}
"""The algorithms shipped in the package -> their Stable-Baselines3 class."""
ALGORITHMS: tuple[str, ...] = tuple(SHIPPED_ALGORITHMS)
"""The trained algorithms of the evaluation, in its table order."""
SHIPPED_ROOT = Path(str(files("smc_gym").joinpath("pretrained")))
"""The package's checkpoints: ``SHIPPED_ROOT/<algo>/<task>/seed<k>/``."""
USER_MODELS = Path("models")
"""The user's checkpoints by default (relative to the current folder): what ``train/train.py`` writes."""
SOURCE_MARK = "@"
"""Between a user's checkpoint's name and the folder it came from in its label (``ppo@models``)."""
TRUST_HELP = ("load checkpoints that only unpickling reads (a vecnormalize.pkl, a custom policy class): unpickling "
              "runs code from the files, so only for folders you trust")
"""The help of the commands' ``--trust-checkpoints`` (:func:`load`'s ``trust=True``)."""
LAYOUT = f"<models>/<algo>/<task>/seed<k>/{MODEL_FILE}"

SB3_CONTRIB_CLASSES = ("RecurrentPPO", "TQC", "TRPO", "ARS", "QRDQN", "CrossQ", "MaskablePPO")
"""The sb3-contrib algorithms (a package of its own): their classes are ``sb3_contrib.<name>``."""
SB3_CLASSES = ("PPO", "SAC", "TD3", "A2C", "DDPG", "DQN", *SB3_CONTRIB_CLASSES)
"""Every algorithm a checkpoint may be of (``model.yaml``'s ``sb3_class``, a policy spec's ``<algo>:``)."""
# The module of the policy class SB3 records in model.zip -> the algorithm's class
# (for folders without model.yaml's sb3_class).
_POLICY_MODULES: dict[str, str] = {"stable_baselines3.common.policies": "PPO",
                                   "stable_baselines3.sac.policies": "SAC",
                                   "stable_baselines3.td3.policies": "TD3",
                                   "stable_baselines3.dqn.policies": "DQN",
                                   "sb3_contrib.common.recurrent.policies": "RecurrentPPO",
                                   "sb3_contrib.tqc.policies": "TQC", "sb3_contrib.qrdqn.policies": "QRDQN",
                                   "sb3_contrib.ars.policies": "ARS", "sb3_contrib.crossq.policies": "CrossQ",
                                   "sb3_contrib.common.maskable.policies": "MaskablePPO"}
# (TRPO records SB3's ActorCriticPolicy, as PPO and A2C do: a policy spec's trpo:<folder> names it.)
# Room for every shipped checkpoint (27) and a user's.
_CACHE_SIZE = 64


def folder_text(root: str | os.PathLike[str]) -> str:
    """A user's folder as its labels show it: the path as given, normalised (``./models/`` -> ``models``)."""
    return os.path.normpath(os.fspath(root))


def user_label(name: str, root: str | os.PathLike[str]) -> str:
    """The label of a user's checkpoints ``<root>/<name>/...``: ``<name>@<root>`` (``ppo@models``)."""
    return f"{name}{SOURCE_MARK}{folder_text(root)}"


def split_label(label: str) -> tuple[str, str | None]:
    """``(name, the user's folder)`` of a label; the folder is ``None`` for a shipped or baseline label."""
    name, mark, root = label.partition(SOURCE_MARK)
    return (name, root) if mark else (label, None)


@dataclass(frozen=True)
class Checkpoint:
    """One checkpoint folder that :func:`find` found.

    Attributes:
        algo: its name (its folder's name: ``"ppo"``, ``"sac"``, ``"ppo-dr"``, a user's ``"myppo"``).
        seed: the training seed (the ``k`` of ``seed<k>/``).
        folder: the checkpoint folder.
        shipped: whether it is the package's (else the user's folder's).
        root: the folder searched (``SHIPPED_ROOT`` or the user's, as given); ``None``: the
            package's when shipped, else the folder three levels above ``folder``.
    """

    algo: str
    seed: int
    folder: Path
    shipped: bool
    root: Path | None = None

    @property
    def label(self) -> str:
        """Its algorithm's label: ``ppo`` shipped, ``ppo@models`` the user's (:func:`user_label`)."""
        if self.shipped:
            return self.algo
        return user_label(self.algo, self.root if self.root is not None else self.folder.parent.parent.parent)

    @property
    def name(self) -> str:
        """``<algo>-seed<k>`` and, for a user's, ``@<folder>``: the robustness study's label."""
        name, root = split_label(self.label)
        return f"{name}-seed{self.seed}" + ("" if root is None else f"{SOURCE_MARK}{root}")


def seed_folder(root: str | os.PathLike[str], algo: str, task: str, seed: int) -> Path:
    """``root/<algo>/<task>/seed<k>``: where a checkpoint of ``algo`` on ``task`` with training seed ``seed`` is."""
    return Path(root) / algo / task / f"seed{int(seed)}"


def _is_seed_name(name: str) -> bool:
    return name.startswith("seed") and name[4:].isdigit()


def _seeds_under(root: Path, algorithms: Collection[str] | None, task: str, shipped: bool
                 ) -> dict[str, dict[int, Checkpoint]]:
    """The checkpoints of ``task`` under ``root`` (``<name>/<task>/seed<k>/`` holding ``model.zip``), by label."""
    if not root.is_dir():
        return {}
    found: dict[str, dict[int, Checkpoint]] = {}
    for algo_dir in sorted(p for p in root.iterdir() if p.is_dir() and SOURCE_MARK not in p.name):
        if algorithms is not None and algo_dir.name not in algorithms:
            continue
        task_dir = algo_dir / task
        seeds = {int(d.name[4:]): d for d in (task_dir.iterdir() if task_dir.is_dir() else ())
                 if _is_seed_name(d.name) and (d / MODEL_FILE).is_file()}
        for k in sorted(seeds):
            checkpoint = Checkpoint(algo_dir.name, k, seeds[k], shipped, root)
            found.setdefault(checkpoint.label, {})[k] = checkpoint
    return found


def find(task: str, models: str | os.PathLike[str] | None = None, *, shipped: bool = True,
         algorithms: Collection[str] | None = None) -> dict[str, dict[int, Checkpoint]]:
    """Every checkpoint of ``task``: label -> training seed -> :class:`Checkpoint`.

    The shipped checkpoints keep their algorithm's label (``ppo``); a user's are labelled
    ``<name>@<models>`` (:func:`user_label`), beside the shipped ones: a user's ``ppo`` never
    replaces or takes the label of the shipped ``ppo``.

    Args:
        task: a task name.
        models: the user's folder of ``<name>/<task>/seed<k>/`` checkpoints (``None``: none;
            a folder that does not exist has none).
        shipped: also the checkpoints shipped in the package.
        algorithms: the names (folder names) taken, in either place; ``None``: every one.

    Returns:
        The shipped labels in :data:`ALGORITHMS` order, then the user's by name; seeds increasing.

    Raises:
        ValueError: an unknown task.
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}{did_you_mean(task, TASKS)}")
    found: dict[str, dict[int, Checkpoint]] = {}
    if shipped:
        allowed = [a for a in SHIPPED_ALGORITHMS if algorithms is None or a in algorithms]
        seeds = _seeds_under(SHIPPED_ROOT, allowed, task, True)
        found.update((a, seeds[a]) for a in ALGORITHMS if a in seeds)
    if models is not None:
        found.update(_seeds_under(Path(models), algorithms, task, False))
    return found


@dataclass(frozen=True)
class Unused:
    """Something under a user's folder that is no checkpoint of the layout: its path and why."""

    path: Path
    reason: str

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"


def unused(models: str | os.PathLike[str]) -> list[Unused]:
    """What :func:`find` passes over under a user's folder ``models``, with the reason: a
    ``seed<k>`` folder without ``model.zip``, a folder that is not ``seed<k>`` where the seeds
    are, a task folder that names no task, a name with :data:`SOURCE_MARK`, a file where a
    folder belongs. Hidden entries (``.name``) are left alone. ``[]`` for a folder that does not exist."""
    root = Path(models)
    if not root.is_dir():
        return []
    out: list[Unused] = []
    for algo_dir in _entries(root):
        if not algo_dir.is_dir():
            out.append(Unused(algo_dir, f"not a folder of the layout {LAYOUT}"))
        elif SOURCE_MARK in algo_dir.name:
            out.append(Unused(algo_dir, f"a checkpoint name must not contain {SOURCE_MARK!r} (it marks the "
                                        "folder in a label)"))
        else:
            out.extend(_unused_tasks(algo_dir))
    return out


def _entries(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if not p.name.startswith("."))


def _unused_tasks(algo_dir: Path) -> list[Unused]:
    out: list[Unused] = []
    for task_dir in _entries(algo_dir):
        if not task_dir.is_dir() or task_dir.name not in TASKS:
            out.append(Unused(task_dir, f"not a task folder (tasks: {', '.join(TASKS)}; layout {LAYOUT})"
                                        f"{did_you_mean(task_dir.name, TASKS)}"))
            continue
        for seed_dir in _entries(task_dir):
            if not seed_dir.is_dir() or not _is_seed_name(seed_dir.name):
                out.append(Unused(seed_dir, f"not a seed<k> folder (layout {LAYOUT})"))
            elif not (seed_dir / MODEL_FILE).is_file():
                out.append(Unused(seed_dir, f"holds no {MODEL_FILE} (not a checkpoint, or its training has "
                                            "not finished)"))
    return out


def algorithm_of(name: str) -> str:
    """The algorithm's label of a :attr:`Checkpoint.name` (``"ppo-dr-seed1"`` -> ``"ppo-dr"``,
    ``"ppo-seed0@models"`` -> ``"ppo@models"``); another name unchanged."""
    base, root = split_label(name)
    algo = base.rsplit("-seed", 1)[0] if "-seed" in base else base
    return algo if root is None else f"{algo}{SOURCE_MARK}{root}"


def search_order(found: Mapping[str, Mapping[int, Checkpoint]]) -> list[Checkpoint]:
    """The checkpoints of :func:`find`'s result as one list: the shipped first, then the user's,
    each by algorithm name, then seed (the robustness study's policy order)."""
    return sorted((c for seeds in found.values() for c in seeds.values()),
                  key=lambda c: (not c.shipped, c.algo, c.seed))


def resolve_label(name: str, known: Collection[str], what: str = "--policies") -> str:
    """The label ``name`` stands for among ``known``: itself, or the one user's label of that
    bare name (``myppo`` -> ``myppo@models``) when no shipped or baseline label is that name.

    Raises:
        ValueError: neither (the message lists ``known`` and the nearest name).
    """
    if name in known:
        return name
    mine = [k for k in known if split_label(k)[1] is not None and split_label(k)[0] == name]
    if len(mine) == 1:
        return mine[0]
    names = [*known, *(split_label(k)[0] for k in known)]
    raise ValueError(f"unknown {what} value {name!r}{did_you_mean(name, names)}; allowed: {', '.join(known)}")


def pretrained(task: str, algo: str = "ppo", seed: int = 0, device: str = "cpu") -> TrainedPolicy:
    """A checkpoint shipped with the package, loaded as a policy: ``pretrained("square", algo="sac", seed=1)``.

    Args:
        task: ``"stabilise"``, ``"track"`` or ``"square"``.
        algo: one of :data:`SHIPPED_ALGORITHMS` (``"ppo"``, ``"sac"``, ``"ppo-dr"``, ``"ppo-pos"``, ``"ppo-rarl"``).
        seed: the training seed (0, 1 or 2).
        device: torch device for the network.

    Raises:
        ValueError / TypeError: an unknown task or algorithm, a non-integer seed.
        FileNotFoundError: that checkpoint is not shipped (the message lists the shipped seeds).
    """
    if not isinstance(algo, str) or algo not in SHIPPED_ALGORITHMS:
        raise ValueError(f"algo must be one of {tuple(SHIPPED_ALGORITHMS)}, got {algo!r}")
    if not isinstance(task, str) or task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {seed!r}")
    seeds = find(task, algorithms=(algo,)).get(algo, {})
    if int(seed) not in seeds:
        shipped = [f"seed{k}" for k in seeds]
        raise FileNotFoundError(f"no shipped {algo} checkpoint for task {task!r} with seed {seed} "
                                f"(shipped: {shipped or 'none'})")
    return load(seeds[int(seed)].folder, device=device)


# ------------------------------------------------------------------ loading


def read_model_info(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """The folder's ``model.yaml`` as a dict (``{}`` when absent), read by YAML's safe loader.

    Raises:
        CheckpointError: the file is not YAML or holds no mapping (one line naming it).
    """
    with require("rl", "reading a checkpoint's model.yaml"):
        import yaml

    path = Path(folder) / MODEL_INFO_FILE
    if not path.is_file():
        return {}
    # libyaml's parser where PyYAML has it (the same documents, ten times faster than the pure-Python one)
    try:
        info = yaml.load(path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise damaged(path, f"not YAML ({first})") from None
    if not isinstance(info, Mapping):
        raise damaged(path, f"it must hold a mapping, got {type(info).__name__}")
    return dict(info)


def _model_zip(path: str | os.PathLike[str]) -> Path:
    """The ``.zip`` of a checkpoint folder or the ``.zip`` itself, or a ``FileNotFoundError`` naming the layout."""
    path = Path(path)
    if path.is_file():
        return path
    if (path / MODEL_FILE).is_file():
        return path / MODEL_FILE
    problem = f"it holds no {MODEL_FILE}" if path.is_dir() else "no such file or folder"
    raise FileNotFoundError(f"no model at {path}: {problem}; a checkpoint is a folder holding {MODEL_FILE} "
                            f"(and {STATISTICS_FILE}, {MODEL_INFO_FILE} if trained so), laid out as "
                            f"{LAYOUT}, or the .zip itself")


def _statistics_beside(zip_path: Path) -> Path | None:
    """The normalisation beside the zip, or where RL Zoo puts it (``<run>/<env_id>/`` for
    ``<run>/<env_id>.zip``): ``vecnormalize.npz`` where there is one, else ``vecnormalize.pkl``."""
    for folder in (zip_path.parent, zip_path.parent / zip_path.stem):
        for name in (STATISTICS_FILE, VECNORMALIZE_FILE):
            if (folder / name).is_file():
                return folder / name
    return None


def _info_of(zip_path: Path) -> dict[str, Any]:
    return read_model_info(zip_path.parent) if zip_path.name == MODEL_FILE else {}


def _sb3_class(zip_path: Path, info: Mapping[str, Any], data: Mapping[str, Any], required: bool = False
               ) -> str | None:
    """The SB3 class a checkpoint is for: ``model.yaml``'s ``sb3_class``, else the policy module in the
    zip; ``None`` where neither says (only SB3's own load, a trusted one, needs it: ``required``).

    Raises:
        ValueError: a bad ``sb3_class``; with ``required``, an unknown policy module.
    """
    name = info.get("sb3_class")
    if name is None:
        policy_class = data.get("policy_class")
        module = policy_class.get("__module__") if isinstance(policy_class, Mapping) else None
        name = _POLICY_MODULES.get(module)  # type: ignore[arg-type]
        if name is None and required:
            raise ValueError(f"{zip_path}: cannot tell the algorithm (policy module {module!r}; "
                             f"known: {sorted(_POLICY_MODULES)}); write sb3_class into {MODEL_INFO_FILE}")
        if name is None:
            return None
    if name not in SB3_CLASSES:
        raise ValueError(f"{zip_path.parent / MODEL_INFO_FILE}: sb3_class must be one of {SB3_CLASSES}, "
                         f"got {name!r}")
    return name


def _stamp(zip_path: Path) -> tuple[tuple[str, int, int], ...]:
    """The files a load reads, with their size and modification time: the cache's key."""
    paths = [zip_path, _statistics_beside(zip_path)]
    if zip_path.name == MODEL_FILE:
        paths.append(zip_path.parent / MODEL_INFO_FILE)
    stamp = []
    for path in paths:
        if path is not None and path.is_file():
            st = path.stat()
            stamp.append((str(path), st.st_size, st.st_mtime_ns))
    return tuple(stamp)


def load(path: str | os.PathLike[str], device: str = "cpu", *, trust: bool = False,
         algorithm: str | None = None) -> TrainedPolicy:
    """A trained SB3 agent (PPO, SAC, ...) as a policy on raw observations, loaded once, running no
    code from the folder.

    The network is rebuilt from ``model.zip``'s plain fields and its ``policy.pth`` weights
    (``torch.load(weights_only=True)``), the normalisation read from ``vecnormalize.npz``
    (:mod:`smc_gym.safe_checkpoint`); the files ``model.yaml`` lists under ``sha256`` are checked first.

    Args:
        path: a checkpoint folder (holding ``model.zip``, ``vecnormalize.npz`` if trained with
            normalisation, ``model.yaml`` naming the algorithm) or the ``.zip`` itself.
        device: torch device for the network (``"cpu"``).
        trust: allow unpickling what the safe path cannot read: a ``vecnormalize.pkl`` without
            its ``.npz``, a custom policy class, a ``policy_kwargs`` object. Unpickling runs code
            from the file: only for folders you trust.
        algorithm: the SB3 class the user says it is (one of :data:`SB3_CLASSES`; a policy spec's
            ``sac:folder``): it must agree with what the folder says, and names the class that
            a trusted load of a folder that does not say uses. ``None``: the folder's.

    Returns:
        A :class:`~smc_gym.controllers.trained.TrainedPolicy`: the same object for the same
        ``path``, ``device`` and ``trust`` while its files keep their size and modification time.

    Raises:
        FileNotFoundError: no model at ``path`` (the message names the layout).
        UntrustedCheckpointError: without ``trust``, a file only unpickling reads (the message
            names it and the opt-in).
        CheckpointError: a damaged, truncated or changed file (one line naming it).
        ValueError: the algorithm cannot be told.
    """
    if not isinstance(trust, bool):
        raise TypeError(f"trust must be True or False, got {trust!r}")
    zip_path = _model_zip(path).resolve()
    return _load_cached(zip_path, str(device), trust, _stamp(zip_path), _checked_algorithm(algorithm))


def check(path: str | os.PathLike[str], *, trust: bool = False, algorithm: str | None = None) -> None:
    """Raise what :func:`load` would raise on the checkpoint's files, without building its network
    (no torch): the checksums, ``model.zip``'s data and the policy it describes, the statistics.

    The commands call it on every folder before any work, so that a refused or damaged
    checkpoint stops them at once with one line. The weights themselves are read by :func:`load`.

    Raises:
        FileNotFoundError, UntrustedCheckpointError, CheckpointError, ValueError: as :func:`load`.
    """
    zip_path = _model_zip(path).resolve()
    info, data, stats_path, _ = _read_plain(zip_path, _checked_algorithm(algorithm))
    observation_of(zip_path, info)
    try:
        policy_spec(zip_path, data, info.get("env_id"))
    except UntrustedCheckpointError:
        if not trust:
            raise
    if stats_path is not None and (stats_path.name != VECNORMALIZE_FILE or not trust):
        _statistics(stats_path, trust=False)


def _checked_algorithm(algorithm: str | None) -> str | None:
    if algorithm is not None and algorithm not in SB3_CLASSES:
        raise ValueError(f"algorithm must be one of {SB3_CLASSES} or None, got {algorithm!r}")
    return algorithm


def _read_plain(zip_path: Path, algorithm: str | None = None
                ) -> tuple[dict[str, Any], dict[str, Any], Path | None, str | None]:
    """``model.yaml``, ``model.zip``'s data JSON, the statistics file and the SB3 class (the folder's,
    or the ``algorithm`` given, which must agree with it), after the checksums."""
    info = _info_of(zip_path)
    if zip_path.name == MODEL_FILE:
        verify_checksums(zip_path.parent, info, (MODEL_FILE, STATISTICS_FILE))
    data = read_zip_data(zip_path)
    found = _sb3_class(zip_path, info, data)
    # The policy module in the zip cannot tell PPO from A2C, TD3 from DDPG: only model.yaml contradicts.
    if algorithm is not None and info.get("sb3_class") not in (None, algorithm):
        raise ValueError(f"{zip_path.parent / MODEL_INFO_FILE}: the folder holds a {found} model, not "
                         f"{algorithm} as given")
    return info, data, _statistics_beside(zip_path), algorithm or found


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _load_cached(zip_path: Path, device: str, trust: bool, stamp: tuple[tuple[str, int, int], ...],
                 algorithm: str | None = None) -> TrainedPolicy:
    info, data, stats_path, sb3_class = _read_plain(zip_path, algorithm)
    with require("rl", "loading a trained agent"):
        import stable_baselines3  # noqa: F401  (and torch: what building the network needs)
    network = _network(zip_path, data, info, sb3_class, device, trust)
    label = str(info["algo"]).upper() if info.get("algo") else (sb3_class or type(network).__name__)
    statistics = None if stats_path is None else _statistics(stats_path, trust)
    observation = observation_of(zip_path, info)
    if statistics is None or not statistics.norm_obs:
        return TrainedPolicy(network, name=label, **observation)
    return TrainedPolicy(network, statistics.mean, statistics.var, clip_obs=statistics.clip_obs,
                         epsilon=statistics.epsilon, name=label, **observation)


def observation_of(zip_path: Path, info: Mapping[str, Any]) -> dict[str, Any]:
    """What the model observes, from ``model.yaml`` (``observe``, default ``"state"``; ``frame_stack``,
    default 1), as :class:`TrainedPolicy` keywords.

    Raises:
        CheckpointError: a value that is not one of those (one line naming the file).
    """
    observe, stack = info.get("observe", "state"), info.get("frame_stack", 1)
    if not isinstance(observe, str) or observe not in OBSERVED_COLUMNS:
        raise damaged(zip_path.parent / MODEL_INFO_FILE, f"observe must be one of {tuple(OBSERVED_COLUMNS)}, "
                                                         f"got {observe!r}")
    if isinstance(stack, bool) or not isinstance(stack, int) or stack < 1:
        raise damaged(zip_path.parent / MODEL_INFO_FILE, f"frame_stack must be an integer >= 1, got {stack!r}")
    return {"observe": observe, "frame_stack": stack}


def _network(zip_path: Path, data: Mapping[str, Any], info: Mapping[str, Any], sb3_class: str | None,
             device: str, trust: bool) -> Any:
    """The SB3 policy rebuilt from plain fields, or (``trust`` only) SB3's own load where it cannot be."""
    try:
        spec = policy_spec(zip_path, data, info.get("env_id"))
        return build_policy(zip_path, spec, device)
    except UntrustedCheckpointError:
        if not trust:
            raise
    sb3_class = sb3_class or _sb3_class(zip_path, info, data, required=True)
    return _load_sb3_model(_algorithm_class(str(sb3_class)), zip_path, device)


def _statistics(path: Path, trust: bool) -> Statistics:
    """The normalisation statistics of ``path``: an ``.npz`` as data; a ``.pkl`` unpickled, with ``trust`` only."""
    if path.name != VECNORMALIZE_FILE:
        return read_statistics(path)
    if not trust:
        raise refusal(path, "a pickled VecNormalize", path.parent)
    with path.open("rb") as f:
        vec_normalize = pickle.load(f)  # a VecNormalize without its envs: the statistics only
    rms = vec_normalize.obs_rms
    return Statistics(np.asarray(rms.mean), np.asarray(rms.var), float(rms.count), float(vec_normalize.clip_obs),
                      float(vec_normalize.epsilon), bool(vec_normalize.norm_obs))


def _algorithm_class(sb3_class: str) -> Any:
    if sb3_class in SB3_CONTRIB_CLASSES:
        import sb3_contrib  # the ImportError says: sb3-contrib is a package of its own

        return getattr(sb3_contrib, sb3_class)
    import stable_baselines3

    return getattr(stable_baselines3, sb3_class)


def _load_sb3_model(cls: Any, zip_path: Path, device: str) -> Any:
    """``cls.load(zip_path, device=device)`` (it unpickles: trusted folders only), for an actor-critic
    (PPO, A2C) without the orthogonal initialisation of weights that the load overwrites at once:
    built with ``ortho_init=False``, then the stored ``policy_kwargs`` are put back, so the model is
    the one SB3 loads (same weights, tested)."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.save_util import json_to_data

    if not issubclass(cls, OnPolicyAlgorithm):
        return cls.load(zip_path, device=device)
    with zipfile.ZipFile(zip_path) as z:
        stored = json_to_data(z.read("data").decode()).get("policy_kwargs") or {}
    if not stored.get("ortho_init", True):
        return cls.load(zip_path, device=device)
    model = cls.load(zip_path, device=device, custom_objects={"policy_kwargs": {**stored, "ortho_init": False}})
    model.policy_kwargs = stored
    model.policy.ortho_init = True
    return model


__all__ = [
    "ALGORITHMS", "LAYOUT", "MODEL_FILE", "MODEL_INFO_FILE", "SB3_CLASSES", "SB3_CONTRIB_CLASSES",
    "SHIPPED_ALGORITHMS", "SHIPPED_ROOT",
    "SOURCE_MARK", "STATISTICS_FILE", "TRUST_HELP", "USER_MODELS", "VECNORMALIZE_FILE", "Checkpoint",
    "CheckpointError", "Unused", "UntrustedCheckpointError", "algorithm_of", "check", "find", "folder_text", "load",
    "pretrained", "read_model_info", "resolve_label", "search_order", "seed_folder", "split_label", "unused",
    "user_label",
]
