"""Argument checks: one message form for every constructor of the package.

A wrong *type* raises ``TypeError``, a wrong *value* ``ValueError`` (as
Gymnasium and the standard library do); every message names the argument, the
value it got and what is allowed, e.g.
``ValueError: param_noise must be a number in [0, 1), got 1.5``.

* :func:`check_number` -- a real number (never a bool), finite, optionally an
  integer and within bounds;
* :func:`lookup` -- a name in a registry (task, model, disturbance, reference).

A positive gain is ``check_number("K", K, low=0, low_open=True)``, a
non-negative one ``check_number("sigma", sigma, low=0)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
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
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return registry[value]

