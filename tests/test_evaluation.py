"""The same-rollout harness: identical episodes for every policy in every
scenario (checked against the seed's streams drawn independently), the
batched path against the env-by-env references (tests/reference_backends.py),
the recorded diagnostics against the control law written out here, save/load,
and the summary tables."""

import math

import numpy as np
import pytest
from reference_backends import lockstep, sequential

from smc_gym.config import EnvConfig
from smc_gym.controllers import BASELINES
from smc_gym.disturbances import make_disturbance
from smc_gym.dynamics import CartPoleParams
from smc_gym.env import STREAM_DISTURBANCE, STREAM_INITIAL_STATE, STREAM_PARAMS, episode_streams
from smc_gym.evaluation import (
    DEFAULT_SEED,
    compare,
    compare_scenarios,
    env_kwargs_of,
    episode_seeds,
    make_env,
    rollout,
    run_batch,
)
from smc_gym.metrics import episode_metrics
from smc_gym.recorders import Fanout, Recorder, RecordRollouts
from smc_gym.rollouts import Rollouts
from smc_gym.scenarios import SCENARIOS, Scenario
from smc_gym.tables import (
    read_summary_csv,
    summarise,
    summary_columns,
    summary_markdown,
    summary_text,
    write_summary_csv,
)
from smc_gym.tasks import TASKS

SHORT = {"horizon": 2.0}


class Linear:
    """u = -k . obs, saturated; a test policy with the SB3 predict contract."""

    def __init__(self, gains, name="LIN"):
        self.k = np.asarray(gains, dtype=np.float64)
        self.name = name

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = np.asarray(observation, dtype=np.float64)
        u = -(self.k[0] * o[..., 0] + self.k[1] * o[..., 1] + self.k[2] * o[..., 2] + self.k[3] * o[..., 3])
        return np.clip(u / 50.0, -1.0, 1.0).astype(np.float32)[..., None], state


class Integrating(Linear):
    """Linear plus a per-env memory (a running sum of |theta|), to check the state plumbing."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = np.asarray(observation, dtype=np.float64)
        n = 1 if o.ndim == 1 else o.shape[0]
        if state is None:
            state = np.zeros(n)
        state = np.where(np.asarray(episode_start, dtype=bool).reshape(n), 0.0, state)
        action, _ = super().predict(observation)
        return action, state + np.abs(o.reshape(n, 4)[:, 0])


def run_one(policy, task, scenario="nominal", n_episodes=20, seed=DEFAULT_SEED, *, label="policy", **kwargs):
    """One policy's comparison: what the study runs for one label."""
    return compare({label: policy}, task, scenario, n_episodes, seed, **kwargs)[label]


STABILISING = Linear([106.9, 28.2, -10.0, -17.2])  # an LQR gain of the nominal linearisation
ZERO = Linear([0.0, 0.0, 0.0, 0.0], name="ZERO")  # the pole falls


@pytest.mark.slow
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_every_policy_gets_the_same_episodes(scenario):
    task = "track"
    seeds = episode_seeds(3, DEFAULT_SEED)
    policies = {**BASELINES, "lin": STABILISING, "lin2": Linear([80.0, 20.0, -5.0, -10.0]), "zero": ZERO}
    runs = compare(policies, task, scenario, n_episodes=3, env_kwargs=SHORT)
    kwargs = SCENARIOS[scenario].env_kwargs
    spec = make_disturbance(kwargs["disturbance"])
    r_noise = kwargs.get("param_noise", 0.0)
    box = TASKS[task]
    for i, seed in enumerate(seeds):
        streams = episode_streams(seed)
        initial = streams[STREAM_INITIAL_STATE].uniform(box.initial_low, box.initial_high)
        factors = streams[STREAM_PARAMS].uniform(1 - r_noise, 1 + r_noise, 3)
        nominal = CartPoleParams()
        expected_params = nominal.scaled(*factors) if r_noise > 0 else nominal
        d = spec.realise(streams[STREAM_DISTURBANCE])
        for label, r in runs.items():
            assert tuple(r.seeds.tolist()) == seeds
            np.testing.assert_array_equal(r.state[i, 0], initial, err_msg=label)
            np.testing.assert_allclose(r.params[i], (expected_params.m_p, expected_params.m_c, expected_params.L),
                                       rtol=1e-15, err_msg=label)
            L = r.length[i]
            expected_d = [d(k * r.dt) for k in range(L)]
            np.testing.assert_array_equal(r.disturbance[i, :L], expected_d, err_msg=label)
    # The policies really act differently (the test compares different trajectories).
    assert not np.allclose(runs["lin"].state[:, 100], runs["lin2"].state[:, 100])
    assert runs["zero"].terminated.all() and not runs["lin"].terminated.any()
    if r_noise > 0:
        assert len({tuple(p) for p in runs["lin"].params}) == 3  # one plant per seed


