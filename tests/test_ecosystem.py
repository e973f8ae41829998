"""The env in the RL ecosystem's own tools: torchrl, Gymnasium's time limits
and wrappers, copy and pickle, the parameter API (RRLS style, SB3's
``env_method``, Gymnasium's vector ``call``/``set_attr``), and the checks of
bad input that those tools run into (a step too long for RK4, a user's
callable returning NaN)."""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import smc_gym
from smc_gym import BoundedNoise, CartPoleParams, Sine
from smc_gym.config import RK4_IMAGINARY_AXIS_LIMIT, swing_frequency
from smc_gym.dynamics import Plant, rk4_step
from smc_gym.vector_env import CartPoleVectorEnv

IDS = smc_gym.ENV_IDS
# Each id's steps at the default dt = 0.01 s: its horizon / dt (20 s, 30 s, 60 s for the three thesis tasks).
STEPS = {smc_gym.env_id(name): round(task.horizon / 0.01) for name, task in smc_gym.TASKS.items()}
INFO_KEYS = {"time", "state", "reference", "disturbance", "force", "failure"}
REPO = Path(__file__).resolve().parents[1]


def user_disturbance(t: float) -> float:
    """A picklable user callable (a module-level function)."""
    return 0.3 * math.cos(2.0 * t)


def nan_after(t: float) -> float:
    return math.nan if t >= 0.37 else 0.1


def ref_nan_after(t: float) -> tuple[float, float, float]:
    return (math.nan if t >= 0.05 else 0.0), 0.0, 0.0


DISTURBANCES = ["none", "sine", "noise", Sine(0.3, 2.0, 0.5), BoundedNoise(0.25, 3.0, 5), user_disturbance]
# Every keyword of EnvConfig changed from its default (render_mode apart: a window is not copied).
ALL_KEYWORDS = dict(reference="square", dt=0.02, substeps=2, max_force=40.0, model="thesis",
                    params=CartPoleParams(m_p=0.12, m_c=0.9, L=0.45), param_noise=0.1,
                    initial_state_low=[-0.3, -0.1, -0.5, -0.1], initial_state_high=[0.3, 0.1, 0.5, 0.1], horizon=8.0,
                    obs_noise=0.5, action_delay=2, actuator_limit=30.0)


# ------------------------------------------------------------------- infos


def _assert_typed(info: dict, batch: int | None) -> None:
    """Every value numeric, of a fixed shape: what a vector client can type."""
    assert INFO_KEYS <= set(info)
    shape = () if batch is None else (batch,)
    for key in INFO_KEYS:
        value = np.asarray(info[key])
        assert value.dtype.kind in "fi", (key, value.dtype)
        expected = shape + ((4,) if key == "state" else (2,) if key == "reference" else ())
        assert value.shape == expected, (key, value.shape)
    assert np.asarray(info["failure"]).dtype.kind == "i"


@pytest.mark.slow
def test_infos_are_numeric_and_present_at_reset_and_every_step() -> None:
    env = gym.make("SmcCartPole-stabilise-v0")
    vec = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=3)
    _, info = env.reset(seed=0)
    _assert_typed(info, None)
    _, vinfo = vec.reset(seed=0)
    _assert_typed(vinfo, 3)
    codes = set()
    for _ in range(300):
        *_, terminated, truncated, info = env.step(np.array([1.0], np.float32))
        _assert_typed(info, None)
        *_, vinfo = vec.step(np.ones((3, 1)))
        _assert_typed(vinfo, 3)
        codes.update(vinfo["failure"].tolist())
        if terminated or truncated:
            codes.add(info["failure"])
            _, info = env.reset()
    assert smc_gym.FAILURE_NAMES == (None, "fallen", "lost", "diverged")
    assert 1 in codes  # full force topples the pole: "fallen" was reported as 1


def test_sb3_infos_are_the_single_envs() -> None:
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    venv = SmcSB3VecEnv("SmcCartPole-stabilise-v0", 2, seed=0)
    venv.reset()
    for info in venv.reset_infos:
        _assert_typed(info, None)
    for _ in range(200):
        *_, infos = venv.step(np.ones((2, 1)))
        for info in infos:
            _assert_typed(info, None)
            assert type(info["failure"]) is np.int64


