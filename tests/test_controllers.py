"""Tests of smc_gym.controllers: the thesis's results, robustness on many seeds,
chattering, gain drift, the policy contract, and an LQR hand-check.

Rollouts step many gymnasium envs in lockstep and call the controller once per
step on the stacked observations (``_rollout``, on the evaluation harness's
loop), which keeps the module fast.
"""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.controllers import (
    BASELINES,
    DEFAULT_BASELINES,
    LQR,
    SWEPT_BASELINES,
    AdaptiveDecoupledSMC,
    Controller,
    ControlStep,
    DecoupledSMC,
    DiagnosticController,
    OutputFeedback,
    PendulumSMC,
    Policy,
    linearise,
)
from smc_gym.dynamics import CartPoleParams, Plant, centrifugal_sign, derivatives
from smc_gym.evaluation import rollout
from smc_gym.tasks import DIVERGED, FALLEN, LOST

THESIS_STATE = [-0.5, 0.0, 0.5, 0.0]  # thesis III.3.1: theta, theta_dot, x, x_dot
SMC_FAMILY = ("smc", "asmc", "asmc-thesis")  # the decoupled controllers with "sat" switching
SEEDS = [int(s) for s in np.random.SeedSequence(20240613).generate_state(50)]
SEED_CASES = {  # name -> (env id, env kwargs, seeds)
    "stabilise": ("SmcCartPole-stabilise-v0", {}, SEEDS),
    "track": ("SmcCartPole-track-v0", {}, SEEDS),
    "square": ("SmcCartPole-square-v0", {}, SEEDS),
    "stabilise-param_noise=0.2": ("SmcCartPole-stabilise-v0", {"param_noise": 0.2}, SEEDS),
    # beyond the per-task cases above (20 seeds, to keep the module fast): the hardest task on a
    # perturbed plant under the random bounded disturbance
    "square-param_noise=0.2-noise": ("SmcCartPole-square-v0", {"param_noise": 0.2, "disturbance": "noise"},
                                     SEEDS[:20]),
}


def _rollout(policy, env_id: str, seeds, state=None, diagnostics: bool = False, **env_kwargs) -> dict:
    """Run ``policy`` on one env per seed, all in lockstep, to the horizon, with
    the evaluation harness's one loop (:func:`smc_gym.evaluation.rollout`).

    Returns ``t`` (T+1,), ``obs`` (T+1, n, 4) (the errors; NaN after an episode
    ended), ``force`` (T, n) in N as applied by the env, ``reward`` (T, n),
    ``diag`` (key -> (T, n)), ``failure`` (list of n names or None) and
    ``steps`` (n,) taken.
    """
    envs = [gym.make(env_id, **env_kwargs) for _ in seeds]
    options = None if state is None else {"state": state}
    r = rollout(policy, envs, list(seeds), options=options, record_diagnostics=diagnostics)
    return {"t": r.time, "obs": r.observation.astype(np.float64).transpose(1, 0, 2), "force": r.force.T,
            "reward": r.reward.T, "diag": {key: value.T for key, value in r.diagnostics.items()},
            "failure": [name or None for name in r.failure.tolist()], "steps": r.length}


@functools.cache
def _thesis_run(name: str, env_id: str = "SmcCartPole-stabilise-v0", **policy_kwargs) -> dict:
    """The thesis's initial state on one env (default sine disturbance)."""
    env = gym.make(env_id)
    if name in BASELINES:
        policy = BASELINES[name](env)
    else:
        policy = {"decoupled": DecoupledSMC, "adaptive": AdaptiveDecoupledSMC, "pendulum": PendulumSMC}[name] \
            .from_env(env, **policy_kwargs)
    return _rollout(policy, env_id, [0], state=THESIS_STATE, diagnostics=hasattr(policy, "predict_with_diagnostics"))


@functools.cache
def _seed_run(case: str, name: str) -> dict:
    env_id, kwargs, seeds = SEED_CASES[case]
    return _rollout(BASELINES[name](gym.make(env_id, **kwargs)), env_id, seeds, **kwargs)


def _last(run: dict, seconds: float) -> np.ndarray:
    """Mask of the samples of ``run["obs"]`` in the last ``seconds`` of the episode."""
    return run["t"] >= run["t"][-1] - seconds - 1e-9


# ------------------------------------------------------------------ thesis case


@pytest.mark.parametrize("name", SMC_FAMILY)
def test_thesis_case_stabilises(name: str) -> None:
    """III.3.1: from [-0.5, 0, 0.5, 0] under 0.4 sin t the pole and cart settle."""
    run = _thesis_run(name)
    assert run["failure"] == [None]
    last5 = _last(run, 5.0)
    theta, x = run["obs"][last5, 0, 0], run["obs"][last5, 0, 2]
    assert np.max(np.abs(theta)) < 0.03
    assert np.max(np.abs(x)) < 0.1
    # The surfaces end in a band set by the sine's forced response (measured ~0.01 and ~0.075).
    d = run["diag"]
    last5_steps = last5[:-1]
    assert np.max(np.abs(d["S1"][last5_steps, 0])) < 0.1
    assert np.max(np.abs(d["S2"][last5_steps, 0])) < 0.15
    z_U = 0.9425
    assert np.all(np.abs(d["z"]) <= z_U)
    # Near the start the cart error asks for a lean: z follows S2 through its boundary layer.
    np.testing.assert_allclose(d["z"][0, 0], z_U * (0.5 * 0.5 + 0.0) / 5.0, rtol=1e-6)


