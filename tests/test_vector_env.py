"""The native vector env against the single env it batches.

The reference is always the single env (``gym.make``), alone or in
Gymnasium's ``SyncVectorEnv``: the vector env must give the same numbers, bit
for bit (``np.array_equal``), for every task, disturbance and parameter noise.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import smc_gym
from smc_gym.disturbances import BoundedNoise, FunctionDisturbance, NoDisturbance, Sine
from smc_gym.episode_draws import DRAWS_AHEAD
from smc_gym.references import Square
from smc_gym.tasks import DIVERGED, FAILURE_NAMES, TASKS
from smc_gym.vector_env import CartPoleVectorEnv

IDS = smc_gym.ENV_IDS
STEP_KEYS = ("time", "state", "disturbance", "force")


def _sync(env_id: str, n: int, **kwargs) -> SyncVectorEnv:
    return SyncVectorEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)])


def _assert_same_infos(ours: dict, theirs: dict) -> None:
    for key in STEP_KEYS:
        assert np.array_equal(ours[key], theirs[key]), key
        assert np.array_equal(ours["_" + key], theirs["_" + key]), key
    assert np.array_equal(ours["reference"], theirs["reference"])
    assert ours["failure"].dtype == theirs["failure"].dtype == np.int64
    assert list(ours["failure"]) == list(theirs["failure"])


def _run_against_sync(env_id: str, n: int, steps: int, seed: int, **kwargs) -> dict[str, int]:
    """Step the vector env and SyncVectorEnv with the same random actions
    (beyond the box, so clipping is exercised) and compare everything."""
    ours = gym.make_vec(env_id, num_envs=n, **kwargs)
    theirs = _sync(env_id, n, **kwargs)
    obs, info = ours.reset(seed=seed)
    obs_ref, info_ref = theirs.reset(seed=seed)
    assert np.array_equal(obs, obs_ref)
    _assert_same_infos(info, info_ref)
    rng = np.random.default_rng(seed)
    counts = {"terminated": 0, "truncated": 0}
    for _ in range(steps):
        action = rng.uniform(-1.3, 1.3, (n, 1)).astype(np.float32)
        result, expected = ours.step(action), theirs.step(action)
        for got, want in zip(result[:4], expected[:4]):
            assert got.shape == want.shape
            assert np.array_equal(got, want)
        _assert_same_infos(result[4], expected[4])
        counts["terminated"] += int(result[2].sum())
        counts["truncated"] += int(result[3].sum())
    return counts


# ------------------------------------------------------------- registration


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_gives_the_native_vector_env(env_id: str) -> None:
    for mode in (None, "vector_entry_point"):
        env = gym.make_vec(env_id, num_envs=3, vectorization_mode=mode, param_noise=0.1)
        assert isinstance(env.unwrapped, CartPoleVectorEnv)
        assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        assert env.num_envs == 3
        assert env.unwrapped.task is TASKS[env_id.split("-")[1]]
        assert env.unwrapped.param_noise == 0.1
        assert env.action_space.shape == (3, 1) and env.observation_space.shape == (3, 4)
        assert env.single_action_space == gym.make(env_id).action_space
        assert env.single_observation_space == gym.make(env_id).observation_space


# -------------------------------------------------------------- equivalence


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("disturbance", ["noise", "sine"])
def test_same_transitions_as_sync_vector_env_of_single_envs(env_id: str, disturbance: str) -> None:
    # A 1 s horizon makes episodes end both ways (falls and truncations)
    # within the run, so the autoreset draws (initial state, plant, noise
    # realisation) of several episodes per env are compared too.
    counts = _run_against_sync(env_id, 4, 450, seed=11, disturbance=disturbance, param_noise=0.3, horizon=1.0)
    assert counts["terminated"] > 0 and counts["truncated"] > 0


@pytest.mark.parametrize("env_id", IDS)
def test_one_env_reproduces_the_single_env(env_id: str) -> None:
    """num_envs=1 against a bare single env, autoreset written out by hand."""
    kwargs = dict(disturbance="noise", param_noise=0.25, horizon=0.6)
    vec = gym.make_vec(env_id, num_envs=1, **kwargs)
    single = gym.make(env_id, **kwargs)
    obs, info = vec.reset(seed=5)
    obs_ref, info_ref = single.reset(seed=5)
    assert obs.shape == (1, 4) and obs.dtype == np.float32
    assert np.array_equal(obs[0], obs_ref)
    assert np.array_equal(info["state"][0], info_ref["state"])
    rng = np.random.default_rng(0)
    done = False
    episodes = 1
    for _ in range(400):
        action = rng.uniform(-1, 1, (1, 1)).astype(np.float32)
        obs, reward, terminated, truncated, info = vec.step(action)
        if done:  # NEXT_STEP: this step is the reset
            obs_ref, info_ref = single.reset()
            reward_ref, terminated_ref, truncated_ref = 0.0, False, False
            episodes += 1
        else:
            obs_ref, reward_ref, terminated_ref, truncated_ref, info_ref = single.step(action[0])
        assert np.array_equal(obs[0], obs_ref)
        assert reward[0] == reward_ref and terminated[0] == terminated_ref and truncated[0] == truncated_ref
        assert info["time"][0] == info_ref["time"] and info["force"][0] == info_ref["force"]
        assert info["disturbance"][0] == info_ref["disturbance"]
        assert np.array_equal(info["state"][0], info_ref["state"])
        assert np.array_equal(info["reference"][0], info_ref["reference"])
        assert info["failure"][0] == info_ref["failure"]
        done = bool(terminated[0] or truncated[0])
    assert episodes >= 5


@pytest.mark.parametrize("buffer", [None, 16])
@pytest.mark.parametrize("param_noise", [0.0, 0.2])
def test_draws_ahead_run_out_and_refill_identically(buffer: int | None, param_noise: float,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # More episodes per env than are drawn ahead: the next block of draws must
    # continue the streams exactly where one-draw-per-reset would be (also with
    # a small buffer, as for very many envs: 2 episodes ahead here). Without
    # parameter noise the kernel starts the new episodes by itself; with it,
    # Python draws each new episode's plant first.
    if buffer is not None:
        monkeypatch.setattr("smc_gym.episode_draws.DRAWS_BUFFER", buffer)
        assert CartPoleVectorEnv(2).draws.ahead == 2
    counts = _run_against_sync("SmcCartPole-stabilise-v0", 2, (DRAWS_AHEAD + 8) * 4, seed=2,
                               param_noise=param_noise, horizon=0.03)
    assert counts["truncated"] >= 2 * (DRAWS_AHEAD + 4)


def test_restarts_clear_the_forces_in_flight() -> None:
    # The kernel starts new episodes by itself here (no parameter noise, a
    # tabulated sine): with a delay, a restarted env must begin with an empty
    # delay line, as a single env's reset does.
    counts = _run_against_sync("SmcCartPole-track-v0", 3, 300, seed=4, action_delay=3, actuator_limit=30.0,
                               horizon=0.4)
    assert counts["truncated"] + counts["terminated"] >= 6


def test_square_wave_jump_and_ramp_reference() -> None:
    # A square wave that jumps within the run (the task's own jumps at 20 s
    # and 40 s are reached only by a controller) and the track task's ramp.
    _run_against_sync("SmcCartPole-square-v0", 3, 120, seed=1, reference=Square(t_on=0.3, t_off=0.6))
    _run_against_sync("SmcCartPole-track-v0", 3, 120, seed=1, reference="ramp", disturbance="none")


def test_user_callables_take_the_generic_batch_path() -> None:
    # A reference without .batch and a plain callable disturbance: per-env loops.
    def reference(t: float) -> tuple[float, float, float]:
        return 0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)

    def disturbance(t: float) -> float:
        return 0.3 * math.cos(3.0 * t)

    _run_against_sync("SmcCartPole-track-v0", 2, 150, seed=4, reference=reference, disturbance=disturbance,
                      param_noise=0.1, substeps=3, model="thesis")


@pytest.mark.parametrize("disturbance", [NoDisturbance(), Sine(0.3, 2.0, 0.5), BoundedNoise(0.4, 8.0, 5),
                                         FunctionDisturbance(lambda t: 0.2 * math.sin(t * t), 0.2)])
def test_batch_realisation_equals_the_scalar_realisation(disturbance) -> None:
    n = 5
    batch = disturbance.batch(n)
    seeds = np.random.SeedSequence(3).spawn(n)
    scalar = [disturbance.realise(np.random.default_rng(s)) for s in seeds]
    for i, s in enumerate(seeds):
        batch.redraw(i, np.random.default_rng(s))
    times = np.random.default_rng(0).uniform(0, 60, (50, n))
    for t in times:
        values = batch(t)
        assert values.shape == (n,) and values.dtype == np.float64
        assert np.array_equal(values, [f(ti) for f, ti in zip(scalar, t.tolist())])
        assert np.all(np.abs(values) <= disturbance.bound)
    if isinstance(disturbance, BoundedNoise):  # each env its own realisation
        assert len({float(v) for v in batch(np.full(n, 1.234))}) == n


# ---------------------------------------------------------------- autoreset


def test_next_step_autoreset_ignores_the_action_and_restarts_the_episode() -> None:
    env = CartPoleVectorEnv(3, task="stabilise", horizon=0.05, disturbance="noise")
    env.reset(seed=0)
    for _ in range(4):
        _, _, terminated, truncated, _ = env.step(np.zeros((3, 1), np.float32))
        assert not truncated.any() and not terminated.any()
    _, _, terminated, truncated, info = env.step(np.zeros((3, 1), np.float32))
    assert truncated.all() and not terminated.any()  # 5 steps = 0.05 s
    ended_state = info["state"].copy()
    # The next step resets whatever the action: compare two different actions.
    twin = CartPoleVectorEnv(3, task="stabilise", horizon=0.05, disturbance="noise")
    twin.reset(seed=0)
    for _ in range(5):
        twin.step(np.zeros((3, 1), np.float32))
    obs, reward, terminated, truncated, info = env.step(np.ones((3, 1), np.float32))
    obs2, *_ = twin.step(-np.ones((3, 1), np.float32))
    assert np.array_equal(obs, obs2)
    assert np.array_equal(reward, np.zeros(3)) and not terminated.any() and not truncated.any()
    assert np.array_equal(info["time"], np.zeros(3)) and np.array_equal(info["force"], np.zeros(3))
    assert not np.array_equal(info["state"], ended_state)
    # ... and the reset is the single env's second episode of that seed.
    single = gym.make("SmcCartPole-stabilise-v0", horizon=0.05, disturbance="noise")
    single.reset(seed=1)
    obs_ref, info_ref = single.reset()
    assert np.array_equal(obs[1], obs_ref) and info["disturbance"][1] == info_ref["disturbance"]
    # The step after the reset is an ordinary step again.
    _, reward, *_ = env.step(np.zeros((3, 1), np.float32))
    assert np.all(reward > 0)


def _slow_ramp(t: float) -> tuple[float, float, float]:
    return 0.5 * t, 0.5, 0.0


@pytest.mark.parametrize("kwargs", [
    dict(task="track", horizon=0.3, disturbance="noise", param_noise=0.2),
    dict(task="square", horizon=0.3, obs_noise=0.7, action_delay=2, actuator_limit=12.0, param_noise=0.3),
    # A user's reference over a horizon too long to tabulate: evaluated at each restart.
    dict(task="track", horizon=3000.0, reference=_slow_ramp, disturbance="sine"),
], ids=["noise", "sensors", "untabulated-reference"])
def test_same_step_autoreset_matches_sync_vector_env_same_step(kwargs: dict) -> None:
    ours = CartPoleVectorEnv(3, autoreset_mode="SameStep", **kwargs)
    theirs = SyncVectorEnv([lambda: gym.make("SmcCartPole-track-v0", **kwargs) for _ in range(3)],
                           autoreset_mode=AutoresetMode.SAME_STEP)
    ours.reset(seed=9)
    theirs.reset(seed=9)
    rng = np.random.default_rng(3)
    finals = 0
    for _ in range(200):
        action = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
        result, expected = ours.step(action), theirs.step(action)
        for got, want in zip(result[:4], expected[:4]):
            assert np.array_equal(got, want)
        _assert_same_infos(result[4], expected[4])
        if "final_obs" in expected[4]:
            finals += 1
            mask = expected[4]["_final_obs"]
            assert np.array_equal(result[4]["_final_obs"], mask)
            assert np.array_equal(result[4]["_final_info"], mask)
            for i in np.flatnonzero(mask):
                assert np.array_equal(result[4]["final_obs"][i], expected[4]["final_obs"][i])
            # The ended envs' final infos only, the others zero and masked out, as SyncVectorEnv's.
            _assert_same_infos(result[4]["final_info"], expected[4]["final_info"])
            assert np.array_equal(result[4]["final_info"]["_reference"], mask)
        else:
            assert "final_obs" not in result[4]
    assert finals > 5


def test_reset_after_same_step_autoresets() -> None:
    env = CartPoleVectorEnv(2, horizon=0.02, autoreset_mode="SameStep")
    env.reset(seed=0)
    for _ in range(3):  # the episodes end at step 2 and restart at once
        env.step(np.zeros((2, 1), np.float32))
    obs, info = env.reset(seed=0)
    assert np.array_equal(obs, CartPoleVectorEnv(2, horizon=0.02).reset(seed=0)[0])
    assert info["time"].tolist() == [0.0, 0.0]


def test_disabled_autoreset_needs_a_masked_reset() -> None:
    env = CartPoleVectorEnv(2, horizon=0.02, autoreset_mode="Disabled")
    env.reset(seed=0)
    env.step(np.zeros((2, 1), np.float32))
    _, _, _, truncated, _ = env.step(np.zeros((2, 1), np.float32))
    assert truncated.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        env.step(np.zeros((2, 1), np.float32))
    env.reset(options={"reset_mask": np.array([True, True])})
    env.step(np.zeros((2, 1), np.float32))


# ------------------------------------------------------------------ seeding


def test_per_env_seeds_streams_and_partial_resets() -> None:
    kwargs = dict(disturbance="noise", param_noise=0.3)
    env = CartPoleVectorEnv(4, **kwargs)
    obs, _ = env.reset(seed=100)
    singles = [smc_gym.CartPoleEnv(**kwargs) for _ in range(4)]
    for i, single in enumerate(singles):
        single_obs, _ = single.reset(seed=100 + i)
        assert np.array_equal(obs[i], single_obs)
        assert env.params[i] == single.params
    assert len({p.m_p for p in env.params}) == 4  # every env its own plant
    # A list of seeds: env i exactly as a single env with seed[i].
    obs, _ = env.reset(seed=[7, 7, 3, 100])
    assert np.array_equal(obs[0], obs[1]) and np.array_equal(obs[3], singles[0].reset(seed=100)[0])
    # seed=None continues each env's streams (the single env's seedless reset).
    singles[2].reset(seed=3)
    obs, _ = env.reset()
    assert np.array_equal(obs[2], singles[2].reset()[0])
    # A masked reset touches only the masked envs, and only they report infos.
    before = env.state.copy()
    mask = np.array([False, True, False, False])
    obs, info = env.reset(seed=[None, 42, None, None], options={"reset_mask": mask})
    assert np.array_equal(env.state[~mask], before[~mask])
    assert np.array_equal(obs[1], smc_gym.CartPoleEnv(**kwargs).reset(seed=42)[0])
    assert info["_time"].tolist() == mask.tolist() and info["_state"].tolist() == mask.tolist()
    single_info = smc_gym.CartPoleEnv(**kwargs).reset(seed=42)[1]
    for key in ("time", "state", "reference", "disturbance", "force", "failure"):
        assert np.array_equal(info[key][1], single_info[key]), key
        assert not np.any(info[key][~mask]), key  # the envs not reset report nothing


def test_reset_options_state_and_errors() -> None:
    env = CartPoleVectorEnv(2)
    obs, info = env.reset(seed=0, options={"state": [0.1, 0.0, -0.5, 0.2]})
    assert np.array_equal(info["state"], np.tile([0.1, 0.0, -0.5, 0.2], (2, 1)))
    states = np.array([[0.1, 0.0, 0.0, 0.0], [-0.2, 0.1, 1.0, 0.0]])
    env.reset(options={"state": states})
    assert np.array_equal(env.state, states)
    with pytest.raises(ValueError, match="options has unknown keys"):
        env.reset(options={"bogus": 1})
    with pytest.raises(ValueError, match=r'options\["state"\]'):
        env.reset(options={"state": [0.0, np.nan, 0.0, 0.0]})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.array([1, 0])})
    with pytest.raises(ValueError, match="seed must be"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="seed must be"):
        env.reset(seed=1.5)


# --------------------------------------------------------------- validation


def test_bad_arguments_and_actions_raise_value_errors() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        CartPoleVectorEnv(0)
    with pytest.raises(ValueError, match="render_mode"):
        CartPoleVectorEnv(2, render_mode="human")
    with pytest.raises(ValueError, match="autoreset_mode"):
        CartPoleVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="param_noise"):  # the single env's own check
        CartPoleVectorEnv(2, param_noise=1.5)
    env = CartPoleVectorEnv(3)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((3, 1), np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 1\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="env 1"):
        env.step(np.array([[0.0], [np.nan], [0.0]], np.float32))
    with pytest.raises(ValueError, match="finite number array"):
        env.step([["a"], ["b"], ["c"]])
    # Out-of-box actions are clipped like the single env's.
    _, _, _, _, info = env.step(np.array([[5.0], [-5.0], [0.5]]))
    assert info["force"].tolist() == [50.0, -50.0, 25.0]


def test_divergence_terminates_without_numpy_warnings() -> None:
    env = CartPoleVectorEnv(2)
    env.reset(seed=0, options={"state": np.array([[0.0, 0.0, 0.0, 0.0], [0.1, 1e160, 0.0, 0.0]])})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, reward, terminated, _, info = env.step(np.zeros((2, 1), np.float32))
        assert terminated.tolist() == [False, True] and reward[1] == 0.0
        assert [FAILURE_NAMES[code] for code in info["failure"].tolist()] == [None, DIVERGED]
        obs, reward, terminated, _, info = env.step(np.zeros((2, 1), np.float32))  # reset, finite again
    assert np.all(np.isfinite(obs)) and not terminated.any() and info["time"][1] == 0.0


def test_observations_and_render() -> None:
    env = CartPoleVectorEnv(2, task="track", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (2, 4)
    assert env.observation_space.contains(obs)
    frames = env.render()
    assert len(frames) == 2 and all(f.shape == (400, 600, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[1])  # two different initial states


def test_gymnasium_vector_wrappers_see_the_same_episodes() -> None:
    from gymnasium.wrappers.vector import ClipAction, RecordEpisodeStatistics

    kwargs = dict(horizon=0.5, disturbance="noise", param_noise=0.1)
    ours = RecordEpisodeStatistics(ClipAction(gym.make_vec("SmcCartPole-track-v0", 3, **kwargs)))
    theirs = RecordEpisodeStatistics(ClipAction(_sync("SmcCartPole-track-v0", 3, **kwargs)))
    ours.reset(seed=0)
    theirs.reset(seed=0)
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(250):
        action = rng.uniform(-2, 2, (3, 1)).astype(np.float32)
        info, info_ref = ours.step(action)[4], theirs.step(action)[4]
        assert ("episode" in info) == ("episode" in info_ref)
        if "episode" in info_ref:
            episodes += int(info_ref["_episode"].sum())
            assert np.array_equal(info["_episode"], info_ref["_episode"])
            for key in ("r", "l"):
                assert np.array_equal(info["episode"][key], info_ref["episode"][key])
    assert episodes >= 6


def test_returned_arrays_are_never_written_later() -> None:
    env = CartPoleVectorEnv(3)
    obs0, _ = env.reset(seed=0)
    obs1, reward, terminated, truncated, info = env.step(np.zeros((3, 1), np.float32))
    kept = [a.copy() for a in (obs0, obs1, reward, info["state"], info["time"])]
    env.reset(seed=5, options={"reset_mask": np.array([True, False, True])})
    env.step(np.ones((3, 1), np.float32))
    for before, now in zip(kept, (obs0, obs1, reward, info["state"], info["time"])):
        assert np.array_equal(before, now)


def test_like_copies_a_single_envs_configuration() -> None:
    single = gym.make("SmcCartPole-square-v0", disturbance="noise", param_noise=0.2, dt=0.02, horizon=3.0,
                      initial_state_low=[-0.1, 0, 0, 0], initial_state_high=[0.1, 0, 0, 0], model="thesis")
    vec = CartPoleVectorEnv.like(single, 2, autoreset_mode="SameStep")
    for name in ("task", "reference", "disturbance", "dt", "substeps", "max_force", "model", "nominal_params",
                 "param_noise", "initial_state_low", "initial_state_high", "horizon", "max_steps"):
        assert getattr(vec, name) == getattr(single.unwrapped, name), name
    assert vec.autoreset_mode is AutoresetMode.SAME_STEP
    obs, _ = vec.reset(seed=4)
    assert np.array_equal(obs[0], single.reset(seed=4)[0])
    with pytest.raises(TypeError, match="CartPoleEnv"):
        CartPoleVectorEnv.like(gym.make("CartPole-v1"), 2)


@pytest.mark.parametrize("param_noise", [0.0, 0.3])
def test_a_bad_action_leaves_every_env_as_it_was(param_noise: float) -> None:
    # Also at a step that restarts envs (with parameter noise Python prepares
    # their new episodes, then the kernel starts them): after the refused step,
    # the env goes on exactly as one that never saw it. A restarting env's own
    # action is not read (as SyncVectorEnv's NEXT_STEP ignores it): a NaN there passes.
    kwargs = dict(param_noise=param_noise, disturbance="noise", horizon=0.2)
    ours = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=4, **kwargs)
    twin = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=4, **kwargs)
    zeros, first = np.zeros((4, 1)), np.array([True, False, False, False])
    for env in (ours, twin):  # env 0 a step behind the others: its episodes end a step later
        env.reset(seed=3)
        env.step(zeros)
        env.reset(options={"reset_mask": first})
    rng = np.random.default_rng(0)
    refused = ignored = 0
    ended = np.zeros(4, dtype=bool)
    for _ in range(120):
        action = rng.uniform(-1, 1, (4, 1))
        mine = action
        if ended.any():  # envs restart at this step: try a NaN in one that does not first
            going = int(np.flatnonzero(~ended)[0])
            bad = action.copy()
            bad[going, 0] = np.nan
            with pytest.raises(ValueError, match=f"actions must be finite, got nan for env {going}"):
                ours.step(bad)
            refused += 1
            mine = action.copy()
            mine[ended, 0] = np.nan
            ignored += 1
        a, b = ours.step(mine), twin.step(action)
        for x, y in zip(a[:4], b[:4]):
            assert np.array_equal(x, y)
        assert np.array_equal(a[4]["state"], b[4]["state"])
        ended = a[2] | a[3]
    assert refused >= 3 and ignored >= 3


# ------------------------------------------------------------------ hold / release


def _failing_envs(n: int) -> CartPoleVectorEnv:
    # Stabilise with a strong disturbance and no control: every pole falls within a second or two.
    return CartPoleVectorEnv(n, task="stabilise", disturbance=Sine(amplitude=8.0))


@pytest.mark.slow
def test_held_envs_stay_put_quietly_and_the_others_do_not_change():
    n, held = 6, np.array([1, 4])
    free, ours = _failing_envs(n), _failing_envs(n)
    free.reset(seed=7)
    ours.reset(seed=7)
    actions = np.random.default_rng(0).uniform(-1, 1, (60, n, 1)).astype(np.float32)
    for k in range(60):
        if k == 10:
            ours.hold(held)
            frozen_state, frozen_time = ours.state[held].copy(), ours.time[held].copy()
        a = actions[k].copy()
        if k >= 10:
            a[held] = np.nan  # a held env's action is not read
        o1, r1, t1, u1, i1 = free.step(actions[k])
        o2, r2, t2, u2, i2 = ours.step(a)
        going = np.setdiff1d(np.arange(n), held) if k >= 10 else np.arange(n)
        for x, y in ((o1, o2), (r1, r2), (t1, t2), (u1, u2), (i1["state"], i2["state"]), (i1["time"], i2["time"])):
            assert np.array_equal(x[going], y[going])
        if k >= 10:
            assert np.array_equal(ours.state[held], frozen_state) and np.array_equal(ours.time[held], frozen_time)
            assert not o2[held].any() and not r2[held].any() and not t2[held].any() and not u2[held].any()
    assert t1.any() or free.time.min() < free.time.max()  # episodes ended and restarted meanwhile


def test_release_restores_a_pending_autoreset_and_reset_clears_the_hold():
    env = _failing_envs(2)
    env.reset(seed=3)
    zero = np.zeros((2, 1), np.float32)
    while True:
        _, _, terminated, _, _ = env.step(zero)
        if terminated[0]:
            break
    env.hold([0])  # ended: its autoreset waits while it is held
    for _ in range(3):
        _, _, _, _, info = env.step(zero)
        assert info["time"][0] > 0  # not restarted
    env.release([0])
    _, _, _, _, info = env.step(zero)
    assert info["time"][0] == 0.0  # the step after release starts its next episode
    env.hold(np.array([0, 1]))
    env.reset(seed=3)
    _, _, _, _, info = env.step(zero)
    assert np.allclose(info["time"], env.dt)  # both step again after the reset
    for bad in ([2], [-1], [[0]], [0.5]):
        with pytest.raises(ValueError, match="envs"):
            env.hold(bad)


@pytest.mark.slow
def test_a_rollout_leaves_no_env_held():
    from smc_gym.controllers import BASELINES
    from smc_gym.evaluation import rollout

    env = CartPoleVectorEnv(3, task="stabilise", disturbance=Sine(amplitude=48.0))  # past what LQR holds
    r = rollout(BASELINES["lqr"](smc_gym.CartPoleEnv(task="stabilise")), env, [1, 2, 3])
    assert r.terminated.any()
    _, _, _, _, info = env.step(np.zeros((3, 1), np.float32))
    assert np.all(info["time"] == 0.0)  # every ended episode autoresets at the next step, as without holding