@pytest.mark.slow
def test_the_harness_records_failure_names() -> None:
    from smc_gym.evaluation import rollout

    class FullForce:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.ones((len(obs), 1), np.float32), None

    r = rollout(FullForce(), gym.make_vec("SmcCartPole-stabilise-v0", num_envs=2), [0, 1])
    assert r.failure.tolist() == ["fallen", "fallen"] and r.terminated.all()


@pytest.mark.slow
def test_torchrl_single_env_passes_check_env_specs_for_every_id() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.libs.gym import default_info_dict_reader
    from torchrl.envs.utils import check_env_specs

    for env_id in IDS:
        env = GymEnv(env_id)
        check_env_specs(env)
        assert env.rollout(50).batch_size[0] > 0
        # torchrl's info reader, which types each info value by its dtype and shape.
        env.set_info_dict_reader(default_info_dict_reader())
        check_env_specs(env)
        rollout = env.rollout(50)
        assert rollout.batch_size[0] > 0 and rollout["next", "reference"].shape[-1] == 2
        failure = rollout["next", "failure"]
        assert not failure.is_floating_point() and not failure[:-1].any()  # 0 until the step that ends it
        env.close()


@pytest.mark.slow
def test_torchrl_wraps_the_native_vector_env_for_every_id() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    for env_id in IDS:
        # torchrl takes vector envs that reset within the step (SAME_STEP) or never.
        env = GymWrapper(gym.make_vec(env_id, num_envs=8, autoreset_mode="SameStep"))
        check_env_specs(env)
        rollout = env.rollout(50)
        assert rollout.batch_size[0] == 8 and rollout["next", "reference"].shape == (*rollout.batch_size, 2)
        assert not rollout["next", "failure"].is_floating_point()
        env.close()


# torchrl's GymEnv(id, num_envs=n) runs n gym.make(id) in an AsyncVectorEnv.
# Under torchrl's default "spawn" a child finds the ids because it re-imports
# the main script, which imports smc_gym as a user's script does; that costs
# each child a fresh interpreter and its own load of the compiled step (about
# a minute for 3 x 8 children on a 2-core machine), so the test forks them
# from a script of its own that has loaded it.
TORCHRL_VECTOR_SCRIPT = textwrap.dedent("""
    import multiprocessing
    import sys

    import smc_gym

    if __name__ == "__main__":
        multiprocessing.set_start_method(sys.argv[1])
        import numpy as np
        from torchrl.envs import GymEnv
        from torchrl.envs.utils import check_env_specs

        warm = smc_gym.CartPoleEnv()  # the forked children inherit the loaded compiled step
        warm.reset(seed=0)
        warm.step(np.zeros(1, np.float32))

        for env_id in sys.argv[2:]:
            env = GymEnv(env_id, num_envs=8)
            check_env_specs(env)
            rollout = env.rollout(50)
            assert rollout.batch_size[0] == 8 and rollout.batch_size[1] > 0, rollout.batch_size
            failure = rollout["next", "failure"]
            assert failure.shape[:2] == rollout.batch_size and not failure.is_floating_point()
            env.close()
        print("ok")
""")


@pytest.mark.slow
def test_torchrl_vector_env_passes_check_env_specs_for_every_id(tmp_path: Path) -> None:
    pytest.importorskip("torchrl")
    script = tmp_path / "torchrl_vector.py"
    script.write_text(TORCHRL_VECTOR_SCRIPT)
    result = subprocess.run([sys.executable, str(script), "fork", *IDS], capture_output=True, text=True, timeout=600,
                            env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0 and result.stdout.strip().endswith("ok"), result.stderr[-3000:]


# ------------------------------------------------------------ copy, pickle


def _continue_identically(original, copies, action_fn, steps: int = 30) -> None:
    for k in range(steps):
        action = action_fn(k)
        expected = original.step(action)
        for other in copies:
            got = other.step(action)
            assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])
            assert np.array_equal(got[2], expected[2]) and np.array_equal(got[3], expected[3])
            assert np.array_equal(np.asarray(got[4]["state"]), np.asarray(expected[4]["state"]))


def _copies(env):
    return [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]


