"""The compiled sliding-mode law (``smc_gym.controllers.compiled``) against the numpy law it copies.

``predict`` of the library's sliding-mode controllers runs the compiled law;
``predict_with_diagnostics`` runs ``compute_action``, the numpy law. Every
test here compares the two bit for bit: float32 actions and float64 ``K_hat``
(the byte-identical results of the evaluation harness rely on it).
"""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.controllers import BASELINES, AdaptiveDecoupledSMC, DecoupledSMC, PendulumSMC
from smc_gym.controllers.base import STATE_CLIP, Controller, as_episode_start, as_observation_batch
from smc_gym.controllers.compiled import sliding_mode_step
from smc_gym.controllers.smc import SlidingMode
from smc_gym.dynamics import CartPoleParams

_ENV = gym.make("SmcCartPole-stabilise-v0")
SLIDING_BASELINES = {name: make(_ENV) for name, make in BASELINES.items() if isinstance(make(_ENV), SlidingMode)}
# Beyond the registry's defaults: every surface x switching x adaptation the compiled law has, a
# floor K_min = 0 (ties of 0.0 and -0.0 in the projection), another plant, another dt and force.
EXTRA = {
    "asmc-sign": AdaptiveDecoupledSMC(switching="sign"),
    "asmc-thesis-sign": AdaptiveDecoupledSMC(switching="sign", adaptation="thesis"),
    "asmc-floor-0": AdaptiveDecoupledSMC(K_min=0.0, K_hat0=0.5, sigma=20.0),
    "pendulum-sign": PendulumSMC(switching="sign"),
    "pendulum-bounded": PendulumSMC(adaptation="bounded"),
    "pendulum-thesis-sign": PendulumSMC(adaptation="thesis", switching="sign"),
    "smc-other-plant": DecoupledSMC(c1=3.3, c2=0.7, z_U=0.5, K=7.1, phi_1=0.13, phi_z=2.9,
                                    params=CartPoleParams(m_c=1.7, m_p=0.23, L=0.31, g=9.81), dt=0.02,
                                    max_force=23.0),
}
CONTROLLERS = {**SLIDING_BASELINES, **EXTRA}


def _numpy_predict(policy, obs, state=None, episode_start=None):
    """The numpy law through the same checks: ``predict_with_diagnostics`` without its diagnostics."""
    action, state, _ = policy.predict_with_diagnostics(obs, state, episode_start)
    return action, state


def _assert_same_bits(compiled, numpy, where) -> None:
    (a, state_a), (b, state_b) = compiled, numpy
    assert a.dtype == b.dtype == np.float32 and a.shape == b.shape, where
    assert a.tobytes() == b.tobytes(), (where, np.flatnonzero(a.view(np.int32) != b.view(np.int32))[:5])
    if state_b is None:
        assert state_a is None, where
    else:
        assert state_a.dtype == state_b.dtype == np.float64 and state_a.tobytes() == state_b.tobytes(), where


def _assert_same_force_unsat(policy, obs, state, starts) -> None:
    """The float64 force before saturation, ``u_eq + u_switch``, has the numpy law's bits too
    (differences in its last bits would rarely survive the float32 action)."""
    checked, _ = as_observation_batch(obs)
    n = checked.shape[0]
    memory = None
    if policy.stateful:  # K_hat at this step: the state given, fresh where an episode starts
        memory = policy.initial_state(n) if state is None else np.array(state, dtype=np.float64)
        fresh = as_episode_start(starts, n)
        if fresh is not None and fresh.any():
            memory[fresh] = policy.initial_state(n)[fresh]
    probe = np.empty(checked.shape[0])
    sliding_mode_step(checked, memory, policy.law_constants(), force_unsat=probe)
    numpy = policy.compute_action(checked, memory).diagnostics["force_unsat"]
    assert probe.tobytes() == numpy.tobytes(), np.flatnonzero(probe != numpy)[:5]


