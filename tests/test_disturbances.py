import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smc_gym.disturbances import (
    BoundedNoise,
    FunctionDisturbance,
    NoDisturbance,
    Sine,
    make_disturbance,
)


def test_sine_default_is_the_thesis_disturbance():
    d = Sine().realise(np.random.default_rng(0))
    for t in (0.0, 0.3, 1.0, 17.5):
        assert d(t) == pytest.approx(0.4 * math.sin(t), abs=1e-15)
    assert Sine().bound == 0.4


def test_none_is_zero():
    d = NoDisturbance().realise(np.random.default_rng(0))
    assert d(0.0) == 0.0 and d(12.3) == 0.0


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), bound=st.floats(0.0, 10.0), bandwidth=st.floats(0.01, 100.0),
       n=st.integers(1, 32), times=st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=50))
def test_bounded_noise_never_exceeds_its_bound(seed, bound, bandwidth, n, times):
    d = BoundedNoise(bound=bound, bandwidth=bandwidth, n_components=n).realise(np.random.default_rng(seed))
    for t in times:
        assert abs(d(t)) <= bound


def test_bounded_noise_uses_most_of_its_bound():
    """Not a trivially small signal: over a long window it comes near the bound."""
    d = BoundedNoise(bound=0.4).realise(np.random.default_rng(3))
    values = np.array([d(t) for t in np.arange(0, 200, 0.01)])
    assert np.max(np.abs(values)) > 0.2


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), t=st.floats(0, 100), h=st.floats(1e-6, 1e-2))
def test_bounded_noise_is_smooth_lipschitz_by_its_bandwidth(seed, t, h):
    """|d'(t)| <= sum a_k w_k <= bound * bandwidth, so d is continuous with that Lipschitz constant."""
    spec = BoundedNoise(bound=0.4, bandwidth=5.0)
    d = spec.realise(np.random.default_rng(seed))
    assert abs(d(t + h) - d(t)) <= spec.bound * spec.bandwidth * h * (1 + 1e-9) + 1e-15


def test_bounded_noise_is_seeded():
    spec = BoundedNoise()
    a = spec.realise(np.random.default_rng(7))
    b = spec.realise(np.random.default_rng(7))
    c = spec.realise(np.random.default_rng(8))
    ts = np.linspace(0, 30, 301)
    assert [a(t) for t in ts] == [b(t) for t in ts]
    assert [a(t) for t in ts] != [c(t) for t in ts]


def test_make_disturbance_names_and_objects():
    assert isinstance(make_disturbance("none"), NoDisturbance)
    assert make_disturbance("sine") == Sine()
    assert make_disturbance("noise") == BoundedNoise()
    spec = Sine(amplitude=1.0)
    assert make_disturbance(spec) is spec
    wrapped = make_disturbance(math.cos)
    assert isinstance(wrapped, FunctionDisturbance)
    assert wrapped.realise(np.random.default_rng(0))(0.0) == 1.0


@pytest.mark.parametrize("bad, error", [("gaussian", ValueError), (3, TypeError), (["sine"], TypeError)])
def test_unknown_disturbance_is_refused_naming_the_argument(bad, error):
    with pytest.raises(error, match="disturbance"):
        make_disturbance(bad)


@pytest.mark.parametrize("kwargs, name", [({"bound": -1.0}, "bound"), ({"bandwidth": 0.0}, "bandwidth"),
                                          ({"n_components": 0}, "n_components"),
                                          ({"bound": float("nan")}, "bound")])
def test_bad_noise_parameters_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=f"BoundedNoise.{name}"):
        BoundedNoise(**kwargs)


@pytest.mark.parametrize("kwargs, name", [({"bound": "0.4"}, "bound"), ({"n_components": 2.0}, "n_components"),
                                          ({"bandwidth": None}, "bandwidth")])
def test_wrong_noise_parameter_types_are_refused(kwargs, name):
    with pytest.raises(TypeError, match=f"BoundedNoise.{name}"):
        BoundedNoise(**kwargs)


def test_only_time_functions_shared_by_every_env_offer_a_common_function():
    t = np.linspace(0.0, 7.0, 11)
    assert np.array_equal(Sine(0.3, 2.0, 0.5).common_function()(t), 0.3 * np.sin(2.0 * t + 0.5))
    assert np.array_equal(NoDisturbance().common_function()(t), np.zeros_like(t))
    assert BoundedNoise().common_function() is None
    assert FunctionDisturbance(math.sin).common_function() is None


