"""A checkpoint's files read as data: loading a folder runs no code from it.

Stable-Baselines3 saves a model as ``model.zip``: a ``data`` JSON of the
algorithm's attributes, where every value JSON cannot hold is a
cloudpickle (``{":type:": ..., ":serialized:": <base64 pickle>, <its plain
fields>}``), and the network weights as ``policy.pth`` (a torch state dict).
SB3's own ``load`` unpickles the ``:serialized:`` entries, and a
``vecnormalize.pkl`` is a pickled ``VecNormalize``: either may carry code
that runs when it is read. This module reads neither:

* **the policy** (:func:`build_policy`): the policy class is taken from the
  ``policy_class`` entry only when its pickle is one reference to a class
  (read opcode by opcode with :mod:`pickletools`, never unpickled) that is
  one of :data:`KNOWN_POLICIES` (the Mlp policies of PPO, A2C, SAC, TD3, DDPG,
  DQN and sb3-contrib's RecurrentPPO); ``policy_kwargs`` from their plain
  values, a class-valued one (``activation_fn``, ...) from its printed name
  and only if it is in :data:`KNOWN_CLASSES`; the observation and action
  spaces from their plain fields (``_shape``, ``dtype``, ``low``, ``high``;
  ``n`` for a discrete space), or where those cannot be read, from the env
  of the smc-gym task the folder's ``model.yaml`` names; the weights by
  ``torch.load(..., weights_only=True)``.
* **the normalisation** (:func:`read_statistics`): ``vecnormalize.npz``, the
  ``VecNormalize`` statistics as arrays (:func:`write_statistics` writes it;
  ``python train/convert_safe.py FOLDER``, or ``python -m smc_gym.training.convert_safe FOLDER``
  where the package is installed, converts a ``vecnormalize.pkl``).
* **checksums** (:func:`verify_checksums`): ``model.yaml``'s ``sha256``
  mapping, file name -> hex digest, checked before a file is read.

What the safe path cannot rebuild raises :class:`UntrustedCheckpointError`,
naming the file and the opt-in (``trust=True`` / ``--trust-checkpoints``);
a damaged file raises :class:`CheckpointError`, one line naming its path.
:func:`smc_gym.checkpoints.load` puts these together.

Imports only the standard library and numpy at import time; torch,
Stable-Baselines3 and gymnasium's spaces when a policy is built.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import json
import os
import pickle
import pickletools
import re
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

STATISTICS_FILE = "vecnormalize.npz"
"""The observation normalisation as data (what :func:`write_statistics` writes)."""
CHECKSUMS_KEY = "sha256"
"""The key of ``model.yaml`` that maps file names to their sha256."""
TRUST_FLAG = "trust=True (Python) or --trust-checkpoints (the commands)"
# What converts a folder, in a checkout or an installed package (train/convert_safe.py in a checkout).
CONVERT_COMMAND = "python -m smc_gym.training.convert_safe"

# The policy classes the safe path builds -> whether the algorithm passes use_sde to the policy
# itself (the on-policy algorithms) instead of through policy_kwargs (SAC).
KNOWN_POLICIES: dict[str, bool] = {
    "stable_baselines3.common.policies.ActorCriticPolicy": True,  # PPO, A2C: MlpPolicy
    "stable_baselines3.sac.policies.SACPolicy": False,  # SAC: MlpPolicy
    "stable_baselines3.td3.policies.TD3Policy": False,  # TD3, DDPG: MlpPolicy
    "stable_baselines3.dqn.policies.DQNPolicy": False,  # DQN: MlpPolicy
    "sb3_contrib.common.recurrent.policies.RecurrentActorCriticPolicy": True,  # RecurrentPPO: MlpLstmPolicy
}
"""The policy classes :func:`build_policy` builds (module.qualname -> on-policy)."""
_ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Mish", "SELU", "CELU",
                "ReLU6", "Hardtanh", "Hardswish", "Softsign", "Tanhshrink")
_OPTIMIZERS = ("adam.Adam", "adamw.AdamW", "rmsprop.RMSprop", "sgd.SGD")
KNOWN_CLASSES: dict[str, frozenset[str]] = {
    "activation_fn": frozenset(f"torch.nn.modules.activation.{a}" for a in _ACTIVATIONS),
    "features_extractor_class": frozenset({"stable_baselines3.common.torch_layers.FlattenExtractor"}),
    # The optimiser is recorded, never built (_NoOptimizer): a loaded policy only predicts.
    "optimizer_class": frozenset({*(f"torch.optim.{o}" for o in _OPTIMIZERS),
                                  "stable_baselines3.common.sb2_compat.rmsprop_tf_like.RMSpropTFLike"}),
}
"""The class-valued ``policy_kwargs`` the safe path accepts, by the name the JSON prints."""
_CLASS_NAME = re.compile(r"<class '([A-Za-z_][\w.]*)'>")
_STATISTICS_KEYS = ("mean", "var", "count", "clip_obs", "epsilon", "norm_obs")
_BOX = "<class 'gymnasium.spaces.box.Box'>"
_DISCRETE = "<class 'gymnasium.spaces.discrete.Discrete'>"


class CheckpointError(ValueError):
    """A checkpoint file that cannot be loaded (damaged, truncated, or not what its metadata
    says); the message is one line naming the file."""


class UntrustedCheckpointError(CheckpointError):
    """Loading the checkpoint would unpickle a file (run code from the folder); the message names
    the file and the opt-in (``trust=True`` / ``--trust-checkpoints``)."""


def damaged(path: str | os.PathLike[str], why: str) -> CheckpointError:
    """The one-line error of a damaged file."""
    return CheckpointError(f"{path} is damaged: {why}")


def refusal(path: str | os.PathLike[str], what: str, folder: str | os.PathLike[str] | None = None
            ) -> UntrustedCheckpointError:
    """The one-line refusal of a file only unpickling reads: what it is, the opt-in, and the conversion."""
    convert = f"; or convert the folder once: {CONVERT_COMMAND} {folder}" if folder is not None else ""
    return UntrustedCheckpointError(f"{path}: {what}, which only unpickling reads and unpickling can run code "
                                    f"from the file; load it only if you trust it, with {TRUST_FLAG}{convert}")


# ------------------------------------------------------------------ model.zip as data


def read_zip_member(zip_path: str | os.PathLike[str], name: str) -> bytes:
    """The bytes of ``name`` in the zip, or a :class:`CheckpointError` naming ``zip_path``."""
    try:
        with zipfile.ZipFile(zip_path) as archive:
            if name not in archive.namelist():
                raise damaged(zip_path, f"it has no {name!r} entry (a truncated or incomplete model.zip)")
            return archive.read(name)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as error:
        raise damaged(zip_path, f"not a readable zip archive ({error})") from None


def read_zip_data(zip_path: str | os.PathLike[str]) -> dict[str, Any]:
    """``model.zip``'s ``data`` JSON as parsed JSON: the ``:serialized:`` entries stay base64 text."""
    raw = read_zip_member(zip_path, "data")
    try:
        data = json.loads(raw)
    except (UnicodeDecodeError, ValueError) as error:
        raise damaged(zip_path, f"its 'data' entry is not JSON ({error})") from None
    if not isinstance(data, dict):
        raise damaged(zip_path, f"its 'data' entry holds {type(data).__name__}, not a mapping")
    return data


