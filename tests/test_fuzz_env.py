"""Property-based tests of the env's keywords (hypothesis): every configuration ``gym.make`` accepts
runs episodes with finite observations or a documented termination, and every keyword it refuses
is named by a ``TypeError`` or ``ValueError``.

The values come from ``tests/env_strategies.py`` (what the Arguments table of ``CartPoleEnv``
allows and excludes), so a check the package lacks, or one too strict, fails here. An example
that once failed is kept as an explicit ``@example``.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from env_strategies import (
    INVALID,
    TASK_FIELDS,
    TASK_INVALID,
    near_rk4_bound,
    one_invalid_kwargs,
    rk4_step_is_stable,
    valid_kwargs,
)
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import smc_gym
from smc_gym.references import Constant
from smc_gym.tasks import FAILURE_NAMES, Task

STEPS = 40  # per example, over as many episodes as fit (a short horizon ends several)
# FUZZ_EXAMPLES=5000 python -m pytest tests/test_fuzz_env.py hunts longer than the suite's 60.
FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "60")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def names(message: str, keyword: str) -> bool:
    """Whether ``message`` names ``keyword`` as a word (``obs_noise[2]`` and ``disturbance["kind"]`` count)."""
    return re.search(rf"(?<![A-Za-z_]){re.escape(keyword)}(?![A-Za-z_])", message) is not None


def maker(env_id: str, kwargs: dict):
    """``gym.make`` of ``env_id``, or the env's class where Gymnasium's make fails on a bad
    ``render_mode`` before the env is built: it calls ``render_mode.endswith`` (another type
    raises AttributeError) and warns with the mode in a %-format string (a ``%`` in it raises
    TypeError). The env's own check is then asked directly."""
    mode = kwargs.get("render_mode")
    if mode is not None and (not isinstance(mode, str) or "%" in mode):
        return smc_gym.CartPoleEnv
    return partial(gym.make, env_id)