@pytest.mark.slow
@pytest.mark.parametrize("disturbance", DISTURBANCES, ids=lambda d: getattr(d, "__name__", repr(d)))
@pytest.mark.parametrize("keywords", [{}, ALL_KEYWORDS], ids=["defaults", "all-keywords"])
def test_a_running_single_env_copies_and_continues_bit_identically(disturbance, keywords) -> None:
    env = gym.make("SmcCartPole-track-v0", disturbance=disturbance, **keywords)
    env.reset(seed=3)
    for k in range(7):
        env.step(np.array([0.3 * math.sin(k)], np.float32))
    action = lambda k: np.array([0.5 * math.cos(0.7 * k)], np.float32)  # noqa: E731
    copies = _copies(env) + _copies(env.unwrapped)
    _continue_identically(env, copies[:2], action)
    _continue_identically(env.unwrapped, [], action, 0)
    # The unwrapped copies were taken at the same state: they continue as the original did.
    reference = copy.deepcopy(copies[2])
    _continue_identically(reference, copies[2:], action)


@pytest.mark.parametrize("disturbance", DISTURBANCES, ids=lambda d: getattr(d, "__name__", repr(d)))
def test_a_running_vector_env_and_sb3_vec_env_copy_bit_identically(disturbance) -> None:
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    vec = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=3, disturbance=disturbance, **ALL_KEYWORDS)
    vec.reset(seed=1)
    for _ in range(5):
        vec.step(np.full((3, 1), 0.4))
    _continue_identically(vec, _copies(vec), lambda k: np.full((3, 1), math.sin(k)), 40)

    sb3 = SmcSB3VecEnv("SmcCartPole-stabilise-v0", 2, seed=0, env_kwargs={"disturbance": disturbance, "dt": 0.05})
    sb3.reset()
    sb3.step(np.ones((2, 1)))
    twins = _copies(sb3)
    for k in range(60):  # long enough for an env to end and reset within the step
        action = np.full((2, 1), math.sin(k))
        expected = sb3.step(action)
        for twin in twins:
            got = twin.step(action)
            assert all(np.array_equal(a, b) for a, b in zip(got[:3], expected[:3]))


# ------------------------------------------------------------- time limits


def test_steps_per_episode_by_hand() -> None:
    assert {i: STEPS[i] for i in ("SmcCartPole-stabilise-v0", "SmcCartPole-track-v0", "SmcCartPole-square-v0")} \
        == {"SmcCartPole-stabilise-v0": 2000, "SmcCartPole-track-v0": 3000, "SmcCartPole-square-v0": 6000}


@pytest.mark.parametrize("env_id", IDS)
def test_spec_max_episode_steps_is_the_envs_own_truncation(env_id) -> None:
    assert gym.make(env_id).spec.max_episode_steps == STEPS[env_id]
    assert gym.make(env_id, dt=0.02).spec.max_episode_steps == STEPS[env_id] // 2
    assert gym.make(env_id, horizon=1.5, dt=0.05).spec.max_episode_steps == 30
    vec = gym.make_vec(env_id, num_envs=2, dt=0.02)
    assert vec.spec.max_episode_steps == STEPS[env_id] // 2
    # The spec's value is where the env truncates (upright at rest on x_d = 0 never fails).
    env = gym.make(env_id, horizon=1.5, dt=0.05, disturbance="none", reference="constant",
                   initial_state_low=[0] * 4, initial_state_high=[0] * 4)
    env.reset(seed=0)
    steps = 0
    while True:
        *_, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == env.spec.max_episode_steps


def _steps_to_truncation(env, vector: bool) -> int:
    env.reset(seed=0)
    for k in range(1, 10_000):
        out = env.step(np.zeros((4, 1)) if vector else np.zeros(1, np.float32))
        if np.all(out[3]):
            assert not np.any(out[2])
            return k
    raise AssertionError("never truncated")


def test_max_episode_steps_of_make_and_make_vec_truncate_there() -> None:
    calm = dict(disturbance="none", initial_state_low=[0] * 4, initial_state_high=[0] * 4)
    env = gym.make("SmcCartPole-stabilise-v0", max_episode_steps=25, **calm)
    assert env.spec.max_episode_steps == 25 and _steps_to_truncation(env, False) == 25
    vec = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=4, max_episode_steps=25, **calm)
    assert vec.spec.max_episode_steps == 25 and vec.unwrapped.max_steps == 25
    assert _steps_to_truncation(vec, True) == 25
    # A limit beyond the horizon does not lengthen the episode (horizon= does).
    vec = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=4, max_episode_steps=10**6, horizon=0.3, **calm)
    assert _steps_to_truncation(vec, True) == 30
    with pytest.raises(ValueError, match="max_episode_steps"):
        gym.make_vec("SmcCartPole-stabilise-v0", num_envs=2, max_episode_steps=0)