def pickled_global(encoded: str) -> str | None:
    """``module.qualname`` when the base64 pickle ``encoded`` is one reference to a global (how a
    class pickles by reference), read by its opcodes (:func:`pickletools.genops` decodes, never
    executes); ``None`` for any other pickle."""
    try:
        ops = list(pickletools.genops(base64.b64decode(encoded, validate=True)))
    except (binascii.Error, ValueError, TypeError):
        return None
    strings: list[str] = []
    found: str | None = None
    for op, arg, _ in ops:
        if op.name in ("PROTO", "FRAME", "MEMOIZE", "PUT", "BINPUT", "LONG_BINPUT", "STOP"):
            continue
        if op.name in ("SHORT_BINUNICODE", "BINUNICODE", "UNICODE") and found is None and len(strings) < 2:
            strings.append(arg)
        elif op.name == "STACK_GLOBAL" and found is None and len(strings) == 2:
            found, strings = ".".join(strings), []
        elif op.name == "GLOBAL" and found is None and not strings:
            found = ".".join(str(arg).split(" ", 1))
        else:
            return None
    return found if not strings else None


def policy_class_name(data: Mapping[str, Any]) -> str | None:
    """The policy class ``data`` refers to (``module.qualname``), or ``None`` where it is not a plain reference."""
    entry = data.get("policy_class")
    if not isinstance(entry, Mapping) or not isinstance(entry.get(":serialized:"), str):
        return None
    name = pickled_global(entry[":serialized:"])
    module = entry.get("__module__")
    return name if name is not None and (module is None or name.startswith(f"{module}.")) else None