def test_scenarios_share_the_initial_states():
    first = {name: run_one(STABILISING, "stabilise", name, 4, env_kwargs={"horizon": 0.05}).state[:, 0]
             for name in SCENARIOS}
    for states in first.values():
        np.testing.assert_array_equal(states, first["nominal"])
    assert len({tuple(s) for s in first["nominal"]}) == 4


@pytest.mark.parametrize("policy", [Integrating([106.9, 28.2, -10.0, -17.2]), ZERO, "asmc"])
def test_lockstep_equals_the_plain_loop(policy):
    policy = BASELINES[policy] if isinstance(policy, str) else policy
    kwargs = dict(n_episodes=4, seed=7, env_kwargs={"horizon": 3.0})
    a = lockstep(policy, "square", "noise", **kwargs)
    b = sequential(policy, "square", "noise", **kwargs)
    for name in Rollouts.ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert (x == y).all(), name
    assert set(a.diagnostics) == set(b.diagnostics)
    for key in a.diagnostics:
        np.testing.assert_array_equal(a.diagnostics[key], b.diagnostics[key], err_msg=key)
    assert (a.policy_state is None) == (b.policy_state is None)
    if a.policy_state is not None:
        np.testing.assert_array_equal(a.policy_state, b.policy_state)


def test_terminated_episodes_are_masked():
    r = run_one(ZERO, "stabilise", "nominal", 5, env_kwargs={"horizon": 5.0})
    assert r.terminated.all() and set(r.failure) == {"fallen"}
    for i in range(5):
        L = r.length[i]
        assert 0 < L < 500
        assert abs(r.state[i, L, 0]) > math.pi / 2 >= np.max(np.abs(r.state[i, :L, 0]))
        assert np.isnan(r.state[i, L + 1:]).all() and np.isnan(r.force[i, L:]).all()
        assert np.isfinite(r.force[i, :L]).all()
        assert r.reward[i, L - 1] == 0.0  # the terminating step pays nothing


def test_surviving_episodes_reach_the_horizon():
    r = run_one(STABILISING, "stabilise", "none", 3, env_kwargs={"horizon": 1.0})
    assert r.length.tolist() == [100, 100, 100] and not r.terminated.any()
    assert r.time[-1] == pytest.approx(1.0)
    # A seed fixes everything: the same call gives the same record.
    again = run_one(STABILISING, "stabilise", "none", 3, env_kwargs={"horizon": 1.0})
    np.testing.assert_array_equal(r.state, again.state)


def test_initial_state_override_keeps_the_seeds_disturbance():
    start = [-0.5, 0.0, 0.5, 0.0]  # the thesis's x(0)
    r = run_one(STABILISING, "stabilise", "noise", 3, initial_state=start, env_kwargs={"horizon": 0.5})
    assert (r.state[:, 0] == start).all()
    assert len({tuple(d) for d in r.disturbance[:, :10]}) == 3


def thesis_law(obs, c1=5.0, c2=0.5, z_U=0.9425, phi_z=5.0):
    """The decoupled SMC's internals written out from the thesis (III.25)-(III.30),
    with the nominal parameters (all the controller knows, also in the mismatch scenario)."""
    e1, e2, e3, e4 = (obs[..., j].astype(np.float64) for j in range(4))
    p = CartPoleParams()
    D = 4.0 / 3.0 * p.m_t - p.m_p * np.cos(e1) ** 2
    f1 = (p.m_t * p.g * np.sin(e1) - p.m_p * p.L * np.sin(e1) * np.cos(e1) * e2**2) / (p.L * D)
    g1 = np.cos(e1) / (p.L * D)
    S2 = c2 * e3 + e4
    z = z_U * np.clip(S2 / phi_z, -1.0, 1.0)
    S1 = c1 * (e1 - z) + e2
    u_eq = (-c1 * e2 - f1) / g1
    return {"S1": S1, "S2": S2, "z": z, "g1": g1, "f1": f1, "u_eq": u_eq}