@pytest.mark.parametrize("name", ("smc", "asmc"))
def test_surfaces_converge_without_disturbance(name: str) -> None:
    """With d = 0 there is no forced response: S1, S2 and the state go to ~0."""
    env = gym.make("SmcCartPole-stabilise-v0", disturbance="none")
    run = _rollout(BASELINES[name](env), "SmcCartPole-stabilise-v0", [0], state=THESIS_STATE, diagnostics=True,
                   disturbance="none", horizon=30.0)
    last = _last(run, 2.0)[:-1]
    assert np.max(np.abs(run["diag"]["S1"][last])) < 1e-3
    assert np.max(np.abs(run["diag"]["S2"][last])) < 1e-2
    assert np.max(np.abs(run["obs"][-1, 0])) < 1e-2


def test_lqr_stabilises_thesis_case() -> None:
    run = _thesis_run("lqr")
    last5 = _last(run, 5.0)
    assert run["failure"] == [None]
    assert np.max(np.abs(run["obs"][last5, 0, 0])) < 0.03
    assert np.max(np.abs(run["obs"][last5, 0, 2])) < 0.1


def test_phi_z_choice() -> None:
    """The documented reason for phi_z = 5: with phi_z = 1 the cart loop is as fast as
    the pendulum's and the cart enters a limit cycle of metres (docs/controllers.md)."""
    swings = {}
    for phi_z in (1.0, 5.0):
        policy = DecoupledSMC(phi_z=phi_z)
        run = _rollout(policy, "SmcCartPole-stabilise-v0", [0], state=THESIS_STATE, horizon=40.0)
        x = run["obs"][_last(run, 10.0), 0, 2]
        swings[phi_z] = x.max() - x.min()
    assert swings[1.0] > 4.0  # peak to peak, i.e. an amplitude of about 3 m
    assert swings[5.0] < 0.2


@pytest.mark.slow
@pytest.mark.parametrize("name", SMC_FAMILY)
def test_ramp_tracking(name: str) -> None:
    """III.6.1: x_d = t; over the last 10 s the cart is within 0.1 m of it."""
    run = _thesis_run(name, "SmcCartPole-track-v0")
    assert run["failure"] == [None]
    assert np.max(np.abs(run["obs"][_last(run, 10.0), 0, 2])) < 0.1


@pytest.mark.slow
@pytest.mark.parametrize("name", SMC_FAMILY)
def test_square_tracking(name: str) -> None:
    """III.7.1: within 15 s after each switch (t = 0, 20, 40) |x - x_d| < 0.1 m until the next."""
    run = _thesis_run(name, "SmcCartPole-square-v0")
    assert run["failure"] == [None]
    t = run["t"]
    for switch in (0.0, 20.0, 40.0):
        window = (t >= switch + 15.0) & (t < switch + 20.0)
        assert np.max(np.abs(run["obs"][window, 0, 2])) < 0.1, f"after the switch at {switch} s"
    # ...and the switches are real: right after one the error is the 4 m jump.
    assert abs(run["obs"][np.searchsorted(t, 20.0) + 1, 0, 2]) > 3.5


# -------------------------------------------------------------- many seeds


@pytest.mark.slow
@pytest.mark.parametrize("case", SEED_CASES)
@pytest.mark.parametrize("name", SMC_FAMILY)
def test_never_terminates_on_50_seeds(case: str, name: str) -> None:
    run = _seed_run(case, name)
    failed = {seed: f for seed, f in zip(SEED_CASES[case][2], run["failure"]) if f is not None}
    assert not failed, f"{name} terminated on {case}: {failed}"
    assert np.all(run["steps"] == len(run["t"]) - 1)


@pytest.mark.slow
def test_lqr_record_on_50_seeds(capsys: pytest.CaptureFixture[str]) -> None:
    """LQR's record on the same seeds, reported whatever it is."""
    lines = []
    for case in SEED_CASES:
        run = _seed_run(case, "lqr")
        failures = [f for f in run["failure"] if f is not None]
        assert set(failures) <= {FALLEN, LOST, DIVERGED}
        horizon_steps = len(run["t"]) - 1
        # an episode either ran to the horizon or ended with a named failure
        assert all((f is None) == (s == horizon_steps) for f, s in zip(run["failure"], run["steps"]))
        counts = {f: failures.count(f) for f in sorted(set(failures))}
        lines.append(f"LQR on {case}: {len(failures)}/{len(run['failure'])} terminated {counts}")
    with capsys.disabled():
        print("\n" + "\n".join(lines))