def test_bad_sine_parameters_are_refused():
    with pytest.raises(ValueError, match="Sine.amplitude"):
        Sine(amplitude=-0.1)
    with pytest.raises(ValueError, match="Sine.frequency"):
        Sine(frequency=float("inf"))


@pytest.mark.parametrize("n", [1, 20])
def test_noise_batch_equals_each_envs_scalar_realisation_bit_for_bit_and_pickles(n):
    import pickle

    noise = BoundedNoise()  # the evaluation's 'noise' scenario: 8 components
    batch = noise.batch(n)
    seeds = np.random.SeedSequence(7).spawn(n)
    scalar = [noise.realise(np.random.default_rng(s)) for s in seeds]
    for i, s in enumerate(seeds):
        batch.redraw(i, np.random.default_rng(s))
    copy = pickle.loads(pickle.dumps(batch))
    for t in np.random.default_rng(1).uniform(0.0, 120.0, (40, n)):
        expected = [f(ti) for f, ti in zip(scalar, t.tolist())]
        assert np.array_equal(batch(t), expected)
        assert np.array_equal(copy(t), expected)
    copy.redraw(0, np.random.default_rng(99))  # the copy owns its components
    t = np.full(n, 3.0)
    assert batch(t)[0] == scalar[0](3.0) != copy(t)[0]


def test_noise_batch_of_several_bounds_with_shared_realisations_equals_each_envs_scalar_realisation():
    # A sweep's noise bounds side by side, each seed under three policies (the evaluation's layout):
    # envs 0-2 share one realisation, 3-5 another; 6-8 have other bounds. Some envs run behind the
    # others (an ended episode holds its clock), so a shared realisation is evaluated at two times.
    from smc_gym.batch_settings import DisturbanceGroups
    from smc_gym.disturbances import batch_of

    specs = [BoundedNoise(0.4)] * 6 + [BoundedNoise(8.0), BoundedNoise(16.0, bandwidth=2.0), BoundedNoise(64.0)]
    seeds = [1, 1, 1, 2, 2, 2, 1, 1, 3]
    batch = batch_of(specs)
    scalar = [d.realise(np.random.default_rng(s)) for d, s in zip(specs, seeds)]
    for i, s in enumerate(seeds):
        batch.redraw(i, np.random.default_rng(s))
    rng = np.random.default_rng(5)
    for _ in range(30):
        t0 = rng.uniform(0.0, 60.0, 2)
        times = np.array([t0[int(behind)] for behind in rng.random(len(specs)) < 0.3])
        stage = np.stack((times, times + 0.005, times + 0.01))
        values = batch.at_times(stage)
        expected = [[f(t) for f, t in zip(scalar, row.tolist())] for row in stage]
        assert np.array_equal(values, expected)
    assert np.all(np.abs(batch.at_times(stage)) <= np.array([d.bound for d in specs]))
    assert batch(np.full(9, 2.5))[6] != batch(np.full(9, 2.5))[0]  # a bound of its own, not env 0's copy
    groups = DisturbanceGroups(specs + [BoundedNoise(0.4, n_components=3)], 10, 0.01, 1, tabulate=True)
    assert [m.tolist() for m in groups.members] == [list(range(9)), [9]]
    with pytest.raises(ValueError, match="BoundedNoise of one n_components"):
        batch_of([BoundedNoise(), Sine()])


def test_a_noise_batch_of_distinct_realisations_stays_right_after_an_env_takes_anothers():
    # No env shares at the first look, so later redraws are not looked at again: a restarted env
    # that happens to draw another's realisation is still evaluated as its own.
    noise = BoundedNoise()
    batch = noise.batch(3)
    for i in range(3):
        batch.redraw(i, np.random.default_rng(10 + i))
    t = np.array([1.0, 2.0, 3.0])
    before = batch(t)
    batch.redraw(0, np.random.default_rng(11))  # env 1's realisation
    expected = [noise.realise(np.random.default_rng(s))(ti) for s, ti in zip((11, 11, 12), t.tolist())]
    assert np.array_equal(batch(t), expected) and batch(t)[1] == before[1]
