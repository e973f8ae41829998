import numpy as np
import pytest

from smc_gym.references import Constant, Ramp, Square, make_reference, reference_batch


def test_constant_ramp_square_values():
    assert Constant()(5.0) == (0.0, 0.0, 0.0)
    assert Ramp()(2.5) == (2.5, 1.0, 0.0)
    square = Square()
    assert square(0.0)[0] == 2.0 and square(19.99)[0] == 2.0
    assert square(20.0)[0] == -2.0 and square(40.0)[0] == -2.0   # the thesis's 20 <= t <= 40
    assert square(40.01)[0] == 2.0 and square(59.0)[0] == 2.0
    assert square(30.0)[1:] == (0.0, 0.0)


@pytest.mark.parametrize("reference", [Constant(1.5), Ramp(0.5), Square()])
def test_batch_equals_scalar_calls(reference):
    t = np.array([0.0, 0.01, 19.99, 20.0, 30.0, 40.0, 40.01, 59.99])
    batch = reference_batch(reference, t)
    for i, ti in enumerate(t):
        assert tuple(float(b[i]) for b in batch) == reference(float(ti))


def test_user_callable_is_accepted_and_batched_by_calls():
    def wave(t):
        return np.sin(t), np.cos(t), -np.sin(t)

    ref = make_reference(wave)
    assert ref is wave
    x, v, a = reference_batch(ref, np.array([0.0, 1.0]))
    assert x[1] == pytest.approx(np.sin(1.0)) and v[0] == pytest.approx(1.0)


@pytest.mark.parametrize("bad", ["sawtooth", lambda t: t, lambda t: (t, 1.0), lambda t: (np.nan, 0, 0)])
def test_bad_references_are_refused_naming_the_argument(bad):
    with pytest.raises(ValueError, match="reference"):
        make_reference(bad)


@pytest.mark.parametrize("bad", [3.0, None, ["ramp"]])
def test_references_of_a_wrong_type_are_refused_naming_the_argument(bad):
    with pytest.raises(TypeError, match="reference"):
        make_reference(bad)
