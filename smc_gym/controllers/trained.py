"""Trained Stable-Baselines3 agents (PPO, SAC, ...) as policies on raw env observations.

``load_policy(folder)`` reads a checkpoint folder of any shipped algorithm and
returns a :class:`TrainedPolicy` with the policy contract of the other
controllers (SB3 ``predict``; see :mod:`smc_gym.controllers.base`): it takes
the env's raw observations, applies the observation normalisation saved
beside the model (``vecnormalize.pkl``, exactly as ``VecNormalize`` does:
``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)``) and calls
``model.predict``. The policy is stateless (MLP policies have no memory):
``state`` passes through unchanged.

A checkpoint folder holds ``model.zip`` and, when trained with normalisation,
``vecnormalize.pkl``. Its ``model.yaml`` (written by ``train/train.py``) says
what it is (``algo``: ``ppo``, ``sac``, ``ppo-dr``; ``sb3_class``: ``PPO``,
``SAC``). A folder without those keys (the first PPO runs, a model saved by
hand, an RL Zoo run) is read by the policy class recorded in the zip itself.

:func:`pretrained` loads a checkpoint shipped inside the package
(``smc_gym/pretrained/<algo>/<task>/seed<k>/``), so it works from an
installed wheel too; :func:`shipped_checkpoints` lists them.

This module imports only the standard library and numpy at import time;
torch and Stable-Baselines3 load when a model is loaded.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from collections.abc import Mapping
from importlib.resources import as_file, files
from pathlib import Path
from typing import Any

import numpy as np

from ..extras import require
from .base import clip

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
MODEL_INFO_FILE = "model.yaml"
# The algorithms shipped in smc_gym/pretrained/ -> their Stable-Baselines3 class.
SHIPPED_ALGORITHMS: dict[str, str] = {"ppo": "PPO", "sac": "SAC", "ppo-dr": "PPO"}
# The module of the policy class SB3 records in model.zip -> the algorithm's class
# (for folders without model.yaml's sb3_class).
_POLICY_MODULES: dict[str, str] = {"stable_baselines3.common.policies": "PPO",
                                   "stable_baselines3.sac.policies": "SAC",
                                   "stable_baselines3.td3.policies": "TD3"}
SB3_CLASSES = ("PPO", "SAC", "TD3", "A2C", "DDPG")


class TrainedPolicy:
    """A trained SB3 model plus its (optional) observation normalisation.

    Args:
        model: a Stable-Baselines3 model (``PPO``, ``SAC``, or anything with ``predict``
            and ``observation_space``).
        obs_mean, obs_var: running mean/variance of the observations from
            ``VecNormalize.obs_rms``, shape ``(4,)``; ``None`` for a model trained
            without normalisation.
        clip_obs: ``VecNormalize.clip_obs``, the bound of normalised observations.
        epsilon: ``VecNormalize.epsilon``, added to the variance.
        name: the label in tables (``"PPO"``, ``"SAC"``, ``"PPO-DR"``).
    """

    def __init__(self, model: Any, obs_mean: np.ndarray | None = None, obs_var: np.ndarray | None = None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8, name: str = "PPO") -> None:
        if (obs_mean is None) != (obs_var is None):
            raise ValueError("obs_mean and obs_var must be given together (both None: no normalisation)")
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.name = str(name)
        self.obs_dim = int(np.prod(model.observation_space.shape))
        self._forward = _direct_forward(model)

    @property
    def forward(self) -> Any:
        """The deterministic forward pass on normalised observations, without
        SB3's ``predict`` (``None`` where the network is not the MLP it reads)."""
        return self._forward

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the model saw it in training (identity without normalisation)."""
        obs = np.asarray(observation)
        if self.obs_mean is None:
            return obs
        return clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The action for raw observations.

        Args:
            observation: shape ``(4,)`` or ``(n_envs, 4)``, the env's raw observation(s).
            state: passed through unchanged (the policy has no memory).
            episode_start: ignored (no memory to reset); accepted for the contract.
            deterministic: the policy's mean action (default) or a sample.

        Returns:
            ``(action, state)``, action float32 of shape ``(1,)`` or ``(n_envs, 1)`` in ``[-1, 1]``.
        """
        obs = np.asarray(observation)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            raise ValueError(f"observation must have shape ({self.obs_dim},) or (n_envs, {self.obs_dim}), "
                             f"got shape {obs.shape}")
        if deterministic and self._forward is not None:
            action = self._forward(self.normalize(obs))
        else:
            action, _ = self.model.predict(self.normalize(obs), deterministic=deterministic)
        return clip(np.asarray(action, dtype=np.float32), -1.0, 1.0), state

    def __repr__(self) -> str:
        return f"TrainedPolicy(name={self.name!r}, normalised={self.obs_mean is not None})"


