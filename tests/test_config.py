"""EnvConfig: the one list of env keywords, validated and normalised once,
taken by the single env, the vector env and the SB3 VecEnv alike."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

import smc_gym
from smc_gym.config import EnvConfig, check_state, make_config
from smc_gym.disturbances import BoundedNoise, NoDisturbance, Sine
from smc_gym.dynamics import CartPoleParams
from smc_gym.references import Ramp, Square
from smc_gym.tasks import TASKS


def test_defaults_are_filled_from_the_task() -> None:
    config = EnvConfig(task="square")
    assert config.task is TASKS["square"] and config.reference == Square() and config.horizon == 60.0
    assert config.initial_state_low == (-0.5, -0.2, -1.0, -0.2) and config.disturbance == Sine()
    assert config.params == CartPoleParams() and config.max_steps == 6000 and config.centrifugal_sign == -1.0
    assert EnvConfig(model="thesis").centrifugal_sign == 1.0


def test_equal_settings_give_equal_configurations() -> None:
    assert EnvConfig(task="track") == EnvConfig(task=TASKS["track"], reference="ramp", disturbance=Sine(),
                                               horizon=30.0, params=CartPoleParams())
    assert EnvConfig(disturbance=None) == EnvConfig(disturbance="none")
    assert EnvConfig(disturbance="none").disturbance == NoDisturbance()
    assert EnvConfig(disturbance="noise") != EnvConfig(disturbance=BoundedNoise(bound=0.5))


def test_kwargs_rebuild_and_replace_revalidates() -> None:
    config = EnvConfig(task="track", dt=0.02, substeps=2, param_noise=0.1, horizon=3.0)
    assert EnvConfig(**config.kwargs()) == config
    assert config.replace(max_force=40.0).max_force == 40.0
    assert config.replace(reference="ramp").reference == Ramp()
    with pytest.raises(ValueError, match="max_force"):
        config.replace(max_force=-1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.dt = 0.5  # type: ignore[misc]


def test_max_steps_is_the_ceiling_of_horizon_over_dt() -> None:
    assert EnvConfig(horizon=1.0, dt=0.01).max_steps == 100  # 1.0 / 0.01 is 100.00000000000001 in floats
    assert EnvConfig(horizon=1.005, dt=0.01).max_steps == 101
    assert EnvConfig(horizon=0.001, dt=0.01).max_steps == 1


def test_the_keyword_list_exists_once() -> None:
    """The single env, the vector env and the SB3 VecEnv take EnvConfig's
    fields as keywords and nothing else of their own but config (and the
    vector env's num_envs, autoreset_mode, max_episode_steps)."""
    fields = {f.name for f in dataclasses.fields(EnvConfig)}
    assert len(fields) == 17  # 13, then obs_noise, action_delay, actuator_limit, observe
    single = inspect.signature(smc_gym.CartPoleEnv).parameters
    assert set(single) == {"config", "kwargs"}
    from smc_gym.vector_env import CartPoleVectorEnv

    assert set(inspect.signature(CartPoleVectorEnv).parameters) == {"num_envs", "config", "autoreset_mode",
                                                                  "max_episode_steps", "kwargs"}
    env = smc_gym.CartPoleEnv(config=EnvConfig(task="track"), dt=0.02)
    assert env.config == EnvConfig(task="track", dt=0.02) and env.dt == 0.02
    vec = CartPoleVectorEnv(2, config=env.config)
    assert vec.config == env.config


def test_make_config_refuses_what_is_not_a_config() -> None:
    assert make_config(None, {"dt": 0.02}) == EnvConfig(dt=0.02)
    with pytest.raises(TypeError, match="config"):
        make_config({"dt": 0.02}, {})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="unexpected keyword"):
        EnvConfig(obs_nosie=0.1)  # type: ignore[call-arg]


@pytest.mark.parametrize("value", [[0, 0, 0], [0, np.nan, 0, 0], "abcd", None])
def test_check_state_needs_four_finite_numbers(value) -> None:
    with pytest.raises(ValueError, match="initial_state_low must be four finite numbers"):
        check_state("initial_state_low", value)
    assert check_state("s", np.array([1, 2, 3, 4])) == (1.0, 2.0, 3.0, 4.0)


@pytest.mark.parametrize("make", [
    lambda: smc_gym.CartPoleEnv(disturbence="none"),
    lambda: __import__("gymnasium").make("SmcCartPole-track-v0", disturbence="none"),
    lambda: __import__("gymnasium").make_vec("SmcCartPole-track-v0", num_envs=2,
                                             vectorization_mode="vector_entry_point", disturbence="none"),
    lambda: make_config(EnvConfig(), {"disturbence": "none"}),
])
def test_an_unknown_keyword_is_refused_by_the_env_with_the_nearest_one(make) -> None:
    with pytest.raises(TypeError) as error:
        make()
    message = str(error.value)
    assert "unexpected keyword argument 'disturbence' (did you mean 'disturbance'?)" in message
    assert "Env" in message.split(" got ")[0] and "EnvConfig.__init__" not in message  # the env, not an internal


def test_a_bad_name_gets_the_nearest_valid_one() -> None:
    with pytest.raises(ValueError, match=r"got 'trak' \(did you mean 'track'\?\)"):
        EnvConfig(task="trak")
    with pytest.raises(ValueError, match=r"got 'snie' \(did you mean 'sine'\?\)"):
        EnvConfig(disturbance="snie")
