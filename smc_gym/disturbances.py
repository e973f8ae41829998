"""Bounded disturbances ``d(t)`` added to both accelerations of the plant.

A disturbance is a *specification* (a frozen dataclass). At each reset the
environment asks it for a *realisation* with :meth:`Disturbance.realise`,
handing it the episode's own random stream; the realisation is a plain
function ``d(t) -> float`` of the episode time, evaluable at any ``t`` (the
RK4 stage times included). Deterministic disturbances return the same
function every time and draw nothing.

Every disturbance declares ``bound``: ``|d(t)| <= bound`` for all ``t``, which is
the ``D`` of the thesis's ``|d_i(t)| <= D_i``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from .validation import check_number, lookup

Realisation = Callable[[float], float]


class Disturbance:
    """Base class: a bounded disturbance specification."""

    bound: float

    def realise(self, rng: np.random.Generator) -> Realisation:
        """The function ``d(t)`` for one episode, drawn from ``rng``."""
        raise NotImplementedError

    def batch(self, n: int) -> BatchRealisation:
        """``n`` realisations side by side, evaluated together (the vector env).

        This generic version holds one :meth:`realise` function per env and
        calls them in a loop; the built-in disturbances override it with a
        numpy evaluation that gives the same numbers.
        """
        return BatchRealisation(self, n)

    def common_function(self) -> Callable[[np.ndarray], np.ndarray] | None:
        """For a disturbance that draws nothing, so that every env sees the
        same ``d(t)``: that function for an array of times (the vector env
        tabulates it once on the step grid). ``None`` for the others."""
        return None


@dataclass(frozen=True)
class NoDisturbance(Disturbance):
    """``d(t) = 0``."""

    bound: float = field(default=0.0, init=False)

    def realise(self, rng: np.random.Generator) -> Realisation:
        return _zero

    def batch(self, n: int) -> BatchRealisation:
        return _DeterministicBatch(self, n, np.zeros_like)

    def common_function(self) -> Callable[[np.ndarray], np.ndarray]:
        return np.zeros_like


def _zero(t: float) -> float:
    return 0.0


@dataclass(frozen=True)
class Sine(Disturbance):
    """``d(t) = amplitude sin(frequency t + phase)``; the thesis's ``0.4 sin t``.

    Args:
        amplitude: in m/s^2 (it is added to accelerations), ``>= 0``.
        frequency: angular frequency in rad/s, ``>= 0``.
        phase: in rad.
    """

    amplitude: float = 0.4
    frequency: float = 1.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_number("Sine.amplitude", self.amplitude, low=0.0))
        object.__setattr__(self, "frequency", check_number("Sine.frequency", self.frequency, low=0.0))
        object.__setattr__(self, "phase", check_number("Sine.phase", self.phase))

    @property
    def bound(self) -> float:  # type: ignore[override]
        return self.amplitude

    def realise(self, rng: np.random.Generator) -> Realisation:
        return _sine(self.amplitude, self.frequency, self.phase, math.sin)

    def batch(self, n: int) -> BatchRealisation:
        return _DeterministicBatch(self, n, self.common_function())

    def common_function(self) -> Callable[[np.ndarray], np.ndarray]:
        return _sine(self.amplitude, self.frequency, self.phase, np.sin)


def _sine_value(a: float, w: float, p: float, sin: Callable, t: Any) -> Any:
    return a * sin(w * t + p)


def _sine(a: float, w: float, p: float, sin: Callable) -> Realisation:
    # One formula for a float t (math.sin) and an array of times (np.sin). A
    # partial of a module function, not a closure, so that envs pickle (and a
    # call costs about what a closure's does, less than a class's __call__).
    return partial(_sine_value, a, w, p, sin)


@dataclass(frozen=True)
class BoundedNoise(Disturbance):
    """Smooth band-limited noise with ``|d(t)| <= bound`` by construction.

    A realisation is a sum of ``n_components`` sinusoids,
    ``d(t) = sum_k a_k sin(w_k t + p_k)``, with frequencies
    ``w_k ~ U(0, bandwidth)`` rad/s, phases ``p_k ~ U(0, 2 pi)`` and amplitudes
    drawn at random and normalised so that ``sum_k a_k = bound``. Hence
    ``|d(t)| <= bound`` for every ``t`` (the result is additionally clipped to
    ``[-bound, bound]`` so that floating-point rounding cannot cross it). It is
    infinitely differentiable in ``t``, so RK4 keeps its order.

    Args:
        bound: the guaranteed bound ``D`` in m/s^2, ``>= 0``.
        bandwidth: the highest angular frequency in rad/s, ``> 0``.
        n_components: number of sinusoids, ``>= 1``.
    """

    bound: float = 0.4
    bandwidth: float = 5.0
    n_components: int = 8

    def __post_init__(self) -> None:
        object.__setattr__(self, "bound", check_number("BoundedNoise.bound", self.bound, low=0.0))
        object.__setattr__(self, "bandwidth",
                           check_number("BoundedNoise.bandwidth", self.bandwidth, low=0.0, low_open=True))
        object.__setattr__(self, "n_components",
                           check_number("BoundedNoise.n_components", self.n_components, low=1, integer=True))

    def sample_components(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Amplitudes, angular frequencies and phases of one realisation."""
        n = self.n_components
        weights = rng.uniform(0.5, 1.0, n)
        amplitudes = self.bound * weights / weights.sum()
        frequencies = rng.uniform(0.0, self.bandwidth, n)
        phases = rng.uniform(0.0, 2.0 * math.pi, n)
        return amplitudes, frequencies, phases

    def realise(self, rng: np.random.Generator) -> Realisation:
        amplitudes, frequencies, phases = self.sample_components(rng)
        terms = tuple(zip(amplitudes.tolist(), frequencies.tolist(), phases.tolist()))
        return _sum_of_sines(terms, self.bound, math.sin, min, max)

    def batch(self, n: int) -> BatchRealisation:
        return _NoiseBatch(self, n)