def test_time_aware_observation_on_the_single_env() -> None:
    calm = dict(disturbance="none", initial_state_low=[0] * 4, initial_state_high=[0] * 4)
    env = gym.wrappers.TimeAwareObservation(gym.make("SmcCartPole-stabilise-v0", horizon=1.0, dt=0.05, **calm),
                                            normalize_time=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (5,) and obs[-1] == 0.0
    for k in range(1, 21):
        obs, *_, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
        assert obs[-1] == pytest.approx(k / 20)
        if terminated or truncated:
            break
    assert truncated and k == 20


def test_autoreset_mode_is_a_plain_keyword_of_make_vec() -> None:
    vec = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=2, autoreset_mode="SameStep")
    assert vec.metadata["autoreset_mode"] is gym.vector.AutoresetMode.SAME_STEP
    with pytest.raises(gym.error.Error, match="vector_kwargs"):
        gym.make_vec("SmcCartPole-stabilise-v0", num_envs=2, vector_kwargs={"autoreset_mode": "SameStep"})


# ------------------------------------------------------------ parameter API


def _episode(env, seed: int | None, steps: int = 40, options=None) -> np.ndarray:
    obs, _ = env.reset(seed=seed, options=options)
    rows = [obs]
    for k in range(steps):
        rows.append(env.step(np.array([0.3 * math.sin(0.2 * k)], np.float32))[0])
    return np.array(rows)


def test_set_params_is_the_plant_from_the_next_reset_on() -> None:
    heavy = CartPoleParams(m_p=0.3, m_c=1.5, L=0.7)
    env = gym.make("SmcCartPole-stabilise-v0", disturbance="noise").unwrapped
    made = gym.make("SmcCartPole-stabilise-v0", disturbance="noise", params=heavy).unwrapped
    env.reset(seed=0)
    env.set_params(heavy)
    assert env.get_params() == CartPoleParams()  # the current episode keeps its plant
    assert np.array_equal(_episode(env, 5), _episode(made, 5))  # as if made with that true plant
    assert env.get_params() == heavy and env.nominal_params == CartPoleParams()
    assert np.array_equal(_episode(env, None), _episode(made, None))  # and it stays
    env.set_params(m_p=0.1)  # fields change the plant set so far
    assert env.get_params() == heavy and _episode(env, 1, 1) is not None
    assert env.get_params() == CartPoleParams(m_p=0.1, m_c=1.5, L=0.7)


def test_reset_options_params_is_for_one_episode_and_leaves_the_draws_alone() -> None:
    light = {"m_p": 0.05, "L": 0.3}
    plain = gym.make("SmcCartPole-track-v0", disturbance="noise", param_noise=0.2).unwrapped
    env = gym.make("SmcCartPole-track-v0", disturbance="noise", param_noise=0.2).unwrapped
    expected = [_episode(plain, 7), _episode(plain, None), _episode(plain, None)]
    first = _episode(env, 7, options={"params": light})
    assert env.get_params() == CartPoleParams(m_p=0.05, L=0.3)  # exact: no noise on an episode's own plant
    assert np.array_equal(first[0], expected[0][0])  # the seed's initial state
    assert not np.array_equal(first, expected[0])  # another plant
    assert np.array_equal(_episode(env, None), expected[1]) and np.array_equal(_episode(env, None), expected[2])


def test_param_noise_scales_around_the_set_plant() -> None:
    set_plant = CartPoleParams(m_p=0.2, m_c=2.0, L=0.4)
    a = gym.make("SmcCartPole-track-v0", param_noise=0.3).unwrapped
    b = gym.make("SmcCartPole-track-v0", param_noise=0.3).unwrapped
    b.set_params(set_plant)
    for seed in (0, None, None):
        a.reset(seed=seed)
        b.reset(seed=seed)
        pa, pb, nominal = a.get_params(), b.get_params(), CartPoleParams()
        for name in ("m_p", "m_c", "L"):  # the same factor U(1-r, 1+r) drawn for both
            assert getattr(pb, name) / getattr(set_plant, name) == pytest.approx(
                getattr(pa, name) / getattr(nominal, name), rel=1e-12)


