"""The policy contract, the base class of the controllers and its input checks.

A :class:`Policy` is anything with Stable-Baselines3's ``predict``::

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

:class:`Controller` is the base class of this package's controllers: a
subclass implements one public method, :meth:`Controller.compute_action`, on a
checked float64 ``(n, 4)`` batch, and inherits ``predict`` (shapes, checks,
``episode_start``, the memory). Controllers are pure: nothing about an episode
is kept in attributes, so one object serves any number of envs (``state``
carries everything). See ``docs/controllers.md`` for the laws and an example.

A controller sees only observations and the *nominal* plant
(:meth:`Controller.from_env` reads ``env.unwrapped.nominal_params``, never the
randomised ``env.unwrapped.params``).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..dynamics import CartPoleParams
from ..validation import check_number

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
    bad = first_non_finite(obs)
    if bad is not None:
        raise ValueError(f"observation must be finite (no NaN or inf), got {obs[bad]!r} at index "
                         f"{bad}{' of a (4,) observation' if single else ''}")
    return obs, single


def first_non_finite(values: np.ndarray) -> tuple[int, ...] | None:
    """The index of the first NaN or infinite entry of ``values``, ``None`` where every entry is finite.

    One sum is cheaper than an elementwise test and is finite whenever every entry is (an overflow to
    inf of finite entries only sends the check to the elementwise test, which then passes)."""
    if math.isfinite(values.sum()) or np.all(np.isfinite(values)):
        return None
    return tuple(int(i) for i in np.argwhere(~np.isfinite(values))[0])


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


def clip(x: np.ndarray, low: float, high: float) -> np.ndarray:
    """``np.clip(x, low, high)``, the same numbers (NaN stays NaN), at half its cost.

    Speed: ``np.clip``'s Python-level argument handling costs ~3 us a call, two
    ufuncs ~1.5 us; the sliding-mode law clips six times per step, and its
    ``predict`` costs about as much as a step of the native vector env, so the
    evaluation harness's time is partly this (profile of ``baselines/evaluate.py``).
    """
    return np.minimum(np.maximum(x, low), high)


def sat(x: np.ndarray) -> np.ndarray:
    """The saturation function ``sat(x) = x`` for ``|x| <= 1``, ``sign(x)`` beyond."""
    return clip(x, -1.0, 1.0)


SWITCHING = {"sat": sat, "sign": np.sign, "tanh": np.tanh}
"""Switching functions ``sw`` applied to ``S g / phi`` (``sign`` ignores ``phi``)."""


def times_transpose(X: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``X @ M.T`` for a batch ``X`` of rows, one column of ``X`` at a time: each row's result is a
    fixed sequence of products and sums, the same bits whatever the batch's size (a BLAS product's
    blocking, and so its last bit, depends on it; the evaluation cuts a batch's rows as episodes end)."""
    out = X[:, :1] * M[:, 0]
    for j in range(1, M.shape[1]):
        out += X[:, j:j + 1] * M[:, j]
    return out


def compiled_module(name: str) -> Any:
    """The compiled module ``smc_gym.controllers.<name>`` (``compiled``, ``compiled_observers``),
    imported at its first use: it imports numba, which a controller's numpy form does not need."""
    return importlib.import_module(f"{__package__}.{name}")


def env_attribute(env: Any, name: str) -> Any:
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


def check_full_state(env: Any, who: str) -> None:
    """Refuse an env whose observation is not the full state (``observe="positions"``): a
    full-state law reads the velocities, which that observation does not hold.

    Raises:
        ValueError: ``env.observe`` is not ``"state"`` (an env of another kind, without it, passes).
    """
    try:
        observe = env_attribute(env, "observe")
    except ValueError:
        return
    if observe != "state":
        raise ValueError(f"{who}.from_env: the env observes {observe!r}, but {who} is a full-state law that reads "
                         f"[theta, theta_dot, x - x_d, x_dot - x_dot_d]; make the env with observe='state' (the "
                         f"default), or estimate the velocities with an observer first")


