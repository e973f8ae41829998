"""Super-twisting and nonsingular terminal sliding modes (``smc_gym.controllers.hosm``).

The laws' cores (``super_twisting``, ``terminal_surface``, ``terminal_acceleration``) are checked on a
double integrator ``x'' = u + d``, ``|d| <= D``, written here with explicit Euler at a small step,
against bounds worked by hand in the comments (not against the code's own output); then the
cart-pole controllers against their compiled copies, the contract, and the default tasks.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym.controllers import BASELINES, DEFAULT_BASELINES, NonsingularTerminalSMC, SuperTwistingSMC
from smc_gym.controllers.hosm import super_twisting, terminal_acceleration, terminal_surface
from smc_gym.evaluation import rollout
from smc_gym.metrics import episode_metrics

DT = 1.0e-4  # the test's own integration step, 100 times below the env's control period


def _sta_gains(L: float) -> tuple[float, float]:
    return 1.5 * math.sqrt(L), 1.1 * L


def _run_sta(k1: float, k2: float, s0: float, d, d_dot_bound: float, T: float) -> dict:
    """``s' = w + d(t)`` (the double integrator ``x1' = x2``, ``x2' = -c x2 + w + d`` on
    ``s = x2 + c x1``: ``s' = w + d`` exactly), ``w`` the super-twisting output, Euler at ``DT``."""
    n = int(round(T / DT))
    s, v = s0, 0.0
    out = {"t": np.arange(n) * DT, "s": np.empty(n), "z2": np.empty(n), "w": np.empty(n)}
    for i in range(n):
        t = i * DT
        w, v_next = super_twisting(np.array([s]), np.array([v]), k1, DT * k2, 1e9)
        out["s"][i], out["w"][i] = s, w[0]
        out["z2"][i] = v + d(t)  # the effective integral state: s' = -k1 |s|^(1/2) sign(s) + z2
        s += DT * (w[0] + d(t))
        v = float(v_next[0])
    return out


def _lyapunov_time(k1: float, k2: float, rho: float, s0: float, z20: float) -> float:
    """A hand-worked bound on the super-twisting convergence time.

    With ``zeta = (|s|^(1/2) sign s, z2)``, ``z2 = v + d`` and ``|d'| <= rho``, the algorithm reads
    ``zeta' = (1 / |zeta1|) (A zeta + (0, |zeta1| d'))``, ``A = [[-k1/2, 1/2], [-k2, 0]]`` (Moreno and
    Osorio's coordinates). ``V = zeta^T P zeta`` with ``A^T P + P A = -I`` gives
    ``V' <= -(1/|zeta1|) |zeta|^2 + 2 rho |P[1]| |zeta| <= -(1 - 2 rho |P[1]|) |zeta|``
    (``|zeta1| <= |zeta|``), and ``|zeta| >= (V / lambda_max(P))^(1/2)``, so ``(V^(1/2))' <=
    -m / (2 lambda_max(P)^(1/2))`` with ``m = 1 - 2 rho |P[1]|`` and zeta reaches 0 by
    ``T = 2 lambda_max(P)^(1/2) V(0)^(1/2) / m`` (requires ``m > 0``).
    """
    A = np.array([[-k1 / 2.0, 0.5], [-k2, 0.0]])
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(2))
    m = 1.0 - 2.0 * rho * np.linalg.norm(P[1])
    assert m > 0, "the bound needs 2 rho |P[1]| < 1"
    zeta0 = np.array([math.sqrt(abs(s0)) * math.copysign(1.0, s0), z20])
    return 2.0 * math.sqrt(np.linalg.eigvalsh(P).max()) * math.sqrt(zeta0 @ P @ zeta0) / m


@pytest.mark.parametrize("rho_fraction", [0.0, 0.1])
def test_super_twisting_converges_within_lyapunov_bound(rho_fraction: float) -> None:
    """(a) s and s' reach 0 (to the Euler step's band) no later than the hand-worked bound."""
    L = 2.0  # the design bound on |d'|
    k1, k2 = _sta_gains(L)
    rho = rho_fraction * L  # the actual |d'|: d = (rho / omega) sin(omega t)
    omega = 1.0
    amplitude = rho / omega

    def d(t: float) -> float:
        return amplitude * math.sin(omega * t)

    s0 = 1.0
    bound = _lyapunov_time(k1, k2, rho, s0, 0.0 + d(0.0))
    run = _run_sta(k1, k2, s0, d, rho, T=bound * 1.2 + 1.0)
    after = run["t"] >= bound
    assert after.any()
    # the Euler step leaves a band: |s| of order k2 DT^2, |z2| of order k2 DT
    assert np.max(np.abs(run["s"][after])) < 1e-5
    assert np.max(np.abs(run["z2"][after])) < 50 * k2 * DT
    # and the first 0.1 s are far from 0 (the bound is not met by the start)
    assert np.abs(run["s"][run["t"] < 0.1]).min() > 0.1