@pytest.mark.parametrize("name", ["smc", "smc-sign", "asmc", "asmc-thesis"])
def test_recorded_diagnostics_reproduce_the_control_law(name):
    r = run_one(BASELINES[name], "square", "mismatch", 3, env_kwargs={"horizon": 4.0})
    T = r.force.shape[1]
    obs = r.observation[:, :T]
    law = thesis_law(obs)
    diag = r.diagnostics
    valid = np.isfinite(r.force)
    for key, value in law.items():
        np.testing.assert_allclose(diag[key][valid], value[valid], rtol=1e-9, atol=1e-9, err_msg=key)
    phi_1 = diag["phi_1"]
    switch = np.sign if name == "smc-sign" else (lambda s: np.clip(s, -1.0, 1.0))
    u = diag["u_eq"] - diag["K"] * switch(diag["S1"] * diag["g1"] / phi_1)
    np.testing.assert_allclose(diag["force_unsat"][valid], u[valid], rtol=1e-12, atol=1e-9)
    # The force the env applied is the saturated law (action float32, so ~1e-6 N).
    np.testing.assert_allclose(r.force[valid], np.clip(u, -50.0, 50.0)[valid], rtol=0, atol=1e-5)
    if name in ("smc", "smc-sign"):
        assert (diag["K"][valid] == 10.0).all() and r.policy_state is None
    else:
        K = diag["K"]
        assert (K[:, 0] == 5.0).all()
        # K_hat after step k (policy_state) is the gain used at step k + 1.
        for i in range(3):
            L = r.length[i]
            np.testing.assert_array_equal(r.policy_state[i, : L - 1], K[i, 1:L])
        if name == "asmc-thesis":
            growth = K[:, 0] + 0.01 * 2.0 * np.abs(diag["S1"][:, 0] * diag["g1"][:, 0])
            np.testing.assert_allclose(K[:, 1], growth, rtol=1e-12)
            assert (np.diff(K[valid[:, 1:].all(1)], axis=1) >= 0).all()  # the thesis's law only grows


def test_save_and_load_round_trip(tmp_path):
    r = run_one(BASELINES["asmc"], "track", "noise", 2, env_kwargs={"horizon": 1.0}, label="asmc")
    path = r.save(tmp_path / "asmc.npz")
    back = Rollouts.load(path)
    assert (back.policy, back.task, back.scenario, back.dt) == ("asmc", "track", "noise", 0.01)
    for name in Rollouts.ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name), err_msg=name)
        assert getattr(back, name).dtype == getattr(r, name).dtype, name
    assert set(back.diagnostics) == set(r.diagnostics) and "S2" in back.diagnostics
    np.testing.assert_array_equal(back.policy_state, r.policy_state)
    np.testing.assert_array_equal(episode_metrics(back)["return"], episode_metrics(r)["return"])


def test_bad_arguments_name_the_argument():
    with pytest.raises(ValueError, match="scenario must be one of"):
        make_env("track", "windy")
    with pytest.raises(ValueError, match="task must be one of"):
        run_one(STABILISING, "swing-up", "nominal", 1)
    with pytest.raises(ValueError, match="n_episodes must be an integer >= 1, got 0"):
        episode_seeds(0)
    with pytest.raises(ValueError, match="seed must be"):
        episode_seeds(3, seed=-1)
    with pytest.raises(ValueError, match="no predict"):
        run_one(lambda env: object(), "track", "nominal", 1)


def test_summary_tables(tmp_path):
    runs = compare({"lin": STABILISING, "zero": ZERO}, "stabilise", "nominal", n_episodes=3,
                   env_kwargs={"horizon": 1.0})
    rows = summarise(runs)
    assert [r["policy"] for r in rows] == ["lin", "zero"]
    assert rows[0]["success_mean"] == 1.0 and rows[1]["success_mean"] == 0.0
    assert rows[1]["settling_time_mean"] == math.inf  # the falling policy never settles
    path = write_summary_csv(rows, tmp_path / "summary.csv")
    back = read_summary_csv(path)
    assert list(back[0]) == summary_columns() and len(back) == 2
    assert back[0]["rmse_x_mean"] == pytest.approx(rows[0]["rmse_x_mean"], rel=1e-5)
    assert back[1]["settling_time_mean"] == math.inf and math.isnan(back[0]["final_K_hat_mean"])
    md = summary_markdown(rows)
    assert md.count("\n") == 2 + len(rows) and "| stabilise | nominal | zero |" in md
    text = summary_text(rows)
    assert len(text.splitlines()) == 2 + len(rows)