@pytest.mark.parametrize("adaptation", [None, "bounded"])
def test_pendulum_smc_loses_the_cart(adaptation: str | None) -> None:
    """Chapter II's SMC keeps the pole up but does nothing for the cart."""
    run = _thesis_run("pendulum", adaptation=adaptation)
    assert run["failure"][0] != FALLEN
    steps = run["steps"][0]
    x, theta = run["obs"][: steps + 1, 0, 2], run["obs"][: steps + 1, 0, 0]  # the episode's samples
    assert np.max(np.abs(x)) > 1.0
    after_transient = slice(200, steps + 1)  # t >= 2 s, to the end of the episode
    assert np.max(np.abs(theta[after_transient])) < 0.05
    # with the pole upright (after the transient) the cart keeps running away
    assert np.max(np.abs(x[after_transient])) > 3.0
    assert run["failure"][0] == LOST or abs(x[steps]) > 3.0


# ------------------------------------------------------------ chattering, drift


@pytest.mark.slow
def test_chattering_sign_vs_sat() -> None:
    """The thesis's chattering argument, measured: total variation of the force."""
    tv = {}
    for switching in ("sat", "sign"):
        run = _thesis_run("decoupled", switching=switching)
        assert run["failure"] == [None]
        tv[switching] = np.sum(np.abs(np.diff(run["force"][:, 0])))
    assert tv["sign"] >= 50.0 * tv["sat"], tv
    # the documented margin of phi_1 = 0.5: a boundary layer ten times thinner chatters like sign
    thin = _thesis_run("decoupled", switching="sat", phi_1=0.03)
    assert np.sum(np.abs(np.diff(thin["force"][:, 0]))) >= 50.0 * tv["sat"]


@pytest.mark.slow
def test_gain_drift_thesis_law_vs_bounded() -> None:
    """Thesis law + sign on the square task: K_hat still rising at the end and
    above the bounded law's; the bounded law stays in [K_min, K_max]; both track."""
    runs = {adaptation: _thesis_run("adaptive", "SmcCartPole-square-v0", adaptation=adaptation, switching="sign")
            for adaptation in ("thesis", "bounded")}
    thesis, bounded = runs["thesis"]["diag"]["K"][:, 0], runs["bounded"]["diag"]["K"][:, 0]
    last10 = _last(runs["thesis"], 10.0)[:-1]
    assert np.all(np.diff(thesis[last10]) > 0)  # |S1 g1| never reaches 0 under sampled sign control
    assert thesis[-1] - thesis[last10][0] > 0.5
    assert thesis[-1] > bounded[-1]
    policy = AdaptiveDecoupledSMC()
    assert np.all((bounded >= policy.K_min) & (bounded <= policy.K_max))
    assert bounded.max() > policy.K_hat0  # the bounded law does adapt during the transients
    t = runs["thesis"]["t"]
    for run in runs.values():
        assert run["failure"] == [None]
        for switch in (0.0, 20.0, 40.0):
            window = (t >= switch + 15.0) & (t < switch + 20.0)
            error = run["obs"][window, 0, 2]
            assert np.max(np.abs(error)) < 0.15  # sign switching adds a few cm of jitter
            assert np.sqrt(np.mean(error**2)) < 0.1


def test_bounded_gain_leaks_back_to_floor() -> None:
    """After the transients the bounded law's gain returns to K_min."""
    run = _thesis_run("asmc")
    policy = AdaptiveDecoupledSMC()
    K = run["diag"]["K"][:, 0]
    assert K.max() > policy.K_hat0
    assert K[-1] == pytest.approx(policy.K_min, abs=0.05)


# ------------------------------------------------------------- the law itself


def _plant_accelerations(state, u, params: CartPoleParams) -> tuple[float, float]:
    """theta_ddot and x_ddot of the (lagrangian) plant with d = 0."""
    p = params
    _, theta_ddot, _, x_ddot = derivatives(tuple(state), u, 0.0, Plant.of(p, centrifugal_sign("lagrangian")))
    return theta_ddot, x_ddot


@pytest.mark.parametrize("obs", [[0.2, -0.3, 0.4, 0.1], [-0.6, 1.5, -3.0, 0.4], [0.05, 0.0, 30.0, -2.0]])
def test_decoupled_law_by_hand(obs) -> None:
    """(III.25)-(III.30) at one observation, worked out from the formulas."""
    policy = DecoupledSMC(max_force=1e9)  # no saturation: the raw law
    _, _, d = policy.predict_with_diagnostics(np.array(obs))
    e1, e2, e3, e4 = obs
    m_p, m_t, L, g = 0.1, 1.1, 0.5, 9.81
    D = 4 / 3 * m_t - m_p * math.cos(e1) ** 2
    f1 = (m_t * g * math.sin(e1) - m_p * L * math.sin(e1) * math.cos(e1) * e2**2) / (L * D)
    g1 = math.cos(e1) / (L * D)
    S2 = 0.5 * e3 + e4
    z = 0.9425 * max(-1.0, min(1.0, S2 / 5.0))
    S1 = 5.0 * (e1 - z) + e2
    u_eq = (-5.0 * e2 - f1) / g1
    u = u_eq - 10.0 * max(-1.0, min(1.0, S1 * g1 / 0.5))
    for key, value in {"S2": S2, "z": z, "S1": S1, "f1": f1, "g1": g1, "u_eq": u_eq, "force_unsat": u}.items():
        np.testing.assert_allclose(d[key], [value], rtol=1e-12, err_msg=key)
    # the plant's own equations: u_eq is the force that keeps c1 e1 + e2 constant
    theta_ddot, _ = _plant_accelerations([e1, e2, 0.0, 0.0], u_eq, CartPoleParams())
    assert theta_ddot == pytest.approx(-5.0 * e2, rel=1e-9, abs=1e-9)