def test_super_twisting_at_the_design_bound_converges() -> None:
    """With |d'| = L itself (where the quadratic bound above is too conservative to apply), the
    gains 1.5 sqrt(L), 1.1 L still bring s and s' to the step's band, and keep them there."""
    L = 2.0
    k1, k2 = _sta_gains(L)
    run = _run_sta(k1, k2, 1.0, lambda t: L * math.sin(t), L, T=15.0)
    late = run["t"] >= 10.0
    assert np.max(np.abs(run["s"][late])) < 1e-5
    assert np.max(np.abs(run["z2"][late])) < 50 * k2 * DT


def _total_variation(u: np.ndarray) -> float:
    return float(np.sum(np.abs(np.diff(u))))


def test_super_twisting_control_is_continuous() -> None:
    """(b) Once ``s`` is in the Euler step's band (``|s| <= eps``, ``eps`` of order ``k2 DT^2``), a step
    moves ``w`` by at most ``|dv| + k1 |d sqrt|s||`` with ``|dv| = k2 DT`` and ``sqrt|s| <= sqrt(eps)``;
    with ``eps <= k2 DT^2`` that is ``(k2 + 2 k1 sqrt(k2)) DT``, so over a window of length ``T`` the
    total variation of ``w`` is at most ``(k2 + 2 k1 sqrt(k2)) T``, whatever the step. A first-order
    law ``w = -K sign(s)`` in its sliding mode switches by ``2 K`` at almost every step: ``~2 K T / DT``."""
    L, D, T, settled = 2.0, 0.4, 10.0, 3.0
    k1, k2 = _sta_gains(L)
    run = _run_sta(k1, k2, 1.0, lambda t: D * math.sin(t), D, T=T)
    window = run["t"] >= settled
    tv_sta = _total_variation(run["w"][window])
    assert tv_sta <= (k2 + 2 * k1 * math.sqrt(k2)) * (T - settled)
    assert tv_sta >= 4 * D * (T - settled) / (2 * math.pi) * 0.9  # at least that of the d it cancels, -d
    K = D + 1.0  # the first-order law on the same plant and step
    s, ws = 1.0, np.empty(len(run["t"]))
    for i in range(len(ws)):
        ws[i] = -K * np.sign(s)
        s += DT * (ws[i] + D * math.sin(i * DT))
    tv_sign = _total_variation(ws[window])
    assert tv_sign > 0.5 * 2 * K * (T - settled) / DT
    assert tv_sign > 100 * tv_sta


def test_terminal_surface_reaching_and_sliding_times() -> None:
    """(c) NTSMC on ``x1' = x2``, ``x2' = u + d``: ``u = terminal_acceleration`` (the drift is 0).

    Reaching (hand-worked; ``r = p/q``, ``x2(0) = 0``, ``s(0) > 0``): while ``s > phi``,
    ``x2' = -(beta/r) |x2|^(2-r) sign(x2) - k + d``; ``|x2|`` grows at least at ``(k-D)/2`` until it
    reaches ``X = (r (k-D) / (2 beta))^(1/(2-r))`` and never falls back below it while ``s > phi``;
    ``s' = (r/beta) |x2|^(r-1) (d - k) <= 0``, and ``<= -(r/beta) X^(r-1) (k-D)`` once ``|x2| >= X``. So
    ``t_r <= 2X/(k-D) + s(0) / ((r/beta) X^(r-1) (k-D))``.
    Sliding: on ``s = 0``, ``x1' = -(beta x1)^(q/p)``, so ``x1`` reaches 0 after
    ``t_s = p / (p-q) |x1(t_r)|^(1-q/p) / beta^(q/p)``.
    """
    p, q, beta, k, D, phi = 5, 3, 3.0, 2.0, 0.4, 1e-3
    r = p / q
    x1, x2, t = 1.0, 0.0, 0.0
    s0 = float(terminal_surface(np.array([x1]), np.array([x2]), r, beta)[0])
    X = (r * (k - D) / (2 * beta)) ** (1 / (2 - r))
    reach_bound = 2 * X / (k - D) + s0 / ((r / beta) * X ** (r - 1) * (k - D))
    t_r = None
    while t < 20.0:
        s = terminal_surface(np.array([x1]), np.array([x2]), r, beta)
        if t_r is None and s[0] <= phi:
            t_r, x1_r = t, x1
            t_s = p / (p - q) * abs(x1_r) ** (1 - q / p) / beta ** (q / p)
        if t_r is not None and abs(x1) < 10 * phi:
            break
        u = terminal_acceleration(np.array([x2]), s, beta / r, 2 - r, k, phi)[0]
        x1, x2, t = x1 + DT * x2, x2 + DT * (u + D * math.sin(3.0 * t)), t + DT
    assert t_r is not None and t_r <= reach_bound
    assert t_r > 0.1 * reach_bound  # a bound that is not vacuous
    assert abs(x1) < 10 * phi and t - t_r <= 1.05 * t_s + 0.01
    assert t - t_r > 0.5 * t_s  # it is the terminal surface's time, not faster