# ------------------------------------------- the batched path against the references


def _assert_same_rollouts(a, b) -> None:
    for name in Rollouts.ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and x.dtype == y.dtype, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name
    assert set(a.diagnostics) == set(b.diagnostics)
    for key in a.diagnostics:
        assert np.array_equal(a.diagnostics[key], b.diagnostics[key], equal_nan=True), key
    assert (a.policy_state is None) == (b.policy_state is None)
    if a.policy_state is not None:
        assert np.array_equal(a.policy_state, b.policy_state, equal_nan=True)


@pytest.mark.slow
@pytest.mark.parametrize("policy, task, scenario", [("asmc", "square", "noise"), ("pendulum-smc", "track", "mismatch"),
                                                    ("lqr", "stabilise", "nominal")])
def test_the_batched_path_gives_the_env_by_env_numbers(policy: str, task: str, scenario: str) -> None:
    kwargs = dict(n_episodes=5, seed=1000, env_kwargs={"horizon": 8.0})
    ours = run_one(BASELINES[policy], task, scenario, **kwargs)
    for reference in (lockstep, sequential):
        _assert_same_rollouts(ours, reference(BASELINES[policy], task, scenario, **kwargs))
    if policy == "pendulum-smc":  # the cart runs away: episodes that end at different steps
        assert ours.terminated.any() and len(set(ours.length.tolist())) > 1
        assert set(ours.failure.tolist()) <= {"", "lost", "fallen"}


class _BatchSizes:
    """A policy wrapper that notes the batch size of every call."""

    def __init__(self, policy) -> None:
        self.policy, self.sizes = policy, []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.sizes.append(np.shape(observation)[0])
        return self.policy.predict(observation, state, episode_start, deterministic)


def test_an_ended_episode_leaves_the_batch_and_the_rest_run_as_alone() -> None:
    """The adaptive law (a per-env gain as its state) under a weak actuator: episodes fall at
    different steps; from then on the policy sees only the running envs' rows, and every
    episode, its gain included, is the one it gives alone in a single env."""
    kwargs = dict(n_episodes=8, seed=1000, env_kwargs={"horizon": 4.0, "actuator_limit": 4.0})
    spy = _BatchSizes(BASELINES["asmc"](make_env("stabilise")))
    ours = run_one(spy, "stabilise", "nominal", record_diagnostics=False, **kwargs)
    alone = sequential(BASELINES["asmc"], "stabilise", "nominal", record_diagnostics=False, **kwargs)
    _assert_same_rollouts(ours, alone)
    lengths = sorted(ours.length.tolist())
    assert ours.terminated.any() and lengths[0] < lengths[-1] == 400
    running = [int((ours.length > k).sum()) for k in range(400)]
    assert spy.sizes == running  # one call a step, on the running envs only
    final_gain = ours.policy_state[np.arange(8), ours.length - 1]
    assert np.isfinite(final_gain).all()  # each episode's last gain kept after it ended


class _Recurrent(Linear):
    """The stabilising gain with a state that is not one entry per env (as a user's recurrent policy
    may have): a step counter."""

    def __init__(self) -> None:
        super().__init__([106.9, 28.2, -10.0, -17.2], name="RECURRENT")
        self.seen = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(observation))
        action, _ = super().predict(observation)
        return action, (0 if state is None else state[0] + 1,)


def test_a_state_that_cannot_be_cut_gets_the_whole_batch_with_zeros_for_ended_envs() -> None:
    policy = _Recurrent()
    env_kwargs = {"horizon": 3.0, "actuator_limit": 3.0}
    r = run_one(policy, "stabilise", "nominal", 6, 1000, env_kwargs=env_kwargs)
    assert r.terminated.any() and not r.terminated.all()
    assert {obs.shape[0] for obs in policy.seen} == {6}
    ended_first = int(np.argmin(r.length))
    later = policy.seen[int(r.length[ended_first]) + 1]
    assert (later[ended_first] == 0.0).all() and (later[r.length > r.length[ended_first]] != 0.0).any()