def test_switching_term_drives_S1_to_zero() -> None:
    """With z saturated (constant), dS1/dt = c1 e2 + theta_ddot = -g1 K sat(S1 g1 / phi_1)
    on the plant's own equations: the reaching law of (III.27)."""
    params = CartPoleParams()
    policy = DecoupledSMC(max_force=1e9)
    for obs in ([0.3, 0.4, 20.0, 1.0], [-0.2, -1.0, -15.0, 0.0], [0.1, 0.5, 12.0, 0.0]):
        _, _, d = policy.predict_with_diagnostics(np.array(obs))
        assert abs(d["S2"][0]) > policy.phi_z  # z = +-z_U, so dz/dt = 0 here
        theta_ddot, _ = _plant_accelerations(obs, d["force_unsat"][0], params)
        S1_dot = policy.c1 * obs[1] + theta_ddot
        expected = -d["g1"][0] * policy.K * np.clip(d["S1"][0] * d["g1"][0] / policy.phi_1, -1, 1)
        assert S1_dot == pytest.approx(expected, rel=1e-9)
        assert S1_dot * d["S1"][0] < 0  # reaching condition S1 dS1/dt < 0


def test_adaptation_laws_one_step() -> None:
    dt, eta = 0.01, 2.0
    obs = np.array([[0.4, 0.5, 0.0, 0.0],    # |S1 g1| well outside the boundary layer
                    [0.001, 0.0, 0.0, 0.0]])  # well inside
    thesis = AdaptiveDecoupledSMC(adaptation="thesis", eta=eta, dt=dt)
    bounded = AdaptiveDecoupledSMC(adaptation="bounded", eta=eta, dt=dt, K_min=2.0, sigma=0.5)
    K0 = np.array([7.0, 7.0])
    _, K_thesis, d = thesis.predict_with_diagnostics(obs, K0)
    s = np.abs(d["S1"] * d["g1"])
    assert s[0] > 0.5 > s[1]
    np.testing.assert_allclose(d["K"], K0)  # the action uses the gain before the update
    np.testing.assert_allclose(K_thesis, K0 + dt * eta * s, rtol=1e-12)
    _, K_bounded = bounded.predict(obs, K0)
    np.testing.assert_allclose(K_bounded, [7.0 + dt * eta * s[0], 7.0 - dt * 0.5 * (7.0 - 2.0)], rtol=1e-12)
    # projection onto [K_min, K_max]
    _, K_top = bounded.predict(obs, np.array([50.0, 2.0]))
    np.testing.assert_allclose(K_top, [50.0, 2.0])


# --------------------------------------------------------------- the contract


# The output-feedback baselines read only the measured positions and keep an observer's state
# (tests/test_observers.py checks their predict); the tests below that read the velocities or a
# gain-shaped state run on the full-state laws.
OUTPUT_FEEDBACK = ("asmc-levant", "asmc-hgo", "lqg")
FULL_STATE = [name for name in BASELINES if name not in OUTPUT_FEEDBACK]


def _policies(env=None):
    env = gym.make("SmcCartPole-track-v0") if env is None else env
    return {name: make(env) for name, make in BASELINES.items()}


def test_baselines_registry() -> None:
    assert list(BASELINES) == ["smc", "smc-sign", "asmc", "asmc-thesis", "pendulum-smc", "lqr", "sta", "ntsmc",
                               *OUTPUT_FEEDBACK, "lmpc", "nmpc"]
    # the evaluation's default list, and the robustness study's: the same without the linear MPC
    assert DEFAULT_BASELINES == ("smc", "smc-sign", "asmc", "asmc-thesis", "pendulum-smc", "lqr", "sta", "ntsmc",
                                 "asmc-levant", "lqg", "lmpc")
    assert SWEPT_BASELINES == DEFAULT_BASELINES[:-1]
    policies = _policies()
    names = {key: p.name for key, p in policies.items()}
    assert names == {"smc": "SMC", "smc-sign": "SMC-sign", "asmc": "ASMC", "asmc-thesis": "ASMC-thesis",
                     "pendulum-smc": "PendulumSMC", "lqr": "LQR", "sta": "STA", "ntsmc": "NTSMC",
                     "asmc-levant": "ASMC-Levant", "asmc-hgo": "ASMC-HGO", "lqg": "LQG", "lmpc": "LMPC", "nmpc": "NMPC"}
    assert all(isinstance(policies[name], OutputFeedback) for name in OUTPUT_FEEDBACK)
    assert policies["smc-sign"].switching == "sign" and policies["smc"].switching == "sat"
    assert policies["asmc"].adaptation == "bounded" and policies["asmc-thesis"].adaptation == "thesis"
    assert policies["smc"].K == 10.0 and (policies["smc"].c1, policies["smc"].c2) == (5.0, 0.5)
    assert all(hasattr(p, "predict_with_diagnostics") for key, p in policies.items()
               if key not in ("lqr", "lqg", "lmpc", "nmpc"))
    assert not any(hasattr(policies[key], "predict_with_diagnostics") for key in ("lqr", "lqg"))