def test_vector_params_through_call_set_attr_and_sb3_env_method() -> None:
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    plants = [CartPoleParams(m_p=0.1 + 0.05 * i, L=0.4 + 0.1 * i) for i in range(3)]
    vec = gym.make_vec("SmcCartPole-square-v0", num_envs=3, disturbance="noise")
    vec.reset(seed=10)
    vec.call("set_params", plants)
    assert vec.call("get_params") == (CartPoleParams(),) * 3  # from the next reset on
    vec.reset(seed=10)
    assert vec.get_attr("params") == tuple(plants)
    singles = [gym.make("SmcCartPole-square-v0", disturbance="noise", params=p) for p in plants]
    obs, _ = vec.reset(seed=20)
    assert np.array_equal(obs, np.array([s.reset(seed=20 + i)[0] for i, s in enumerate(singles)]))
    for _ in range(30):
        obs = vec.step(np.full((3, 1), 0.2, np.float32))[0]
        assert np.array_equal(obs, np.array([s.step(np.array([0.2], np.float32))[0] for s in singles]))
    vec.set_attr("params", CartPoleParams(m_p=0.4))  # the current episodes, now (as on single envs)
    assert vec.get_attr("params") == (CartPoleParams(m_p=0.4),) * 3
    with pytest.raises(ValueError, match="share g"):
        vec.call("set_params", CartPoleParams(g=1.6))

    sb3 = SmcSB3VecEnv("SmcCartPole-square-v0", 2, seed=0)
    sb3.env_method("set_params", plants[2], indices=[1])
    sb3.reset()
    assert sb3.env_method("get_params") == [CartPoleParams(), plants[2]]
    sb3.env_method("set_params", m_p=0.3)
    sb3.reset()
    assert sb3.env_method("get_params", indices=[0]) == [CartPoleParams(m_p=0.3)]


def test_params_api_errors_name_the_argument() -> None:
    env = gym.make("SmcCartPole-track-v0").unwrapped
    with pytest.raises(TypeError, match="params must be a CartPoleParams"):
        env.set_params(3.0)
    with pytest.raises(ValueError, match="unknown fields"):
        env.set_params({"mass": 1.0})
    with pytest.raises(ValueError, match=r"CartPoleParams.L must be a finite number > 0, got -1.0"):
        env.reset(options={"params": {"L": -1.0}})
    with pytest.raises(ValueError, match=r'options\["params"\] has unknown fields'):
        env.reset(options={"params": {"mass": 1.0}})
    with pytest.raises(ValueError, match="too fast"):
        gym.make("SmcCartPole-track-v0", dt=0.5).unwrapped.set_params(L=0.01)


def test_disturbance_bound_is_data_that_the_disturbance_keeps() -> None:
    for disturbance, bound in (("none", 0.0), ("sine", 0.4), ("noise", 0.4), (BoundedNoise(0.25), 0.25)):
        env = gym.make("SmcCartPole-stabilise-v0", disturbance=disturbance).unwrapped
        assert env.disturbance_bound == bound
        env.reset(seed=4)
        t = np.linspace(0.0, 20.0, 4001)
        assert max(abs(env.disturbance_at(float(ti))) for ti in t) <= bound
    assert gym.make_vec("SmcCartPole-stabilise-v0", num_envs=2).unwrapped.disturbance_bound == 0.4
    assert gym.make("SmcCartPole-stabilise-v0", disturbance=user_disturbance).unwrapped.disturbance_bound == math.inf


# --------------------------------------------------------------- bad input


def test_rk4_stability_limit_on_the_imaginary_axis() -> None:
    """RK4's amplification R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 has |R(iy)| = 1
    at y = 2 sqrt(2) (hand-worked: R = -1/3 - (2 sqrt(2)/3) i there) and > 1 beyond."""
    def amplification(y: float) -> float:
        z = 1j * y
        return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)

    assert amplification(RK4_IMAGINARY_AXIS_LIMIT) == pytest.approx(1.0, abs=1e-12)
    assert amplification(0.99 * RK4_IMAGINARY_AXIS_LIMIT) < 1.0 < amplification(1.01 * RK4_IMAGINARY_AXIS_LIMIT)