class _Counting:
    """A user's recorder: the steps each env ran, and the largest |theta| it reached."""

    wants_diagnostics = False

    def begin(self, n, steps, dt, seeds):
        self.steps, self.peak = np.zeros(n, dtype=int), np.zeros(n)
        self.diagnosed = False

    def reset(self, obs, info, params):
        self.peak[:] = np.abs(np.asarray(info["state"])[:, 0])

    def act(self, k, block, rows, action, policy_state, diagnostics):
        self.diagnosed |= diagnostics is not None

    def step(self, k, rows, obs, reward, info):
        self.steps[rows] += 1
        self.peak[rows] = np.maximum(self.peak[rows], np.abs(np.asarray(info["state"])[rows, 0]))

    def end(self, ended, k, terminated, failures):
        pass

    def result(self):
        return self.steps, self.peak


def test_a_users_recorder_runs_on_any_vector_env() -> None:
    """The Recorder protocol is public: a recorder of one's own sees what the full record sees, on
    Gymnasium's SyncVectorEnv and on the native vector env alike."""
    from gymnasium.vector import SyncVectorEnv

    from smc_gym.env import CartPoleEnv
    from smc_gym.summaries import EpisodeSummaries
    from smc_gym.vector_env import CartPoleVectorEnv

    assert all(isinstance(r, Recorder) for r in (RecordRollouts(), EpisodeSummaries(), _Counting(),
                                                 Fanout(_Counting())))
    kwargs = {"task": "stabilise", "horizon": 3.0, "actuator_limit": 3.0}
    seeds = [1000, 1001, 1002, 1003]
    policy = BASELINES["asmc"](make_env("stabilise"))
    full = sequential(policy, "stabilise", "nominal", 4, env_kwargs={"horizon": 3.0, "actuator_limit": 3.0})
    assert full.terminated.any() and not full.terminated.all()
    for venv in (SyncVectorEnv([lambda: CartPoleEnv(**kwargs)] * 4), CartPoleVectorEnv(num_envs=4, **kwargs)):
        counting = _Counting()
        steps, peak = rollout(policy, venv, seeds, recorder=counting)
        assert not counting.diagnosed  # it wants none: the policy's plain predict ran
        np.testing.assert_array_equal(steps, full.length)
        np.testing.assert_array_equal(peak, [np.max(np.abs(full.state[i, :m + 1, 0])) for i, m in
                                             enumerate(full.length)])
        (steps, _), record = rollout(policy, venv, seeds, recorder=Fanout(_Counting(), RecordRollouts()))
        _assert_same_rollouts(record, full)
        venv.close()


def test_rollout_takes_envs_of_one_horizon() -> None:
    """Envs made elsewhere go to rollout(), which refuses envs of different horizons (one record has
    one time axis)."""
    envs = [make_env("stabilise", "nominal"), make_env("stabilise", "noise")]
    with pytest.raises(ValueError, match="share dt and horizon"):
        rollout(BASELINES["lqr"](envs[0]), [envs[0], make_env("stabilise", horizon=1.0)], [0, 1])
    with pytest.raises(ValueError, match="one seed per env"):
        rollout(BASELINES["lqr"](envs[0]), envs, [0])
    with pytest.raises(TypeError, match="env must be a gymnasium VectorEnv"):
        rollout(BASELINES["lqr"](envs[0]), "stabilise", [0])


def test_rollout_runs_a_single_env_lockstep_envs_and_a_gym_vector_env_alike() -> None:
    """The one loop, fed the three shapes of env a user has: a single (wrapped) env, a list of
    envs, and gym.make_vec's native vector env, gives the numbers of the batched path."""
    import gymnasium as gym

    policy = BASELINES["asmc"](make_env("track"))
    seeds = [1000, 1001, 1002]
    expected = run_one(policy, "track", "nominal", 3, env_kwargs={"horizon": 2.0})
    venv = gym.make_vec("SmcCartPole-track-v0", num_envs=3, vectorization_mode="vector_entry_point", horizon=2.0)
    for env in (venv, [gym.make("SmcCartPole-track-v0", horizon=2.0) for _ in seeds]):
        got = rollout(policy, env, seeds, task="track", scenario="nominal")
        _assert_same_rollouts(expected, got)
    one = rollout(policy, gym.make("SmcCartPole-track-v0", horizon=2.0), [1001])
    _assert_same_rollouts(expected.select([1]), one)
    assert (one.task, one.scenario, one.policy) == ("custom", "custom", "ASMC")