# nmpc: one SQP per env and step at these wide states; tests/test_nmpc.py checks the same on fewer steps.
@pytest.mark.parametrize("name", [n for n in FULL_STATE if n != "nmpc"])
def test_batched_predict_equals_single_calls(name: str) -> None:
    policy = _policies()[name]
    rng = np.random.default_rng(3)
    n = 6
    batch_state = None
    single_states = [None] * n
    for step in range(25):
        obs = rng.uniform([-1.2, -3, -5, -3], [1.2, 3, 5, 3], size=(n, 4)).astype(np.float32)
        starts = rng.random(n) < 0.2 if step else np.ones(n, dtype=bool)
        action, batch_state = policy.predict(obs, batch_state, starts)
        assert action.shape == (n, 1) and action.dtype == np.float32
        for i in range(n):
            a_i, single_states[i] = policy.predict(obs[i], single_states[i], starts[i])
            assert a_i.shape == (1,) and a_i.dtype == np.float32
            np.testing.assert_array_equal(a_i, action[i])
            if batch_state is None:
                assert single_states[i] is None
            else:
                assert single_states[i].shape == (1, *batch_state.shape[1:])  # one row per env
                np.testing.assert_array_equal(single_states[i], batch_state[i:i + 1])
    if policy.stateful:
        assert not np.allclose(batch_state, policy.initial_state(n))  # the memory (K_hat, v) did move


