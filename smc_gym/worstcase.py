"""The worst case, searched rather than gridded: the worst plant inside a
relative box, or the worst disturbance signal with ``|d(t)| <= D``, that an
evolution strategy finds with a stated budget, re-measured on fresh seeds.

The sweeps of :mod:`smc_gym.robustness` walk fixed grids (one sine, the box's
eight corners); a grid says where a controller breaks along one axis, not
whether another signal within the same bound, or a plant inside the box
that is no corner, breaks it earlier. Here the bound stays and the shape is
searched:

* **search spaces** (data): :class:`PlantSpace`, the factors ``1 + r x`` of
  ``m_p, m_c, L`` for ``x`` in ``[-1, 1]^3``; :class:`DisturbanceSpace`, a
  :class:`DisturbanceFamily` (parameters in a box -> a
  :class:`~smc_gym.disturbances.Disturbance` with ``|d| <= D`` by construction):
  :class:`SineSumFamily` (a clipped sum of sinusoids with free amplitudes,
  frequencies and phases) or :class:`StepsFamily` (values held on a fixed time
  grid), or a user's class with the same four members. Each space names its
  **anchors**, evaluated first and always candidates: the box's 8 corners, or
  the grid's sine ``D sin t`` and the constants ``+-D``.
* **the objective** (:func:`score`, the policy's score, which the search
  minimises): ``success rate + mean normalised return / (2 n)`` over the ``n``
  episodes, the return normalised by the steps of a full episode (a step's
  reward is in ``[0, 1]``, 0 once terminated). The second term is below
  ``1 / (2 n)``, half a success step, so the order is lexicographic: first
  the success rate, then the return, which is lower the earlier the
  failures come and, among successes, the worse the tracking.
* **the search** (:func:`search`): the anchors, then pycma's
  ``CMAEvolutionStrategy`` by ask/tell in the unit box (pycma's ``bounds``
  option, its default ``BoundTransform``: every candidate it asks for lies in the
  box), started at the box's centre with step size :attr:`Budget.sigma0`,
  its normal draws from a generator of the job's seed: the same seed gives the
  same candidates. Each generation is one :func:`smc_gym.robustness.run_cells`
  call: population x episodes envs in one vector env
  (:meth:`~smc_gym.vector_env.CartPoleVectorEnv.from_configs`; a deterministic
  disturbance is tabulated once per candidate). The worst case is the lowest
  score of every candidate, the first in evaluation order on a tie (an anchor
  before a searched case).
* **re-measured** (:func:`worst_case_job`): the worst case found, the grid's
  answer (the ``sine-amplitude`` sweep's ``D sin t``, or the ``mismatch-box``
  sweep's random plants in the box) and the worst anchor (the corners'
  answer), on fresh seeds, with Wilson intervals: the search's own rate is the
  lowest of many on the same episodes, biased low; the fresh one is not.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .config import EnvConfig
from .disturbances import Disturbance, PiecewiseConstant, Sine, SumOfSines
from .dynamics import CartPoleParams
from .evaluation import env_kwargs_of
from .extras import require
from .robustness import box_corners, build_policy, corner_label, run_cells
from .stats import wilson_interval
from .summaries import CellEpisodes
from .validation import check_number

WORST_DISTURBANCE = "worst-disturbance"
WORST_PLANT = "worst-plant"
WORST_SWEEPS: tuple[str, ...] = (WORST_DISTURBANCE, WORST_PLANT)
"""The ``--sweeps`` names of the searches."""

FRESH_SEED_OFFSET = 100_000
"""The re-measurement's reset seeds start this far above the search's (``5000`` -> ``105000``)."""


# ----------------------------------------------------------------- families


@runtime_checkable
class DisturbanceFamily(Protocol):
    """Disturbances parametrised by a vector in a box, bounded by construction.

    ``disturbance(params, bound)`` must give ``|d(t)| <= bound`` for every
    ``params`` inside ``box()`` (the search never asks outside it). A frozen
    dataclass pickles to the workers and names a job's result (:mod:`smc_gym.jobstore`).
    An optional ``describe(params, bound) -> str`` writes ``worst_case.csv``'s ``worst``
    column (else the disturbance's formula or ``repr``).
    """

    name: str

    @property
    def dimension(self) -> int: ...

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """The lower and upper corners of the parameter box, each ``(dimension,)``."""
        ...

    def disturbance(self, params: np.ndarray, bound: float) -> Disturbance: ...

    def anchors(self, bound: float) -> list[np.ndarray]:
        """Parameters evaluated before the search (may be empty)."""
        ...


@dataclass(frozen=True)
class SineSumFamily:
    """``d(t) = clip(D sum_k a_k sin(w_k t + p_k), -D, D)``, ``k = 1..terms``
    (:class:`~smc_gym.disturbances.SumOfSines`).

    Parameters ``[a_1..a_K, w_1..w_K, p_1..p_K]``: ``a_k`` in ``[0, max_amplitude]``
    (units of ``D``: a sum above 1 is clipped, so a single large term is a
    near-square wave), ``w_k`` in ``[0, max_frequency]`` rad/s, ``p_k`` in
    ``[0, 2 pi]``. Anchors: the grid's ``D sin t`` and the constants ``+D``, ``-D``.
    """

    terms: int = 3
    max_amplitude: float = 2.0
    max_frequency: float = 10.0
    name: str = "sines"

    def __post_init__(self) -> None:
        object.__setattr__(self, "terms", check_number("SineSumFamily.terms", self.terms, low=1, integer=True))
        for key in ("max_amplitude", "max_frequency"):
            object.__setattr__(self, key, check_number(f"SineSumFamily.{key}", getattr(self, key), low=0,
                                                       low_open=True))

    @property
    def dimension(self) -> int:
        return 3 * self.terms

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        k = self.terms
        high = np.concatenate([np.full(k, self.max_amplitude), np.full(k, self.max_frequency),
                               np.full(k, 2.0 * math.pi)])
        return np.zeros(3 * k), high

    def disturbance(self, params: np.ndarray, bound: float) -> SumOfSines:
        a, w, p = np.asarray(params, dtype=np.float64).reshape(3, self.terms)
        return SumOfSines(tuple((bound * a).tolist()), tuple(w.tolist()), tuple(p.tolist()), bound)

    def anchors(self, bound: float) -> list[np.ndarray]:
        k = self.terms
        sine = np.zeros(3 * k)
        sine[0], sine[k] = 1.0, 1.0  # D sin(1 t + 0)
        constants = []
        for phase in (0.5 * math.pi, 1.5 * math.pi):  # sin(0 t + p) = +-1, times the largest amplitude, clipped
            x = np.zeros(3 * k)
            x[0], x[2 * k] = self.max_amplitude, phase
            constants.append(x)
        return [sine, *constants]


@dataclass(frozen=True)
class StepsFamily:
    """``d(t) = D v_j`` on ``[j interval, (j + 1) interval)``, ``v_j`` in ``[-1, 1]``,
    ``j = 0..pieces - 1``, the last held on (:class:`~smc_gym.disturbances.PiecewiseConstant`).
    Anchors: the constants ``+D`` and ``-D``."""

    pieces: int = 12
    interval: float = 5.0
    name: str = "steps"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pieces", check_number("StepsFamily.pieces", self.pieces, low=1, integer=True))
        object.__setattr__(self, "interval", check_number("StepsFamily.interval", self.interval, low=0,
                                                          low_open=True))

    @property
    def dimension(self) -> int:
        return self.pieces

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        return -np.ones(self.pieces), np.ones(self.pieces)

    def disturbance(self, params: np.ndarray, bound: float) -> PiecewiseConstant:
        values = bound * np.asarray(params, dtype=np.float64)
        return PiecewiseConstant(tuple(values.tolist()), self.interval, bound)

    def anchors(self, bound: float) -> list[np.ndarray]:
        return [np.ones(self.pieces), -np.ones(self.pieces)]


FAMILIES: dict[str, DisturbanceFamily] = {"sines": SineSumFamily(), "steps": StepsFamily()}
"""The built-in families by ``--family`` name."""


# ------------------------------------------------------------------- spaces


@dataclass(frozen=True)
class DisturbanceSpace:
    """The disturbance signals of ``family`` with ``|d| <= level`` (the plant nominal)."""

    family: DisturbanceFamily = field(default_factory=SineSumFamily)
    name: str = WORST_DISTURBANCE

    @property
    def dimension(self) -> int:
        return self.family.dimension

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        return self.family.box()

    def anchors(self, level: float) -> list[np.ndarray]:
        return [np.asarray(x, dtype=np.float64) for x in getattr(self.family, "anchors", lambda _: [])(level)]

    def settings(self, x: np.ndarray, level: float) -> dict[str, Any]:
        d = self.family.disturbance(x, level)
        if not d.bound <= level:
            raise ValueError(f"family {self.family.name!r} gave a disturbance of bound {d.bound} above {level}")
        return {"disturbance": d}

    def grid_setting(self, level: float) -> dict[str, Any]:
        """The grid's case at this bound: the ``sine-amplitude`` sweep's ``D sin t``."""
        return {"disturbance": Sine(amplitude=level)}

    def describe(self, x: np.ndarray, level: float) -> str:
        """The ``worst`` column's text: the family's own ``describe(params, bound)`` if it has one."""
        own = getattr(self.family, "describe", None)
        if callable(own):
            return str(own(x, level))
        d = self.family.disturbance(x, level)
        if isinstance(d, SumOfSines):
            return " + ".join(f"{a:.3g} sin({w:.3g} t + {p:.3g})" for a, w, p in d.terms()) + f" clipped at {level:g}"
        if isinstance(d, PiecewiseConstant):
            return f"steps of {d.interval:g} s: " + " ".join(f"{v:.3g}" for v in d.values)
        return repr(d)


@dataclass(frozen=True)
class PlantSpace:
    """The true plants ``m_p, m_c, L`` scaled by ``1 + r x``, ``x`` in ``[-1, 1]^3``, inside the relative
    box ``r = level`` (the controllers keep the nominal model)."""

    name: str = WORST_PLANT

    @property
    def dimension(self) -> int:
        return 3

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        return -np.ones(3), np.ones(3)

    def anchors(self, level: float) -> list[np.ndarray]:
        """The box's corners, in :func:`smc_gym.robustness.box_corners` order (one at ``r = 0``)."""
        if level == 0:
            return [np.zeros(3)]
        return [np.array([-1.0 if f < 1.0 else 1.0 for f in corner]) for corner in box_corners(level)]

    def factors(self, x: np.ndarray, level: float) -> tuple[float, float, float]:
        # 1 + r * (-1) is 1 - r exactly: a corner's plant is the mismatch-box-worst sweep's, bit for bit.
        return tuple(1.0 + level * float(v) for v in x)  # type: ignore[return-value]

    def settings(self, x: np.ndarray, level: float) -> dict[str, Any]:
        m_p, m_c, length = self.factors(x, level)
        return {"params": CartPoleParams().scaled(m_p=m_p, m_c=m_c, L=length)}

    def grid_setting(self, level: float) -> dict[str, Any]:
        """The grid's case at this box: the ``mismatch-box`` sweep's random plants inside it."""
        return {"param_noise": level}

    def describe(self, x: np.ndarray, level: float) -> str:
        return corner_label(self.factors(x, level))


# ---------------------------------------------------------------- objective


@dataclass(frozen=True)
class Score:
    """A candidate's evaluation on the search's episodes."""

    score: float
    successes: int
    episodes: int
    mean_return: float
    env_steps: int


def score(cell: CellEpisodes, max_steps: int) -> Score:
    """``success rate + mean(return / max_steps) / (2 n)`` over the ``n`` episodes (module docstring)."""
    success = np.asarray(cell.metrics["success"])
    n = int(success.size)
    k = int(np.sum(success == 1.0))
    normalised = float(np.mean(np.asarray(cell.metrics["return"]) / max_steps))
    steps = int(np.sum(cell.steps)) if cell.steps is not None else n * max_steps
    return Score(k / n + normalised / (2 * n), k, n, normalised, steps)


# ------------------------------------------------------------------- search


@dataclass(frozen=True)
class Budget:
    """The search's budget: ``generations`` of ``population`` candidates after the anchors.

    ``sigma0`` is CMA-ES's initial step size in the unit box (the parameter box scaled to
    ``[0, 1]`` per axis): 0.3 puts most of the first generation inside the box."""

    population: int = 8
    generations: int = 6
    sigma0: float = 0.3

    def __post_init__(self) -> None:
        for key, low in (("population", 2), ("generations", 0)):
            object.__setattr__(self, key, check_number(f"Budget.{key}", getattr(self, key), low=low, integer=True))
        object.__setattr__(self, "sigma0", check_number("Budget.sigma0", self.sigma0, low=0, high=1, low_open=True))


@dataclass(frozen=True)
class SearchResult:
    """Every candidate the search evaluated, in order, and which was worst.

    Attributes:
        candidates: ``(m, dimension)`` parameters (the anchors first).
        scores: one :class:`Score` per candidate.
        n_anchors: how many of the first candidates are anchors.
        worst: the index of the lowest score (the first on a tie).
        worst_anchor: the index of the lowest-scoring anchor (``None`` without anchors).
    """

    candidates: np.ndarray
    scores: tuple[Score, ...]
    n_anchors: int
    worst: int
    worst_anchor: int | None

    @property
    def env_steps(self) -> int:
        return sum(s.env_steps for s in self.scores)

    @property
    def episodes(self) -> int:
        return sum(s.episodes for s in self.scores)


def _standard_normal(rng: np.random.Generator, *shape: int) -> np.ndarray:
    return rng.standard_normal(shape)


def search(space: Any, level: float, evaluate: Callable[[list[np.ndarray]], Sequence[Score]], budget: Budget,
           seed: int) -> SearchResult:
    """The anchors of ``space`` at ``level``, then ``budget.generations`` generations of pycma's
    CMA-ES in the unit box (module docstring); ``evaluate`` scores a list of parameter vectors
    (one batch: the anchors and the first generation together, then each generation).
    Reproducible: the same arguments give the same candidates and result."""
    with require("study", "the worst-case search (pycma)"):
        import cma

    low, high = (np.asarray(v, dtype=np.float64) for v in space.box())
    width = high - low
    anchors = [np.clip(np.asarray(a, dtype=np.float64), low, high) for a in space.anchors(level)]
    if not anchors and not budget.generations:
        raise ValueError(f"nothing to search: the space has no anchors at {level!r} and the budget no generations")
    candidates: list[np.ndarray] = list(anchors)
    scores: list[Score] = []
    if not budget.generations:
        scores = list(evaluate(anchors))
    else:
        rng = np.random.default_rng(np.random.SeedSequence(seed))
        # The normal draws come from the job's own generator (never numpy's global state).
        options = {"bounds": [0.0, 1.0], "popsize": budget.population, "randn": partial(_standard_normal, rng),
                   "seed": math.nan, "verbose": -9, "verb_log": 0, "verb_disp": 0,
                   "tolfun": 0.0, "tolx": 0.0, "tolflatfitness": budget.generations + 1,
                   "maxiter": budget.generations}
        es = cma.CMAEvolutionStrategy(np.full(len(low), 0.5), budget.sigma0, options)
        for generation in range(budget.generations):
            asked = [np.asarray(u, dtype=np.float64) for u in es.ask()]
            xs = [np.clip(low + u * width, low, high) for u in asked]  # the clip only guards rounding
            # The anchors ride in the first generation's batch (CMA-ES is never told their scores):
            # one pass over the horizon fewer, whose per-step cost is mostly fixed.
            first = anchors if generation == 0 else []
            got = list(evaluate([*first, *xs]))
            scores += got[:len(first)]
            got = got[len(first):]
            es.tell(asked, [s.score for s in got])
            candidates += xs
            scores += got
    values = [s.score for s in scores]
    worst = int(np.argmin(values))
    worst_anchor = int(np.argmin(values[:len(anchors)])) if anchors else None
    return SearchResult(np.array(candidates), tuple(scores), len(anchors), worst, worst_anchor)


# --------------------------------------------------------------------- jobs


SPACES: dict[str, Callable[..., Any]] = {WORST_DISTURBANCE: DisturbanceSpace, WORST_PLANT: PlantSpace}


def resolve_family(family: str | DisturbanceFamily) -> DisturbanceFamily:
    """The family ``family`` names: a :class:`DisturbanceFamily` as it is, a name of :data:`FAMILIES`,
    or a user's ``module:attr`` / ``path/to/file.py:attr`` naming a family, or a class or a
    zero-argument factory of one (imported here, in the process that runs the search, as a policy
    spec's callable is: :func:`smc_gym.policy_spec.import_callable`).

    Raises:
        ValueError: an unknown name, or a ``module:attr`` that cannot be imported.
        TypeError: what it names is no :class:`DisturbanceFamily`.
    """
    if isinstance(family, str):
        if family in FAMILIES:
            return FAMILIES[family]
        if ":" not in family:
            raise ValueError(f"family must be one of {tuple(FAMILIES)}, module:attr or path/to/file.py:attr, "
                             f"got {family!r}")
        from .policy_spec import PolicySpecError, import_callable

        try:
            found = import_callable(family)
        except PolicySpecError as problem:
            raise ValueError(f"family {family!r}: {problem}") from None
        if isinstance(found, type) or (callable(found) and not isinstance(found, DisturbanceFamily)):
            found = found()  # a class or a factory: the family it makes with its defaults
        if not isinstance(found, DisturbanceFamily):
            raise TypeError(f"family {family!r} names {found!r}, which is no DisturbanceFamily (name, dimension, "
                            "box(), disturbance(params, bound), anchors(bound))")
        return found
    if isinstance(family, type) or not isinstance(family, DisturbanceFamily):
        raise TypeError(f"family must be a name of {tuple(FAMILIES)}, module:attr or a DisturbanceFamily, "
                        f"got {family!r}")
    return family


def family_label(family: str | DisturbanceFamily) -> str:
    """What a row's ``family`` column says: the text that names it (which :func:`resolve_family`
    takes back), else the family's ``name``."""
    return family if isinstance(family, str) else family.name


def make_space(name: str, family: str | DisturbanceFamily = "sines") -> Any:
    """The search space ``name`` of :data:`WORST_SWEEPS`; a disturbance space with ``family``
    (:func:`resolve_family`)."""
    if name == WORST_PLANT:
        return PlantSpace()
    if name != WORST_DISTURBANCE:
        raise ValueError(f"space must be one of {WORST_SWEEPS}, got {name!r}")
    return DisturbanceSpace(resolve_family(family))


def _measured(cell: CellEpisodes, prefix: str) -> dict[str, Any]:
    success = np.asarray(cell.metrics["success"])
    n, k = int(success.size), int(np.sum(success == 1.0))
    lo, hi = wilson_interval(k, n)
    return {f"{prefix}successes": k, f"{prefix}episodes": n, f"{prefix}success": k / n,
            f"{prefix}success_lo": lo, f"{prefix}success_hi": hi}


def _unmeasured(prefix: str) -> dict[str, Any]:
    return {f"{prefix}successes": 0, f"{prefix}episodes": 0, f"{prefix}success": math.nan,
            f"{prefix}success_lo": math.nan, f"{prefix}success_hi": math.nan}


def worst_case_job(space: str, task: str, policy: str, level: float, budget: Budget, seeds: Sequence[int],
                   fresh_seeds: Sequence[int], seed: int, checkpoint: str | None = None, trust: bool = False,
                   spec: str | None = None, family: str | DisturbanceFamily = "sines") -> dict[str, Any]:
    """One search (``space`` of :data:`WORST_SWEEPS`, ``task``, ``policy``, bound ``level``) on the
    episodes ``seeds`` with CMA-ES seed ``seed``, then the worst case, the grid's case and the worst
    anchor re-measured on ``fresh_seeds``. A pure function of its arguments (a job of
    :mod:`smc_gym.runner`); ``checkpoint``, ``trust`` and ``spec`` as
    :func:`smc_gym.robustness.build_policy`'s.

    Returns:
        A row: the labels, the worst case's parameters and description, its search and fresh
        success rates (Wilson 95 %), the grid's and the worst anchor's, and the evaluations
        (candidates, episodes, env-steps).
    """
    built = build_policy(policy, task, checkpoint, trust, spec)
    searched = make_space(space, family)
    max_steps = EnvConfig(**env_kwargs_of(task)).max_steps

    grid: list[CellEpisodes] = []

    def evaluate(xs: list[np.ndarray]) -> list[Score]:
        # The grid's case rides in the first batch (an env's episode does not depend on its batch).
        first = [] if grid else [searched.grid_setting(level)]
        cells = run_cells(built, task, [*first, *(searched.settings(x, level) for x in xs)], seeds)
        grid.extend(cells[:len(first)])
        return [score(c, max_steps) for c in cells[len(first):]]

    result = search(searched, level, evaluate, budget, seed)
    grid_cell = grid[0] if grid else run_cells(built, task, [searched.grid_setting(level)], seeds)[0]
    worst_x = result.candidates[result.worst]
    fresh_settings = [searched.settings(worst_x, level), searched.grid_setting(level)]
    if result.worst_anchor is not None:
        fresh_settings.append(searched.settings(result.candidates[result.worst_anchor], level))
    fresh = run_cells(built, task, fresh_settings, fresh_seeds)
    found = result.scores[result.worst]
    row: dict[str, Any] = {
        "sweep": space, "task": task, "policy": policy, "level": float(level),
        "family": family_label(family) if isinstance(searched, DisturbanceSpace) else "",
        "worst": searched.describe(worst_x, level), "params": tuple(float(v) for v in worst_x),
        "search_successes": found.successes, "search_success": found.successes / found.episodes,
        "search_return": found.mean_return, **_measured(fresh[0], ""),
        "grid_search_success": float(np.mean(grid_cell.metrics["success"])), **_measured(fresh[1], "grid_"),
        "anchor": "" if result.worst_anchor is None else searched.describe(result.candidates[result.worst_anchor],
                                                                           level),
        "anchor_search_success": math.nan if result.worst_anchor is None else
        result.scores[result.worst_anchor].successes / result.scores[result.worst_anchor].episodes,
        **(_measured(fresh[2], "anchor_") if len(fresh) > 2 else _unmeasured("anchor_")),
        "found_by": "anchor" if result.worst < result.n_anchors else "search",
        "candidates": len(result.scores), "search_episodes": result.episodes, "env_steps": result.env_steps,
        "population": budget.population, "generations": budget.generations, "seed": int(seed),
    }
    return row


def signal(params: Sequence[float], level: float, family: str | DisturbanceFamily, times: np.ndarray) -> np.ndarray:
    """The disturbance of ``params`` at ``times`` (for a figure)."""
    space = make_space(WORST_DISTURBANCE, family)
    d = space.settings(np.asarray(params, dtype=np.float64), level)["disturbance"]
    return np.array([d.realise(np.random.default_rng(0))(float(t)) for t in times])


def measured_of(row: Mapping[str, Any], prefix: str = "") -> tuple[int, int]:
    """``(successes, episodes)`` of a row's fresh re-measurement (``prefix`` ``"grid_"``/``"anchor_"``)."""
    return int(row[f"{prefix}successes"]), int(row[f"{prefix}episodes"])