def run_episodes(env: gym.Env, seed: int, steps: int = STEPS) -> list[int]:
    """Step ``env`` with random actions of its action space for ``steps`` steps, resetting at each
    episode's end; check every transition against the env's documented contract, and return the
    failure code of each episode that terminated."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    max_steps = env.unwrapped.max_steps
    # The measured outputs alone under observe="positions" (theta, x - x_d), else the full four.
    shape = (2,) if env.unwrapped.config.observe == "positions" else (4,)
    assert env.observation_space.shape == shape
    assert obs.shape == shape and obs.dtype == np.float32 and np.all(np.isfinite(obs)), obs
    assert info["failure"] == 0 and info["time"] == 0.0
    failures, length = [], 0
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        length += 1
        code = int(info["failure"])
        assert code in (0, 1, 2, 3), code
        assert terminated == (code != 0), (terminated, code)
        assert obs.shape == shape and obs.dtype == np.float32
        if code != 3:  # only a diverged state (NaN, inf or beyond float32's range) is not observable
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(info["state"])), (obs, info["state"])
        assert math.isfinite(reward) and 0.0 <= reward <= 1.0, reward
        if terminated:
            assert reward == 0.0
        assert truncated == (not terminated and length == max_steps), (truncated, length, max_steps)
        assert length <= max_steps
        if terminated or truncated:
            if terminated:
                failures.append(code)
            obs, info = env.reset()
            assert np.all(np.isfinite(obs)) and info["failure"] == 0
            length = 0
    return failures


@FUZZ
@given(env_id=st.sampled_from(smc_gym.ENV_IDS), kwargs=valid_kwargs(), seed=st.integers(0, 2**32 - 1))
@example(env_id="SmcCartPole-stabilise-v0", kwargs={}, seed=0)
# The step beyond float32's range (theta_dot -1.3e41 while theta was -1.5e20): observed as -inf, it
# had fallen; it has diverged.
@example(env_id="SmcCartPole-stabilise-v0", kwargs={"dt": 0.09375, "substeps": 3, "max_force": 49989.0}, seed=0)
# balance's free cart beyond float32's range with the pole still up: -inf observed, not terminated.
@example(env_id="SmcCartPole-balance-v0", kwargs={"params": smc_gym.CartPoleParams(L=1e300)}, seed=0)
def test_every_accepted_configuration_runs_episodes(env_id: str, kwargs: dict, seed: int) -> None:
    if near_rk4_bound(kwargs):
        return  # within rounding of the bound, either answer is right
    if not rk4_step_is_stable(kwargs):
        with pytest.raises(ValueError, match="dt must be at most"):
            gym.make(env_id, **kwargs)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium's passive checker on extreme plants' first observations
        env = gym.make(env_id, **kwargs)
        failures = run_episodes(env, seed)
        if kwargs.get("render_mode") == "rgb_array":
            frame = env.render()
            assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert all(FAILURE_NAMES[code] is not None for code in failures)


@pytest.mark.filterwarnings("ignore:.*render_mode")  # Gymnasium's make, on a refused mode
@FUZZ
@given(env_id=st.sampled_from(smc_gym.ENV_IDS), case=one_invalid_kwargs())
# A dict's bad field named the class (Sine.amplitude), not the keyword the user wrote.
@example(env_id="SmcCartPole-stabilise-v0", case=({"disturbance": {"kind": "sine", "amplitude": -1.0}}, "disturbance"))
# Accepted, then a float32 -inf observation (a noise, an initial state beyond float32's range).
@example(env_id="SmcCartPole-stabilise-v0", case=({"obs_noise": 1e40}, "obs_noise"))
@example(env_id="SmcCartPole-stabilise-v0", case=({"obs_noise": [0.0, 0.0, 1e39, 0.0]}, "obs_noise"))
@example(env_id="SmcCartPole-balance-v0", case=({"initial_state_low": [0.0, 0.0, 1e39, 0.0]}, "initial_state_low"))
# Accepted, then a MemoryError (the delay line; the vector env's step tables) or an OverflowError (1 / dt).
@example(env_id="SmcCartPole-stabilise-v0", case=({"action_delay": 10**12}, "action_delay"))
@example(env_id="SmcCartPole-stabilise-v0", case=({"horizon": 1e12}, "horizon"))
@example(env_id="SmcCartPole-stabilise-v0", case=({"dt": 5e-324}, "dt"))
def test_every_refused_keyword_is_named(env_id: str, case: tuple[dict, str]) -> None:
    kwargs, bad = case
    with pytest.raises((TypeError, ValueError)) as caught:
        maker(env_id, kwargs)(**kwargs)
    assert names(str(caught.value), bad), (bad, kwargs[bad], str(caught.value))


@pytest.mark.filterwarnings("ignore:.*render_mode")  # Gymnasium's make, on a refused mode
@FUZZ
@given(env_id=st.sampled_from(smc_gym.ENV_IDS), kwargs=valid_kwargs(),
       bad=st.lists(st.sampled_from(sorted(INVALID)), min_size=2, max_size=4, unique=True), data=st.data())
def test_several_refused_keywords_name_one_of_them(env_id: str, kwargs: dict, bad: list[str], data) -> None:
    if "initial_state_low" in bad or "initial_state_high" in bad:
        kwargs.pop("initial_state_low", None), kwargs.pop("initial_state_high", None)
    for name in bad:
        kwargs[name] = data.draw(INVALID[name], label=name)
    with pytest.raises((TypeError, ValueError)) as caught:
        maker(env_id, kwargs)(**kwargs)
    assert any(names(str(caught.value), name) for name in bad), (bad, str(caught.value))


@FUZZ
@given(bad=st.sampled_from(sorted(TASK_INVALID)), data=st.data())
def test_a_task_refuses_a_bad_field_naming_it(bad: str, data) -> None:
    """A Task is the task= keyword's other form: its fields are checked when it is built."""
    fields = dict(zip(TASK_FIELDS, ("mine", Constant(0.0), 10.0, (-0.1,) * 4, (0.1,) * 4, 1.0, 0.1, 1.0, 10.0)))
    fields[bad] = data.draw(TASK_INVALID[bad], label=bad)
    with pytest.raises((TypeError, ValueError)) as caught:
        Task(**fields)
    assert names(str(caught.value), f"Task.{bad}"), (bad, fields[bad], str(caught.value))


def test_the_strategies_cover_every_keyword() -> None:
    """A keyword added to EnvConfig without values here fails (env_strategies asserts it at import)."""
    from env_strategies import VALID

    assert set(INVALID) == set(smc_gym.config.KEYWORDS)
    assert set(VALID) | {"initial_state_low", "initial_state_high"} == set(INVALID)