def _direct_forward(model: Any) -> Any:
    """``obs -> action``, the same numbers as ``model.predict(obs, deterministic=True)``
    without its per-call wrapper (mode switch, shape checks, and for PPO and SAC
    a torch distribution object built only to take its mode), which costs more
    than the network on the batches of an evaluation; ``None`` where the model
    is not a plain PPO-style or SAC policy (then ``model.predict`` is used).

    The steps are SB3's own: the observation as float32 (SB3's preprocessing
    casts it so), the actor network, the distribution's mode (PPO's Gaussian
    mean; SAC's squashed Gaussian: tanh of the mean), then SB3's clip to the
    action space (PPO) or its unscaling from [-1, 1] (SAC, a squashing policy).
    Where the actor is a plain MLP (a flatten extractor, then linear layers and
    tanh/ReLU), its layers run as ``torch.nn.functional`` calls on the module's
    own weight tensors (:func:`_plain_mlp`): the ATen kernels ``nn.Linear`` and
    ``nn.Tanh`` call, so the same bits, without ``nn.Module.__call__``'s hooks
    and attribute look-ups, which cost more than the arithmetic at these sizes.
    """
    policy = getattr(model, "policy", None)
    if policy is None or not hasattr(model, "predict"):
        return None
    from gymnasium import spaces
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
    from stable_baselines3.sac.policies import SACPolicy

    if not isinstance(policy.action_space, spaces.Box) or not isinstance(policy.observation_space, spaces.Box):
        return None
    if isinstance(policy, ActorCriticPolicy) and isinstance(policy.action_dist, DiagGaussianDistribution) \
            and not policy.squash_output:
        layers = _plain_mlp(policy.pi_features_extractor, [*policy.mlp_extractor.policy_net, policy.action_net])

        def mean_action(obs: Any) -> Any:
            features = BasePolicy.extract_features(policy, obs, policy.pi_features_extractor)
            return policy.action_net(policy.mlp_extractor.forward_actor(features))
    elif isinstance(policy, SACPolicy) and not policy.actor.use_sde and policy.squash_output:
        actor = policy.actor
        layers = _plain_mlp(actor.features_extractor, [*actor.latent_pi, actor.mu])
        if layers is not None:
            import torch

            layers.append(torch.tanh)

        def mean_action(obs: Any) -> Any:
            features = actor.extract_features(obs, actor.features_extractor)
            return actor.mu(actor.latent_pi(features)).tanh()
    else:
        return None
    import torch

    policy.set_training_mode(False)  # once: predict would switch to eval mode at every call
    shape = policy.observation_space.shape
    action_shape = policy.action_space.shape
    low, high = policy.action_space.low, policy.action_space.high
    on_cpu = policy.device.type == "cpu"
    if layers is not None and len(shape) == 1 and on_cpu:
        def network(obs: np.ndarray) -> np.ndarray:
            # float32 in numpy is the same rounding as SB3's tensor .float(); from_numpy shares the memory.
            # No grad-mode switch is needed: neither the input nor the detached weights require grad,
            # so autograd records nothing (a no_grad block would cost more than a layer).
            x = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))
            for layer in layers:
                x = layer(x)
            return x.numpy()
    else:
        def network(obs: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                actions = mean_action(torch.as_tensor(obs, device=policy.device))
            return actions.cpu().numpy()

    def forward(observation: np.ndarray) -> np.ndarray:
        actions = network(np.asarray(observation).reshape((-1, *shape))).reshape((-1, *action_shape))
        actions = policy.unscale_action(actions) if policy.squash_output else clip(actions, low, high)
        return actions if np.ndim(observation) > 1 else actions.squeeze(axis=0)

    return forward


def _plain_mlp(extractor: Any, modules: list[Any]) -> list[Any] | None:
    """The functional form of ``extractor`` then ``modules``, each ``tensor -> tensor``, when the
    extractor flattens (a no-op on ``(n, d)`` observations) and every module is a ``Linear``, ``Tanh``
    or ``ReLU`` (exact types: a subclass may change ``forward``); ``None`` otherwise."""
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn
    from torch.nn import functional

    if type(extractor) is not FlattenExtractor:
        return None
    layers: list[Any] = []
    for module in modules:
        if type(module) is nn.Linear:
            weight, bias = module.weight.detach(), None if module.bias is None else module.bias.detach()
            layers.append(lambda x, weight=weight, bias=bias: functional.linear(x, weight, bias))
        elif type(module) is nn.Tanh:
            layers.append(torch.tanh)
        elif type(module) is nn.ReLU:
            layers.append(torch.relu)
        else:
            return None
    return layers


# The name of the first version of this class (a PPO model plus its normalisation).
PPOPolicy = TrainedPolicy


def _model_zip(path: str | Path, caller: str) -> Path:
    path = Path(path)
    zip_path = path / MODEL_FILE if path.is_dir() else path
    if not zip_path.is_file():
        raise FileNotFoundError(f"{caller}: no model at {zip_path} (path must be a folder holding "
                                f"{MODEL_FILE} or the .zip itself)")
    return zip_path


def read_model_info(folder: Path) -> dict[str, Any]:
    """The folder's ``model.yaml`` as a dict (``{}`` when absent)."""
    with require("rl", "reading a checkpoint's model.yaml"):
        import yaml

    path = folder / MODEL_INFO_FILE
    if not path.is_file():
        return {}
    # libyaml's parser where PyYAML has it (the same documents, ten times faster than the pure-Python one)
    info = yaml.load(path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    if not isinstance(info, Mapping):
        raise ValueError(f"{path} must hold a mapping, got {type(info).__name__}")
    return dict(info)


def sb3_class_of(zip_path: Path, info: Mapping[str, Any] | None = None) -> str:
    """The SB3 class a checkpoint is for: ``model.yaml``'s ``sb3_class``, else the policy class in the zip.
    ``info``: that ``model.yaml`` if the caller has read it already (:func:`read_model_info`).

    Raises:
        ValueError: neither says (an unknown policy module or a bad ``sb3_class``).
    """
    if info is None:
        info = read_model_info(zip_path.parent) if zip_path.name == MODEL_FILE else {}
    name = info.get("sb3_class")
    if name is None:
        with zipfile.ZipFile(zip_path) as z:
            module = json.loads(z.read("data")).get("policy_class", {}).get("__module__")
        name = _POLICY_MODULES.get(module)
        if name is None:
            raise ValueError(f"{zip_path}: cannot tell the algorithm (policy module {module!r}; "
                             f"known: {sorted(_POLICY_MODULES)}); write sb3_class into {MODEL_INFO_FILE}")
    if name not in SB3_CLASSES:
        raise ValueError(f"{zip_path.parent / MODEL_INFO_FILE}: sb3_class must be one of {SB3_CLASSES}, "
                         f"got {name!r}")
    return name


def _label(info: Mapping[str, Any], sb3_class: str) -> str:
    algo = info.get("algo")
    return str(algo).upper() if algo else sb3_class


def _statistics_beside(zip_path: Path) -> Path | None:
    """``vecnormalize.pkl`` beside the zip, or where RL Zoo puts it (``<run>/<env_id>/`` for ``<run>/<env_id>.zip``)."""
    for candidate in (zip_path.parent / VECNORMALIZE_FILE, zip_path.parent / zip_path.stem / VECNORMALIZE_FILE):
        if candidate.is_file():
            return candidate
    return None


def load_policy(path: str | Path, device: str = "cpu") -> TrainedPolicy:
    """Load a trained SB3 agent of any shipped algorithm as a policy on raw observations.

    Args:
        path: a checkpoint folder (holding ``model.zip``, and ``vecnormalize.pkl`` if trained
            with normalisation; its ``model.yaml`` names the algorithm) or the ``.zip`` itself
            (``vecnormalize.pkl`` is looked for beside it, and in RL Zoo's place: the
            folder named like the zip, e.g. ``<run>/SmcCartPole-track-v0/`` for
            ``<run>/SmcCartPole-track-v0.zip``).
        device: torch device for the network (``"cpu"``).

    Raises:
        FileNotFoundError: no model at ``path``.
        ValueError: the algorithm cannot be told (see :func:`sb3_class_of`).
    """
    with require("rl", "loading a trained agent"):
        import stable_baselines3

    zip_path = _model_zip(path, "load_policy")
    info = read_model_info(zip_path.parent) if zip_path.name == MODEL_FILE else {}
    sb3_class = sb3_class_of(zip_path, info)
    model = _load_sb3_model(getattr(stable_baselines3, sb3_class), zip_path, device)
    label = _label(info, sb3_class)
    stats_path = _statistics_beside(zip_path)
    if stats_path is None:
        return TrainedPolicy(model, name=label)
    with stats_path.open("rb") as f:
        vec_normalize = pickle.load(f)  # a VecNormalize without its envs: the statistics only
    if not vec_normalize.norm_obs:
        return TrainedPolicy(model, name=label)
    rms = vec_normalize.obs_rms
    return TrainedPolicy(model, rms.mean, rms.var, clip_obs=vec_normalize.clip_obs, epsilon=vec_normalize.epsilon,
                         name=label)


def _load_sb3_model(cls: Any, zip_path: Path, device: str) -> Any:
    """``cls.load(zip_path, device=device)``, for an actor-critic (PPO, A2C) without the
    orthogonal initialisation of weights that the load overwrites at once (QR decompositions,
    three quarters of a PPO load): built with ``ortho_init=False``, then the stored
    ``policy_kwargs`` are put back, so the model is the one SB3 loads (same weights, tested)."""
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


def load_ppo(path: str | Path, device: str = "cpu") -> TrainedPolicy:
    """Load a trained PPO as a policy on raw observations (:func:`load_policy` for PPO folders).

    Args:
        path: a training folder (holding ``model.zip`` and, if trained with
            normalisation, ``vecnormalize.pkl``) or the ``.zip`` itself.
        device: torch device for the network (``"cpu"``).

    Raises:
        FileNotFoundError: no model at ``path``.
        ValueError: the folder holds another algorithm's model.
    """
    zip_path = _model_zip(path, "load_ppo")
    sb3_class = sb3_class_of(zip_path)
    if sb3_class != "PPO":
        raise ValueError(f"load_ppo: {zip_path} holds a {sb3_class} model; use load_policy")
    return load_policy(zip_path.parent if zip_path.name == MODEL_FILE else zip_path, device=device)


def pretrained_folder(task: str, algo: str = "ppo", seed: int = 0) -> Any:
    """The package-data folder (a ``Traversable``) of a shipped checkpoint; see :func:`pretrained`."""
    from ..tasks import TASKS

    if not isinstance(algo, str) or algo not in SHIPPED_ALGORITHMS:
        raise ValueError(f"algo must be one of {tuple(SHIPPED_ALGORITHMS)}, got {algo!r}")
    if not isinstance(task, str) or task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {seed!r}")
    folder = files("smc_gym").joinpath("pretrained", algo, task, f"seed{int(seed)}")
    if not folder.joinpath(MODEL_FILE).is_file():
        parent = files("smc_gym").joinpath("pretrained", algo, task)
        shipped = sorted(p.name for p in parent.iterdir() if p.joinpath(MODEL_FILE).is_file()) \
            if parent.is_dir() else []
        raise FileNotFoundError(f"no shipped {algo} checkpoint for task {task!r} with seed {seed} "
                                f"(shipped: {shipped or 'none'})")
    return folder


def shipped_checkpoints(algo: str | None = None, task: str | None = None) -> list[tuple[str, str, int]]:
    """The ``(algo, task, seed)`` of every checkpoint shipped in the package, sorted; optionally of one
    algorithm and/or task (e.g. to aggregate an algorithm over its training seeds)."""
    root = files("smc_gym").joinpath("pretrained")
    found = []
    if root.is_dir():
        for a in root.iterdir():
            if a.name not in SHIPPED_ALGORITHMS or (algo is not None and a.name != algo):
                continue
            for t in a.iterdir():
                if task is not None and t.name != task or not t.is_dir():
                    continue
                found += [(a.name, t.name, int(s.name[4:])) for s in t.iterdir()
                          if s.name.startswith("seed") and s.name[4:].isdigit() and s.joinpath(MODEL_FILE).is_file()]
    return sorted(found)


def pretrained(task: str, algo: str = "ppo", seed: int = 0, device: str = "cpu") -> TrainedPolicy:
    """A checkpoint shipped with the package, loaded as a policy: ``pretrained("square", algo="sac", seed=1)``.

    Args:
        task: ``"stabilise"``, ``"track"`` or ``"square"``.
        algo: one of :data:`SHIPPED_ALGORITHMS` (``"ppo"``, ``"sac"``, ``"ppo-dr"``).
        seed: the training seed (0, 1 or 2).
        device: torch device for the network.

    Raises:
        ValueError / TypeError: an unknown task or algorithm, a non-integer seed.
        FileNotFoundError: that checkpoint is not shipped (the message lists the shipped seeds).
    """
    with as_file(pretrained_folder(task, algo, seed)) as folder:
        return load_policy(folder, device=device)