def test_a_custom_scenario_labels_the_runs_and_the_tables() -> None:
    windy = Scenario("windy", {"disturbance": "noise", "param_noise": 0.1})
    runs = compare({"lin": STABILISING}, "stabilise", windy, n_episodes=2, env_kwargs={"horizon": 0.5})
    assert runs["lin"].scenario == "windy"
    # the settings are the scenario's: the same episodes as the same keywords under a built-in label
    same = run_one(STABILISING, "stabilise", "nominal", 2,
                   env_kwargs={"horizon": 0.5, "disturbance": "noise", "param_noise": 0.1})
    np.testing.assert_array_equal(runs["lin"].state, same.state)
    assert len({tuple(p) for p in runs["lin"].params}) == 2  # param_noise took effect
    rows = summarise(runs)
    assert rows[0]["scenario"] == "windy" and "| stabilise | windy | lin |" in summary_markdown(rows)
    with pytest.raises(ValueError, match="Scenario"):
        run_one(STABILISING, "stabilise", "windy", 1)
    with pytest.raises(TypeError, match="scenario must be"):
        run_one(STABILISING, "stabilise", {"disturbance": "noise"}, 1)


THESIS_AND_LQR = ("smc", "smc-sign", "asmc", "asmc-thesis", "pendulum-smc", "lqr")


def _policies_with_trained(task: str) -> dict:
    from smc_gym.checkpoints import pretrained

    # the thesis family and LQR: the assertions on which episodes end early are about them
    return {**{name: BASELINES[name] for name in THESIS_AND_LQR}, "ppo": pretrained(task, "ppo", 0),
            "sac": pretrained(task, "sac", 1)}


@pytest.mark.slow
@pytest.mark.parametrize("task, scenario", [("track", "noise"), ("square", "mismatch"), ("stabilise", "none")])
def test_compare_gives_each_policys_own_run(task: str, scenario: str) -> None:
    """All policies in one vector env: each record is that policy's run alone in lockstep single
    envs, bit for bit (diagnostics, adaptive gains, episodes that fail at different steps, a trained
    PPO and SAC among them, called on as many rows as alone)."""
    policies = _policies_with_trained(task)
    kwargs = dict(n_episodes=4, seed=1000, env_kwargs={"horizon": 6.0})
    together = compare(policies, task, scenario, **kwargs)
    assert list(together) == list(policies)
    ended_early = False
    for label, policy in policies.items():
        alone = lockstep(policy, task, scenario, label=label, **kwargs)
        assert together[label].policy == label and together[label].scenario == scenario
        _assert_same_rollouts(together[label], alone)
        ended_early |= bool(alone.terminated.any())
    assert ended_early == (task == "track")  # pendulum-smc's cart runs away on track
    without = compare({"asmc": BASELINES["asmc"], "lqr": BASELINES["lqr"]}, task, scenario,
                      record_diagnostics=False, **kwargs)
    assert without["asmc"].diagnostics == {}
    _assert_same_rollouts(without["lqr"], together["lqr"])
    alone = compare({"smc": BASELINES["smc"]}, task, scenario, **kwargs)  # one policy: one block
    _assert_same_rollouts(alone["smc"], together["smc"])
    assert together["lqr"].diagnostics == {} and together["lqr"].policy_state is None  # its own fields only
    with pytest.raises(ValueError, match="policies"):
        compare({}, task, scenario)


def _rows_round_alike(policy, n_rows: int, n_block: int) -> bool:
    """Whether ``policy`` gives each of ``n_rows`` observations the same bits in one call as in calls
    of ``n_block`` rows. A trained network's float32 matrix products need not: the BLAS kernel a row
    goes through can depend on the batch's size and the row's place in it (on x86 with MKL, rows in
    whole blocks of 4 round alike, a batch's remainder rows differently)."""
    obs = np.random.default_rng(0).normal(scale=0.3, size=(n_rows, 4)).astype(np.float32)
    whole = policy.predict(obs)[0]
    parts = np.concatenate([policy.predict(obs[k:k + n_block])[0] for k in range(0, n_rows, n_block)])
    return bool(np.array_equal(whole, parts))