def _sum_of_sines_value(terms: Sequence[tuple[Any, Any, Any]], bound: float, sin: Callable, minimum: Callable,
                        maximum: Callable, t: Any) -> Any:
    total = 0.0
    for a, w, p in terms:
        total += a * sin(w * t + p)
    return minimum(bound, maximum(-bound, total))


def _sum_of_sines(terms: Sequence[tuple[Any, Any, Any]], bound: float, sin: Callable, minimum: Callable,
                  maximum: Callable) -> Realisation:
    # The single env's formula (terms of floats, math.sin, min, max); _NoiseBatch
    # evaluates the same sum for n envs in the same order (the same bits). A
    # partial of a module function, not a closure, so that envs pickle.
    return partial(_sum_of_sines_value, terms, bound, sin, minimum, maximum)


def _checked_terms(name: str, values: Any) -> tuple[float, ...]:
    """``values`` as a non-empty tuple of finite floats (``TypeError``/``ValueError`` naming ``name``)."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) == 0:
        raise TypeError(f"{name} must be a non-empty sequence of numbers, got {values!r}")
    return tuple(check_number(f"{name}[{k}]", v) for k, v in enumerate(values))


@dataclass(frozen=True)
class SumOfSines(Disturbance):
    """A given sum of sinusoids clipped to the bound:
    ``d(t) = clip(sum_k a_k sin(w_k t + p_k), -bound, bound)``, so ``|d(t)| <= bound``
    for any terms (the worst-case search moves the terms freely, and a large sum
    clipped is a near-square wave). Deterministic: every episode sees the same
    ``d(t)``, and a vector env tabulates it once per distinct disturbance.

    Args:
        amplitudes: ``a_k`` in m/s^2, one per term.
        frequencies: ``w_k`` in rad/s, ``>= 0``, as many.
        phases: ``p_k`` in rad, as many.
        bound: the clip ``D`` in m/s^2, ``>= 0``.
    """

    amplitudes: tuple[float, ...]
    frequencies: tuple[float, ...]
    phases: tuple[float, ...]
    bound: float = 0.4

    def __post_init__(self) -> None:
        terms = [_checked_terms(f"SumOfSines.{name}", getattr(self, name))
                 for name in ("amplitudes", "frequencies", "phases")]
        if len({len(t) for t in terms}) != 1:
            raise ValueError(f"SumOfSines: amplitudes, frequencies and phases must have one length, got "
                             f"{[len(t) for t in terms]}")
        if any(w < 0 for w in terms[1]):
            raise ValueError(f"SumOfSines.frequencies must be >= 0, got {terms[1]}")
        for name, values in zip(("amplitudes", "frequencies", "phases"), terms):
            object.__setattr__(self, name, values)
        object.__setattr__(self, "bound", check_number("SumOfSines.bound", self.bound, low=0.0))

    def terms(self) -> tuple[tuple[float, float, float], ...]:
        """``(a_k, w_k, p_k)`` per term, in order (the order of the sum)."""
        return tuple(zip(self.amplitudes, self.frequencies, self.phases))

    def realise(self, rng: np.random.Generator) -> Realisation:
        return _sum_of_sines(self.terms(), self.bound, math.sin, min, max)

    def batch(self, n: int) -> BatchRealisation:
        return _DeterministicBatch(self, n, self.common_function())

    def common_function(self) -> Callable[[np.ndarray], np.ndarray]:
        # The single env's formula with array operations: the same sum in the same order.
        return _sum_of_sines(self.terms(), self.bound, np.sin, np.minimum, np.maximum)


@dataclass(frozen=True)
class PiecewiseConstant(Disturbance):
    """Values held on a fixed time grid, clipped to the bound: ``d(t) = clip(v_j, -bound, bound)``
    for ``j = floor(t / interval)`` (the last value from the last interval on), so ``|d(t)| <= bound``.
    Deterministic, like :class:`SumOfSines`.

    Args:
        values: ``v_j`` in m/s^2, one per interval.
        interval: the grid's step in s, ``> 0``.
        bound: the clip ``D`` in m/s^2, ``>= 0``.
    """

    values: tuple[float, ...]
    interval: float = 1.0
    bound: float = 0.4

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _checked_terms("PiecewiseConstant.values", self.values))
        object.__setattr__(self, "interval",
                           check_number("PiecewiseConstant.interval", self.interval, low=0.0, low_open=True))
        object.__setattr__(self, "bound", check_number("PiecewiseConstant.bound", self.bound, low=0.0))

    def realise(self, rng: np.random.Generator) -> Realisation:
        clipped = tuple(min(self.bound, max(-self.bound, v)) for v in self.values)
        return partial(_held_value, clipped, self.interval)

    def batch(self, n: int) -> BatchRealisation:
        return _DeterministicBatch(self, n, self.common_function())

    def common_function(self) -> Callable[[np.ndarray], np.ndarray]:
        clipped = np.minimum(self.bound, np.maximum(-self.bound, np.array(self.values)))
        return partial(_held_values, clipped, self.interval)


def _held_value(values: tuple[float, ...], interval: float, t: float) -> float:
    return values[max(0, min(len(values) - 1, math.floor(t / interval)))]


def _held_values(values: np.ndarray, interval: float, t: np.ndarray) -> np.ndarray:
    index = np.clip(np.floor(np.asarray(t, dtype=np.float64) / interval), 0, len(values) - 1).astype(np.int64)
    return values[index]


@dataclass(frozen=True)
class FunctionDisturbance(Disturbance):
    """A user's deterministic function ``d(t)`` with a declared ``bound``:
    ``FunctionDisturbance(d, bound=0.5)`` promises ``|d(t)| <= 0.5``.

    The bound is the user's promise; the env does not check it at every step.
    A plain callable given as ``disturbance=d`` becomes ``FunctionDisturbance(d)``,
    whose bound is unknown (``inf``): a fixed-gain sliding-mode controller,
    whose gain is designed against the bound, then refuses to be built from the
    env (:meth:`smc_gym.controllers.smc.SlidingMode.from_env`).
    """

    function: Callable[[float], float]
    bound: float = math.inf

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise TypeError(f"FunctionDisturbance.function must be callable, got {self.function!r}")
        if isinstance(self.bound, (bool, np.bool_)) or not isinstance(self.bound, (int, float, np.integer,
                                                                                   np.floating)):
            raise TypeError(f"FunctionDisturbance.bound must be a number >= 0 (inf: unknown), "
                            f"got {type(self.bound).__name__} {self.bound!r}")
        if not self.bound >= 0:  # NaN too
            raise ValueError(f"FunctionDisturbance.bound must be a number >= 0 (inf: unknown), got {self.bound!r}")
        object.__setattr__(self, "bound", float(self.bound))

    def realise(self, rng: np.random.Generator) -> Realisation:
        return self.function


class BatchRealisation:
    """``n`` realisations of one :class:`Disturbance`, one per env, evaluated
    together: calling it with the ``(n,)`` array of per-env times ``t`` (s)
    gives the ``(n,)`` array of ``d_i(t_i)`` (m/s^2).

    :meth:`redraw` gives env ``i`` a new realisation drawn from ``rng``
    exactly as :meth:`Disturbance.realise` draws it, so env ``i`` of a vector
    env sees the same disturbance as a single env fed the same stream. This
    generic version loops over per-env :meth:`~Disturbance.realise` functions
    (any disturbance, a user's callable included); the built-in ones are
    vectorised.

    Args:
        disturbance: the specification.
        n: number of envs, ``>= 1``.
    """

    draws: bool = True  # False: redraw() draws nothing and may be skipped

    def __init__(self, disturbance: Disturbance, n: int) -> None:
        self.disturbance = disturbance
        self.n = n
        self._functions: list[Realisation] = [_zero] * n

    def redraw(self, index: int, rng: np.random.Generator) -> None:
        """Replace env ``index``'s realisation by one drawn from ``rng``."""
        self._functions[index] = self.disturbance.realise(rng)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return np.array([f(ti) for f, ti in zip(self._functions, t.tolist())], dtype=np.float64)

    def at_times(self, times: np.ndarray) -> np.ndarray:
        """The ``(m, n)`` values at ``m`` times per env, ``times`` of shape ``(m, n)`` (e.g. a
        step's stage times): row ``j`` is ``self(times[j])``."""
        return np.array([self(t) for t in times])


class _DeterministicBatch(BatchRealisation):
    """A disturbance that draws nothing: one array function serves every env."""

    draws = False

    def __init__(self, disturbance: Disturbance, n: int, function: Callable[[np.ndarray], np.ndarray]) -> None:
        super().__init__(disturbance, n)
        self._function = function

    def redraw(self, index: int, rng: np.random.Generator) -> None:
        pass  # realise() draws nothing from the stream either

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self._function(t)


class _NoiseBatch(BatchRealisation):
    """:class:`BoundedNoise` for ``n`` envs: component arrays of shape ``(n_components, n)``.

    The envs may hold different :class:`BoundedNoise` specifications of one
    ``n_components`` (``specs``, one per env: a sweep's noise bounds side by side), each
    clipped to its own bound. A call evaluates all components in one array
    operation each (sine of a ``(n_components, n)`` array), then sums them with
    ``np.add.accumulate`` over a leading row of zeros: ``((0 + term_0) + term_1) + ...``,
    the single env's sum in the single env's order (an accumulation is sequential by
    definition, unlike ``np.sum``'s pairwise summation), so the same bits as
    :func:`_sum_of_sines_value` component by component, at a third of the calls.

    Envs with the same realisation at the same time (the same seed under several
    policies of one evaluation batch) are evaluated once: every column's arithmetic
    is its own, so computing a column once and copying it gives the same bits. Which
    envs share is looked up again after a redraw only while the last look found some
    (the evaluation's batches, which redraw at their reset only): a training batch of
    distinct seeds, whose envs restart at every step, does not pay for the look.
    """

    def __init__(self, disturbance: BoundedNoise, n: int, specs: Sequence[BoundedNoise] | None = None) -> None:
        super().__init__(disturbance, n)
        self._specs = list(specs) if specs is not None else [disturbance] * n
        if len(self._specs) != n or any(s.n_components != disturbance.n_components for s in self._specs):
            raise ValueError(f"specs must be {n} BoundedNoise of {disturbance.n_components} components")
        k = disturbance.n_components
        self._amplitudes = np.zeros((k, n))
        self._frequencies = np.zeros((k, n))
        self._phases = np.zeros((k, n))
        self._bound = np.array([s.bound for s in self._specs])
        self._source: np.ndarray | None = None  # env -> the first env of its realisation; None: to find
        self._shares = True  # the last look found envs that share a realisation (before the first: unknown)

    def redraw(self, index: int, rng: np.random.Generator) -> None:
        amplitudes, frequencies, phases = self._specs[index].sample_components(rng)
        self._amplitudes[:, index] = amplitudes
        self._frequencies[:, index] = frequencies
        self._phases[:, index] = phases
        if self._shares:
            self._source = None

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self.at_times(np.asarray(t, dtype=np.float64)[None])[0]

    def _sources(self) -> np.ndarray:
        """Per env, the first env whose realisation (components and bound) has the same bytes."""
        if self._source is None:
            rows = np.ascontiguousarray(np.vstack((self._amplitudes, self._frequencies, self._phases,
                                                   self._bound[None])).T)
            keys = rows.view(np.dtype((np.void, rows.itemsize * rows.shape[1]))).ravel()
            _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
            self._source = first[inverse.ravel()]
            self._shares = bool(np.any(self._source != np.arange(self.n)))
        return self._source

    def at_times(self, times: np.ndarray) -> np.ndarray:
        # The envs whose realisation another env holds at the same time copy its values.
        source = self._sources()
        if self._shares:
            source = np.where(np.all(times == times[:, source], axis=0), source, np.arange(self.n))
            computed = np.flatnonzero(source == np.arange(self.n))
            if computed.size < self.n:
                position = np.empty(self.n, dtype=np.int64)
                position[computed] = np.arange(computed.size)
                return self._evaluate(times[:, computed], computed)[:, position[source]]
        return self._evaluate(times, slice(None))

    def _evaluate(self, times: np.ndarray, envs: Any) -> np.ndarray:
        # All m times in one pass of each operation over a (components, m, envs) array: the noise
        # is evaluated at a step's three stage times, and three passes cost three times the calls.
        amplitudes, frequencies, phases = self._amplitudes[:, envs], self._frequencies[:, envs], self._phases[:, envs]
        bound = self._bound[envs]
        k, (m, n) = amplitudes.shape[0], times.shape
        terms = np.empty((k + 1, m, n))
        terms[0] = 0.0
        components = terms[1:]
        np.multiply(frequencies[:, None, :], times[None], out=components)
        components += phases[:, None, :]
        np.sin(components, out=components)
        components *= amplitudes[:, None, :]
        total = np.add.accumulate(terms, axis=0)[-1]
        return np.minimum(bound, np.maximum(-bound, total))


def batch_of(disturbances: Sequence[Disturbance]) -> BatchRealisation:
    """One :class:`BatchRealisation` of ``len(disturbances)`` envs, env ``i`` drawing
    ``disturbances[i]``: all equal, or :class:`BoundedNoise` of one ``n_components``
    (their bounds and bandwidths may differ: evaluated together)."""
    first = disturbances[0]
    if all(d is first or d == first for d in disturbances):
        return first.batch(len(disturbances))
    if not same_batch(disturbances):
        raise ValueError("disturbances must be equal, or BoundedNoise of one n_components, to share a batch")
    return _NoiseBatch(first, len(disturbances), disturbances)  # type: ignore[arg-type]


def same_batch(disturbances: Sequence[Disturbance]) -> bool:
    """Whether :func:`batch_of` evaluates these in one batch although they differ."""
    first = disturbances[0]
    return all(type(d) is BoundedNoise and d.n_components == first.n_components  # type: ignore[attr-defined]
               for d in disturbances)


# The disturbance=... names of the env, each a factory of its specification.
DISTURBANCES: dict[str, Callable[[], Disturbance]] = {"none": NoDisturbance, "sine": Sine, "noise": BoundedNoise}
DISTURBANCE_NAMES: tuple[str, ...] = tuple(DISTURBANCES)


def make_disturbance(disturbance: str | Disturbance | Callable[[float], float] | None) -> Disturbance:
    """Turn the env's ``disturbance=`` argument into a :class:`Disturbance`.

    Accepts a name (``"none"``, ``"sine"``: ``Sine()``, ``"noise"``:
    ``BoundedNoise()``), ``None`` (same as ``"none"``), a :class:`Disturbance`
    or a plain callable ``d(t)``. An unknown name raises ``ValueError``,
    anything else ``TypeError``.
    """
    if disturbance is None:
        return NoDisturbance()
    if isinstance(disturbance, Disturbance):
        return disturbance
    if callable(disturbance):
        return FunctionDisturbance(disturbance)
    if isinstance(disturbance, Mapping):
        return disturbance_from_data(disturbance)
    return lookup("disturbance", disturbance, DISTURBANCES, "a Disturbance, a dict or a callable d(t)")()


def disturbance_from_data(data: Mapping[str, Any]) -> Disturbance:
    """A disturbance written as data, for sweeps and config files:
    ``{"kind": "sine", "amplitude": 2.0, "frequency": 3.0}`` is
    ``Sine(amplitude=2.0, frequency=3.0)``; ``"kind"`` is a name of
    :data:`DISTURBANCES`, the other keys the fields of its class
    (``Sine``: amplitude, frequency, phase; ``BoundedNoise``: bound,
    bandwidth, n_components; ``none``: no fields).

    Raises:
        ValueError: no ``"kind"``, an unknown kind or a key its class lacks
            (the message names them); TypeError/ValueError of the class's own checks,
            led by ``disturbance`` and the dict (the argument the user wrote).
    """
    if "kind" not in data:
        raise ValueError(f"disturbance as a dict needs a 'kind' out of {list(DISTURBANCE_NAMES)}, got {dict(data)!r}")
    fields = {k: v for k, v in data.items() if k != "kind"}
    factory = lookup('disturbance["kind"]', data["kind"], DISTURBANCES)
    allowed = [f.name for f in dataclasses.fields(factory) if f.init]  # type: ignore[arg-type]
    unknown = sorted(set(fields) - set(allowed))
    if unknown:
        raise ValueError(f"disturbance of kind {data['kind']!r} has no field(s) {unknown}; allowed: {allowed}")
    try:
        return factory(**fields)
    except (TypeError, ValueError) as problem:
        raise type(problem)(f"disturbance {dict(data)!r}: {problem}") from None
