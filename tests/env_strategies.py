"""Hypothesis strategies for the env's keywords (``gym.make(id, **kwargs)``): for each keyword of
:class:`smc_gym.config.EnvConfig`, values it must accept and values it must refuse, written from
the ``CartPoleEnv`` docstring's Arguments table (not from the checks in ``smc_gym.config``).

``valid_kwargs()`` draws a configuration of accepted values (any subset of the keywords);
``one_invalid_kwargs()`` the same with exactly one keyword set to a value the table excludes,
and returns that keyword's name too. The RK4 step-size bound, the one rule that ties keywords
together (``dt``, ``substeps``, ``params``, ``param_noise``), is :func:`rk4_step_is_stable`,
computed here from the bound as ``docs/physics.md`` states it.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np
from hypothesis import strategies as st

from smc_gym.config import FLOAT32_MAX, KEYWORDS, MAX_ACTION_DELAY, MAX_OBS_NOISE_STD, MIN_DT
from smc_gym.disturbances import BoundedNoise, FunctionDisturbance, NoDisturbance, Sine
from smc_gym.dynamics import CartPoleParams
from smc_gym.references import Constant, Ramp, Square
from smc_gym.tasks import TASKS, Task

TASK_NAMES = tuple(TASKS)


# ------------------------------------------------------------ user callables (picklable)

def sine_disturbance(amplitude: float, frequency: float, t: float) -> float:
    return amplitude * math.sin(frequency * t)


def moving_reference(speed: float, t: float) -> tuple[float, float, float]:
    return speed * t, speed, 0.0


def nan_reference(t: float) -> tuple[float, float, float]:
    return math.nan, 0.0, 0.0


def short_reference(t: float) -> tuple[float, float]:
    return 0.0, 0.0


def not_callable_and_not_a_name() -> Any:
    return st.one_of(st.integers(), st.floats(), st.booleans(), st.lists(st.integers(), max_size=3))


# ------------------------------------------------------------------------ numbers

def finite(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


def not_a_number() -> st.SearchStrategy[Any]:
    """Values that are no real number: a string, a bool, None, a list."""
    return st.one_of(st.text(max_size=4), st.booleans(), st.none(), st.lists(finite(0, 1), max_size=2))


def non_finite() -> st.SearchStrategy[float]:
    return st.sampled_from([math.nan, math.inf, -math.inf])


def positive() -> st.SearchStrategy[float]:
    """Finite numbers > 0 over every order of magnitude."""
    return st.one_of(finite(1e-6, 1e6), st.integers(1, 10**6), finite(5e-324, 1.7e308))


def not_positive() -> st.SearchStrategy[Any]:
    return st.one_of(finite(-1e9, 0.0), st.integers(-10**6, 0), non_finite(), not_a_number())


# --------------------------------------------------------------------- the keywords

def params() -> st.SearchStrategy[CartPoleParams]:
    return st.builds(CartPoleParams, m_p=finite(1e-3, 10.0), m_c=finite(1e-2, 100.0), L=finite(0.05, 5.0),
                     g=finite(0.1, 30.0))


def states(low: float = -2.0, high: float = 2.0) -> st.SearchStrategy[list[float]]:
    return st.lists(finite(low, high), min_size=4, max_size=4)


@st.composite
def state_box(draw: Any, wide: bool = True) -> tuple[list[float], list[float]]:
    """An initial-state box ``low <= high``: mostly within the failure limits of every task
    (|theta| <= 1.5), else anywhere within float32's range (``wide``)."""
    limit = draw(st.sampled_from([1.5, 1.5, 1.5, FLOAT32_MAX] if wide else [1.5]))
    a, b = draw(states(-limit, limit)), draw(states(-limit, limit))
    return [min(x, y) for x, y in zip(a, b)], [max(x, y) for x, y in zip(a, b)]


def references() -> st.SearchStrategy[Any]:
    return st.one_of(
        st.none(), st.sampled_from(["constant", "ramp", "square"]),
        st.builds(Constant, finite(-5, 5)), st.builds(Ramp, finite(-2, 2)),
        st.builds(Square, finite(-3, 3), finite(-3, 3), finite(0, 1), finite(1, 2)),
        st.builds(partial, st.just(moving_reference), finite(-2, 2)))


def disturbances() -> st.SearchStrategy[Any]:
    sine = {"amplitude": finite(0, 5), "frequency": finite(0, 20), "phase": finite(-7, 7)}
    noise = {"bound": finite(0, 5), "bandwidth": finite(1e-3, 50), "n_components": st.integers(1, 16)}
    return st.one_of(
        st.none(), st.sampled_from(["none", "sine", "noise"]),
        st.fixed_dictionaries({"kind": st.just("sine")}, optional=sine),
        st.fixed_dictionaries({"kind": st.just("noise")}, optional=noise),
        st.just({"kind": "none"}),
        st.builds(Sine, **sine), st.builds(BoundedNoise, **noise), st.just(NoDisturbance()),
        st.builds(partial, st.just(sine_disturbance), finite(0, 2), finite(0, 10)),
        st.builds(FunctionDisturbance, st.builds(partial, st.just(sine_disturbance), finite(0, 2), finite(0, 10)),
                  bound=st.just(2.0)))


