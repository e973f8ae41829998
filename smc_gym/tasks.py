"""The four tasks as data: reference, horizon, initial-state box, reward.

A task knows nothing of integrators: it says what the cart should follow, for
how long, where episodes start, what is rewarded and when an episode has
failed. Registering an env id is one line that points at a task here.

The tasks (``TASKS``; each env page of the documentation opens with its
task's entry below, then the rest of its page is made from the task's data and
the :class:`~smc_gym.env.CartPoleEnv` docstring):

``stabilise``
    Thesis section III.3.1: bring the cart to rest at ``x_d = 0`` and hold
    the pole upright from a start up to 0.5 rad off upright and 1 m off the
    origin, under the disturbance.

``track``
    Thesis section III.6.1: the cart follows the ramp ``x_d = t`` (1 m/s)
    with the pole upright; ``reference=`` swaps in another reference (a
    constant, the square wave or any callable).

``square``
    Thesis section III.7.1: the cart follows a square wave that jumps 4 m
    twice, from ``+2`` m to ``-2`` m at ``t = 20`` s and back after
    ``t = 40`` s, with the pole upright; each jump is, for the controller, a
    start 4 m off the reference.

``balance``
    Thesis section II.9 (chapter II, the pendulum alone): keep the pole
    upright from ``theta, theta_dot ~ U(-0.5, 0.5)``; the cart is free (never
    "lost", not in the reward).

Reward (per step, in ``[0, 1]``, smooth; dm_control-style bounded factors)::

    r = upright * centred * gentle
    upright = (1 + cos theta) / 2                      1 upright, 0.5 at |theta| = pi/2
    centred = 1 / (1 + ((x - x_d) / position_scale)^2) 1 on the reference
    gentle  = 1 - control_weight * a^2                 a = u / max_force in [-1, 1]

and ``r = 0`` on a terminating step, so surviving always pays more than
falling. The Cauchy-shaped ``centred`` keeps a gradient even metres away from
the reference (the square wave jumps by 4 m), where a Gaussian would be flat.

The ``balance`` task (thesis II.9, the pendulum alone) says in its data that
the cart does not matter: ``position_scale = inf`` makes ``centred`` 1 and
``max_position_error = inf`` makes "lost" impossible, ``control_weight = 0``
makes ``gentle`` 1, so its reward is the upright term alone,
``r = (1 + cos theta) / 2``, and only the pole falling (or a diverging state)
ends an episode early. Its initial box ``theta, theta_dot ~ U(-0.5, 0.5)``
with the cart at rest at 0 has the thesis's case ``[0.5, 0.5]`` as a corner
(the cart's start does not matter to the task; at rest at 0 it keeps
``x - x_d`` in the observation small early on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .references import Constant, Ramp, ReferenceFn, Square
from .validation import check_number, is_number

# Failure names reported in info["failure"], and the integer codes the
# compiled kernel returns for them (0: the episode goes on).
FALLEN = "fallen"
LOST = "lost"
DIVERGED = "diverged"
NO_FAILURE, FALLEN_CODE, LOST_CODE, DIVERGED_CODE = range(4)
FAILURE_NAMES: tuple[str | None, ...] = (None, FALLEN, LOST, DIVERGED)  # indexed by code

STATE_LIMIT = 3.4028234663852886e38
"""float32's largest finite value. The observation is float32: a state with a
component beyond it (or NaN, or infinite) cannot be observed, and has diverged."""


def step_reward(theta: float, position_error: float, action: float, position_scale: float,
                control_weight: float) -> float:
    """The per-step reward of a non-terminating step (formula in the module
    docstring); plain float arithmetic, which the compiled kernel shares."""
    return step_reward_from_cos(math.cos(theta), position_error, action, position_scale, control_weight)


def step_reward_from_cos(cos_theta: float, position_error: float, action: float, position_scale: float,
                         control_weight: float) -> float:
    """:func:`step_reward` given the cosine of the pole's angle (which the
    compiled kernel has already, for the env's next step)."""
    e = position_error / position_scale
    return 0.5 * (1.0 + cos_theta) / (1.0 + e * e) * (1.0 - control_weight * action * action)


def observable(theta: float, theta_dot: float, x: float, x_dot: float) -> bool:
    """Whether every component of a state is within :data:`STATE_LIMIT` (NaN is not):
    the ``finite`` of :func:`failure_code`."""
    return abs(theta) <= STATE_LIMIT and abs(theta_dot) <= STATE_LIMIT and abs(x) <= STATE_LIMIT \
        and abs(x_dot) <= STATE_LIMIT


def failure_code(theta: float, position_error: float, finite: bool, max_angle: float,
                 max_position_error: float) -> int:
    """The failure code of a state (``FAILURE_NAMES[code]`` names it): a
    state that is not finite, or not :func:`observable`, has diverged, before it
    can have fallen or got lost."""
    if not finite:
        return DIVERGED_CODE
    if abs(theta) > max_angle:
        return FALLEN_CODE
    if abs(position_error) > max_position_error:
        return LOST_CODE
    return NO_FAILURE