@pytest.mark.parametrize("name", ["smc", "smc-sign", "asmc", "asmc-thesis", "pendulum-smc"])  # sta, ntsmc: test_hosm.py
def test_diagnostics_match_predict(name: str) -> None:
    policy = _policies()[name]
    obs = np.array([[0.3, -0.2, 1.0, 0.5], [-0.1, 0.4, -2.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    state = None if not policy.stateful else np.array([3.0, 8.0, 20.0])
    action, new_state = policy.predict(obs, state)
    action_d, state_d, diag = policy.predict_with_diagnostics(obs, state)
    np.testing.assert_array_equal(action, action_d)
    np.testing.assert_array_equal(new_state, state_d)
    keys = {"S1", "g1", "f1", "u_eq", "K", "phi_1", "u_switch", "force_unsat", "force"}
    if name != "pendulum-smc":
        keys |= {"S2", "z"}
    assert set(diag) == keys
    for value in diag.values():
        assert value.shape == (3,) and value.dtype == np.float64
    np.testing.assert_allclose(diag["force"], policy.max_force * action[:, 0])
    np.testing.assert_allclose(diag["force_unsat"], diag["u_eq"] + diag["u_switch"])
    np.testing.assert_allclose(diag["force"], np.clip(diag["force_unsat"], -policy.max_force, policy.max_force),
                               rtol=1e-6)
    if state is not None:
        np.testing.assert_array_equal(diag["K"], state)
    _, _, single = policy.predict_with_diagnostics(obs[0])
    assert all(v.shape == (1,) for v in single.values())


def test_episode_start_resets_gain() -> None:
    policy = AdaptiveDecoupledSMC()
    obs = np.zeros((3, 4))
    _, _, d = policy.predict_with_diagnostics(obs, np.array([30.0, 30.0, 30.0]), np.array([True, False, True]))
    np.testing.assert_array_equal(d["K"], [policy.K_hat0, 30.0, policy.K_hat0])
    _, state = policy.predict(obs, None)
    assert state.shape == (3,) and state.dtype == np.float64
    _, state = policy.predict(obs[0], None)
    assert state.shape == (1,)
    caller_state = np.array([9.0])
    policy.predict(obs[0], caller_state, True)
    assert caller_state[0] == 9.0  # the caller's array is not modified


@pytest.mark.parametrize("name", ["smc", "pendulum-smc", "lqr"])
def test_stateless_returns_state_unchanged(name: str) -> None:
    policy = _policies()[name]
    assert policy.predict(np.zeros(4))[1] is None
    marker = (np.zeros(3), "anything")
    assert policy.predict(np.zeros((2, 4)), marker, np.array([True, False]))[1] is marker


@pytest.mark.parametrize("name", list(BASELINES))
@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((2, 5)), np.zeros((0, 4)), np.zeros((2, 2, 4)), 1.0,
                                 "obs", [[0.0, 0.0, 0.0, 0.0], [1.0]]])
def test_bad_observation_shape_raises(name: str, bad) -> None:
    with pytest.raises(ValueError, match="observation"):
        _policies()[name].predict(bad)


@pytest.mark.parametrize("name", FULL_STATE)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_observation_raises(name: str, value: float) -> None:
    policy = _policies()[name]
    with pytest.raises(ValueError, match="observation"):
        policy.predict(np.array([0.1, value, 0.0, 0.0]))
    with pytest.raises(ValueError, match="observation"):
        policy.predict(np.array([[0.0] * 4, [0.0, 0.0, value, 0.0]], dtype=np.float32))


def test_bad_state_and_episode_start_raise() -> None:
    policy = AdaptiveDecoupledSMC()
    obs = np.zeros((3, 4))
    for bad in (np.zeros(2), np.zeros((3, 1)), [1.0, np.nan, 1.0], "K"):
        with pytest.raises(ValueError, match="state"):
            policy.predict(obs, bad)
    for bad in (np.zeros(2, dtype=bool), [0.5, 0, 1]):
        with pytest.raises(ValueError, match="episode_start"):
            policy.predict(obs, None, bad)


@pytest.mark.parametrize("kwargs, match", [
    ({"switching": "sigmoid"}, "switching"), ({"phi_1": 0.0}, "phi_1"), ({"phi_z": -1.0}, "phi_z"),
    ({"z_U": 1.0}, "z_U"), ({"K": float("nan")}, "K"), ({"dt": 0}, "dt"),
    ({"max_force": -50.0}, "max_force"), ({"params": (0.1, 1.0)}, "params"),
])
def test_bad_constructor_arguments(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        DecoupledSMC(**kwargs)
    # A wrong type is a TypeError (smc_gym.validation's convention), with the same message form.
    with pytest.raises(TypeError, match=r"^c1 must be a finite number > 0, got str '5'$"):
        DecoupledSMC(c1="5")


def test_bad_adaptive_arguments() -> None:
    for kwargs, match in [({"adaptation": "fast"}, "adaptation"), ({"eta": 0.0}, "eta"),
                          ({"K_hat0": 1.0, "K_min": 2.0}, "K_hat0"), ({"sigma": 200.0}, "sigma")]:
        with pytest.raises(ValueError, match=match):
            AdaptiveDecoupledSMC(**kwargs)
    with pytest.raises(ValueError, match="R"):
        LQR(R=0.0)
    with pytest.raises(ValueError, match="Q"):
        LQR(Q=-np.eye(4))


@pytest.mark.parametrize("theta", [math.pi / 2, -math.pi / 2, math.pi / 2 + 1e-12, math.pi / 2 - 1e-9, math.pi,
                                   3 * math.pi / 2])
def test_finite_action_near_g1_zero(theta: float) -> None:
    """cos(theta) -> 0 makes g1 -> 0 and u_eq -> inf; the action stays finite and saturated."""
    obs = np.array([[theta, 0.0, 0.0, 0.0], [theta, 5.0, -1.0, 2.0], [theta, -40.0, 3.0, -1.0]])
    for name, policy in _policies().items():
        action, state = policy.predict(obs)
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0), name
        if state is not None:
            assert np.all(np.isfinite(state)), name


@settings(max_examples=150, deadline=None)
@given(obs=arrays(np.float64, (2, 4), elements=st.floats(allow_nan=False, allow_infinity=False)),
       gain=st.floats(0.0, 1e300))
def test_any_finite_observation_gives_valid_action(obs: np.ndarray, gain: float) -> None:
    for name, policy in _POLICIES.items():
        if name == "nmpc":  # its memory is the previous solution, not a gain: tests/test_nmpc.py
            continue
        # an output-feedback policy's state is its observer's, not a gain: it starts afresh
        state = np.full(2, gain) if policy.stateful and name not in OUTPUT_FEEDBACK else None
        action, new_state = policy.predict(obs, state)
        assert action.shape == (2, 1) and action.dtype == np.float32
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0), (name, obs)
        if policy.stateful and getattr(policy, "adaptation", None) == "bounded":
            assert np.all((new_state >= policy.K_min) & (new_state <= policy.K_max))


_POLICIES = _policies()


def test_from_env_reads_nominal_parameters() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    nominal = CartPoleParams(m_p=0.2, m_c=1.5, L=0.6)
    kwargs = {"params": nominal, "param_noise": 0.3, "dt": 0.02, "max_force": 30.0}
    env = gym.make("SmcCartPole-stabilise-v0", **kwargs)
    env.reset(seed=1)
    assert env.unwrapped.params != nominal  # the true plant is randomised...
    wrapped = gym.wrappers.RecordEpisodeStatistics(env)
    vec = make_vec_env("SmcCartPole-stabilise-v0", n_envs=2, env_kwargs=kwargs)
    vec.reset()
    gym_vec = gym.vector.SyncVectorEnv([lambda: gym.make("SmcCartPole-stabilise-v0", **kwargs)] * 2)
    for source in (env, wrapped, vec, gym_vec):
        for name, make in BASELINES.items():
            policy = make(source)
            assert policy.params == nominal, (name, source)  # ...the controller knows only the nominal one
            assert (policy.dt, policy.max_force) == (0.02, 30.0)
    try:
        from smc_gym.vector_env import CartPoleVectorEnv
    except ImportError:  # the numpy vector env is optional here
        pass
    else:
        policy = DecoupledSMC.from_env(CartPoleVectorEnv(num_envs=3, **kwargs))
        assert policy.params == nominal and (policy.dt, policy.max_force) == (0.02, 30.0)
    lqr = LQR.from_env(env, R=0.5)
    assert lqr.R == 0.5 and lqr.params == nominal
    with pytest.raises(ValueError, match="nominal_params"):
        DecoupledSMC.from_env(gym.make("CartPole-v1"))