def env_settings(env: Any) -> dict[str, Any]:
    """``dt`` (s), ``max_force`` (N) and the *nominal* ``params`` of ``env``.

    Works with a :class:`~smc_gym.env.CartPoleEnv`, any gymnasium wrapper of
    one, an SB3 ``VecEnv`` or a gymnasium ``VectorEnv`` of them (all sub-envs
    must agree). Never reads ``env.unwrapped.params`` (the true, possibly
    randomised plant): a controller knows only the nominal model.
    """
    params = env_attribute(env, "nominal_params")
    if not isinstance(params, CartPoleParams):
        raise ValueError(f"env's nominal_params must be a CartPoleParams, got {params!r}")
    return {"dt": float(env_attribute(env, "dt")), "max_force": float(env_attribute(env, "max_force")),
            "params": params}


def env_disturbance_bound(env: Any) -> float:
    """The bound ``D`` (m/s^2) that ``env``'s disturbance declares, ``|d(t)| <= D``
    (``inf`` for a plain callable ``d(t)``): design knowledge a controller may use, as it
    uses the nominal plant. An env of another kind, which declares nothing, gives ``inf``."""
    try:
        return float(env_attribute(env, "disturbance_bound"))
    except ValueError:
        return float("inf")


def env_sensor_noise(env: Any) -> tuple[float, float, float, float]:
    """The standard deviations of ``env``'s observation noise ``(rad, rad/s, m, m/s)`` (its
    ``obs_noise``): sensor knowledge an observer's design may use, as a controller uses the nominal
    plant. An env of another kind, which declares none, gives zeros."""
    try:
        config = env_attribute(env, "config")
    except ValueError:
        return (0.0, 0.0, 0.0, 0.0)
    stds = getattr(config, "obs_noise_std", None)
    if stds is None:
        return (0.0, 0.0, 0.0, 0.0)
    return tuple(float(s) for s in stds)  # type: ignore[return-value]


