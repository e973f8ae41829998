"""Argument checks shared by the env and the controllers: one message format,
naming the argument, the value and what is allowed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _is_number(value: Any) -> bool:
    # bool is an int subclass, but True is no mass, period or gain.
    return not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))


def check_positive(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite number > 0, else ``ValueError`` naming ``name``."""
    if not _is_number(value) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def check_nonnegative(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite number >= 0, else ``ValueError`` naming ``name``."""
    if not _is_number(value) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)