# -------------------------------------------------------------- evaluate_policy


# nmpc: about 36 s (one SQP per env and step), so with the slow tests.
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "nmpc" else n for n in BASELINES])
def test_evaluate_policy(name: str) -> None:
    """SB3's evaluate_policy on one env and on a DummyVecEnv of three; the
    episodes' returns equal those of this module's own rollout on the same seeds."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    env_id, kwargs = "SmcCartPole-square-v0", {"horizon": 3.0}
    steps = 300
    single = Monitor(gym.make(env_id, **kwargs))
    policy = BASELINES[name](single)
    rewards, lengths = evaluate_policy(policy, single, n_eval_episodes=2, return_episode_rewards=True)
    assert lengths == [steps, steps]
    assert all(r > 0 for r in rewards)

    seeds = [11, 12, 13]
    vec = DummyVecEnv([lambda: Monitor(gym.make(env_id, **kwargs)) for _ in seeds])
    vec.seed(seeds[0])  # DummyVecEnv seeds env i with seeds[0] + i at its next reset
    rewards, lengths = evaluate_policy(policy, vec, n_eval_episodes=3, return_episode_rewards=True)
    assert lengths == [steps] * 3
    own = _rollout(policy, env_id, seeds, **kwargs)
    # Monitor rounds episode returns to 6 decimals
    np.testing.assert_allclose(sorted(rewards), sorted(own["reward"].sum(axis=0)), rtol=0, atol=1e-5)


# ------------------------------------------------------------------------ LQR


def _numerical_jacobians(params: CartPoleParams, model: str) -> tuple[np.ndarray, np.ndarray]:
    """A and B by central differences of the plant's own equations at upright."""
    sign = centrifugal_sign(model)
    p = params

    def f(x, u):
        return np.array(derivatives(tuple(x), u, 0.0, Plant.of(p, sign)))

    h = 1e-6
    A = np.column_stack([(f(h * np.eye(4)[j], 0.0) - f(-h * np.eye(4)[j], 0.0)) / (2 * h) for j in range(4)])
    B = ((f(np.zeros(4), h) - f(np.zeros(4), -h)) / (2 * h))[:, None]
    return A, B


@pytest.mark.parametrize("model", ["lagrangian", "thesis"])
@pytest.mark.parametrize("params", [CartPoleParams(), CartPoleParams(m_p=0.3, m_c=0.7, L=0.8)])
def test_linearisation_matches_plant(model: str, params: CartPoleParams) -> None:
    A, B = linearise(params)
    A_num, B_num = _numerical_jacobians(params, model)
    np.testing.assert_allclose(A, A_num, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(B, B_num, rtol=1e-6, atol=1e-8)
    assert B[1, 0] > 0 and B[3, 0] > 0  # pushing towards +x tips the pole towards -x (theta > 0)
    assert A[1, 0] > 0  # upright is unstable


@pytest.mark.parametrize("Q, R", [(None, 0.01), (np.diag([1.0, 0.1, 5.0, 0.5]), 0.1), ([100.0, 1, 1, 1], 1e-3)])
def test_lqr_hand_check(Q, R) -> None:
    control = pytest.importorskip("control")
    lqr = LQR(Q=Q, R=R)
    A, B, P = lqr.A, lqr.B, lqr.P
    K = lqr.K[None, :]
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)  # closed loop Hurwitz
    residual = A.T @ P + P @ A - P @ B @ B.T @ P / R + lqr.Q
    assert np.max(np.abs(residual)) < 1e-8 * max(1.0, np.max(np.abs(P)))
    assert np.all(np.linalg.eigvalsh((P + P.T) / 2) > 0)
    K_ref, _, _ = control.lqr(A, B, lqr.Q, np.array([[R]]))
    np.testing.assert_allclose(K, np.asarray(K_ref), rtol=1e-6)
    # the policy applies u = -K e, saturated
    e = np.array([0.01, -0.02, 0.03, 0.01])
    action, _ = lqr.predict(e)
    assert action[0] == pytest.approx(np.clip(-(K @ e)[0] / lqr.max_force, -1, 1), rel=1e-6)
    # theta > 0 leans the pole towards -x: the cart must move under it, towards -x
    assert lqr.predict(np.array([1.0, 0, 0, 0]))[0][0] == -1.0



# ---------------------------------------------------- the extension point


class _Proportional(Controller):
    """A user's stateless controller: u = -k theta - d theta_dot, as a fraction of max_force."""

    name = "P"

    def compute_action(self, obs, memory):
        return np.clip(-(60.0 * obs[:, 0] + 10.0 * obs[:, 1]) / self.max_force, -1.0, 1.0)


class _Counting(DiagnosticController):
    """A user's stateful controller: counts its steps in the memory and reports a diagnostic."""

    stateful = True

    def initial_state(self, n_envs):
        return np.zeros(n_envs)

    def compute_action(self, obs, memory):
        return ControlStep(np.zeros(obs.shape[0]), memory + 1.0, {"theta_abs": np.abs(obs[:, 0])})