# ---------------------------------------------------------------- the cart-pole controllers

_ENV = gym.make("SmcCartPole-stabilise-v0")
LAWS = {"sta": SuperTwistingSMC.from_env(_ENV), "ntsmc": NonsingularTerminalSMC.from_env(_ENV),
        "sta-other": SuperTwistingSMC(c1=3.0, D=1.3, omega_d=2.0, dt=0.02, max_force=20.0),
        "ntsmc-other": NonsingularTerminalSMC(p=7, q=5, beta=1.7, eta=4.0, phi=0.2, D=0.9)}


def test_registry_and_defaults() -> None:
    assert list(BASELINES)[6:8] == ["sta", "ntsmc"]  # after the thesis family and LQR
    assert "sta" in DEFAULT_BASELINES and "ntsmc" in DEFAULT_BASELINES
    assert set(DEFAULT_BASELINES) <= set(BASELINES)
    sta, ntsmc = LAWS["sta"], LAWS["ntsmc"]
    assert (sta.name, ntsmc.name) == ("STA", "NTSMC")
    # D from the env's declared bound: 0.4 sin t; L = omega_d D + L_cart = 5 * 0.4 + 40
    assert sta.D == 0.4 and sta.L == pytest.approx(42.0)
    assert (sta.k1, sta.k2) == (pytest.approx(1.5 * math.sqrt(42.0)), pytest.approx(46.2))
    assert ntsmc.k == pytest.approx(5.4)  # D + eta
    windy = SuperTwistingSMC.from_env(gym.make("SmcCartPole-stabilise-v0", disturbance={"kind": "sine",
                                                                                          "amplitude": 2.0}))
    assert windy.D == 2.0 and windy.L == pytest.approx(50.0)


@pytest.mark.parametrize("cls", [SuperTwistingSMC, NonsingularTerminalSMC])
def test_unbounded_disturbance_refused(cls) -> None:
    env = gym.make("SmcCartPole-stabilise-v0", disturbance=lambda t: 0.1)
    with pytest.raises(ValueError, match="declares no bound"):
        cls.from_env(env)
    assert cls.from_env(env, D=0.1).D == 0.1


@pytest.mark.parametrize("kwargs, match", [({"p": 4}, "odd"), ({"p": 7, "q": 3}, "p/q"), ({"beta": 0.0}, "beta"),
                                           ({"phi": -1.0}, "phi"), ({"D": -0.1}, "D")])