def test_swing_frequency_is_the_linearised_plants(lagrangian) -> None:
    """omega from the mass-matrix reference: theta_ddot ~ -omega^2 (theta - pi) near hanging."""
    for params in (CartPoleParams(), CartPoleParams(m_p=0.5, m_c=0.3, L=0.2)):
        eps = 1e-6
        slope = (lagrangian(math.pi + eps, 0.0, 0.0, params)[0] - lagrangian(math.pi - eps, 0.0, 0.0, params)[0]) \
            / (2 * eps)
        assert swing_frequency(params) == pytest.approx(math.sqrt(-slope), rel=1e-6)
    # param_noise: the worst corner of the box is the fastest plant.
    r, p = 0.3, CartPoleParams()
    corners = [p.scaled(a, b, c) for a in (1 - r, 1 + r) for b in (1 - r, 1 + r) for c in (1 - r, 1 + r)]
    assert swing_frequency(p, r) == pytest.approx(max(swing_frequency(q) for q in corners), rel=1e-12)


def test_rk4_beyond_the_bound_pumps_energy_into_a_free_swing() -> None:
    """The bound is where the integrator, not the plant, goes wrong: a small
    free swing about hanging keeps its amplitude below it and grows above it."""
    p = CartPoleParams()
    h_max = RK4_IMAGINARY_AXIS_LIMIT / swing_frequency(p)

    def amplitude_after(h: float, steps: int = 200) -> float:
        state = (math.pi + 1e-3, 0.0, 0.0, 0.0)
        for _ in range(steps):
            state = rk4_step(state, 0.0, 0.0, 0.0, 0.0, h, Plant.of(p, -1.0))
        return abs(state[0] - math.pi) + abs(state[1]) * h

    assert amplitude_after(0.95 * h_max) < 1e-2
    assert amplitude_after(1.1 * h_max) > 1.0


def test_a_step_too_long_for_rk4_is_a_clear_value_error() -> None:
    with pytest.raises(ValueError, match=r"dt must be at most 0\.71\d* s with substeps=1.*got dt=10\.0"):
        gym.make("SmcCartPole-track-v0", dt=10.0)
    gym.make("SmcCartPole-track-v0", dt=10.0, substeps=20).reset(seed=0)  # 0.5 s RK4 steps: fine
    with pytest.raises(ValueError, match="param_noise=0.5"):
        gym.make("SmcCartPole-track-v0", dt=0.6, param_noise=0.5)
    with pytest.raises(ValueError, match=r"substeps must be an integer in \[1, 1000\]"):
        gym.make("SmcCartPole-track-v0", substeps=1001)
    with pytest.raises(ValueError, match="dt must be at most"):
        CartPoleVectorEnv(2, dt=1.0)


def test_a_callable_returning_nan_is_named_at_its_step() -> None:
    env = gym.make("SmcCartPole-stabilise-v0", disturbance=nan_after, dt=0.01)
    env.reset(seed=0)
    for _ in range(36):  # the stage times of steps 0..35 end at 0.36 s
        env.step(np.zeros(1, np.float32))
    with pytest.raises(ValueError, match=r"disturbance returned nan at t=0\.37 s"):
        env.step(np.zeros(1, np.float32))
    vec = CartPoleVectorEnv(2, disturbance=nan_after)
    vec.reset(seed=0)
    for _ in range(36):
        vec.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match=r"disturbance returned nan at t=0\.37 s"):
        vec.step(np.zeros((2, 1)))

    env = gym.make("SmcCartPole-stabilise-v0", reference=ref_nan_after, dt=0.01)
    env.reset(seed=0)
    for _ in range(4):
        env.step(np.zeros(1, np.float32))
    with pytest.raises(ValueError, match=r"reference returned nan at t=0\.05 s"):
        env.step(np.zeros(1, np.float32))
    # The vector env tabulates a reference on the step grid: the NaN is found when it is built.
    with pytest.raises(ValueError, match=r"reference returned nan at t=0\.05 s"):
        CartPoleVectorEnv(2, reference=ref_nan_after)
