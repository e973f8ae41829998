"""The worst-case search (smc_gym.worstcase): the families' bound holds by construction, their
batched form is the single env's bit for bit, CMA-ES finds a known minimum, the box's corners
are the first candidates and give the corner sweep's cells, a seed fixes the result, the score
orders candidates by success first."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.vector import SyncVectorEnv
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_gym.config import EnvConfig
from smc_gym.disturbances import PiecewiseConstant, SumOfSines
from smc_gym.dynamics import stage_times
from smc_gym.env import CartPoleEnv
from smc_gym.evaluation import episode_seeds
from smc_gym.robustness import box_corners, build_policy, run_cells, sweeps_job
from smc_gym.summaries import CellEpisodes
from smc_gym.vector_env import CartPoleVectorEnv
from smc_gym.worstcase import (
    FAMILIES,
    Budget,
    DisturbanceFamily,
    DisturbanceSpace,
    PlantSpace,
    Score,
    SineSumFamily,
    StepsFamily,
    make_space,
    score,
    search,
    worst_case_job,
)

TIMES = np.concatenate([np.linspace(0.0, 60.0, 2001), [1e-9, 123.456, 1e4]])


def _in_box(family: DisturbanceFamily, unit: np.ndarray) -> np.ndarray:
    low, high = family.box()
    return low + unit[:family.dimension] * (high - low)


@settings(max_examples=40, deadline=None)
@given(unit=st.lists(st.floats(0.0, 1.0), min_size=36, max_size=36), bound=st.floats(0.0, 50.0),
       name=st.sampled_from(sorted(FAMILIES)))
def test_a_familys_disturbance_never_exceeds_its_bound_anywhere_in_the_box(unit, bound, name):
    family = FAMILIES[name]
    d = family.disturbance(_in_box(family, np.array(unit)), bound)
    assert d.bound == bound
    single = d.realise(np.random.default_rng(0))
    values = np.array([single(float(t)) for t in TIMES])
    assert np.all(np.abs(values) <= bound) and np.all(np.abs(d.common_function()(TIMES)) <= bound)


@settings(max_examples=40, deadline=None)
@given(terms=st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(0.0, 1e3), st.floats(-10.0, 10.0)),
                      min_size=1, max_size=6), bound=st.floats(0.0, 10.0))
def test_a_sum_of_sines_is_clipped_to_its_bound_whatever_its_terms(terms, bound):
    a, w, p = zip(*terms)
    d = SumOfSines(a, w, p, bound)
    assert np.all(np.abs(d.common_function()(TIMES)) <= bound)
    # Below the clip, it is the plain sum of its terms.
    small = SumOfSines((0.1, 0.2), (1.0, 3.0), (0.0, 1.0), bound=1.0)
    t = 0.7
    assert small.realise(np.random.default_rng(0))(t) == pytest.approx(0.1 * math.sin(0.7) + 0.2 * math.sin(3.1))


def test_piecewise_constant_holds_each_value_over_its_interval_and_the_last_after():
    d = PiecewiseConstant((1.0, -3.0, 0.5), interval=2.0, bound=2.0)
    f = d.realise(np.random.default_rng(0))
    assert [f(t) for t in (0.0, 1.99, 2.0, 3.5, 4.0, 100.0)] == [1.0, 1.0, -2.0, -2.0, 0.5, 0.5]


def _step_both(ours, theirs, steps: int) -> None:
    obs, info = ours.reset(seed=3)
    ref, ref_info = theirs.reset(seed=3)
    assert np.array_equal(obs, ref)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        action = rng.uniform(-1, 1, (ours.num_envs, 1)).astype(np.float32)
        got, want = ours.step(action), theirs.step(action)
        for a, b in zip(got[:4], want[:4]):
            assert np.array_equal(a, b)
        for key in ("state", "disturbance", "time"):
            assert np.array_equal(got[4][key], want[4][key]), key


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_every_env_with_its_own_parameters_is_the_single_env_bit_for_bit(name):
    family = FAMILIES[name]
    rng = np.random.default_rng(1)
    configs = [EnvConfig(task="square", horizon=0.5, disturbance=family.disturbance(
        _in_box(family, rng.uniform(0, 1, family.dimension)), bound)) for bound in (0.4, 4.0, 12.0, 4.0, 30.0)]
    ours = CartPoleVectorEnv.from_configs(configs)
    # Each candidate is a deterministic disturbance: tabulated once, read by step index (no per-env loop).
    assert ours.physics.dist.table is not None and len(ours.physics.dist.members) == len(configs)
    _step_both(ours, SyncVectorEnv([lambda c=c: CartPoleEnv(config=c) for c in configs]), steps=60)


def test_the_batched_table_is_the_scalar_realisation_at_the_stage_times():
    d = FAMILIES["sines"].disturbance(np.array([1.5, 0.3, 2.0, 0.7, 3.0, 9.0, 0.1, 2.0, 5.0]), 2.0)
    grid = np.arange(501) * 0.01
    table = np.array([d.common_function()(t) for t in stage_times(grid, 0.01, 1)])
    single = d.realise(np.random.default_rng(0))
    expected = np.array([[single(float(t)) for t in row] for row in stage_times(grid, 0.01, 1)])
    assert np.array_equal(table, expected)


# ------------------------------------------------------------------ search


class _Toy:
    """A 2-d space whose score has its single minimum at (0.7, 0.2) of the box [0, 1] x [0, 2]."""

    dimension = 2

    def box(self):
        return np.zeros(2), np.array([1.0, 2.0])

    def anchors(self, level):
        return [np.array([0.0, 0.0]), np.array([1.0, 2.0])]


class _NoAnchors(_Toy):
    def anchors(self, level):
        return []


def _toy_scores(xs, asked):
    asked.append([x.copy() for x in xs])
    return [Score(float((x[0] - 0.7) ** 2 + (x[1] - 0.2) ** 2), 1, 1, 0.0, 1) for x in xs]


def test_cma_es_finds_the_known_minimum_inside_the_box_and_asks_only_inside_it():
    asked: list = []
    result = search(_Toy(), 1.0, lambda xs: _toy_scores(xs, asked), Budget(population=8, generations=30), seed=3)
    assert np.allclose(result.candidates[result.worst], [0.7, 0.2], atol=1e-2)
    assert result.scores[result.worst].score < 1e-4 and result.n_anchors == 2
    everything = np.concatenate([np.array(batch) for batch in asked])
    assert np.all(everything >= 0.0) and np.all(everything <= [1.0, 2.0])
    assert [len(b) for b in asked] == [2 + 8] + [8] * 29  # one batch per generation, the anchors in the first


def test_the_same_seed_gives_the_same_search_and_another_seed_another():
    def run(seed):
        np.random.seed(seed + 17)  # numpy's global state must not matter
        return search(_Toy(), 1.0, lambda xs: _toy_scores(xs, []), Budget(4, 3), seed=seed).candidates

    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


def test_the_corners_are_the_first_candidates_in_box_corners_order():
    asked: list = []
    search(PlantSpace(), 0.3, lambda xs: _toy_scores([x[:2] for x in xs], asked) or [], Budget(4, 0), seed=0)
    factors = [tuple(PlantSpace().factors(x, 0.3)) for x in PlantSpace().anchors(0.3)]
    assert factors == box_corners(0.3) and len(asked) == 1 and len(asked[0]) == 8


def test_the_score_orders_by_success_first_then_by_the_return():
    def cell(successes, returns):
        n = len(returns)
        return CellEpisodes(metrics={"success": np.array([1.0] * successes + [0.0] * (n - successes)),
                                     "return": np.array(returns, dtype=float)}, in_band=np.zeros(n, bool),
                            steps=np.full(n, 100))

    # One more success beats any return: 9/10 with full returns below 10/10 with zero returns.
    assert score(cell(9, [100.0] * 10), 100).score < score(cell(10, [0.0] * 10), 100).score
    assert score(cell(5, [10.0] * 10), 100).score < score(cell(5, [20.0] * 10), 100).score
    assert score(cell(5, [50.0] * 10), 100).score == pytest.approx(0.5 + 0.5 / 20)


# --------------------------------------------------------------------- jobs


SEEDS = episode_seeds(2, 5000)
FRESH = episode_seeds(2, 105000)


def test_a_plant_search_evaluates_the_corners_as_the_corner_sweep_does():
    row = worst_case_job("worst-plant", "stabilise", "lqr", 0.5, Budget(2, 1), SEEDS, FRESH, 0)
    (corner_row,) = sweeps_job("stabilise", "lqr", [("mismatch-box-worst", (0.5,))], SEEDS)
    assert row["anchor_search_success"] == corner_row["success"]
    assert row["anchor"] == corner_row["detail"]  # the same worst corner, by the same tie-break
    assert row["search_success"] <= row["anchor_search_success"]
    assert row["candidates"] == 8 + 2 and row["search_episodes"] == 10 * len(SEEDS)


def test_a_disturbance_search_finds_a_signal_that_the_grids_sine_misses():
    """LQR on the square task at D = 2: the grid's 2 sin t does not break it (its sine breaking point
    is 2 m/s^2); a bounded signal of the same D does, on fresh episodes too."""
    row = worst_case_job("worst-disturbance", "square", "lqr", 2.0, Budget(6, 2), episode_seeds(4, 5000),
                         episode_seeds(4, 105000), 0)
    assert row["grid_search_success"] == 1.0 and row["grid_success"] == 1.0
    assert row["success"] < 0.95 and row["search_success"] < 0.95
    d = make_space("worst-disturbance").settings(np.array(row["params"]), 2.0)["disturbance"]
    assert d.bound == 2.0


def test_each_generation_is_one_vector_env_of_its_whole_population(monkeypatch):
    import smc_gym.robustness as robustness

    batches = []
    real = robustness.run_batch

    def counted(policies, configs, seeds, **kwargs):
        batches.append((len(configs), len(seeds), len({c.disturbance for c in configs})))
        return real(policies, configs, seeds, **kwargs)

    monkeypatch.setattr(robustness, "run_batch", counted)
    row = worst_case_job("worst-disturbance", "stabilise", "smc", 4.0, Budget(5, 2), SEEDS, FRESH, 0)
    # The grid's sine, the 3 anchors and the first generation's 5 distinct candidates, the second
    # generation, then the worst, the sine and the worst anchor on the fresh seeds (one env set
    # less if the worst is that anchor): one run_batch call each.
    fresh = 2 if row["found_by"] == "anchor" else 3
    assert batches == [(1 + 3 + 5, 2, 9), (5, 2, 5), (fresh, 2, fresh)]
    assert row["candidates"] == 13 and row["search_episodes"] == 13 * 2


def test_the_same_arguments_give_the_same_row():
    args = ("worst-disturbance", "stabilise", "smc", 4.0, Budget(3, 1), SEEDS, FRESH, 7)
    assert worst_case_job(*args) == worst_case_job(*args)


def test_a_users_family_fits_the_interface():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Constant:
        name: str = "constant"
        dimension: int = 1

        def box(self):
            return np.array([-1.0]), np.array([1.0])

        def disturbance(self, params, bound):
            return SumOfSines((bound * float(params[0]),), (0.0,), (math.pi / 2,), bound)

        def anchors(self, bound):
            return []

    assert isinstance(Constant(), DisturbanceFamily)
    space = make_space("worst-disturbance", Constant())
    policy = build_policy("smc", "stabilise")
    result = search(space, 8.0, lambda xs: [score(c, 2000) for c in run_cells(
        policy, "stabilise", [space.settings(x, 8.0) for x in xs], SEEDS)], Budget(3, 1), seed=0)
    assert result.n_anchors == 0 and len(result.scores) == 3
    with pytest.raises(ValueError, match="family must be one of"):
        make_space("worst-disturbance", "wavelets")
    with pytest.raises(TypeError, match="DisturbanceFamily"):
        make_space("worst-disturbance", object())


def test_bad_families_and_budgets_are_refused_naming_the_field():
    with pytest.raises(ValueError, match="SineSumFamily.terms"):
        SineSumFamily(terms=0)
    with pytest.raises(ValueError, match="StepsFamily.interval"):
        StepsFamily(interval=0.0)
    with pytest.raises(ValueError, match="Budget.population"):
        Budget(population=1)
    with pytest.raises(ValueError, match="nothing to search"):
        search(_NoAnchors(), 1.0, lambda xs: [], Budget(2, 0), seed=0)
    with pytest.raises(ValueError, match="SumOfSines: amplitudes, frequencies and phases"):
        SumOfSines((1.0, 2.0), (1.0,), (0.0,), 1.0)
    assert isinstance(DisturbanceSpace().family, SineSumFamily)


# A user's family in a file of their own: a chirp of one amplitude, its frequency rising from w0 to w1
# over the horizon; |d| <= bound because |sin| <= 1 and the amplitude is in [0, 1].
CHIRP_MODULE = '''
import math
from dataclasses import dataclass

import numpy as np

from smc_gym.disturbances import FunctionDisturbance


def _chirp(amplitude, w0, w1, horizon, t):
    return amplitude * math.sin(w0 * t + 0.5 * (w1 - w0) * t * t / horizon)


@dataclass(frozen=True)
class Chirp:
    horizon: float = 20.0
    name: str = "chirp"
    dimension: int = 3

    def box(self):
        return np.zeros(3), np.array([1.0, 10.0, 10.0])

    def disturbance(self, params, bound):
        a, w0, w1 = (float(v) for v in params)
        return FunctionDisturbance(_Call(bound * a, w0, w1, self.horizon), bound)

    def anchors(self, bound):
        return [np.array([1.0, 1.0, 1.0])]  # the grid's sine

    def describe(self, params, bound):
        return "chirp " + " ".join(f"{float(v):.3g}" for v in params)


@dataclass(frozen=True)
class _Call:
    amplitude: float
    w0: float
    w1: float
    horizon: float

    def __call__(self, t):
        return _chirp(self.amplitude, self.w0, self.w1, self.horizon, t)


def make_slow_chirp():
    return Chirp(horizon=200.0)


NOT_A_FAMILY = 42
'''


@pytest.fixture
def chirp_file(tmp_path):
    path = tmp_path / "chirp.py"
    path.write_text(CHIRP_MODULE)
    return path


def test_a_users_family_is_named_by_its_file_and_class_or_factory(chirp_file):
    from smc_gym.worstcase import resolve_family, signal

    family = resolve_family(f"{chirp_file}:Chirp")
    assert (family.name, family.dimension, family.horizon) == ("chirp", 3, 20.0)
    assert resolve_family(f"{chirp_file}:make_slow_chirp").horizon == 200.0
    # Its anchor (a = 1, w0 = w1 = 1) is the grid's D sin t, hand-computed at a few times.
    times = np.array([0.0, 0.5, 2.0, 7.0])
    assert np.allclose(signal([1.0, 1.0, 1.0], 0.4, f"{chirp_file}:Chirp", times), 0.4 * np.sin(times))
    # A chirp from 0 to 2 rad/s over 20 s: its phase at t = 10 s is 0.5 * 2 * 100 / 20 = 5 rad.
    assert signal([0.5, 0.0, 2.0], 2.0, f"{chirp_file}:Chirp", np.array([10.0]))[0] == pytest.approx(math.sin(5.0))
    with pytest.raises(TypeError, match="NOT_A_FAMILY' names 42, which is no DisturbanceFamily"):
        resolve_family(f"{chirp_file}:NOT_A_FAMILY")
    with pytest.raises(ValueError, match="has no 'Wavelet'"):
        resolve_family(f"{chirp_file}:Wavelet")


def test_a_users_family_searches_inside_its_box_and_keeps_its_bound(chirp_file):
    text = f"{chirp_file}:Chirp"
    row = worst_case_job("worst-disturbance", "stabilise", "lqr", 3.0, Budget(3, 1), SEEDS, FRESH, 0, family=text)
    assert row["family"] == text and row["candidates"] == 1 + 3
    params = np.array(row["params"])
    assert row["worst"] == "chirp " + " ".join(f"{v:.3g}" for v in params)  # the family's own describe
    assert np.all(params >= 0.0) and np.all(params <= [1.0, 10.0, 10.0])
    d = make_space("worst-disturbance", text).settings(params, 3.0)["disturbance"]
    values = np.array([d.realise(np.random.default_rng(0))(t) for t in np.linspace(0, 20, 2001)])
    assert d.bound == 3.0 and np.max(np.abs(values)) <= 3.0
