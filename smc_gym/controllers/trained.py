"""Trained Stable-Baselines3 agents (PPO, SAC, ...) as policies on raw env observations.

A :class:`TrainedPolicy` is an SB3 policy network (or a whole SB3 model) plus
the observation normalisation it was trained with, with the policy contract of
the other controllers (SB3 ``predict``; see :mod:`smc_gym.controllers.base`): it
takes the env's raw observations, normalises them exactly as ``VecNormalize``
does (``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)``) and computes
the network's deterministic action. An MLP policy is stateless: ``state``
passes through unchanged. A recurrent one (sb3-contrib's RecurrentPPO) keeps its
LSTM state in ``state``, reset where ``episode_start`` is true, as SB3's
``predict`` does. A policy trained on a history of observations (SB3's
``VecFrameStack`` over ``VecNormalize``: ``frame_stack > 1``) keeps that history
in ``state``, one row per env, filled as ``VecFrameStack`` fills it: zeros at an
episode's start, then each normalised observation pushed in as the newest.
A policy trained on ``observe="positions"`` (the pole angle and the cart error
only) takes the env's observations of either kind: the positions themselves,
``(n, 2)``, or the full ``(n, 4)`` observation, of which it reads columns 0 and 2
(the same numbers: the env's positions are those columns, bit for bit), so it
runs beside the full-state controllers in one vector env and never reads the
velocities.

This module knows nothing of files: :func:`smc_gym.checkpoints.load` reads a
checkpoint folder and builds the policy, :func:`smc_gym.checkpoints.find` finds
the folders. It imports only numpy at import time; torch and Stable-Baselines3
are imported when a policy is built from a network.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from ..config import OBSERVED_COLUMNS
from .base import clip

# The size of the env's full observation [theta, theta_dot, x - x_d, x_dot - x_dot_d].
FULL_SIZE = len(OBSERVED_COLUMNS["state"])
# Action spaces whose actions are not clipped to [-1, 1] (a DQN's are indices).
_DISCRETE = (spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)


class TrainedPolicy:
    """A trained SB3 policy network plus its (optional) observation normalisation.

    Args:
        model: a Stable-Baselines3 policy (``ActorCriticPolicy``, ``SACPolicy``, ...: what
            :func:`smc_gym.checkpoints.load` builds), or a whole model (``PPO``, ``SAC``), or
            anything with ``predict`` and ``observation_space``.
        obs_mean, obs_var: running mean/variance of the observations from
            ``VecNormalize.obs_rms``, shape ``(4,)``; ``None`` for a model trained
            without normalisation.
        clip_obs: ``VecNormalize.clip_obs``, the bound of normalised observations.
        epsilon: ``VecNormalize.epsilon``, added to the variance.
        name: the label in tables (``"PPO"``, ``"SAC"``, ``"PPO-DR"``).
        observe: what the model observes, a value of the env's ``observe``
            (``"state"``: the four-vector; ``"positions"``: ``[theta, x - x_d]``).
        frame_stack: observations per network input (``VecFrameStack``'s
            ``n_stack``; 1: the current one only).
    """

    def __init__(self, model: Any, obs_mean: np.ndarray | None = None, obs_var: np.ndarray | None = None,
                 clip_obs: float = 10.0, epsilon: float = 1e-8, name: str = "PPO", *, observe: str = "state",
                 frame_stack: int = 1) -> None:
        if (obs_mean is None) != (obs_var is None):
            raise ValueError("obs_mean and obs_var must be given together (both None: no normalisation)")
        if observe not in OBSERVED_COLUMNS:
            raise ValueError(f"observe must be one of {tuple(OBSERVED_COLUMNS)}, got {observe!r}")
        if isinstance(frame_stack, bool) or not isinstance(frame_stack, (int, np.integer)) or frame_stack < 1:
            raise ValueError(f"frame_stack must be an integer >= 1, got {frame_stack!r}")
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.name = str(name)
        self.observe, self.frame_stack = observe, int(frame_stack)
        self.columns = None if observe == "state" else np.array(OBSERVED_COLUMNS[observe])
        network_inputs = int(np.prod(model.observation_space.shape))
        if network_inputs % self.frame_stack:
            raise ValueError(f"frame_stack {frame_stack} does not divide the network's {network_inputs} inputs")
        # One observation's size: what the env with this policy's `observe` returns.
        self.obs_dim = network_inputs // self.frame_stack
        if self.frame_stack > 1 and hasattr(self.network, "lstm_actor"):
            raise ValueError("frame_stack > 1 with a recurrent policy is not supported")
        # A recurrent policy's LSTM state travels in predict's state; an MLP's state passes through.
        self.recurrent = hasattr(self.network, "lstm_actor")
        self._clip = not isinstance(getattr(self.network, "action_space", None), _DISCRETE)
        self._forward = None if self.recurrent else _direct_forward(model)

    @property
    def network(self) -> Any:
        """The SB3 policy (the torch module that computes the actions): ``model`` itself, or ``model.policy``."""
        return getattr(self.model, "policy", self.model)

    @property
    def forward(self) -> Any:
        """The deterministic forward pass on normalised observations, without
        SB3's ``predict`` (``None`` where the network is not the MLP it reads)."""
        return self._forward

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the model saw it in training (identity without normalisation); of a
        full observation, a positions policy takes columns 0 and 2 first."""
        obs = np.asarray(observation)
        if self.columns is not None and obs.ndim and obs.shape[-1] == FULL_SIZE != self.obs_dim:
            obs = obs[..., self.columns]
        if self.obs_mean is None:
            return obs
        return clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs, self.clip_obs)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The action for raw observations.

        Args:
            observation: shape ``(d,)`` or ``(n_envs, d)``, the env's raw observation(s): ``d = 4``,
                or for a positions policy ``d = 2`` (an ``observe="positions"`` env) or 4 (it reads
                columns 0 and 2).
            state: passed through unchanged (an MLP policy has no memory); a recurrent
                policy's LSTM state, a frame-stacked policy's history (``(n_envs, frame_stack * d')``,
                ``d'`` the observed size; ``None``: a fresh one).
            episode_start: a recurrent policy resets the state of the envs where it is true, a
                frame-stacked one their history (``None``: no env starts, except with a fresh state);
                ignored otherwise (accepted for the contract).
            deterministic: the policy's mean action (default) or a sample.

        Returns:
            ``(action, state)``, action float32 of shape ``(1,)`` or ``(n_envs, 1)`` in ``[-1, 1]``
            (for a discrete action space: the network's actions as they are).
        """
        obs = self._observed(np.asarray(observation))
        if self.recurrent:
            action, state = self.model.predict(self.normalize(obs), state=state, episode_start=episode_start,
                                               deterministic=deterministic)
            return self._clipped(action), state
        inputs = self.normalize(obs)
        if self.frame_stack > 1:
            inputs = state = self.history(inputs, state, episode_start)
        if deterministic and self._forward is not None:
            action = self._forward(inputs)
        else:
            action, _ = self.model.predict(inputs, deterministic=deterministic)
        return self._clipped(action), state

    def _observed(self, obs: np.ndarray) -> np.ndarray:
        """The observation this policy reads: ``obs`` itself, or its observed columns of a full one."""
        full = FULL_SIZE
        if self.columns is not None and obs.ndim in (1, 2) and obs.shape[-1] == full != self.obs_dim:
            return obs[..., self.columns]
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            sizes = f"{self.obs_dim} or {full}" if self.columns is not None else f"{self.obs_dim}"
            raise ValueError(f"observation must have shape (d,) or (n_envs, d) with d = {sizes} (this policy "
                             f"observes {self.observe!r}), got shape {obs.shape}")
        return obs

    def history(self, normalized: np.ndarray, state: Any, episode_start: np.ndarray | None) -> np.ndarray:
        """The network input of a frame-stacked policy: ``state`` (the last ``frame_stack`` normalised
        observations, oldest first, float32 as ``VecFrameStack`` holds them) shifted by one observation,
        ``normalized`` the newest; the envs of ``episode_start`` (all of them with ``state=None``) start
        from zeros. A new array: the caller's ``state`` is never written."""
        d, width = self.obs_dim, self.obs_dim * self.frame_stack
        shape = (*normalized.shape[:-1], width)
        if state is None:
            stacked = np.zeros(shape, dtype=np.float32)
        else:
            try:
                stacked = np.asarray(state, dtype=np.float32)
            except (TypeError, ValueError):
                stacked = np.empty(0)
            if stacked.shape != shape:
                raise ValueError(f"state must be this policy's history of shape {shape} (or None), "
                                 f"got shape {stacked.shape}")
            stacked = np.concatenate((stacked[..., d:], np.zeros((*shape[:-1], d), dtype=np.float32)), axis=-1)
            if episode_start is not None:
                start = np.asarray(episode_start, dtype=bool).reshape(shape[:-1])
                stacked[start] = 0.0
        stacked[..., -d:] = normalized
        return stacked

    def _clipped(self, action: Any) -> np.ndarray:
        if not self._clip:
            return np.asarray(action)
        return clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)

    def __repr__(self) -> str:
        extra = "" if self.observe == "state" and self.frame_stack == 1 else \
            f", observe={self.observe!r}, frame_stack={self.frame_stack}"
        return f"TrainedPolicy(name={self.name!r}, normalised={self.obs_mean is not None}{extra})"


def _direct_forward(model: Any) -> Any:
    """``obs -> action``, the same numbers as ``model.predict(obs, deterministic=True)``
    without its per-call wrapper (mode switch, shape checks, and for PPO and SAC
    a torch distribution object built only to take its mode), which costs more
    than the network on the batches of an evaluation; ``None`` where the model
    is not a plain PPO-style or SAC policy (then ``model.predict`` is used). ``model`` is an SB3
    model or the policy itself.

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
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
    from stable_baselines3.sac.policies import SACPolicy

    policy = model if isinstance(model, BasePolicy) else getattr(model, "policy", None)
    if policy is None or not hasattr(model, "predict"):
        return None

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