def test_ntsmc_bad_arguments(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        NonsingularTerminalSMC(**kwargs)


def test_sta_bad_arguments() -> None:
    with pytest.raises(ValueError, match="L = omega_d D"):
        SuperTwistingSMC(D=0.0, L_cart=0.0)
    assert SuperTwistingSMC(D=0.0, L_cart=0.0, k1=1.0, k2=1.0).k2 == 1.0
    with pytest.raises(ValueError, match="z_U"):
        SuperTwistingSMC(z_U=1.0)


@pytest.mark.parametrize("name", list(LAWS))
def test_compiled_law_gives_numpy_bits(name: str) -> None:
    policy = LAWS[name]
    rng = np.random.default_rng(7)
    state_c = state_n = None
    for step in range(40):
        obs = rng.uniform([-2, -8, -6, -6], [2, 8, 6, 6], size=(9, 4))
        obs[0] = [math.pi / 2, 0.0, 0.0, 0.0]  # g1 = 0
        obs[1] = [0.0, 0.0, 0.0, 0.0]          # S1 = 0, e2 = 0
        obs[2] = [1e9, -1e9, 1e9, 1e9]         # beyond the clip
        starts = rng.random(9) < 0.2
        a_c, state_c = policy.predict(obs, state_c, starts)
        a_n, state_n, diag = policy.predict_with_diagnostics(obs, state_n, starts)
        assert a_c.tobytes() == a_n.tobytes(), (name, step)
        if policy.stateful:
            assert state_c.tobytes() == state_n.tobytes(), (name, step)
            assert np.all(np.abs(state_c) <= policy.v_max)
        else:
            assert state_c is None and state_n is None
        np.testing.assert_allclose(diag["force"], np.clip(diag["force_unsat"], -policy.max_force,
                                                           policy.max_force), rtol=1e-6)


def test_sta_memory_is_per_env_and_resets() -> None:
    policy = LAWS["sta"]
    obs = np.array([[0.2, 0.0, 0.0, 0.0], [-0.2, 0.0, 0.0, 0.0]])
    _, v = policy.predict(obs)
    np.testing.assert_allclose(v, [-policy.dt * policy.k2, policy.dt * policy.k2])  # v <- v - dt k2 sign(S1)
    _, _, diag = policy.predict_with_diagnostics(obs, np.array([3.0, 3.0]), np.array([True, False]))
    np.testing.assert_array_equal(diag["v"], [0.0, 3.0])
    caller = np.array([1.0, 2.0])
    policy.predict(obs, caller)
    np.testing.assert_array_equal(caller, [1.0, 2.0])


@pytest.mark.parametrize("name", ["sta", "ntsmc"])
@pytest.mark.parametrize("task", ["stabilise", "track"])
def test_default_tasks_succeed(name: str, task: str) -> None:
    """Regression: a few seeded episodes of the default stabilise and track tasks, no termination."""
    env_id = f"SmcCartPole-{task}-v0"
    envs = [gym.make(env_id) for _ in range(4)]
    r = rollout(BASELINES[name](envs[0]), envs, [0, 1, 2, 3])
    assert r.failure.tolist() == [""] * 4
    horizon_steps = {"stabilise": 2000, "track": 3000}[task]  # 20 s and 30 s at dt = 0.01
    assert r.length.tolist() == [horizon_steps] * 4
    # settled to the sine's forced response over the last 5 s (measured: 0.077 m and 0.016 rad for
    # sta, 0.054 m and 0.016 rad for ntsmc; a cart loop too slow for the pendulum's leaves metres)
    last = r.time >= r.time[-1] - 5.0
    assert np.max(np.abs(r.state[:, last, 2] - r.reference[:, last, 0])) < 0.1
    assert np.max(np.abs(r.state[:, last, 0])) < 0.03
    # the super-twisting integral is no adaptive gain: the tables' final_K_hat stays NaN
    if name == "sta":
        assert r.policy_state is None
    assert np.all(np.isnan(episode_metrics(r)["final_K_hat"]))


def test_in_the_studies_by_default_and_by_name(tmp_path) -> None:
    """Both laws run in the evaluation and the robustness study by default, and alone when named."""
    from smc_gym.commands.robustness import resolve_policies
    from smc_gym.controllers import SWEPT_BASELINES
    from smc_gym.report import factories, policy_names, resolve_policy_names

    assert {"sta", "ntsmc"} <= set(policy_names(["stabilise"], tmp_path, shipped=False))
    assert resolve_policy_names(["sta", "ntsmc"], ["stabilise"], tmp_path, shipped=False) == ["sta", "ntsmc"]
    assert factories(["sta", "ntsmc"], "stabilise", tmp_path, shipped=False) == \
        {"sta": BASELINES["sta"], "ntsmc": BASELINES["ntsmc"]}
    said: list[str] = []
    default = resolve_policies(None, ["stabilise"], tmp_path, said.append, shipped=False)["stabilise"]
    assert list(default) == list(SWEPT_BASELINES) and {"sta", "ntsmc"} <= set(default)
    chosen = resolve_policies(["sta", "ntsmc"], ["stabilise"], tmp_path, said.append, shipped=False)["stabilise"]
    assert chosen == {"sta": None, "ntsmc": None} and said == []