@runtime_checkable
class Policy(Protocol):
    """The Stable-Baselines3 ``predict`` contract (module docstring): what the
    evaluation harness runs (the controllers, SB3 models, the PPO adapter)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


class ControlStep(NamedTuple):
    """What :meth:`Controller.compute_action` returns for a batch of ``n`` observations.

    Attributes:
        action: ``(n,)`` (or ``(n, 1)``) actions in ``[-1, 1]`` (force / ``max_force``).
        memory: the next per-env memory, float64 ``(n,)``, for a stateful controller; ``None`` otherwise.
        diagnostics: name -> ``(n,)`` values of the law's internals (``predict_with_diagnostics``).
    """

    action: np.ndarray
    memory: np.ndarray | None = None
    diagnostics: Mapping[str, np.ndarray] = {}


class Controller:
    """Base class of the controllers: the SB3 ``predict`` contract around one law.

    A subclass implements :meth:`compute_action` (the law on a checked batch)
    and, if it keeps per-env memory, sets ``stateful = True`` and overrides
    :meth:`initial_state`. :meth:`predict` handles shapes, checks and
    ``episode_start``.

    Args:
        params: nominal plant parameters (a controller never sees the true ones).
        dt: control period in s (the adaptive laws integrate with it).
        max_force: N; action = clip(force / max_force, -1, 1).
        name: short label used as a table's row name.
    """

    name: str = "policy"
    stateful: bool = False
    # Whether the memory is an adaptive gain, which the evaluation records as ``final_K_hat``
    # (False for a memory of another kind, e.g. the super-twisting law's integral state).
    state_is_gain: bool = True

    def __init__(self, params: CartPoleParams | None = None, dt: float = 0.01, max_force: float = 50.0,
                 name: str | None = None) -> None:
        if params is None:
            params = CartPoleParams()
        if not isinstance(params, CartPoleParams):
            raise ValueError(f"params must be a CartPoleParams, got {params!r}")
        self.params = params
        self.dt = check_number("dt", dt, low=0, low_open=True)
        self.max_force = check_number("max_force", max_force, low=0, low_open=True)
        if name is not None:
            if not isinstance(name, str) or not name:
                raise ValueError(f"name must be a non-empty string, got {name!r}")
            self.name = name

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> Controller:
        """A controller for ``env``: its ``dt``, ``max_force`` and nominal parameters.

        Args:
            env: a CartPoleEnv, a wrapper of one, or a vector env of them.
            **overrides: any constructor argument (they win over the env's values).
        """
        check_full_state(env, cls.__name__)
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

    # ------------------------------------------------------------ the law

    def compute_action(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep | np.ndarray:
        """The law: the actions for a batch of observations. Implement this in a subclass.

        Args:
            obs: float64 ``(n, 4)``, checked finite: ``[theta, theta_dot, x - x_d, x_dot - x_dot_d]``.
            memory: float64 ``(n,)``, each env's memory before this step (already
                re-initialised where an episode starts), or ``None`` for a stateless controller.

        Returns:
            the actions, an ``(n,)`` array in ``[-1, 1]``, or a :class:`ControlStep`
            ``(action, memory, diagnostics)`` (a stateful controller must return one,
            with the next memory).
        """
        raise NotImplementedError(f"{type(self).__name__} must implement compute_action(obs, memory), returning "
                                  f"the (n,) actions or a ControlStep(action, memory, diagnostics)")

    def _checked_step(self, obs: np.ndarray, memory: np.ndarray | None) -> ControlStep:
        out = self.compute_action(obs, memory)
        n = obs.shape[0]
        expected = ("the (n,) actions or a ControlStep(action, memory, diagnostics)" if not self.stateful
                    else "a ControlStep(action, memory, diagnostics) with memory of shape (n,)")
        where = f"{type(self).__name__}.compute_action(obs, memory) must return {expected} for n = {n}"
        if isinstance(out, np.ndarray):
            out = ControlStep(out)
        elif not isinstance(out, ControlStep):
            kind = f"a tuple of {len(out)} values" if isinstance(out, tuple) else type(out).__name__
            raise TypeError(f"{where}; got {kind}")
        action = np.asarray(out.action)
        if action.shape not in ((n,), (n, 1)):
            raise ValueError(f"{where}; got action of shape {action.shape}")
        if self.stateful and (out.memory is None or np.shape(out.memory) != (n,)):
            raise ValueError(f"{where}; got memory {out.memory if out.memory is None else np.shape(out.memory)}")
        return out

    def _run(self, observation: Any, state: Any, episode_start: Any,
             step: Callable[[np.ndarray, np.ndarray | None], ControlStep] | None = None
             ) -> tuple[np.ndarray, Any, Mapping[str, np.ndarray]]:
        # step: the law on the checked batch, _checked_step (the subclass's compute_action) unless given
        # (the sliding-mode controllers' compiled predict passes theirs).
        obs, single = as_observation_batch(observation)
        n = obs.shape[0]
        starts = as_episode_start(episode_start, n)
        memory = self._prepare_state(state, starts, n)
        action, new_memory, diagnostics = (step or self._checked_step)(obs, memory)
        action = np.asarray(action).astype(np.float32).reshape(n, 1)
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


class DiagnosticController(Controller):
    """A :class:`Controller` that also offers ``predict_with_diagnostics``, so
    that the evaluation harness records the ``diagnostics`` of its
    :class:`ControlStep` at every step."""

    def predict_with_diagnostics(self, observation: Any, state: Any = None, episode_start: Any = None,
                                 deterministic: bool = True) -> tuple[np.ndarray, Any, Mapping[str, np.ndarray]]:
        """:meth:`predict` plus the ``diagnostics`` that :meth:`compute_action` returned.

        Returns ``(action, state, diagnostics)``; ``action`` and ``state`` are exactly :meth:`predict`'s.
        """
        return self._run(observation, state, episode_start)


__all__ = [
    "OBS_DIM", "STATE_CLIP", "SWITCHING", "ControlStep", "Controller", "DiagnosticController", "Policy",
    "as_episode_start", "as_observation_batch", "clip", "compiled_module", "env_settings", "first_non_finite",
    "sat", "times_transpose",
]
