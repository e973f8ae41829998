"""A full-state controller behind an observer: a policy that reads only the measured positions.

:class:`OutputFeedback` keeps, per env, its observer's state (:mod:`.observers`), the last
measured cart error, the force it commanded and the inner controller's own memory (``asmc``'s
``K_hat``), all in ``predict``'s ``state``, so one object serves any number of envs and
``episode_start`` restarts an env's observer and controller together.

It reads the positions ``[theta, x - x_d]``: the ``(n, 2)`` observation of an
``observe="positions"`` env, or columns 0 and 2 of the full ``(n, 4)`` one (the same numbers, noise
included, bit for bit), never its velocities. So it runs beside the full-state laws in one vector
env, as the evaluation and the robustness study run every policy, and on a positions env alone,
as the shipped ``ppo-pos`` does. The factories (``from_env``, the named baselines ``asmc-levant``,
``asmc-hgo`` and ``lqg``) build from either kind of env.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..validation import check_number
from .base import STATE_CLIP, Controller, as_episode_start, clip, env_settings, first_non_finite
from .observers import FULL, POSITIONS, Observer

# Where the cart's error is in the measurement y = [theta, x - x_d], and in the observer's state.
CART = 1
CART_COLUMN = POSITIONS[CART]


def as_positions(observation: Any) -> tuple[np.ndarray, bool]:
    """``observation`` as the float64 ``(n, 2)`` measured positions and whether it was a single one.

    Takes ``(2,)`` / ``(n, 2)`` positions or ``(4,)`` / ``(n, 4)`` full observations (their columns
    0 and 2). Raises ``ValueError`` (naming ``observation``) for another shape, an empty batch, a
    non-numeric value or a NaN / infinite measured entry.
    """
    try:
        obs = np.asarray(observation, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"observation must be a numeric array of shape (2,), (4,), (n_envs, 2) or (n_envs, 4), "
                         f"got {observation!r}") from None
    single = obs.ndim == 1
    if single:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] not in (2, FULL) or obs.shape[0] == 0:
        raise ValueError(f"observation must have shape (2,) or (n_envs, 2) (the positions [theta, x - x_d]) or "
                         f"(4,) or (n_envs, 4) (a full observation, of which columns 0 and 2 are read), with "
                         f"n_envs >= 1; got shape {np.shape(observation)}")
    y = obs[:, list(POSITIONS)] if obs.shape[1] == FULL else obs
    bad = first_non_finite(y)
    if bad is not None:
        raise ValueError(f"observation's measured positions must be finite (no NaN or inf), got "
                         f"{y[bad]!r} at (env, position) {bad}")
    return clip(y, -STATE_CLIP, STATE_CLIP), single


class OutputFeedback:
    """A full-state :class:`~smc_gym.controllers.base.Controller` fed by an :class:`Observer`'s
    estimate: the SB3 ``predict`` contract on the measured positions (module docstring).

    Each call, per env: if the measured cart error moved by more than ``reference_step`` since the
    last call, the observer's cart estimate moves with it (a step of the reference, such as the
    square wave's 4 m jumps, is no motion: the full observation's ``e4 = x_dot - x_dot_d`` has no
    impulse there, ``x_dot_d = 0``, and a differentiator that saw the step would report one); the
    observer advances one period with the new measurement and the force commanded over the last
    period; the controller acts on the estimate. At an episode's start the observer restarts at the
    measured positions with zero velocities, and the controller's memory restarts too.

    Args:
        controller: the full-state law (any ``Controller``; its ``predict`` is called on the estimate).
        observer: the estimator.
        name: the label in tables (default ``"<controller>-<observer>"``).
        reference_step: m, a change of the measured cart error in one period beyond which it is taken
            as a reference step (``None``: never). 1 m in 0.01 s is 100 m/s, ten times any speed a cart
            of the tasks reaches, and 70 standard deviations of the one-period change of the default
            sensor noise (0.01 m).

    ``state`` (``predict``): float64 ``(n_envs, observer.size + 2 + m)``: the observer's state, the
    last measured cart error, the last commanded force (N), and the controller's memory (``m = 1``
    for a stateful controller, else 0). ``None`` starts every env.
    """

    stateful = True
    # The memory is no gain: the evaluation's records leave it out of final_K_hat.
    state_is_gain = False
    observe = "positions"

    def __init__(self, controller: Controller, observer: Observer, name: str | None = None,
                 reference_step: float | None = 1.0) -> None:
        if not isinstance(controller, Controller):
            raise TypeError(f"controller must be a smc_gym Controller (its predict reads the full state), got "
                            f"{type(controller).__name__} {controller!r}")
        if not isinstance(observer, Observer):
            raise TypeError(f"observer must be a smc_gym Observer, got {type(observer).__name__} {observer!r}")
        if not math.isclose(observer.dt, controller.dt):
            raise ValueError(f"observer.dt ({observer.dt}) must equal controller.dt ({controller.dt}): both run at "
                             f"the control period")
        self.controller, self.observer = controller, observer
        if name is not None and (not isinstance(name, str) or not name):
            raise ValueError(f"name must be a non-empty string, got {name!r}")
        self.name = name or f"{controller.name}-{observer.name}"
        self.reference_step = None if reference_step is None else \
            check_number("reference_step", reference_step, low=0, low_open=True)
        self.width = observer.size + 2 + (1 if controller.stateful else 0)

    @classmethod
    def from_env(cls, env: Any, controller: type[Controller] | Controller, observer: type[Observer] | Observer,
                 name: str | None = None, reference_step: float | None = 1.0,
                 controller_kwargs: dict[str, Any] | None = None, **observer_kwargs: Any) -> OutputFeedback:
        """An output-feedback policy for ``env`` (full-state or ``observe="positions"``).

        Args:
            env: a CartPoleEnv, a wrapper of one, or a vector env of them.
            controller: a Controller class, built with the env's ``dt``, ``max_force`` and nominal
                parameters plus ``controller_kwargs``, or an instance, used as it is.
            observer: an Observer class, built by its ``from_env(env, **observer_kwargs)``, or an instance.
            name, reference_step: as the class's.
        """
        if isinstance(controller, type):
            if not issubclass(controller, Controller):
                raise TypeError(f"controller must be a Controller class or instance, got {controller!r}")
            controller = controller(**{**env_settings(env), **(controller_kwargs or {})})
        if isinstance(observer, type):
            if not issubclass(observer, Observer):
                raise TypeError(f"observer must be an Observer class or instance, got {observer!r}")
            observer = observer.from_env(env, **observer_kwargs)  # type: ignore[attr-defined]
        return cls(controller, observer, name=name, reference_step=reference_step)

    # The nominal model and the clock: the controller's (what the studies read of a policy).
    @property
    def params(self) -> Any:
        return self.controller.params

    @property
    def dt(self) -> float:
        return self.controller.dt

    @property
    def max_force(self) -> float:
        return self.controller.max_force

    def initial_state(self, observation: Any) -> np.ndarray:
        """The state of fresh episodes whose first observation is ``observation``."""
        y, _ = as_positions(observation)
        return self._fresh(y)

    def _fresh(self, y: np.ndarray) -> np.ndarray:
        state = np.zeros((y.shape[0], self.width))
        k = self.observer.size
        state[:, :k] = self.observer.initial(y)
        state[:, k] = y[:, CART]
        if self.controller.stateful:
            state[:, k + 2] = self.controller.initial_state(y.shape[0])  # type: ignore[index]
        return state

    def _checked_state(self, state: Any, n: int) -> np.ndarray:
        try:
            memory = np.asarray(state, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"state must be None or a float array of shape ({n}, {self.width}), got {state!r}") \
                from None
        if memory.shape != (n, self.width):
            raise ValueError(f"state must be None or of shape ({n}, {self.width}) for {n} env(s) ({self.name}: the "
                             f"observer's {self.observer.size} columns, the last cart error, the last force"
                             f"{', the controller memory' if self.controller.stateful else ''}), got shape "
                             f"{memory.shape}")
        if not math.isfinite(memory.sum()) and not np.all(np.isfinite(memory)):
            raise ValueError(f"state must be finite, got {state!r}")
        return memory

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The action for the measured positions (SB3's contract).

        Args:
            observation: ``(2,)`` / ``(n_envs, 2)`` positions or ``(4,)`` / ``(n_envs, 4)`` full
                observations (columns 0 and 2 read).
            state: ``None`` (every env starts) or the state the previous call returned.
            episode_start: ``None``, a bool or bools ``(n_envs,)``: True restarts that env.
            deterministic: accepted for SB3 compatibility.

        Returns:
            ``(action, state)``: float32 ``(1,)`` / ``(n_envs, 1)`` in ``[-1, 1]``, and the new state
            ``(n_envs, width)`` (a new array: the caller's is never written).
        """
        action, new_state, _ = self._step(observation, state, episode_start, diagnostics=False)
        return action, new_state

    @property
    def predict_with_diagnostics(self) -> Any:
        """:meth:`predict` plus the law's diagnostics (``S1``, ``K``, ...) on the estimate and the
        estimates ``theta_dot_hat``, ``e4_hat`` the law read: ``(action, state, diagnostics)``, the
        action and state exactly :meth:`predict`'s. Only where the law has diagnostics (``asmc``
        has, ``lqr`` has none: then there is no such attribute, as for ``lqr`` itself)."""
        if not hasattr(self.controller, "predict_with_diagnostics"):
            raise AttributeError(f"{self.name}: its controller {self.controller.name} has no predict_with_diagnostics")
        return self._predict_with_diagnostics

    def _predict_with_diagnostics(self, observation: Any, state: Any = None, episode_start: Any = None,
                                  deterministic: bool = True) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        return self._step(observation, state, episode_start, diagnostics=True)

    def _step(self, observation: Any, state: Any, episode_start: Any, diagnostics: bool
              ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        y, single = as_positions(observation)
        n = y.shape[0]
        starts = as_episode_start(episode_start, n)
        if state is None:
            starts = np.ones(n, dtype=bool)
            memory = self._fresh(y)
        else:
            memory = self._checked_state(state, n)
        k = self.observer.size
        new_state = np.empty((n, self.width))
        if not self.observer.compiled_advance(memory, y, k, k + 1, self.reference_step, new_state):
            new_state[:, :k] = self.advance(memory, y)
        z = new_state[:, :k]
        any_start = starts is not None and bool(starts.any())
        if any_start:
            z[starts] = self.observer.initial(y[starts])
        inner = memory[:, k + 2] if self.controller.stateful else None
        estimate = self.observer.estimate(z)
        starts_or_none = starts if any_start else None
        diag: dict[str, np.ndarray] = {}
        if diagnostics:
            action, inner, law = self.controller.predict_with_diagnostics(estimate, inner, starts_or_none)  # type: ignore[attr-defined]
            diag = {**law, "theta_dot_hat": estimate[:, 1].copy(), "e4_hat": estimate[:, 3].copy()}
        else:
            action, inner = self.controller.predict(estimate, inner, starts_or_none)
        action = np.asarray(action, dtype=np.float32).reshape(n, 1)
        new_state[:, k] = y[:, CART]
        new_state[:, k + 1] = self.max_force * action[:, 0].astype(np.float64)
        if self.controller.stateful:
            new_state[:, k + 2] = np.asarray(inner, dtype=np.float64).reshape(n)
        return (action[0] if single else action), new_state, diag

    def advance(self, memory: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The observer's state after this period, the readable form (``predict`` runs the
        observer's compiled copy, :meth:`Observer.compiled_advance`, which gives its bits): the
        cart's estimate shifted by a reference step, then one :meth:`Observer.update` with the
        measurement ``y`` and the force of the last period, both from the checked ``memory``."""
        k = self.observer.size
        z = memory[:, :k].copy()
        if self.reference_step is not None:
            step = y[:, CART] - memory[:, k]
            jumped = np.abs(step) > self.reference_step
            if jumped.any():
                z[jumped, CART_COLUMN] += step[jumped]
        return self.observer.update(z, y, memory[:, k + 1])

    def __repr__(self) -> str:
        return f"OutputFeedback(name={self.name!r}, controller={self.controller!r}, observer={self.observer!r})"