def _assert_close_rollouts(a, b) -> None:
    """Two runs of a trained network whose actions round differently in the last float32 bits."""
    np.testing.assert_array_equal(a.length, b.length)
    for name in ("state", "action", "force", "reward"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-3, atol=1e-3, err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("task, n_episodes", [("track", 4), ("square", 3)])
def test_compare_scenarios_gives_each_scenarios_own_comparison(task: str, n_episodes: int) -> None:
    """Every scenario in one vector env (envs differing in disturbance and parameter noise, a policy
    called on all its scenarios' rows at once): each record is compare's of that scenario
    alone, bit for bit for the controllers, episodes that fail at different steps too. A trained
    network is bit for bit where it rounds a row alike in a batch of one scenario's rows and of all
    of them (4 episodes on x86: whole blocks of 4 rows, as the evaluation's 20), else to the last
    float32 bits of its actions (3 episodes)."""
    policies = _policies_with_trained(task)
    kwargs = dict(n_episodes=n_episodes, seed=1000, env_kwargs={"horizon": 6.0})
    scenarios = ["nominal", "none", "noise", "mismatch"]
    together = compare_scenarios(policies, task, scenarios, **kwargs)
    assert list(together) == scenarios
    exact = {label: label in BASELINES or _rows_round_alike(p, len(scenarios) * n_episodes, n_episodes)
             for label, p in policies.items()}
    ended_early = False
    for scenario in scenarios:
        alone = compare(policies, task, scenario, **kwargs)
        assert list(together[scenario]) == list(policies)
        for label in policies:
            r = together[scenario][label]
            assert (r.policy, r.task, r.scenario) == (label, task, scenario)
            (_assert_same_rollouts if exact[label] else _assert_close_rollouts)(r, alone[label])
            ended_early |= bool(r.terminated.any())
    assert ended_early == (task == "track")  # pendulum-smc's cart runs away on track
    # the scenarios' own settings took effect: no disturbance, and a true plant per episode under mismatch
    assert np.all(together["none"]["lqr"].disturbance[:, 0] == 0.0)
    assert len({tuple(p) for p in together["mismatch"]["lqr"].params}) == n_episodes


def test_compare_scenarios_refuses_what_one_vector_env_cannot_hold() -> None:
    lqr = {"lqr": BASELINES["lqr"]}
    with pytest.raises(ValueError, match="distinct names"):
        compare_scenarios(lqr, "stabilise", ["none", "none"], 1)
    with pytest.raises(ValueError, match="at least one scenario"):
        compare_scenarios(lqr, "stabilise", [], 1)
    with pytest.raises(TypeError, match="scenarios must be a sequence"):
        compare_scenarios(lqr, "stabilise", "none", 1)
    with pytest.raises(ValueError, match="share"):  # the horizon is every env's
        compare_scenarios(lqr, "stabilise", ["none", Scenario("short", {"horizon": 1.0})], 1)
    with pytest.raises(ValueError, match="policies"):
        compare_scenarios({}, "stabilise", ["none"], 1)
    with pytest.raises(ValueError, match="configs and seeds must be non-empty"):
        run_batch(lqr, [], [1000])


def _kept(task: str, policies, kept_episodes, diagnostics: bool):
    """run_batch keeping the metrics of every episode and the full record of ``kept_episodes``
    (scenario index -> episode indices) of every policy, as the evaluation's grid does."""
    from smc_gym.summaries import EpisodeSummaries

    scenarios = ["nominal", "none", "noise", "mismatch"]
    configs = [EnvConfig(**env_kwargs_of(task, s, horizon=6.0)) for s in scenarios]
    envs = [(g * len(configs) + c) * 3 + i for g in range(len(policies)) for c in sorted(kept_episodes)
            for i in kept_episodes[c]]
    summaries, kept = EpisodeSummaries(), RecordRollouts(task=task, diagnostics=diagnostics, envs=envs)
    batch = run_batch(policies, configs, episode_seeds(3, 1000), recorder=Fanout(summaries, kept))
    assert batch.result[1] is kept.result()
    return scenarios, batch, kept


@pytest.mark.slow
@pytest.mark.parametrize("task", ["track", "stabilise"])
def test_summaries_and_kept_episodes_give_the_full_records_numbers(task: str) -> None:
    """Only the metrics and a few full records, from the same loop: the metrics are episode_metrics
    of compare_scenarios' full records (the final adaptive gain included), the kept episodes are
    those records' episodes with their diagnostics."""
    policies = _policies_with_trained(task)
    kept_episodes = {0: [0], 3: [0, 1]}
    scenarios, batch, kept = _kept(task, policies, kept_episodes, diagnostics=True)
    full = compare_scenarios(policies, task, scenarios, 3, 1000, env_kwargs={"horizon": 6.0})
    episodes = batch.result[0]
    for c, scenario in enumerate(scenarios):
        for label in policies:
            envs = batch.envs(label, c)
            got = episodes.block(envs.start, envs.stop).metrics
            expected = episode_metrics(full[scenario][label])
            assert set(got) == set(expected)
            for name in expected:
                np.testing.assert_array_equal(got[name], expected[name], err_msg=f"{scenario} {label} {name}")
    envs = batch.envs("asmc", 0)
    assert np.all(np.isfinite(episodes.block(envs.start, envs.stop).metrics["final_K_hat"]))
    _, bare, bare_kept = _kept(task, policies, kept_episodes, diagnostics=False)
    for name, values in episodes.metrics.items():  # without diagnostics: the same metrics
        np.testing.assert_array_equal(bare.result[0].metrics[name], values)
    row = 0
    for label in batch.labels:
        for c, chosen in kept_episodes.items():
            part = kept.part(row, row + len(chosen))
            _assert_same_rollouts(part, full[scenarios[c]][label].select(chosen))
            without = bare_kept.part(row, row + len(chosen))
            assert without.diagnostics == {}
            part.diagnostics = {}
            _assert_same_rollouts(without, part)
            row += len(chosen)
    g, lqr = batch.labels.index("asmc"), batch.labels.index("lqr")  # three kept rows per policy
    assert "S1" in kept.part(g * 3, g * 3 + 3).diagnostics and kept.part(g * 3, g * 3 + 3).policy_state is not None
    assert kept.part(lqr * 3, lqr * 3 + 3).diagnostics == {} and kept.part(lqr * 3, lqr * 3 + 3).policy_state is None
    if task == "track":  # a kept episode that ended early (pendulum-smc's): NaN past its end, as recorded
        g = batch.labels.index("pendulum-smc")
        r = kept.part(g * 3 + 1, g * 3 + 3)
        assert r.seeds.tolist() == [1000, 1001] and r.terminated.tolist() == [False, True]
        assert np.isnan(r.action[1, r.length[1]:]).all() and np.isnan(r.state[1, r.length[1] + 1:]).all()
    with pytest.raises(ValueError, match="increasing"):
        RecordRollouts(envs=[3, 1])
    with pytest.raises(ValueError, match="env indices 0..11"):
        run_batch({"lqr": BASELINES["lqr"]}, [EnvConfig(task=task, horizon=1.0)] * 4, [1000, 1001, 1002],
                  recorder=RecordRollouts(envs=[12]))


def test_a_block_of_a_record_is_a_view_of_its_episodes() -> None:
    r = run_one(BASELINES["asmc"], "stabilise", "nominal", 4, env_kwargs={"horizon": 0.5})
    part = r.block(1, 3)
    _assert_same_rollouts(part, r.select([1, 2]))
    part.action[0, 0] = 7.0  # a view: the write shows in the record
    assert r.action[1, 0] == 7.0
    with pytest.raises(ValueError, match="0 <= start <= stop <= 4"):
        r.block(2, 5)


def test_a_class_passed_for_a_policy_says_to_pass_its_factory_or_an_instance() -> None:
    from smc_gym.controllers import LQR
    from smc_gym.report import run_grid

    fix = r"is the class LQR, not a policy: pass LQR.from_env \(a factory"
    with pytest.raises(TypeError, match=r"policies\['lqr'\] " + fix):
        compare({"lqr": LQR}, "track", n_episodes=1)
    with pytest.raises(TypeError, match=r"policies\['lqr'\] " + fix):
        compare_scenarios({"lqr": LQR}, "track", ["none"], n_episodes=1)
    with pytest.raises(TypeError, match="policy " + fix):
        rollout(LQR, make_env("track"), [0])
    with pytest.raises(TypeError, match=r"policies\['track'\]\['lqr'\] " + fix):
        run_grid({"track": {"lqr": LQR}}, ["none"], 1)
    # What the message says to pass runs.
    assert compare({"lqr": LQR.from_env}, "track", "none", 1, env_kwargs={"horizon": 0.05})["lqr"].policy == "lqr"


def test_an_unknown_env_keyword_of_a_comparison_names_the_nearest() -> None:
    with pytest.raises(TypeError, match=r"env_kwargs got an unexpected keyword argument 'horizn' "
                                        r"\(did you mean 'horizon'\?\)"):
        compare({"smc": BASELINES["smc"]}, "track", "none", 1, env_kwargs={"horizn": 1.0})