def _plain_kwarg(key: str, value: Any) -> Any:
    """A ``policy_kwargs`` value as the constructor takes it, or ``KeyError`` where it is not plain data."""
    match = _CLASS_NAME.fullmatch(value) if isinstance(value, str) else None
    if key in KNOWN_CLASSES:
        if match is None or match.group(1) not in KNOWN_CLASSES[key]:
            raise KeyError(key)
        import importlib

        module, _, name = match.group(1).rpartition(".")
        return getattr(importlib.import_module(module), name)
    if match is not None or (isinstance(value, str) and value.startswith("<")):
        raise KeyError(key)  # a printed object the JSON could not hold: only its pickle has it
    return value


def policy_kwargs(data: Mapping[str, Any]) -> dict[str, Any]:
    """``policy_kwargs`` from their plain values (``KeyError`` naming a value that is not plain)."""
    stored = data.get("policy_kwargs") or {}
    if not isinstance(stored, Mapping):
        raise KeyError("policy_kwargs")
    kwargs = {k: _plain_kwarg(k, v) for k, v in stored.items() if not k.startswith(":") and k != "device"}
    arch = kwargs.get("net_arch")
    if isinstance(arch, list) and arch and isinstance(arch[0], dict):  # SB3 < 1.8's format, as SB3's load reads it
        kwargs["net_arch"] = arch[0]
    return kwargs


def _array(text: Any, shape: tuple[int, ...], dtype: np.dtype) -> np.ndarray | None:
    """A bound printed by numpy (``"[-1.  2.5]"``), or ``None`` where it was summarised or is not numbers."""
    if not isinstance(text, str) or "..." in text:
        return None
    try:
        values = np.array([float(v) for v in text.replace("[", " ").replace("]", " ").split()], dtype=dtype)
    except ValueError:
        return None
    return values.reshape(shape) if values.size == int(np.prod(shape)) else None


def plain_space(entry: Any) -> Any:
    """A gymnasium ``Box`` or ``Discrete`` from a space's plain fields, or ``None`` where they do not say."""
    from gymnasium import spaces

    if not isinstance(entry, Mapping):
        return None
    try:
        if entry.get(":type:") == _BOX:
            shape, dtype = tuple(int(n) for n in entry["_shape"]), np.dtype(str(entry["dtype"]))
            low, high = _array(entry.get("low"), shape, dtype), _array(entry.get("high"), shape, dtype)
            return None if low is None or high is None else spaces.Box(low, high, shape, dtype)
        if entry.get(":type:") == _DISCRETE:
            return spaces.Discrete(int(str(entry["n"])), start=int(str(entry.get("start", 0))))
    except (KeyError, TypeError, ValueError):
        return None
    return None


