"""The native vector env against ``SyncVectorEnv`` of the single env, fuzzed (hypothesis): random
configurations (``tests/env_strategies.py``), random actions with NaN, inf and out-of-range
entries, over episodes short enough to autoreset several times.

Both must agree on everything both provide: observations, rewards, terminated, truncated, the
info keys and their masks (with ``"SameStep"``, ``final_obs`` and ``final_info`` too), bit for bit.
A NaN or infinite action of an env that steps raises ``ValueError`` in both (then the example
ends: ``SyncVectorEnv`` has stepped the envs before the bad one, the vector env none); one of an
env that restarts at this step is ignored by both; an out-of-range one is clipped by both.
``tests/test_vector_env.py`` holds the hand-picked cases of the same equivalence.
"""

from __future__ import annotations

import math
import os
import warnings

import gymnasium as gym
import numpy as np
from env_strategies import rk4_step_is_stable, valid_kwargs
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import smc_gym

STEPS = 30
FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "40")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
SHARED_INFO_KEYS = ("time", "state", "reference", "disturbance", "force", "failure")
# A short horizon, so that 30 steps see several autoresets; render frames are compared elsewhere.
EXCLUDE = ("horizon", "render_mode")

ACTION = st.one_of(st.floats(-1, 1), st.floats(-5, 5), st.sampled_from([math.nan, math.inf, -math.inf, 1e300]))


def assert_same_infos(ours: dict, theirs: dict) -> None:
    for key in SHARED_INFO_KEYS:
        assert key in ours and key in theirs, key
        nan = ours[key].dtype.kind == "f"  # a diverged state is NaN in both
        assert np.array_equal(ours[key], theirs[key], equal_nan=nan), (key, ours[key], theirs[key])
        assert np.array_equal(ours["_" + key], theirs["_" + key]), key


def assert_same_step(ours: tuple, theirs: tuple) -> None:
    for name, got, want in zip(("obs", "reward", "terminated", "truncated"), ours[:4], theirs[:4]):
        assert got.shape == want.shape and got.dtype == want.dtype, (name, got.dtype, want.dtype)
        assert np.array_equal(got, want, equal_nan=True), (name, got, want)
    assert_same_infos(ours[4], theirs[4])
    for key in ("final_obs", "final_info"):
        assert (key in ours[4]) == (key in theirs[4]), key
        if key in theirs[4]:
            assert np.array_equal(ours[4]["_" + key], theirs[4]["_" + key])
    if "final_obs" in theirs[4]:
        for i in np.flatnonzero(theirs[4]["_final_obs"]):
            assert np.array_equal(ours[4]["final_obs"][i], theirs[4]["final_obs"][i], equal_nan=True)
        assert_same_infos(ours[4]["final_info"], theirs[4]["final_info"])


def step_both(ours, theirs, actions: np.ndarray) -> tuple | None:
    """Both envs' step, or ``None`` after both raised ``ValueError`` for the same action."""
    errors = []
    results = []
    for env in (ours, theirs):
        try:
            results.append(env.step(actions))
        except ValueError as problem:
            errors.append(problem)
    assert len(errors) in (0, 2), (actions.ravel(), errors)
    if errors:
        assert all("finite" in str(e) for e in errors), errors
        return None
    return tuple(results)


@FUZZ
@given(env_id=st.sampled_from(smc_gym.ENV_IDS), kwargs=valid_kwargs(exclude=EXCLUDE),
       horizon=st.floats(0.01, 0.12), n=st.integers(1, 4),
       mode=st.sampled_from([AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP]), seed=st.integers(0, 2**31),
       data=st.data())
@example(env_id="SmcCartPole-stabilise-v0", kwargs={}, horizon=0.03, n=2, mode=AutoresetMode.NEXT_STEP, seed=0,
         data=None).via("a NaN action of an env that restarts: SyncVectorEnv ignored it, the vector env raised")
def test_vector_env_equals_sync_vector_env(env_id, kwargs, horizon, n, mode, seed, data) -> None:
    if not rk4_step_is_stable(kwargs):
        return
    kwargs = {**kwargs, "horizon": horizon}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium's passive checker on extreme plants' observations
        ours = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs)
        theirs = SyncVectorEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)], autoreset_mode=mode)
        obs, info = ours.reset(seed=seed)
        obs_ref, info_ref = theirs.reset(seed=seed)
        assert np.array_equal(obs, obs_ref)
        assert_same_infos(info, info_ref)
        rng = np.random.default_rng(seed)
        ended = np.zeros(n, dtype=bool)
        for _ in range(STEPS):
            actions = rng.uniform(-1.5, 1.5, (n, 1)).astype(np.float32)
            if data is not None and data.draw(st.integers(0, 5), label="special step") == 0:
                actions[:, 0] = data.draw(st.lists(ACTION, min_size=n, max_size=n), label="actions")
            elif ended.any():  # the explicit example: a NaN for each env that restarts now
                actions[ended, 0] = np.nan
            results = step_both(ours, theirs, actions)
            if results is None:
                stepping = ~ended if mode is AutoresetMode.NEXT_STEP else np.ones(n, dtype=bool)
                assert not np.all(np.isfinite(actions[stepping])), actions.ravel()
                return
            assert_same_step(*results)
            ended = results[0][2] | results[0][3]
