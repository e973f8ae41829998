"""Gymnasium's and Stable-Baselines3's env checkers on every id across a sample of
configurations: sensor noise, action delay, a saturated actuator, the thesis's model, other
disturbances (as names, as data, a user's callable), parameter noise, another step and horizon,
a start outside the default box. ``tests/test_env.py`` runs both at the defaults."""

from __future__ import annotations

import warnings
from functools import partial

import gymnasium as gym
import pytest
from env_strategies import sine_disturbance

import smc_gym
from smc_gym import CartPoleParams, FunctionDisturbance

CONFIGURATIONS = {
    "default": {},
    "obs-noise": {"obs_noise": 2.0},
    "obs-noise-stds": {"obs_noise": [0.02, 0.0, 0.05, 0.1]},
    "delay": {"action_delay": 3},
    "saturated": {"actuator_limit": 10.0, "max_force": 80.0},
    "thesis-model": {"model": "thesis"},
    "noise": {"disturbance": "noise"},
    "no-disturbance": {"disturbance": None},
    "sine-as-data": {"disturbance": {"kind": "sine", "amplitude": 1.5, "frequency": 3.0}},
    "callable": {"disturbance": FunctionDisturbance(partial(sine_disturbance, 0.5, 2.0), bound=0.5)},
    "param-noise": {"param_noise": 0.3, "params": CartPoleParams(m_p=0.2, L=0.4)},
    "clock": {"dt": 0.02, "substeps": 4, "horizon": 5.0},
    "wide-start": {"initial_state_low": [-1.0, -1.0, -3.0, -1.0], "initial_state_high": [1.0, 1.0, 3.0, 1.0]},
    "short": {"horizon": 0.05, "obs_noise": 1.0, "action_delay": 1, "disturbance": "noise"},
}


def checked(check, env_id: str, kwargs: dict) -> list[str]:
    """The warnings ``check`` (a checker) gives on the env of ``env_id`` and ``kwargs``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check(gym.make(env_id, **kwargs).unwrapped)
    return [str(w.message) for w in caught]


@pytest.mark.parametrize("name", CONFIGURATIONS)
@pytest.mark.parametrize("env_id", smc_gym.ENV_IDS)
def test_gymnasium_env_checker_passes_without_warnings(env_id: str, name: str) -> None:
    from gymnasium.utils.env_checker import check_env

    # Its render check would open a window for "human" (test_env.py's slow test runs it).
    assert checked(partial(check_env, skip_render_check=True), env_id, CONFIGURATIONS[name]) == []


@pytest.mark.parametrize("name", CONFIGURATIONS)
@pytest.mark.parametrize("env_id", smc_gym.ENV_IDS)
def test_stable_baselines3_env_checker_passes_without_warnings(env_id: str, name: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    assert checked(partial(check_env, warn=True), env_id, CONFIGURATIONS[name]) == []


@pytest.mark.parametrize("env_id", smc_gym.ENV_IDS)
def test_gymnasium_render_check_with_sensors_and_actuator(env_id: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The render check too (each declared mode, "human" in SDL's window-less driver)."""
    pytest.importorskip("pygame")
    from gymnasium.utils.env_checker import check_env

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    kwargs = {"render_mode": "rgb_array", "obs_noise": 1.0, "action_delay": 2, "actuator_limit": 20.0}
    assert checked(check_env, env_id, kwargs) == []
