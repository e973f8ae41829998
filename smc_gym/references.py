"""Reference trajectories for the cart: ``t -> (x_d, x_dot_d, x_ddot_d)``.

The pendulum's reference is always upright (``theta_d = theta_dot_d = 0``).
A reference is any callable of the time ``t`` (s) returning the desired cart
position (m), velocity (m/s) and acceleration (m/s^2). The built-in ones are
small frozen dataclasses; a user's own callable is accepted by the env as is,
after one check at ``t = 0``.

Each built-in reference also has :meth:`batch`, the same trajectory for an
array of times (the vector env, where every env has its own clock).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .validation import lookup

ReferenceFn = Callable[[float], tuple[float, float, float]]


@dataclass(frozen=True)
class Constant:
    """``x_d = position`` (m), at rest. The stabilisation task's ``x_d = 0``."""

    position: float = 0.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        return self.position, 0.0, 0.0

    def batch(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zeros = np.zeros_like(t, dtype=np.float64)
        return zeros + self.position, zeros, zeros.copy()


@dataclass(frozen=True)
class Ramp:
    """``x_d = slope t`` (m), ``x_dot_d = slope`` (m/s); the thesis's ``x_d = t`` (III.6.1)."""

    slope: float = 1.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        return self.slope * t, self.slope, 0.0

    def batch(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=np.float64)
        return self.slope * t, np.full_like(t, self.slope), np.zeros_like(t)


@dataclass(frozen=True)
class Square:
    """The thesis's square wave (III.7.1): ``x_d = low`` for ``t_on <= t <= t_off``,
    else ``high``; ``x_dot_d = x_ddot_d = 0`` (the jumps are steps, not ramps)."""

    high: float = 2.0
    low: float = -2.0
    t_on: float = 20.0
    t_off: float = 40.0

    def __call__(self, t: float) -> tuple[float, float, float]:
        return (self.low if self.t_on <= t <= self.t_off else self.high), 0.0, 0.0

    def batch(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=np.float64)
        inside = (t >= self.t_on) & (t <= self.t_off)
        return np.where(inside, self.low, self.high), np.zeros_like(t), np.zeros_like(t)


# The reference=... names of the env, each a factory of the built-in reference.
REFERENCES: dict[str, Callable[[], ReferenceFn]] = {"constant": Constant, "ramp": Ramp, "square": Square}
REFERENCE_NAMES: tuple[str, ...] = tuple(REFERENCES)


def make_reference(reference: str | ReferenceFn) -> ReferenceFn:
    """Turn the env's ``reference=`` argument into a reference callable.

    A name (``"constant"``, ``"ramp"``, ``"square"``) gives the built-in
    reference; a callable is checked once: ``reference(0.0)`` must return
    three finite numbers ``(x_d, x_dot_d, x_ddot_d)`` (else ``ValueError``).
    An unknown name raises ``ValueError``, anything else ``TypeError``.
    """
    if not callable(reference):
        return lookup("reference", reference, REFERENCES, "a callable t -> (x_d, x_dot_d, x_ddot_d)")()
    value = reference(0.0)
    try:
        triple = tuple(float(v) for v in value)
    except TypeError:
        triple = ()
    if len(triple) != 3 or not all(math.isfinite(v) for v in triple):
        raise ValueError(f"reference callable must return three finite numbers (x_d, x_dot_d, x_ddot_d); "
                         f"reference(0.0) returned {value!r}")
    return reference


def reference_batch(reference: ReferenceFn, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``reference`` at an array of times: the built-in's vectorised
    :meth:`batch` where it has one, else one call per time."""
    batch = getattr(reference, "batch", None)
    if batch is not None:
        return batch(t)
    values = np.array([tuple(reference(float(ti))) for ti in np.asarray(t).ravel()], dtype=np.float64)
    return values[:, 0], values[:, 1], values[:, 2]
