"""Scenarios as data: the built-in table, the user's Scenario and its checks."""

from __future__ import annotations

import pickle

import pytest

from smc_gym.scenarios import SCENARIOS, Scenario, as_scenario, scenario_kwargs


def test_built_in_scenarios() -> None:
    assert list(SCENARIOS) == ["nominal", "none", "noise", "mismatch"]
    assert all(name == s.name for name, s in SCENARIOS.items())
    assert scenario_kwargs("mismatch") == {"disturbance": "sine", "param_noise": 0.2}
    copy = scenario_kwargs("none")
    copy["disturbance"] = "sine"
    assert SCENARIOS["none"].env_kwargs == {"disturbance": "none"}  # a copy was handed out
    assert as_scenario("noise") is SCENARIOS["noise"]


def test_a_user_scenario_keeps_its_name_and_settings() -> None:
    settings = {"disturbance": "noise", "dt": 0.02}
    windy = Scenario("windy", settings, "gusts")
    settings["dt"] = 1.0
    assert windy.env_kwargs == {"disturbance": "noise", "dt": 0.02}  # copied at construction
    assert as_scenario(windy) is windy and scenario_kwargs(windy) == {"disturbance": "noise", "dt": 0.02}
    assert pickle.loads(pickle.dumps(windy)) == windy  # travels to worker processes


def test_bad_scenarios_name_the_argument() -> None:
    with pytest.raises(ValueError, match=r"scenario must be one of \('nominal', 'none', 'noise', 'mismatch'\) "
                                         r"or a Scenario\(name, env_kwargs\) for other settings, got 'custom'"):
        as_scenario("custom")
    with pytest.raises(TypeError, match="scenario must be a name of .* or a Scenario, got dict"):
        as_scenario({"disturbance": "none"})
    with pytest.raises(TypeError, match="Scenario name must be a str, got int 3"):
        Scenario(3)
    with pytest.raises(ValueError, match="non-empty"):
        Scenario("")
    with pytest.raises(TypeError, match="env_kwargs must be a mapping"):
        Scenario("x", [("dt", 0.1)])
    with pytest.raises(ValueError, match="must not set task"):
        Scenario("x", {"task": "track"})


def test_a_scenario_checks_its_keywords_when_it_is_built() -> None:
    with pytest.raises(TypeError, match=r"Scenario 'x' got an unexpected keyword argument 'disturbence' "
                                        r"\(did you mean 'disturbance'\?\)"):
        Scenario("x", {"disturbence": "none"})
