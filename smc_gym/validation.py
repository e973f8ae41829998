"""Argument checks: one message form for every constructor of the package.

A wrong *type* raises ``TypeError``, a wrong *value* ``ValueError`` (as
Gymnasium and the standard library do); every message names the argument, the
value it got and what is allowed, e.g.
``ValueError: param_noise must be a number in [0, 1), got 1.5``.

* :func:`check_number` -- a real number (never a bool), finite, optionally an
  integer and within bounds;
* :func:`lookup` -- a name in a registry (task, model, disturbance, reference), with the
  nearest registered name for a typo (:func:`did_you_mean`);
* :func:`as_action_array`, :func:`check_finite_actions` -- the actions of a
  single env (shape ``(1,)``) and of a vector env (``(n, 1)``);
* :func:`check_finite_returns` -- what a user's disturbance or reference
  callable returned.

A positive gain is ``check_number("K", K, low=0, low_open=True)``, a
non-negative one ``check_number("sigma", sigma, low=0)``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

_REAL_TYPES = (int, float, np.integer, np.floating)
_INTEGER_TYPES = (int, np.integer)


def is_number(value: Any) -> bool:
    """``True`` for a real number of Python or numpy; ``False`` for a bool
    (an ``int`` subclass, but ``True`` is no mass, period or gain) and anything else."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, _REAL_TYPES)


def is_integer(value: Any) -> bool:
    """``True`` for a Python or numpy integer that is not a bool."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, _INTEGER_TYPES)


def _allowed(integer: bool, low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    kind = "an integer" if integer else "a finite number"
    if low is not None and high is not None:
        return f"{'an integer' if integer else 'a number'} in {'(' if low_open else '['}{low:g}, " \
               f"{high:g}{')' if high_open else ']'}"
    if low is not None:
        return f"{kind} {'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f"{kind} {'<' if high_open else '<='} {high:g}"
    return kind


def check_number(name: str, value: Any, *, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False, integer: bool = False) -> Any:
    """``value`` as a Python ``float`` (``int`` with ``integer=True``) if it is a
    finite number within the bounds.

    Args:
        name: the argument's name, as the user wrote it (``"dt"``, ``"Sine.amplitude"``).
        value: what the user passed.
        low, high: bounds, ``None`` for none; inclusive unless ``low_open`` /
            ``high_open``.
        integer: the value must be an integer (a float such as ``2.0`` is refused).

    Raises:
        TypeError: not a number (a bool, a string, ``None``, ...), or not an
            integer where one is needed.
        ValueError: NaN, infinite, or out of bounds.
    """
    allowed = _allowed(integer, low, high, low_open, high_open)
    if not (is_integer(value) if integer else is_number(value)):
        raise TypeError(f"{name} must be {allowed}, got {type(value).__name__} {value!r}")
    number = int(value) if integer else float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    too_low = low is not None and (number <= low if low_open else number < low)
    too_high = high is not None and (number >= high if high_open else number > high)
    if too_low or too_high:
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return number


def did_you_mean(value: Any, allowed: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the allowed name nearest ``value`` (:mod:`difflib`), else ``""``:
    what follows the unknown name in a message."""
    if not isinstance(value, str):
        return ""
    close = difflib.get_close_matches(value, list(allowed), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def lookup(name: str, value: Any, registry: Mapping[str, T], alternatives: str = "") -> T:
    """``registry[value]`` for a registered name.

    Args:
        name: the argument's name (``"task"``).
        value: what the user passed; must be one of the registry's keys.
        registry: names to objects.
        alternatives: what else the caller accepts besides a name, for the
            message (``"a Task"``); the caller handles those before calling.

    Raises:
        TypeError: ``value`` is not a string.
        ValueError: ``value`` is an unknown name.
    """
    allowed = f"one of {tuple(registry)}" + (f" or {alternatives}" if alternatives else "")
    if not isinstance(value, str):
        raise TypeError(f"{name} must be {allowed}, got {type(value).__name__} {value!r}")
    if value not in registry:
        raise ValueError(f"{name} must be {allowed}, got {value!r}{did_you_mean(value, registry)}")
    return registry[value]


def as_action_array(actions: Any, shape: tuple[int, ...], name: str = "actions") -> np.ndarray:
    """``actions`` as a C-contiguous float array of ``shape``: as given if it is
    a float32 or float64 one, else converted to float64.

    Raises:
        ValueError: not numbers, or another shape (the message names ``name``,
            the shape and the value). Finiteness is :func:`check_finite_actions`'s.
    """
    if type(actions) is np.ndarray and actions.shape == shape and actions.dtype in (np.float32, np.float64) \
            and actions.flags.c_contiguous:
        return actions
    try:
        arr = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number array of shape {shape}, got {actions!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got shape {arr.shape}: {actions!r}")
    return np.ascontiguousarray(arr)


def check_finite_actions(actions: np.ndarray, held: np.ndarray | None = None, name: str = "actions") -> None:
    """``ValueError`` naming ``name`` and the first NaN or infinite value of
    ``actions`` (of an env not ``held``: the envs whose actions are not read; for a
    batch ``(n, 1)``, the env too)."""
    finite = np.isfinite(actions.reshape(len(actions), -1)[:, 0])
    if finite.all():
        return
    bad = np.flatnonzero(~finite if held is None else ~finite & ~held)
    if bad.size:
        i = int(bad[0])
        where = f" for env {i}" if actions.ndim == 2 else ""
        raise ValueError(f"{name} must be finite, got {float(actions.reshape(len(actions), -1)[i, 0])!r}{where}")


def check_finite_returns(name: str, values: Any, times: Any) -> None:
    """``ValueError`` naming the callable ``name``, the value and the first
    time (s) at which one of its ``values`` (``times`` of the same shape) is
    not finite: a user's disturbance or reference that returns NaN would
    otherwise make the episode diverge silently."""
    values = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        first = tuple(np.argwhere(bad)[0])
        raise ValueError(f"{name} returned {float(values[first])!r} at t={float(np.asarray(times)[first]):.6g} s; "
                         f"it must return finite numbers")
