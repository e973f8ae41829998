"""The shared argument checks: TypeError for a wrong type, ValueError for a
wrong value, messages naming the argument, the value and what is allowed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smc_gym.validation import check_number, is_integer, is_number, lookup


def test_numbers_of_python_and_numpy_but_never_bools() -> None:
    assert all(is_number(v) for v in (1, 1.5, np.float32(2), np.int64(3), -0.0))
    assert not any(is_number(v) for v in (True, np.bool_(False), "1", None, [1], 1j))
    assert is_integer(3) and is_integer(np.int8(3))
    assert not any(is_integer(v) for v in (3.0, True, "3"))


def test_check_number_returns_python_floats_and_ints() -> None:
    value = check_number("dt", np.float32(0.5), low=0.0, low_open=True)
    assert value == 0.5 and type(value) is float
    count = check_number("substeps", np.int64(4), low=1, integer=True)
    assert count == 4 and type(count) is int


@pytest.mark.parametrize("value, kwargs, message", [
    (0.0, {"low": 0.0, "low_open": True}, "x must be a finite number > 0, got 0.0"),
    (-1, {"low": 0.0}, "x must be a finite number >= 0, got -1"),
    (1.0, {"low": 0.0, "high": 1.0, "high_open": True}, r"x must be a number in \[0, 1\), got 1.0"),
    (5, {"high": 2.0}, "x must be a finite number <= 2, got 5"),
    (math.nan, {}, "x must be a finite number, got nan"),
    (math.inf, {"low": 0.0}, "x must be a finite number >= 0, got inf"),
    (0, {"low": 1, "integer": True}, "x must be an integer >= 1, got 0"),
])
def test_wrong_values_raise_value_errors_saying_what_is_allowed(value, kwargs, message) -> None:
    with pytest.raises(ValueError, match=f"^{message}$"):
        check_number("x", value, **kwargs)


@pytest.mark.parametrize("value, kwargs", [("1", {}), (True, {}), (None, {"low": 0.0}), (2.0, {"integer": True}),
                                           ([1.0], {})])
def test_wrong_types_raise_type_errors_naming_the_argument_and_value(value, kwargs) -> None:
    with pytest.raises(TypeError, match=rf"^x must be .*, got {type(value).__name__} "):
        check_number("x", value, **kwargs)


def test_bounds_are_inclusive_unless_open() -> None:
    assert check_number("x", 0.0, low=0.0) == 0.0 and check_number("x", 1.0, high=1.0) == 1.0
    with pytest.raises(ValueError):
        check_number("x", 1.0, high=1.0, high_open=True)


def test_lookup_one_message_form() -> None:
    registry = {"a": 1, "b": 2}
    assert lookup("kind", "b", registry) == 2
    with pytest.raises(ValueError, match=r"^kind must be one of \('a', 'b'\) or a Thing, got 'c'$"):
        lookup("kind", "c", registry, "a Thing")
    with pytest.raises(TypeError, match=r"^kind must be one of \('a', 'b'\), got int 3$"):
        lookup("kind", 3, registry)


def test_positive_and_non_negative_gains_name_the_argument_value_and_bound() -> None:
    assert check_number("K", 2, low=0, low_open=True) == 2.0 and check_number("K_min", 0, low=0) == 0.0
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match=rf"^K must be a finite number > 0, got {bad!r}$"):
            check_number("K", bad, low=0, low_open=True)
    for bad in ("5", True, None):
        with pytest.raises(TypeError, match=r"^K must be a finite number > 0, got \w+ "):
            check_number("K", bad, low=0, low_open=True)
    with pytest.raises(ValueError, match=r"^sigma must be a finite number >= 0, got -1e-09$"):
        check_number("sigma", -1e-9, low=0)
    with pytest.raises(ValueError, match=r"^sigma must be a finite number >= 0, got inf$"):
        check_number("sigma", math.inf, low=0)