def _hard_batch(policy, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` observations mixing ordinary states with the law's edges: errors beyond STATE_CLIP,
    g1 near 0 (cos(theta) near 0), |S1 g1| within a few ulps of phi_1, S1 g1 = 0, signed zeros."""
    obs = rng.normal(0.0, 1.0, (n, 4)) * rng.choice([1e-3, 0.3, 3.0, 50.0], (n, 4))
    kind = rng.integers(0, 6, n)
    obs[kind == 1] *= rng.choice([1e5, 1e7, 1e300], (np.count_nonzero(kind == 1), 4))  # beyond STATE_CLIP
    near_half_pi = (math.pi / 2) * rng.choice([-1.0, 1.0, 3.0, -3.0], np.count_nonzero(kind == 2))
    obs[kind == 2, 0] = near_half_pi + rng.choice([0.0, 1e-15, -1e-12, 1e-7, 1e-4], near_half_pi.size)
    obs[kind == 5] = rng.choice([0.0, -0.0], (np.count_nonzero(kind == 5), 4))
    # kind 3 and 4: rate e2 chosen so that S1 g1 is +-phi_1 (3) or 0 (4), up to rounding
    diag = policy.predict_with_diagnostics(obs)[2]
    target = np.where(kind == 3, rng.choice([-1.0, 1.0], n) * policy.phi_1, 0.0)
    edge = (kind == 3) | (kind == 4)
    obs[edge, 1] += (target / diag["g1"] - diag["S1"])[edge]
    return obs


@pytest.mark.parametrize("name", list(CONTROLLERS))
@pytest.mark.parametrize("n", [1, 80, 1000])
def test_compiled_predict_is_the_numpy_law_bit_for_bit(name: str, n: int) -> None:
    """Multi-step: the K_hat trajectory, with episode_start resets on random envs (and all, and none)."""
    policy = CONTROLLERS[name]
    assert policy.law_constants() is not None, "this controller must take the compiled path"
    rng = np.random.default_rng([n, len(name)])
    states = [None, None]
    near_phi = 0
    for step in range(12):
        obs = _hard_batch(policy, rng, n)
        starts = [None, rng.random(n) < 0.2, True, False][step % 4]
        compiled = policy.predict(obs, states[0], starts)
        numpy = _numpy_predict(policy, obs, states[1], starts)
        _assert_same_bits(compiled, numpy, (name, n, step))
        _assert_same_force_unsat(policy, obs, states[0], starts)
        states = [compiled[1], numpy[1]]
        s = policy.predict_with_diagnostics(obs)[2]
        near_phi += np.count_nonzero(np.abs(np.abs(s["S1"] * s["g1"]) - policy.phi_1) < 1e-12 * policy.phi_1)
    # float32 observations (what an env returns) go through the same conversion
    obs32 = np.clip(obs, -1e30, 1e30).astype(np.float32)
    _assert_same_bits(policy.predict(obs32, states[0]), _numpy_predict(policy, obs32, states[1]), (name, n, "f32"))
    # and so does a batch that is not C-contiguous (another compiled specialisation)
    columns = np.asfortranarray(obs)
    _assert_same_bits(policy.predict(columns, states[0]), _numpy_predict(policy, columns, states[1]), (name, n, "F"))
    if n >= 80:
        assert near_phi > 0, "the batches must reach the boundary of the layer |S1 g1| = phi_1"


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_compiled_predict_on_one_observation(name: str) -> None:
    policy = CONTROLLERS[name]
    state = policy.initial_state(1)
    for obs in ([0.1, -0.3, 0.5, 0.2], (3.0, 40.0, -2e6, 7.0), np.array([math.pi / 2, 0.0, 0.0, 0.0], np.float32)):
        compiled = policy.predict(obs, None if state is None else state[0:1], True)
        assert compiled[0].shape == (1,)
        _assert_same_bits(compiled, _numpy_predict(policy, obs, None if state is None else state[0:1], True), obs)


@pytest.mark.parametrize("name", ["smc", "asmc-thesis", "pendulum-thesis-sign"])
def test_a_closed_loop_rollout_gives_the_same_bits(name: str) -> None:
    """Closed loop on the real env (square task, noise): the compiled and the numpy path act alike at every step."""
    policy = CONTROLLERS[name]
    env = gym.make_vec("SmcCartPole-square-v0", num_envs=8, vectorization_mode="vector_entry_point",
                       disturbance="noise")
    obs, _ = env.reset(seed=3)
    state = [None, None]
    starts = np.ones(8, bool)
    for _ in range(400):
        compiled = policy.predict(obs, state[0], starts)
        numpy = _numpy_predict(policy, obs, state[1], starts)
        _assert_same_bits(compiled, numpy, name)
        state = [compiled[1], numpy[1]]
        obs, _, terminated, truncated, _ = env.step(compiled[0])
        starts = terminated | truncated
    env.close()


@settings(max_examples=200, deadline=None)
@given(obs=arrays(np.float64, (3, 4), elements=st.floats(allow_nan=False, allow_infinity=False)),
       gain=st.floats(0.0, 1e300))
def test_any_finite_observation_and_gain_give_the_same_bits(obs: np.ndarray, gain: float) -> None:
    for name, policy in CONTROLLERS.items():
        state = np.full(3, gain) if policy.stateful else None
        _assert_same_bits(policy.predict(obs, state), _numpy_predict(policy, obs, state), (name, obs, gain))
        _assert_same_force_unsat(policy, obs, state, None)


def test_libm_sin_and_cos_are_numpys() -> None:
    """The compiled law's premise: numba's math.sin/math.cos (libm) give np.sin/np.cos's bits,
    on 200,000 angles of every range the law sees (STATE_CLIP bounds them)."""
    import numba

    @numba.njit(error_model="numpy")
    def libm_sin_cos(x):
        out = np.empty((2, x.size))
        for i in range(x.size):
            out[0, i], out[1, i] = math.sin(x[i]), math.cos(x[i])
        return out

    rng = np.random.default_rng(7)
    angles = np.concatenate([rng.normal(0.0, 0.2, 50_000), rng.uniform(-10.0, 10.0, 50_000),
                             rng.uniform(-STATE_CLIP, STATE_CLIP, 50_000),
                             np.pi / 2 * rng.integers(-8, 9, 50_000) + rng.normal(0.0, 1e-9, 50_000)])
    sin_cos = libm_sin_cos(angles)
    assert sin_cos[0].tobytes() == np.sin(angles).tobytes()
    assert sin_cos[1].tobytes() == np.cos(angles).tobytes()


def test_tanh_and_users_laws_keep_compute_action() -> None:
    """Only the library's own sat/sign law is compiled: tanh and a subclass's law run compute_action."""

    class Softer(DecoupledSMC):  # a user's surface
        def _surface(self, e1, e2, e3, e4):
            S1, extra = super()._surface(e1, e2, e3, e4)
            return 0.5 * S1, extra

    class Unchanged(AdaptiveDecoupledSMC):  # a subclass that keeps the law
        pass

    tanh = AdaptiveDecoupledSMC(switching="tanh")
    softer = Softer()
    assert tanh.law_constants() is None and softer.law_constants() is None
    assert Unchanged().law_constants() is not None
    obs = np.array([[0.01, 0.0, 0.0, 0.0]])  # inside the boundary layer, where S1 sets the force
    assert softer.predict(obs)[0].tobytes() == Controller.predict(softer, obs)[0].tobytes()
    assert softer.predict(obs)[0] != DecoupledSMC().predict(obs)[0]  # its own law, not the library's
    _assert_same_bits(tanh.predict(obs), _numpy_predict(tanh, obs), "tanh")


def test_compiled_predict_reads_the_attributes_at_each_call() -> None:
    """A gain changed after construction reaches the compiled law, as it reaches compute_action."""
    policy = DecoupledSMC()
    obs = np.array([[0.05, 0.02, 0.0, 0.0]])
    before = policy.predict(obs)[0]
    policy.K = 0.5
    assert policy.predict(obs)[0] != before
    _assert_same_bits(policy.predict(obs), _numpy_predict(policy, obs), "K changed")


@pytest.mark.parametrize("name", ["smc", "asmc"])
def test_compiled_predict_raises_what_the_numpy_path_raises(name: str) -> None:
    policy = CONTROLLERS[name]
    cases = [((np.zeros(3),), {}), ((np.zeros((0, 4)),), {}), ((np.array([0.1, np.nan, 0.0, 0.0]),), {}),
             ((np.array([[0.0] * 4, [0.0, 0.0, np.inf, 0.0]]),), {}), (("obs",), {}),
             ((np.zeros((3, 4)),), {"episode_start": [0.5, 0, 1]}), ((np.zeros((3, 4)),), {"episode_start": [1, 0]})]
    if policy.stateful:
        cases += [((np.zeros((3, 4)), np.zeros(2)), {}), ((np.zeros((3, 4)), [1.0, np.nan, 1.0]), {})]
    for args, kwargs in cases:
        with pytest.raises(ValueError) as compiled:
            policy.predict(*args, **kwargs)
        with pytest.raises(ValueError) as numpy:
            Controller.predict(policy, *args, **kwargs)
        assert str(compiled.value) == str(numpy.value) and str(compiled.value)


@pytest.mark.slow
def test_numba_loads_at_the_first_compiled_predict() -> None:
    code = ("import sys, numpy as np, smc_gym, smc_gym.controllers as c; "
            "p = c.AdaptiveDecoupledSMC(switching='tanh'); p.predict(np.zeros(4)); c.DecoupledSMC(); "
            "before = 'numba' in sys.modules; c.DecoupledSMC().predict(np.zeros(4)); "
            "print(before, 'numba' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["False", "True"]