@dataclass(frozen=True)
class Task:
    """One control task.

    Attributes:
        name: short name, also the middle of the env id.
        reference: cart reference ``t -> (x_d, x_dot_d, x_ddot_d)``.
        horizon: episode length in s (truncation).
        initial_low, initial_high: the default box ``[theta, theta_dot, x, x_dot]``
            from which the initial state is drawn uniformly.
        position_scale: m, the cart error at which ``centred`` is 1/2.
        control_weight: weight of the action penalty, in ``[0, 1)``.
        max_angle: rad, ``|theta|`` beyond it ends the episode ("fallen").
        max_position_error: m, ``|x - x_d|`` beyond it ends the episode ("lost").
        thesis_section: the thesis's section that the task reproduces (e.g. ``"III.3.1"``);
            not part of the task's identity (``==`` ignores it).

    Raises (at construction), naming the field (``Task.horizon``): TypeError for a
    wrong type, ValueError for a value outside what is listed above (``horizon``
    and ``max_angle`` finite and > 0, ``position_scale`` and
    ``max_position_error`` > 0 or ``inf``, ``control_weight`` in ``[0, 1)``, the
    boxes four finite numbers with ``initial_low <= initial_high``).
    """

    name: str
    reference: ReferenceFn
    horizon: float
    initial_low: tuple[float, float, float, float] = (-0.5, -0.2, -1.0, -0.2)
    initial_high: tuple[float, float, float, float] = (0.5, 0.2, 1.0, 0.2)
    position_scale: float = 1.0
    control_weight: float = 0.1
    max_angle: float = math.pi / 2
    max_position_error: float = 10.0
    thesis_section: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"Task.name must be a non-empty str, got {type(self.name).__name__} {self.name!r}")
        if not callable(self.reference):
            raise TypeError(f"Task.reference must be a callable t -> (x_d, x_dot_d, x_ddot_d), got {self.reference!r}")
        low, high = (tuple(check_number(f"Task.{name}[{i}]", v) for i, v in enumerate(check_box(name, box)))
                     for name, box in (("initial_low", self.initial_low), ("initial_high", self.initial_high)))
        if any(lo > hi for lo, hi in zip(low, high)):
            raise ValueError(f"Task.initial_low must be <= Task.initial_high component-wise, got {low} and {high}")
        values = {"horizon": check_number("Task.horizon", self.horizon, low=0.0, low_open=True),
                  "initial_low": low, "initial_high": high,
                  "position_scale": positive_or_inf("Task.position_scale", self.position_scale),
                  "control_weight": check_number("Task.control_weight", self.control_weight, low=0.0, high=1.0,
                                                  high_open=True),
                  "max_angle": check_number("Task.max_angle", self.max_angle, low=0.0, low_open=True),
                  "max_position_error": positive_or_inf("Task.max_position_error", self.max_position_error)}
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def reward(self, theta: float, position_error: float, action: float) -> float:
        """The per-step reward of a non-terminating step (see :func:`step_reward`)."""
        return step_reward(theta, position_error, action, self.position_scale, self.control_weight)

    def failure(self, theta: float, position_error: float, finite: bool) -> str | None:
        """The failure name of a state, or ``None`` if the episode may go on."""
        return FAILURE_NAMES[failure_code(theta, position_error, finite, self.max_angle,
                                          self.max_position_error)]


def check_box(name: str, box: Any) -> tuple[Any, ...]:
    """``box`` as a tuple if it is a sequence of four items; ``TypeError`` naming ``Task.<name>`` otherwise."""
    if isinstance(box, (str, bytes)) or not hasattr(box, "__len__") or len(box) != 4:
        raise TypeError(f"Task.{name} must be four numbers [theta, theta_dot, x, x_dot], got {box!r}")
    return tuple(box)


def positive_or_inf(name: str, value: Any) -> float:
    """``value`` as a float if it is a number > 0 or ``inf`` (no limit); else TypeError/ValueError naming ``name``."""
    if is_number(value) and value == math.inf:
        return math.inf
    if not is_number(value):
        raise TypeError(f"{name} must be a number > 0 or inf, got {type(value).__name__} {value!r}")
    if not value > 0:  # NaN too
        raise ValueError(f"{name} must be a number > 0 or inf, got {value!r}")
    return float(value)


STABILISE = Task("stabilise", Constant(0.0), 20.0, thesis_section="III.3.1")
TRACK = Task("track", Ramp(1.0), 30.0, thesis_section="III.6.1")
SQUARE = Task("square", Square(), 60.0, thesis_section="III.7.1")
BALANCE = Task("balance", Constant(0.0), 20.0, initial_low=(-0.5, -0.5, 0.0, 0.0), initial_high=(0.5, 0.5, 0.0, 0.0),
               position_scale=math.inf, control_weight=0.0, max_position_error=math.inf, thesis_section="II.9")

TASKS: dict[str, Task] = {task.name: task for task in (STABILISE, TRACK, SQUARE, BALANCE)}


def env_id(task: str) -> str:
    """The registered Gymnasium id of a task name, e.g. ``"SmcCartPole-track-v0"``."""
    return f"SmcCartPole-{task}-v0"