def tasks() -> st.SearchStrategy[Any]:
    """A task's name or a :class:`~smc_gym.tasks.Task` within the limits its docstring gives."""
    box = state_box(wide=False)
    task = st.builds(
        lambda name, reference, horizon, b, scale, weight, angle, lost: Task(
            name, reference, horizon, tuple(b[0]), tuple(b[1]), scale, weight, angle, lost),
        st.text("abcdefgh", min_size=1, max_size=6), st.sampled_from([Constant(0.0), Ramp(1.0), Square()]),
        finite(0.01, 100.0), box, st.one_of(finite(0.01, 100.0), st.just(math.inf)), finite(0.0, 0.99),
        finite(0.1, math.pi / 2), st.one_of(finite(0.1, 100.0), st.just(math.inf)))
    return st.one_of(st.sampled_from(TASK_NAMES), task)


TASK_FIELDS = ("name", "reference", "horizon", "initial_low", "initial_high", "position_scale", "control_weight",
               "max_angle", "max_position_error")
TASK_INVALID: dict[str, st.SearchStrategy[Any]] = {
    "name": st.one_of(st.just(""), st.integers(), st.none()),
    "reference": st.one_of(st.integers(), st.text(max_size=3), st.none()),
    "horizon": not_positive(),
    "initial_low": st.one_of(st.lists(finite(-1, 1), max_size=3), st.just([0.0, math.nan, 0.0, 0.0]),
                             st.just([9.0, 0.0, 0.0, 0.0]), st.text(max_size=4), st.integers()),
    "initial_high": st.one_of(st.lists(finite(-1, 1), min_size=5, max_size=6), st.just([0.0, "a", 0.0, 0.0]),
                              st.just([-9.0, 0.0, 0.0, 0.0])),
    "position_scale": st.one_of(finite(-10, 0), st.just(math.nan), st.just(-math.inf), not_a_number()),
    "control_weight": st.one_of(finite(-10, -1e-9), finite(1.0, 10), non_finite(), not_a_number()),
    "max_angle": not_positive(),
    "max_position_error": st.one_of(finite(-10, 0), st.just(math.nan), st.just(-math.inf), not_a_number()),
}


def obs_noise() -> st.SearchStrategy[Any]:
    stds = st.lists(st.one_of(finite(0.0, 1.0), finite(0.0, MAX_OBS_NOISE_STD)), min_size=4, max_size=4)
    return st.one_of(finite(0.0, 100.0), st.integers(0, 100), finite(0.0, MAX_OBS_NOISE_STD / 0.05), stds,
                     st.builds(np.array, stds))


VALID: dict[str, st.SearchStrategy[Any]] = {
    "task": tasks(),
    "reference": references(),
    "disturbance": disturbances(),
    "dt": st.one_of(finite(1e-3, 0.1), finite(MIN_DT, 1e-3)),
    "substeps": st.integers(1, 20),
    "max_force": positive(),
    "model": st.sampled_from(["lagrangian", "thesis"]),
    "params": st.one_of(st.none(), params()),
    "param_noise": st.one_of(st.just(0.0), finite(0.0, 0.9)),
    "horizon": st.one_of(st.none(), finite(1e-3, 100.0)),
    "render_mode": st.sampled_from([None, "rgb_array"]),
    "obs_noise": obs_noise(),
    "action_delay": st.one_of(st.integers(0, 50), st.integers(0, MAX_ACTION_DELAY)),
    "actuator_limit": st.one_of(st.none(), positive()),
    "observe": st.sampled_from(("state", "positions")),
}
# initial_state_low and initial_state_high are drawn together (low <= high), see valid_kwargs.