@dataclass(frozen=True)
class PolicySpec:
    """What :func:`build_policy` builds: the policy class, its keyword arguments and spaces."""

    class_name: str
    kwargs: dict[str, Any]
    observation_space: Any
    action_space: Any


def policy_spec(zip_path: Path, data: Mapping[str, Any], env_id: str | None) -> PolicySpec:
    """The policy ``data`` describes, from plain fields only.

    ``env_id``: an smc-gym env whose spaces stand in for spaces the JSON does not state plainly.

    Raises:
        UntrustedCheckpointError: a custom or unknown policy class, a ``policy_kwargs`` value or a
            space that only the pickle holds.
    """
    folder = zip_path.parent
    name = policy_class_name(data)
    if name not in KNOWN_POLICIES:
        what = f"its policy class {name}" if name else "a policy class that is not a plain class reference"
        raise refusal(zip_path, f"{what} (the safe loader builds {sorted(KNOWN_POLICIES)})", folder)
    try:
        kwargs = policy_kwargs(data)
    except KeyError as error:
        raise refusal(zip_path, f"policy_kwargs[{error.args[0]!r}] is an object the JSON does not state", folder
                      ) from None
    if KNOWN_POLICIES[name]:
        kwargs = {"use_sde": bool(data.get("use_sde", False)), **kwargs}
    observation, action = plain_space(data.get("observation_space")), plain_space(data.get("action_space"))
    if (observation is None or action is None) and env_id is not None:
        env = _task_env(env_id)
        if env is not None:
            observation = observation if observation is not None else env.observation_space
            action = action if action is not None else env.action_space
    for key, space in (("observation_space", observation), ("action_space", action)):
        if space is None:
            raise refusal(zip_path, f"its {key} is not stated in plain fields (and no smc-gym env_id is given in "
                                    f"model.yaml)", folder)
    return PolicySpec(name, kwargs, observation, action)


def _task_env(env_id: str) -> Any:
    """The smc-gym env ``env_id`` (a task's id only: no other code is named by a folder), or ``None``."""
    from .tasks import TASKS
    from .tasks import env_id as task_env_id

    if env_id not in {task_env_id(t) for t in TASKS}:
        return None
    import gymnasium as gym

    return gym.make(env_id)


def _no_schedule(_: float) -> float:
    """The learning rate the policy's constructor is given (no optimiser is built: the policy only predicts)."""
    return 0.0


class _NoOptimizer:
    """What the policy's constructor builds in place of its optimiser: a loaded policy only
    predicts, and building any of torch's optimisers imports ``torch._dynamo`` (about a second,
    in every process that loads a checkpoint). The rebuilt policy keeps the optimiser's class and
    arguments as the checkpoint states them; its ``optimizer`` is ``None``."""

    def __init__(self, params: Any, **kwargs: Any) -> None:
        pass


