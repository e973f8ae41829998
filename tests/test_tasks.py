"""The tasks as data: the reward formula, the failure rules and their codes."""

from __future__ import annotations

import math

import pytest

from smc_gym.tasks import (
    DIVERGED,
    FAILURE_NAMES,
    FALLEN,
    LOST,
    TASKS,
    env_id,
    failure_code,
    step_reward,
)


def test_registered_tasks_and_ids() -> None:
    assert set(TASKS) >= {"stabilise", "track", "square"}
    assert env_id("track") == "SmcCartPole-track-v0"
    assert [TASKS[name].horizon for name in ("stabilise", "track", "square")] == [20.0, 30.0, 60.0]


def test_reward_hand_worked() -> None:
    """theta = pi/3: (1 + 1/2)/2 = 0.75; error 1 m at scale 1: 1/2; a = 0.5 at
    weight 0.1: 0.975. Product 0.365625."""
    assert step_reward(math.pi / 3, 1.0, 0.5, 1.0, 0.1) == pytest.approx(0.365625, rel=1e-15)
    assert TASKS["stabilise"].reward(0.0, 0.0, 0.0) == 1.0
    assert TASKS["stabilise"].reward(math.pi / 3, -1.0, -0.5) == pytest.approx(0.365625, rel=1e-15)


@pytest.mark.parametrize("theta, error, finite, name", [
    (0.0, 0.0, True, None), (math.pi / 2, 10.0, True, None), (math.pi / 2 + 1e-9, 0.0, True, FALLEN),
    (-2.0, 0.0, True, FALLEN), (0.0, -10.0 - 1e-9, True, LOST), (2.0, 20.0, True, FALLEN),
    (0.0, 0.0, False, DIVERGED), (math.nan, 0.0, False, DIVERGED),
])
def test_failure_rules_in_order_diverged_fallen_lost(theta, error, finite, name) -> None:
    task = TASKS["track"]
    code = failure_code(theta, error, finite, task.max_angle, task.max_position_error)
    assert FAILURE_NAMES[code] == name == task.failure(theta, error, finite)
    assert (code == 0) == (name is None)