INVALID: dict[str, st.SearchStrategy[Any]] = {
    "task": st.one_of(st.text(max_size=8).filter(lambda s: s not in TASKS), st.integers(), st.none(),
                      st.just(TASKS)),
    "reference": st.one_of(st.text(max_size=8).filter(lambda s: s not in ("constant", "ramp", "square")),
                           st.integers(), st.just(nan_reference), st.just(short_reference)),
    "disturbance": st.one_of(
        st.text(max_size=8).filter(lambda s: s not in ("none", "sine", "noise")), st.integers(),
        st.just({"amplitude": 1.0}), st.just({"kind": "gust"}), st.just({"kind": "sine", "bound": 1.0}),
        st.just({"kind": "sine", "amplitude": -1.0}), st.just({"kind": "noise", "bandwidth": 0.0}),
        st.just({"kind": "noise", "n_components": 1.5}), st.just({"kind": "sine", "frequency": math.nan})),
    "dt": st.one_of(not_positive(), finite(5e-324, MIN_DT * 0.999)),
    "substeps": st.one_of(st.integers(-10, 0), st.integers(1001, 10**9), finite(1.0, 10.0), not_a_number()),
    "max_force": not_positive(),
    "model": st.one_of(st.text(max_size=10).filter(lambda s: s not in ("lagrangian", "thesis")), st.integers()),
    "params": st.one_of(st.integers(), st.text(max_size=3), st.just({"m_p": 0.2}), st.just((0.1, 1.0, 0.5, 9.81))),
    "param_noise": st.one_of(finite(-10, -1e-9), finite(1.0, 10), non_finite(), not_a_number()),
    "initial_state_low": st.one_of(st.lists(finite(-1, 1), max_size=3), st.lists(finite(-1, 1), min_size=5,
                                                                                     max_size=6),
                                   st.just([0.0, math.nan, 0.0, 0.0]), st.just([0.0, 0.0, -1e39, 0.0]),
                                   st.text(max_size=3), st.integers()),
    "initial_state_high": st.one_of(st.lists(finite(-1, 1), max_size=3), st.just([math.inf, 0.0, 0.0, 0.0]),
                                    st.text(max_size=3)),
    # None is the task's horizon; beyond 1e7 s no dt >= MIN_DT that the strategies draw (<= 0.1 s)
    # keeps an episode within MAX_EPISODE_STEPS.
    "horizon": st.one_of(not_positive().filter(lambda v: v is not None), finite(1e8 + 1, 1.7e308)),
    "render_mode": st.one_of(st.text(max_size=8).filter(lambda s: s not in ("human", "rgb_array")), st.integers()),
    "obs_noise": st.one_of(finite(-10, -1e-9), non_finite(), st.text(max_size=3), st.booleans(),
                           finite(MAX_OBS_NOISE_STD / 0.05 * 1.001, 1e300), st.just([0.0, 0.0, 1e39, 0.0]),
                           st.lists(finite(0, 1), min_size=1, max_size=3), st.just([0.1, -0.1, 0.0, 0.0]),
                           st.just([0.1, math.nan, 0.0, 0.0]), st.just([0.1, "a", 0.0, 0.0])),
    "action_delay": st.one_of(st.integers(-100, -1), st.integers(MAX_ACTION_DELAY + 1, 10**15), finite(0.5, 3.5),
                              not_a_number(), non_finite()),
    "actuator_limit": st.one_of(finite(-10, 0), non_finite(), st.text(max_size=3), st.booleans()),
    "observe": st.one_of(st.text(max_size=9).filter(lambda s: s not in ("state", "positions")), st.integers(),
                         st.none(), st.just(["positions"])),
}

assert set(VALID) | {"initial_state_low", "initial_state_high"} == set(KEYWORDS) == set(INVALID)


@st.composite
def valid_kwargs(draw: Any, exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """Accepted keywords: each present or not; ``exclude`` never present."""
    kwargs = {}
    for name, strategy in VALID.items():
        if name not in exclude and draw(st.booleans()):
            kwargs[name] = draw(strategy)
    if draw(st.booleans()):
        low, high = draw(state_box())
        kwargs["initial_state_low"], kwargs["initial_state_high"] = low, high
    return kwargs


@st.composite
def one_invalid_kwargs(draw: Any) -> tuple[dict[str, Any], str]:
    """Accepted keywords and one refused one: ``(kwargs, the refused keyword)``."""
    bad = draw(st.sampled_from(sorted(INVALID)))
    kwargs = draw(valid_kwargs(exclude=(bad, "initial_state_low", "initial_state_high")))
    kwargs[bad] = draw(INVALID[bad])
    return kwargs, bad


# ----------------------------------------------------------- the RK4 step-size bound

def fastest_mode(p: CartPoleParams, param_noise: float) -> float:
    """rad/s, the small swing of the hanging pole, ``sqrt(m_t g / (L ((4/3) m_t - m_p)))``, at the
    corner of the parameter box that ``param_noise`` draws from where it is fastest (L, m_c down,
    m_p up); docs/physics.md, "Step size bound"."""
    r = param_noise
    m_p, m_c, length = p.m_p * (1 + r), p.m_c * (1 - r), p.L * (1 - r)
    m_t = m_p + m_c
    return math.sqrt(m_t * p.g / (length * (4.0 / 3.0 * m_t - m_p)))


def rk4_step_is_stable(kwargs: dict[str, Any]) -> bool:
    """Whether ``dt / substeps <= 2 sqrt(2) / omega`` (RK4's stability interval on the imaginary
    axis), with a margin of 1e-9 either way left to the test's caller (:func:`near_rk4_bound`)."""
    return step_ratio(kwargs) <= 1.0


def near_rk4_bound(kwargs: dict[str, Any]) -> bool:
    return abs(step_ratio(kwargs) - 1.0) < 1e-9


def step_ratio(kwargs: dict[str, Any]) -> float:
    p = kwargs.get("params") or CartPoleParams()
    h = kwargs.get("dt", 0.01) / kwargs.get("substeps", 1)
    return h * fastest_mode(p, kwargs.get("param_noise", 0.0)) / (2.0 * math.sqrt(2.0))