def build_policy(zip_path: Path, spec: PolicySpec, device: str = "cpu") -> Any:
    """The SB3 policy of ``spec`` with ``model.zip``'s ``policy.pth`` weights (``weights_only=True``), in eval mode.

    An actor-critic is built without the orthogonal initialisation the weights overwrite at
    once (most of a PPO build's time), then records ``ortho_init`` as stored.
    """
    import importlib

    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    module, _, qualname = spec.class_name.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), qualname)
    except ImportError as error:  # sb3-contrib's policies: a package of its own
        raise ImportError(f"{zip_path}: its policy {spec.class_name} needs {error.name} (pip install "
                          f"{str(error.name).replace('_', '-')})", name=error.name) from error
    kwargs = dict(spec.kwargs)
    ortho = kwargs.pop("ortho_init", True) if "ortho_init" in _init_parameters(cls) else None
    if ortho is not None:
        kwargs["ortho_init"] = False
    optimizer_class = kwargs.get("optimizer_class", torch.optim.Adam)  # BasePolicy's default
    kwargs["optimizer_class"] = _NoOptimizer
    try:
        policy = cls(spec.observation_space, spec.action_space, _no_schedule, **kwargs)
    except (TypeError, ValueError, KeyError, AssertionError) as error:
        raise refusal(zip_path, f"a policy the safe loader cannot rebuild ({type(error).__name__}: {error})",
                      zip_path.parent) from None
    if ortho is not None:
        policy.ortho_init = ortho
    for module in (policy, *(getattr(policy, part, None) for part in ("actor", "critic"))):
        if getattr(module, "optimizer_class", None) is _NoOptimizer:
            module.optimizer_class = optimizer_class  # type: ignore[union-attr]
        if hasattr(module, "optimizer"):
            module.optimizer = None  # type: ignore[union-attr]
    if optimizer_class is torch.optim.Adam and spec.kwargs.get("optimizer_kwargs") is None \
            and isinstance(policy, ActorCriticPolicy):
        policy.optimizer_kwargs = {"eps": 1e-5}  # what ActorCriticPolicy records for Adam where none are given
    raw = read_zip_member(zip_path, "policy.pth")
    try:
        state = torch.load(io.BytesIO(raw), map_location=device, weights_only=True)
        policy.load_state_dict(state)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, KeyError, TypeError, AttributeError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise damaged(zip_path, f"its policy.pth does not load as the weights of {qualname} ({first})") from None
    policy.to(device)
    policy.set_training_mode(False)
    if getattr(policy, "use_sde", False) and hasattr(policy, "reset_noise"):
        policy.reset_noise()  # as SB3's load does: the exploration matrix of a gSDE policy
    return policy


def _init_parameters(cls: type) -> tuple[str, ...]:
    import inspect

    return tuple(inspect.signature(cls.__init__).parameters)


# ------------------------------------------------------------------ statistics as data


@dataclass(frozen=True)
class Statistics:
    """``VecNormalize``'s observation statistics: ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``."""

    mean: np.ndarray
    var: np.ndarray
    count: float
    clip_obs: float
    epsilon: float
    norm_obs: bool


def statistics_arrays(vec_normalize: Any) -> dict[str, np.ndarray]:
    """The arrays :func:`write_statistics` saves from a ``VecNormalize`` (observations and, for a
    resumed training, the return statistics and the reward settings)."""
    obs_rms, ret_rms = vec_normalize.obs_rms, vec_normalize.ret_rms
    if isinstance(obs_rms, Mapping):
        raise ValueError("vec_normalize normalises a Dict observation space; the statistics file holds one Box's")
    return {"mean": np.asarray(obs_rms.mean, dtype=np.float64), "var": np.asarray(obs_rms.var, dtype=np.float64),
            "count": np.float64(obs_rms.count), "clip_obs": np.float64(vec_normalize.clip_obs),
            "epsilon": np.float64(vec_normalize.epsilon), "norm_obs": np.bool_(vec_normalize.norm_obs),
            "norm_reward": np.bool_(vec_normalize.norm_reward), "clip_reward": np.float64(vec_normalize.clip_reward),
            "gamma": np.float64(vec_normalize.gamma), "ret_mean": np.float64(ret_rms.mean),
            "ret_var": np.float64(ret_rms.var), "ret_count": np.float64(ret_rms.count)}


def write_statistics(path: str | os.PathLike[str], vec_normalize: Any) -> Path:
    """Write a ``VecNormalize``'s statistics to ``path`` (an ``.npz`` of plain arrays), atomically."""
    from .io import atomic_write

    arrays = statistics_arrays(vec_normalize)
    return atomic_write(path, lambda f: np.savez(f, **arrays), binary=True)


