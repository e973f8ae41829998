"""The policy contract shared by every controller, and its input checks.

Every controller is a :class:`Policy` with Stable-Baselines3's ``predict``::

    action, state = policy.predict(observation, state=None, episode_start=None, deterministic=True)

* ``observation``: shape ``(4,)`` (one env) or ``(n_envs, 4)``, the env's
  ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]`` (rad, rad/s, m, m/s).
* ``action``: float32, shape ``(1,)`` or ``(n_envs, 1)``, in ``[-1, 1]``
  (force / ``max_force``).
* ``state``: per-env memory (the adaptive gain ``K_hat``, float64 of shape
  ``(n_envs,)``; ``(1,)`` for a ``(4,)`` observation). ``None`` means
  "initial". Where ``episode_start[i]`` is True, env ``i``'s memory is
  re-initialised before acting. Stateless controllers hand ``state`` back
  unchanged.

Controllers are pure: nothing about an episode is kept in attributes, so one
object serves any number of envs (``state`` carries everything).

A controller sees only observations and the *nominal* plant
(:meth:`Policy.from_env` reads ``env.unwrapped.nominal_params``, never the
randomised ``env.unwrapped.params``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import CartPoleParams
from ..validation import check_positive

OBS_DIM = 4

# Observations are clipped to this magnitude before a law is evaluated. Any
# state beyond it saturates the force anyway (50 N is reached at errors of
# metres and rad/s, not 1e6), and the bound keeps products such as f1's
# theta_dot^2 or c1 * theta finite in float64 for any finite input (even 1e300).
STATE_CLIP = 1.0e6


def as_observation_batch(observation: Any) -> tuple[np.ndarray, bool]:
    """``observation`` as a float64 ``(n, 4)`` array and whether it was a single ``(4,)`` one.

    Raises ``ValueError`` (naming ``observation``) for any other shape, an
    empty batch, a non-numeric value or a NaN / infinite entry.
    """
    try:
        obs = np.asarray(observation, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"observation must be a numeric array of shape (4,) or (n_envs, 4), "
                         f"got {observation!r}") from None
    single = obs.ndim == 1
    if single:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] != OBS_DIM or obs.shape[0] == 0:
        raise ValueError(f"observation must have shape (4,) or (n_envs, 4) with n_envs >= 1, "
                         f"got shape {np.shape(observation)}")
    if not np.all(np.isfinite(obs)):
        bad = np.argwhere(~np.isfinite(obs))[0]
        raise ValueError(f"observation must be finite (no NaN or inf), got {obs[tuple(bad)]!r} at index "
                         f"{tuple(int(i) for i in bad)}{' of a (4,) observation' if single else ''}")
    return obs, single


def as_episode_start(episode_start: Any, n: int) -> np.ndarray | None:
    """``episode_start`` as a bool ``(n,)`` array (``None`` stays ``None``).

    A scalar applies to every env; otherwise the shape must be ``(n,)``.
    """
    if episode_start is None:
        return None
    try:
        starts = np.asarray(episode_start)
    except (TypeError, ValueError):
        raise ValueError(f"episode_start must be None or booleans of shape ({n},), got {episode_start!r}") from None
    if starts.ndim == 0:
        starts = np.full(n, bool(starts))
    if starts.shape != (n,):
        raise ValueError(f"episode_start must be None, a bool or of shape ({n},) for {n} env(s), "
                         f"got shape {starts.shape}")
    if starts.dtype != bool:
        if not np.issubdtype(starts.dtype, np.number) or not np.all(np.isin(starts, (0, 1))):
            raise ValueError(f"episode_start must hold booleans, got {episode_start!r}")
        starts = starts.astype(bool)
    return starts


def sat(x: np.ndarray) -> np.ndarray:
    """The saturation function ``sat(x) = x`` for ``|x| <= 1``, ``sign(x)`` beyond."""
    return np.clip(x, -1.0, 1.0)


SWITCHING = {"sat": sat, "sign": np.sign, "tanh": np.tanh}
"""Switching functions ``sw`` applied to ``S g / phi`` (``sign`` ignores ``phi``)."""


def _get_attr(env: Any, name: str) -> Any:
    """Attribute ``name`` of the (possibly wrapped, possibly vectorised) env."""
    unwrapped = getattr(env, "unwrapped", None)
    if unwrapped is not None and hasattr(unwrapped, name):
        return getattr(unwrapped, name)
    if hasattr(env, "get_attr"):  # SB3 VecEnv or gymnasium VectorEnv: one value per sub-env
        values = list(env.get_attr(name))
        first = values[0]
        for other in values[1:]:
            if other != first:
                raise ValueError(f"env's sub-envs disagree on {name}: {first!r} vs {other!r}; "
                                 f"one controller needs one nominal plant")
        return first
    if hasattr(env, name):
        return getattr(env, name)
    raise ValueError(f"env {env!r} has no attribute {name!r} (expected a smc_gym CartPoleEnv, a wrapper of one, "
                     f"or a vector env of them)")


def env_settings(env: Any) -> dict[str, Any]:
    """``dt`` (s), ``max_force`` (N) and the *nominal* ``params`` of ``env``.

    Works with a :class:`~smc_gym.env.CartPoleEnv`, any gymnasium wrapper of
    one, an SB3 ``VecEnv`` or a gymnasium ``VectorEnv`` of them (all sub-envs
    must agree). Never reads ``env.unwrapped.params`` (the true, possibly
    randomised plant): a controller knows only the nominal model.
    """
    params = _get_attr(env, "nominal_params")
    if not isinstance(params, CartPoleParams):
        raise ValueError(f"env's nominal_params must be a CartPoleParams, got {params!r}")
    return {"dt": float(_get_attr(env, "dt")), "max_force": float(_get_attr(env, "max_force")), "params": params}


class Policy:
    """Base class of the controllers: the SB3 ``predict`` contract.

    Subclasses implement :meth:`_predict` on a float64 ``(n, 4)`` batch with a
    state already initialised; :meth:`predict` handles shapes, checks and
    ``episode_start``.

    Args:
        params: nominal plant parameters (a controller never sees the true ones).
        dt: control period in s (the adaptive laws integrate with it).
        max_force: N; action = clip(force / max_force, -1, 1).
        name: short label used as a table's row name.
    """

    name: str = "policy"
    stateful: bool = False

    def __init__(self, params: CartPoleParams | None = None, dt: float = 0.01, max_force: float = 50.0,
                 name: str | None = None) -> None:
        if params is None:
            params = CartPoleParams()
        if not isinstance(params, CartPoleParams):
            raise ValueError(f"params must be a CartPoleParams, got {params!r}")
        self.params = params
        self.dt = check_positive("dt", dt)
        self.max_force = check_positive("max_force", max_force)
        if name is not None:
            if not isinstance(name, str) or not name:
                raise ValueError(f"name must be a non-empty string, got {name!r}")
            self.name = name

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> Policy:
        """A controller for ``env``: its ``dt``, ``max_force`` and nominal parameters.

        Args:
            env: a CartPoleEnv, a wrapper of one, or a vector env of them.
            **overrides: any constructor argument (they win over the env's values).
        """
        kwargs = env_settings(env)
        kwargs.update(overrides)
        return cls(**kwargs)

    # -------------------------------------------------------------- state

    def initial_state(self, n_envs: int) -> np.ndarray | None:
        """The memory of ``n_envs`` fresh episodes (``None`` for a stateless controller)."""
        return None

    def _prepare_state(self, state: Any, starts: np.ndarray | None, n: int) -> np.ndarray | None:
        if not self.stateful:
            return None
        if state is None:
            return self.initial_state(n)
        try:
            memory = np.array(state, dtype=np.float64)  # a copy: the caller's array is never changed
        except (TypeError, ValueError):
            raise ValueError(f"state must be None or a float array of shape ({n},), got {state!r}") from None
        if memory.shape != (n,):
            raise ValueError(f"state must be None or of shape ({n},) for {n} env(s), got shape {memory.shape}")
        if not np.all(np.isfinite(memory)):
            raise ValueError(f"state must be finite, got {state!r}")
        if starts is not None and starts.any():
            memory[starts] = self.initial_state(n)[starts]
        return memory

    # ------------------------------------------------------------ predict

    def _predict(self, obs: np.ndarray, memory: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray | None, dict[str, np.ndarray]]:
        """Action ``(n,)`` float64 in [-1, 1], next memory, diagnostics, for a checked batch."""
        raise NotImplementedError

    def _run(self, observation: Any, state: Any, episode_start: Any
             ) -> tuple[np.ndarray, Any, dict[str, np.ndarray]]:
        obs, single = as_observation_batch(observation)
        n = obs.shape[0]
        starts = as_episode_start(episode_start, n)
        memory = self._prepare_state(state, starts, n)
        action, new_memory, diagnostics = self._predict(obs, memory)
        action = action.astype(np.float32).reshape(n, 1)
        if single:
            action = action[0]
        return action, (new_memory if self.stateful else state), diagnostics

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The action for ``observation`` (SB3's contract; see the module docstring).

        Args:
            observation: ``(4,)`` or ``(n_envs, 4)``: ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``.
            state: ``None`` or the state returned by the previous call.
            episode_start: ``None``, a bool, or bools of shape ``(n_envs,)``; True
                re-initialises that env's memory before acting.
            deterministic: accepted for SB3 compatibility; the controllers are deterministic.

        Returns:
            ``(action, state)``: float32 action of shape ``(1,)`` / ``(n_envs, 1)``
            in ``[-1, 1]`` and the state to pass to the next call.
        """
        action, state, _ = self._run(observation, state, episode_start)
        return action, state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, dt={self.dt}, max_force={self.max_force})"