def test_a_custom_controller_implements_compute_action() -> None:
    p = _Proportional()
    obs = np.array([[0.1, -0.2, 0.0, 0.0], [0.0, 0.5, 1.0, 0.0]])
    action, state = p.predict(obs)
    np.testing.assert_allclose(action[:, 0], [-(6.0 - 2.0) / 50.0, -5.0 / 50.0], rtol=1e-6)
    assert action.dtype == np.float32 and state is None and isinstance(p, Policy)
    assert p.predict(obs[0])[0].shape == (1,)
    c = _Counting()
    _, memory, diag = c.predict_with_diagnostics(obs, None)
    _, memory, diag = c.predict_with_diagnostics(obs, memory, np.array([True, False]))
    np.testing.assert_array_equal(memory, [1.0, 2.0])  # the episode start re-initialised env 0
    np.testing.assert_array_equal(diag["theta_abs"], [0.1, 0.0])
    # and the harness runs it like a built-in one, recording its memory and diagnostics
    run = _rollout(c, "SmcCartPole-stabilise-v0", [0, 1], diagnostics=True, horizon=0.05)
    assert run["steps"].tolist() == [5, 5] and set(run["diag"]) == {"theta_abs"}


def test_wrong_compute_action_returns_name_the_method_and_the_contract() -> None:
    class TwoValues(Controller):
        def compute_action(self, obs, memory):
            return np.zeros(obs.shape[0]), memory

    class WrongShape(Controller):
        def compute_action(self, obs, memory):
            return np.zeros((obs.shape[0], 2))

    class LostMemory(_Counting):
        def compute_action(self, obs, memory):
            return ControlStep(np.zeros(obs.shape[0]))

    obs = np.zeros((3, 4))
    with pytest.raises(TypeError, match=r"TwoValues\.compute_action\(obs, memory\) must return the \(n,\) actions "
                                        r"or a ControlStep\(action, memory, diagnostics\) for n = 3; got a tuple of 2"):
        TwoValues().predict(obs)
    with pytest.raises(ValueError, match=r"WrongShape\.compute_action.*got action of shape \(3, 2\)"):
        WrongShape().predict(obs)
    with pytest.raises(ValueError, match=r"LostMemory.*memory of shape \(n,\) for n = 3; got memory None"):
        LostMemory().predict(obs)
    with pytest.raises(NotImplementedError, match="must implement compute_action"):
        Controller().predict(obs)


@pytest.mark.slow
def test_the_example_of_docs_controllers_runs_as_written() -> None:
    """The custom-controller example of docs/controllers.md, executed: its PD row and the ASMC row
    come out of the tables, and the scenario example labels its run with its own name."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "controllers.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    # The custom-controller example (it subclasses Controller) and the scenario example after it.
    example = next(b for b in blocks if "Controller)" in b)
    scenario = next(b for b in blocks if "Scenario(" in b)
    namespace: dict = {}
    exec(example.replace("print(", "printed = ("), namespace)
    lines = namespace["printed"].splitlines()
    assert [line.split()[2] for line in lines[2:]] == ["pd", "asmc"]
    exec(scenario, namespace)
    assert namespace["runs"]["pd"].scenario == "gusty"


def test_a_fixed_gain_law_refuses_an_env_whose_disturbance_declares_no_bound() -> None:
    from smc_gym.controllers import AdaptiveDecoupledSMC, DecoupledSMC, PendulumSMC
    from smc_gym.disturbances import FunctionDisturbance
    from smc_gym.env import CartPoleEnv
    from smc_gym.vector_env import CartPoleVectorEnv

    unbounded = CartPoleEnv(disturbance=math.sin)  # a plain callable: disturbance_bound = inf
    assert unbounded.disturbance_bound == math.inf
    for cls in (DecoupledSMC, PendulumSMC):
        with pytest.raises(ValueError, match=r"declares no bound .*FunctionDisturbance\(d, bound=D\)"):
            cls.from_env(unbounded)
    with pytest.raises(ValueError, match="declares no bound"):
        DecoupledSMC.from_env(CartPoleVectorEnv(2, disturbance=math.sin))
    # A declared bound, an explicit gain, or an adaptive law: built as before.
    bounded = CartPoleEnv(disturbance=FunctionDisturbance(math.sin, bound=1.0))
    assert bounded.disturbance_bound == 1.0 and DecoupledSMC.from_env(bounded).K == 10.0
    assert DecoupledSMC.from_env(unbounded, K=12.0).K == 12.0
    assert AdaptiveDecoupledSMC.from_env(unbounded).adaptation == "bounded"
    assert PendulumSMC.from_env(unbounded, adaptation="thesis").adaptation == "thesis"
    with pytest.raises(ValueError, match="FunctionDisturbance.bound must be a number >= 0"):
        FunctionDisturbance(math.sin, bound=-1.0)
    with pytest.raises(TypeError, match="FunctionDisturbance.bound must be a number"):
        FunctionDisturbance(math.sin, bound="0.4")