def read_statistics(path: str | os.PathLike[str]) -> Statistics:
    """The statistics in ``path`` (``allow_pickle=False``: arrays only), or a :class:`CheckpointError`."""
    try:
        with np.load(path, allow_pickle=False) as f:
            missing = [k for k in _STATISTICS_KEYS if k not in f.files]
            if missing:
                raise damaged(path, f"it lacks {missing} (it holds {sorted(f.files)})")
            values = {k: f[k] for k in _STATISTICS_KEYS}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        if isinstance(error, CheckpointError):
            raise
        raise damaged(path, f"not a readable .npz of arrays ({error})") from None
    mean, var = np.asarray(values["mean"], dtype=np.float64), np.asarray(values["var"], dtype=np.float64)
    if mean.shape != var.shape or mean.ndim != 1:
        raise damaged(path, f"mean and var must be vectors of one shape, got {mean.shape} and {var.shape}")
    return Statistics(mean, var, float(values["count"]), float(values["clip_obs"]), float(values["epsilon"]),
                      bool(values["norm_obs"]))


def restore_vec_normalize(path: str | os.PathLike[str], venv: Any) -> Any:
    """A ``VecNormalize`` around ``venv`` with the statistics of ``path`` (a resumed training)."""
    from stable_baselines3.common.vec_env import VecNormalize

    with np.load(path, allow_pickle=False) as f:
        v = {k: f[k] for k in f.files}
    vec = VecNormalize(venv, norm_obs=bool(v["norm_obs"]), norm_reward=bool(v["norm_reward"]),
                       clip_obs=float(v["clip_obs"]), clip_reward=float(v["clip_reward"]), gamma=float(v["gamma"]),
                       epsilon=float(v["epsilon"]))
    vec.obs_rms.mean, vec.obs_rms.var, vec.obs_rms.count = v["mean"].copy(), v["var"].copy(), float(v["count"])
    vec.ret_rms.mean, vec.ret_rms.var, vec.ret_rms.count = (float(v["ret_mean"]), float(v["ret_var"]),
                                                            float(v["ret_count"]))
    return vec


# ------------------------------------------------------------------ checksums


def sha256_of(path: str | os.PathLike[str]) -> str:
    """The file's sha256, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def checksums(folder: str | os.PathLike[str], names: tuple[str, ...]) -> dict[str, str]:
    """``{name: sha256}`` of the files of ``names`` present in ``folder``: what ``model.yaml``'s ``sha256`` holds."""
    folder = Path(folder)
    return {name: sha256_of(folder / name) for name in names if (folder / name).is_file()}


def verify_checksums(folder: Path, info: Mapping[str, Any], names: tuple[str, ...]) -> None:
    """Each file of ``names`` that ``info``'s ``sha256`` lists is in ``folder`` with that checksum.

    Raises:
        CheckpointError: a listed file that is absent, or whose sha256 differs (one line naming it).
    """
    recorded = info.get(CHECKSUMS_KEY)
    if recorded is None:
        return
    if not isinstance(recorded, Mapping):
        raise damaged(folder / "model.yaml", f"its {CHECKSUMS_KEY} must map file names to hex digests")
    for name in names:
        expected = recorded.get(name)
        if expected is None:
            continue
        path = folder / name
        if not path.is_file():
            raise damaged(path, f"it is missing, and model.yaml records its sha256 {expected}")
        actual = sha256_of(path)
        if actual != str(expected).lower():
            raise damaged(path, f"its sha256 is {actual}, model.yaml records {expected} (a truncated, corrupted "
                                f"or replaced file)")


__all__ = [
    "CHECKSUMS_KEY", "KNOWN_CLASSES", "KNOWN_POLICIES", "STATISTICS_FILE", "CheckpointError", "PolicySpec",
    "Statistics", "UntrustedCheckpointError", "build_policy", "checksums", "policy_spec", "read_statistics",
    "read_zip_data", "restore_vec_normalize", "sha256_of", "verify_checksums", "write_statistics",
]
