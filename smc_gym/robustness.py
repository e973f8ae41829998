"""Robustness sweeps: how far each kind of uncertainty can grow before a
controller fails, on the same rollouts for every controller.

A sweep is data (:class:`Sweep`, like :mod:`smc_gym.scenarios`): a name, a
function ``level -> env keyword arguments``, its levels, the nominal level,
which way is harder, which tasks. The region of attraction is a grid of
initial states instead (:class:`RoaGrid`). Everything else here is the
arithmetic on the results:

* **success** of an episode: it reaches the horizon without termination
  (the harness's ``success`` metric). Each cell (sweep, task, policy, level)
  reports the success rate with its Wilson 95 % interval
  (:func:`smc_gym.stats.wilson_interval`) and the harness's metrics
  (:func:`smc_gym.metrics.aggregate`: mean and mean of the worst 10 %).
* **same rollouts**: every policy sees the reset seeds
  ``SWEEP_SEED, SWEEP_SEED + 1, ...`` (:data:`SWEEP_SEED` = 5000, disjoint from
  the baseline evaluation's 1000..1019) at every level, so two cells differ
  by the policy or the level only. A level changes the env's configuration,
  never the seed's initial state or disturbance realisation (the env draws
  them from separate streams).
* **breaking point** (:func:`breaking_point`): walking from the easy end of
  the sweep (its nominal level for a two-sided sweep) towards the harder
  end, the last level before the first level whose success rate is below
  :data:`SURVIVAL_RATE` = 0.95. The rule uses the point estimate (a level
  with 48 of 50 successes survives, one with 47 does not); the Wilson
  interval of the breaking level is reported beside it, so the reader sees
  how much 50 episodes can tell. A level that fails ends the walk even if a
  harder level is survived again (a non-monotone sweep): everything up to
  the breaking point is survived, nothing is claimed beyond it.
* **worst corner** of the relative box ``r`` (:func:`box_corners`,
  :func:`worst_corner`): the 8 plants with ``m_p``, ``m_c``, ``L`` each
  scaled by ``1 - r`` or ``1 + r``; the worst is the lowest success rate,
  ties broken by the highest mean RMSE of ``x - x_d``.
* **region of attraction** (:func:`roa_area`): on the stabilise task without
  disturbance, an initial state belongs to it if the episode reaches the
  horizon and its final state is inside the settling band of
  :mod:`smc_gym.metrics` (``|x - x_d| <= 0.05`` m, ``|theta| <= 0.02`` rad).
  Its area is the fraction of grid points that succeed times the grid's
  extent.

Controllers always keep the nominal model: a plant sweep changes the true
plant (``params=``) while the policy is built from a nominal env.

The harness is reached through one function, :func:`run_cells` (which calls
:func:`smc_gym.evaluation.run_batch`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from .config import EnvConfig
from .disturbances import BoundedNoise, Sine
from .dynamics import CartPoleParams
from .evaluation import env_kwargs_of, run_batch
from .metrics import (
    DERIVED,
    METRICS,
    SETTLE_ANGLE,
    SETTLE_POSITION,
    aggregate,
    episode_metrics,
)
from .recorders import RecordRollouts
from .stats import wilson_interval
from .summaries import CellEpisodes, EpisodeSummaries
from .tasks import TASKS

SWEEP_SEED = 5000
"""Base reset seed of the sweeps: episodes use ``5000, 5001, ...``."""

SURVIVAL_RATE = 0.95
"""A level is survived if its success rate is at least this."""

DEFAULT_EPISODES = 50
QUICK_EPISODES = 4

# The tasks swept: chapter III's. The chapter II task "balance" (the cart free) is
# left out, so that a new task does not silently lengthen the default run.
ALL_TASKS: tuple[str, ...] = tuple(name for name in TASKS if name != "balance")
UNSWEPT_TASKS: dict[str, str] = {
    "balance": "it is chapter II's pendulum-only task (the cart runs free and is never a failure), and the "
               "sweeps are defined on chapter III's tasks, where the cart's failures are what breaks; "
               "smc-gym evaluate runs it"}
"""Why a task of :data:`~smc_gym.tasks.TASKS` is not in :data:`ALL_TASKS`: the refusal's reason."""
HARDER = ("up", "down", "both")

# The fixed amplitude of the frequency sweep, m/s^2: on the square task at
# 1 rad/s every sliding-mode law and PPO survive it and LQR does not, so the
# frequency sweep shows where the frequency helps or hurts each of them.
FREQUENCY_SWEEP_AMPLITUDE = 6.0

MAX_FORCE = 50.0  # N, the env's default actuator (the actuator-limit sweep's nominal)


def grid(*parts: Any) -> tuple[float, ...]:
    """Sorted unique levels of ``parts`` (``np.linspace`` / ``np.geomspace``
    grids, which keep both end points, or single levels such as the nominal
    one), each rounded to 6 significant digits so that a level reads the same
    in a table as in the code (``0.2``, not ``0.19999999999999998``)."""
    values = np.concatenate([np.atleast_1d(np.asarray(p, dtype=np.float64)) for p in parts])
    return tuple(sorted({float(f"{v:.6g}") for v in values}))


# ------------------------------------------------------------------ sweeps


def _sine_amplitude(level: float) -> dict[str, Any]:
    return {"disturbance": Sine(amplitude=level)}


def _sine_frequency(level: float) -> dict[str, Any]:
    return {"disturbance": Sine(amplitude=FREQUENCY_SWEEP_AMPLITUDE, frequency=level)}


def _noise_bound(level: float) -> dict[str, Any]:
    return {"disturbance": BoundedNoise(bound=level)}


def _plant_factor(parameter: str, level: float) -> dict[str, Any]:
    return {"params": CartPoleParams().scaled(**{parameter: level})}


def _param_noise(level: float) -> dict[str, Any]:
    return {"param_noise": level}


def _corner_plant(factors: tuple[float, float, float]) -> dict[str, Any]:
    m_p, m_c, length = factors
    return {"params": CartPoleParams().scaled(m_p=m_p, m_c=m_c, L=length)}


def _obs_noise(level: float) -> dict[str, Any]:
    return {"obs_noise": level}


def _action_delay(level: float) -> dict[str, Any]:
    return {"action_delay": int(round(level))}


def _actuator_limit(level: float) -> dict[str, Any]:
    return {"actuator_limit": level}


@dataclass(frozen=True)
class Sweep:
    """One robustness sweep.

    Attributes:
        name: the command-line name.
        description: one line, with the unit of the level.
        env_kwargs: ``level -> CartPoleEnv keyword arguments`` (on top of the
            nominal scenario: the thesis's ``0.4 sin t``, the nominal plant);
            for a corner sweep ``(f_mp, f_mc, f_L) -> keyword arguments``.
        levels: increasing, both end points included.
        nominal: the level of the nominal scenario (one of ``levels``).
        harder: ``"up"`` (larger levels are harder), ``"down"`` or ``"both"``
            (both sides of the nominal level, e.g. a mass factor).
        tasks: the tasks it runs on.
        log_scale: the levels are log-spaced (the figures' x axis).
        quick_levels: the levels of a quick run (a subset, with the nominal).
        corners: the level is a relative box ``r`` and a cell is the worst of
            its 8 corners (:func:`worst_corner`) instead of one env setting.
        unit: the level's unit, for axes and tables.
    """

    name: str
    description: str
    env_kwargs: Callable[[float], dict[str, Any]]
    levels: tuple[float, ...]
    nominal: float
    harder: str = "up"
    tasks: tuple[str, ...] = ALL_TASKS
    log_scale: bool = False
    quick_levels: tuple[float, ...] = ()
    corners: bool = False
    unit: str = ""

    def __post_init__(self) -> None:
        levels = tuple(float(v) for v in self.levels)
        if len(levels) < 2 or any(b <= a for a, b in zip(levels, levels[1:])):
            raise ValueError(f"Sweep {self.name!r}: levels must be >= 2 strictly increasing numbers, got {levels}")
        if self.nominal not in levels:
            raise ValueError(f"Sweep {self.name!r}: nominal {self.nominal!r} must be one of the levels {levels}")
        if self.harder not in HARDER:
            raise ValueError(f"Sweep {self.name!r}: harder must be one of {HARDER}, got {self.harder!r}")
        quick = tuple(float(v) for v in self.quick_levels) or (self.nominal, levels[-1])
        if any(v not in levels for v in quick) or self.nominal not in quick:
            raise ValueError(f"Sweep {self.name!r}: quick_levels must be levels including the nominal, got {quick}")
        unknown = [t for t in self.tasks if t not in TASKS]
        if unknown or not self.tasks:
            raise ValueError(f"Sweep {self.name!r}: tasks must be names of {tuple(TASKS)}, got {self.tasks}")
        object.__setattr__(self, "levels", levels)
        object.__setattr__(self, "quick_levels", tuple(sorted(quick)))


# Each range below was set by quick runs on the square task (seeds
# 5000..5007, every baseline and the shipped PPO), then checked on the
# stabilise and track tasks (4 seeds) and extended where lqr or ppo still
# held on there; the comment beside it says
# where each policy broke (a rate: the success rate at that level). The ranges
# reach the level where every policy fails, or a physical limit said there.
# pendulum-smc controls the pendulum only and loses the cart at every level of
# every cart task (success <= 25 % throughout): it is left out of the "every
# policy fails" reasoning.
SWEEPS: dict[str, Sweep] = {s.name: s for s in (
    Sweep("sine-amplitude", "amplitude A of the disturbance d = A sin t, m/s^2", _sine_amplitude,
          # Square: lqr fails from 4, ppo from 8, asmc 12 % at 8, smc / smc-sign
          # survive 8 and fail at 12, asmc-thesis 62 % at 12; all fail at 16.
          # Stabilise: ppo 88 % at 24 and fails at 32, lqr survives 32 and
          # fails at 48, past the 45 m/s^2 (50 N / 1.1 kg) the actuator can
          # give the cart: the physical limit.
          grid(0.4, np.linspace(2.0, 16.0, 8), np.linspace(24.0, 48.0, 4)), 0.4, "up",
          quick_levels=(0.4, 8.0, 48.0), unit="m/s^2"),
    Sweep("sine-frequency", f"angular frequency w of d = {FREQUENCY_SWEEP_AMPLITUDE:g} sin(w t), rad/s",
          _sine_frequency,
          # At A = 6: lqr fails below 3 rad/s; every other law survives
          # 0.1..30 (at A = 8 asmc and ppo fail at 1 rad/s only). The end
          # points are physical limits: below 0.1 rad/s the period (63 s)
          # exceeds the longest horizon (60 s), so d is a quasi-constant bias;
          # at 30 rad/s the disturbance moves the state by about A / w^2 = 7 mm.
          grid(np.geomspace(0.1, 1.0, 4), np.geomspace(1.0, 30.0, 6)), 1.0, "both", log_scale=True,
          quick_levels=(0.1, 1.0, 30.0), unit="rad/s"),
    Sweep("noise-bound", "bound D of the smooth bounded noise |d| <= D (bandwidth 5 rad/s), m/s^2", _noise_bound,
          # lqr 62 % at 8; at 32 smc 38 %, smc-sign 50 %, asmc 0, asmc-thesis
          # 88 %, lqr 50 %, ppo 62 %; at 48 all <= 38 %; all fail at 64, past
          # the 45 m/s^2 (50 N / 1.1 kg) the actuator can give the cart.
          grid(0.4, np.linspace(8.0, 64.0, 8)), 0.4, "up", quick_levels=(0.4, 32.0, 64.0), unit="m/s^2"),
    Sweep("mass-pole", "factor of the true pole mass m_p (controllers keep the nominal 0.1 kg)",
          partial(_plant_factor, "m_p"),
          # asmc and lqr survive 3x and fail at 10x; smc, smc-sign and
          # asmc-thesis survive 10x and fail at 15x (asmc-thesis 12 %); ppo
          # survives 15x and fails at 20x on the square task; on stabilise lqr
          # 50 % at 60x, ppo 38 % at 100x: the range ends at 100x. The light
          # end is a physical limit: every policy survives 0.01x, the pole's
          # coupling to the cart, m_p / (m_p + m_c), is already 1 % at 0.1x.
          grid(np.geomspace(0.1, 1.0, 4), np.geomspace(1.0, 100.0, 7)), 1.0, "both", log_scale=True,
          quick_levels=(0.1, 1.0, 100.0), unit="x nominal"),
    Sweep("mass-cart", "factor of the true cart mass m_c (controllers keep the nominal 1 kg)",
          partial(_plant_factor, "m_c"),
          # Heavier: smc, smc-sign, asmc and lqr survive 1.5x and fail at 2x,
          # asmc-thesis and ppo survive 2x and fail at 3x (square); lqr and ppo
          # survive 4x and fail at 10x on stabilise. Lighter: asmc-thesis
          # 88 % and ppo 38 % at 0.03x; at 0.01x every sliding-mode law and ppo
          # <= 50 %, asmc-thesis and ppo <= 25 % at 0.003x. lqr survives even
          # 0.001x, where the physical limit ends the range: a 1 g cart under
          # a 100 g pole is a pole on a massless pivot.
          grid(np.geomspace(0.001, 1.0, 7), np.geomspace(1.0, 10.0, 7)), 1.0, "both", log_scale=True,
          quick_levels=(0.001, 1.0, 10.0), unit="x nominal"),
    Sweep("length", "factor of the true pole half-length L (controllers keep the nominal 0.5 m)",
          partial(_plant_factor, "L"),
          # Longer: lqr and ppo fail at 1.5x; smc and smc-sign survive 2x and
          # fail at 3x, asmc 62 % and asmc-thesis 75 % at 3x; all fail at 10x.
          # Shorter: asmc, asmc-thesis, lqr and ppo survive 0.1x and fail at
          # 0.03x, smc and smc-sign survive 0.03x; all fail at 0.01x.
          grid(np.geomspace(0.01, 1.0, 5), np.geomspace(1.0, 10.0, 7)), 1.0, "both", log_scale=True,
          quick_levels=(0.01, 1.0, 10.0), unit="x nominal"),
    Sweep("mismatch-box", "relative box r: m_p, m_c, L each scaled by U(1 - r, 1 + r) at every reset",
          _param_noise,
          # lqr 88 % from 0.2; at 0.9 every law but asmc-thesis 88 %,
          # asmc-thesis 100 %. 0.9 is the physical limit: r < 1 keeps every
          # mass and length positive (0.9 leaves a tenth of each).
          grid(np.linspace(0.0, 0.9, 10)), 0.0, "up", quick_levels=(0.0, 0.5, 0.9)),
    Sweep("mismatch-box-worst", "relative box r: the worst of the 8 corner plants (1 +- r) m_p, m_c, L",
          _corner_plant,  # called with a corner's factors, see box_corners
          # Quick run (4 seeds, r = 0, 0.5, 0.9): on the square task every
          # policy but asmc-thesis fails the worst corner at 0.5, asmc-thesis
          # at 0.9; on stabilise asmc, asmc-thesis and ppo hold 0.5, and all
          # fail at 0.9. The corners' single factors already break them
          # (1.5x L breaks lqr and ppo, 2x m_c every law but asmc-thesis and ppo).
          grid(np.linspace(0.0, 0.9, 10)), 0.0, "up", quick_levels=(0.0, 0.5, 0.9), corners=True),
    Sweep("sensor-noise", "scale s of the Gaussian observation noise, std = s x (0.01 rad, 0.05 rad/s, 0.01 m, "
          "0.05 m/s)", _obs_noise,
          # Quick run (4 seeds each task, levels 0, 1, 2, 4, ..., 256): on the
          # square task lqr 25 % at 8 and ppo 75 % at 16, asmc 75 % and
          # asmc-thesis 25 % at 32, smc and smc-sign survive 32; on stabilise
          # and track lqr and ppo survive 16 and fail at 32, every
          # sliding-mode law survives 32 (asmc-thesis 50 % at 32 on track);
          # all fail at 64 on every task (an angle noise of 0.64 rad std).
          grid(0.0, np.geomspace(1.0, 64.0, 13)), 0.0, "up", quick_levels=(0.0, 16.0, 64.0),
          unit="x default std"),
    Sweep("delay", "delay of the applied force, control periods (0.01 s each)", _action_delay,
          # Quick run (8 seeds each task): square: lqr survives 1 and fails at
          # 2, ppo survives 3, asmc-thesis 4, asmc 6, smc and smc-sign 9, all
          # fail at 10. Stabilise and track: lqr and ppo survive 4-5 and fail
          # at 6-7, asmc-thesis 4-5, asmc 6, smc and smc-sign 9 (<= 75 % at
          # 10); all fail at 11. One-period steps up to 12 resolve that; the
          # range ends at 0.24 s: the upright pole's unstable eigenvalue is
          # about 4 rad/s (time constant 0.25 s).
          grid(np.linspace(0.0, 12.0, 13), 16.0, 24.0), 0.0, "up", quick_levels=(0.0, 6.0, 24.0),
          unit="periods"),
    Sweep("actuator-limit", "saturation of the applied force, N (the action still means a * 50 N)", _actuator_limit,
          # Quick run (8 seeds each task): square: lqr survives 39.7 N and
          # fails at 31.5, ppo 19.9, smc, smc-sign and asmc-thesis 10-12.6,
          # asmc 7.9; stabilise and track: every law survives 7.9-15.8 N and
          # is below 90 % at 5 N; every policy is at or below 12 % from 1.26 N
          # down. The range ends at 0.5 N: cancelling the nominal 0.4 m/s^2
          # on the 1.1 kg cart and pole takes 0.44 N. Denser steps from 5 N up,
          # where the breaking points lie.
          grid(np.geomspace(0.5, 5.0, 6), np.geomspace(5.0, MAX_FORCE, 11)), MAX_FORCE, "down", log_scale=True,
          quick_levels=(0.5, 5.0, MAX_FORCE), unit="N"),
)}


# ----------------------------------------------------- region of attraction


STATE_AXES: dict[str, tuple[int, str]] = {"theta": (0, "rad"), "theta_dot": (1, "rad/s"), "x": (2, "m"),
                                          "x_dot": (3, "m/s")}


@dataclass(frozen=True)
class RoaGrid:
    """A grid of initial states for the region of attraction.

    The two named state components run over ``low..high`` (``np.linspace``,
    end points included) on a ``points x points`` grid; the other two are 0.
    Episodes run on ``task`` with no disturbance.
    """

    name: str
    axes: tuple[str, str]
    low: tuple[float, float]
    high: tuple[float, float]
    points: int = 41
    quick_points: int = 9
    task: str = "stabilise"

    def __post_init__(self) -> None:
        if any(a not in STATE_AXES for a in self.axes) or self.axes[0] == self.axes[1]:
            raise ValueError(f"RoaGrid {self.name!r}: axes must be two of {tuple(STATE_AXES)}, got {self.axes}")
        if any(hi <= lo for lo, hi in zip(self.low, self.high)):
            raise ValueError(f"RoaGrid {self.name!r}: low must be < high, got {self.low} and {self.high}")

    def values(self, points: int) -> tuple[np.ndarray, np.ndarray]:
        """The two axes' grid values."""
        return (np.linspace(self.low[0], self.high[0], points), np.linspace(self.low[1], self.high[1], points))

    def initial_states(self, points: int) -> np.ndarray:
        """``(points * points, 4)`` initial states, first axis slowest (``indexing="ij"``)."""
        first, second = np.meshgrid(*self.values(points), indexing="ij")
        states = np.zeros((points * points, 4))
        states[:, STATE_AXES[self.axes[0]][0]] = first.ravel()
        states[:, STATE_AXES[self.axes[1]][0]] = second.ravel()
        return states

    @property
    def extent(self) -> float:
        """The grid's area, in the product of the axes' units."""
        return float((self.high[0] - self.low[0]) * (self.high[1] - self.low[1]))

    @property
    def area_unit(self) -> str:
        return f"{STATE_AXES[self.axes[0]][1]} x {STATE_AXES[self.axes[1]][1]}"


ROA_GRIDS: dict[str, RoaGrid] = {g.name: g for g in (
    # theta spans the whole range the task allows (|theta| > pi/2 is a
    # fall), and so does x (|x - x_d| > 10 m is lost). theta_dot: at theta =
    # 0 the sliding-mode laws hold 6 rad/s and lose 8, lqr and ppo lose 6; at
    # theta = -1.5 rad the sliding-mode laws hold theta_dot = 10 rad/s (back
    # towards upright) and lose 12, so the band ends inside +-12 rad/s.
    RoaGrid("roa-theta-theta_dot", ("theta", "theta_dot"), (-math.pi / 2, -12.0), (math.pi / 2, 12.0)),
    RoaGrid("roa-theta-x", ("theta", "x"), (-math.pi / 2, -10.0), (math.pi / 2, 10.0)),
)}

ROA = "roa"
SWEEP_NAMES: tuple[str, ...] = (*SWEEPS, ROA)
"""The names ``--sweeps`` accepts: every :data:`SWEEPS` entry and ``"roa"`` (both grids)."""


def roa_area(success: np.ndarray, roa: RoaGrid) -> float:
    """The region of attraction's area: the fraction of grid points that
    succeed times the grid's extent (unit :attr:`RoaGrid.area_unit`)."""
    s = np.asarray(success, dtype=bool)
    if s.ndim != 2 or s.shape[0] != s.shape[1] or s.size == 0:
        raise ValueError(f"success must be a square 2-D grid, got shape {s.shape}")
    return float(s.mean() * roa.extent)


# ----------------------------------------------------------- breaking point


@dataclass(frozen=True)
class BreakingPoint:
    """Where a policy breaks in one direction of a sweep.

    Attributes:
        direction: ``"up"`` or ``"down"`` (the way the walk went).
        level: the last survived level before the first failed one; ``None``
            if the walk's first level already failed.
        success, success_lo, success_hi: that level's success rate and Wilson
            95 % interval (NaN if ``level`` is ``None``).
        first_failure: the first failed level, ``None`` if every level of the
            walk was survived (the breaking point lies beyond the range).
    """

    direction: str
    level: float | None
    success: float
    success_lo: float
    success_hi: float
    first_failure: float | None

    @property
    def in_range(self) -> bool:
        """The policy failed somewhere in the range."""
        return self.first_failure is not None

    def row(self, sweep: str, task: str, policy: str) -> dict[str, Any]:
        """Its row of ``breaking_points.csv`` for that sweep (or search), task and policy."""
        return {"sweep": sweep, "task": task, "policy": policy, "direction": self.direction,
                "breaking_point": self.level, "success": self.success, "success_lo": self.success_lo,
                "success_hi": self.success_hi, "first_failure": self.first_failure, "in_range": self.in_range}


def curves(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, str, str], list[Mapping[str, Any]]]:
    """Cell rows by (sweep, task, policy), in first-seen order, each curve's cells by level."""
    groups: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["sweep"], row["task"], row["policy"]), []).append(row)
    return {key: sorted(cells, key=lambda r: r["level"]) for key, cells in groups.items()}


def _walk(direction: str, order: Sequence[int], levels: Sequence[float], successes: Sequence[int],
          episodes: Sequence[int], threshold: float) -> BreakingPoint:
    last_survived: int | None = None
    first_failed: int | None = None
    for i in order:
        if successes[i] / episodes[i] < threshold:
            first_failed = i
            break
        last_survived = i
    first_failure = None if first_failed is None else float(levels[first_failed])
    if last_survived is None:
        return BreakingPoint(direction, None, math.nan, math.nan, math.nan, first_failure)
    k, n = int(successes[last_survived]), int(episodes[last_survived])
    lo, hi = wilson_interval(k, n)
    return BreakingPoint(direction, float(levels[last_survived]), k / n, lo, hi, first_failure)


def breaking_point(levels: Sequence[float], successes: Sequence[int], episodes: Sequence[int], harder: str,
                   nominal: float | None = None, threshold: float = SURVIVAL_RATE) -> tuple[BreakingPoint, ...]:
    """The breaking point(s) of one policy on one sweep.

    Args:
        levels: the sweep's levels, increasing.
        successes, episodes: per level, the successful and total episodes.
        harder: ``"up"`` walks from the smallest level upwards, ``"down"`` from
            the largest downwards, ``"both"`` from ``nominal`` both ways.
        nominal: the start of a ``"both"`` walk (one of ``levels``).
        threshold: the survival rate (default :data:`SURVIVAL_RATE`).

    Returns:
        One :class:`BreakingPoint` (``"up"`` / ``"down"``), or two (down, up) for ``"both"``.
    """
    n = len(levels)
    if not (len(successes) == len(episodes) == n) or n == 0:
        raise ValueError(f"levels, successes and episodes must have one equal non-zero length, got "
                         f"{n}, {len(successes)}, {len(episodes)}")
    if any(b <= a for a, b in zip(levels, levels[1:])):
        raise ValueError(f"levels must be strictly increasing, got {list(levels)}")
    if any(e < 1 or not 0 <= s <= e for s, e in zip(successes, episodes)):
        raise ValueError(f"need 0 <= successes <= episodes and episodes >= 1, got {list(successes)} of "
                         f"{list(episodes)}")
    walk = partial(_walk, levels=levels, successes=successes, episodes=episodes, threshold=threshold)
    if harder == "up":
        return (walk("up", range(n)),)
    if harder == "down":
        return (walk("down", range(n - 1, -1, -1)),)
    if harder != "both":
        raise ValueError(f"harder must be one of {HARDER}, got {harder!r}")
    if nominal not in levels:
        raise ValueError(f"nominal must be one of the levels for harder='both', got {nominal!r}")
    k = list(levels).index(nominal)
    return walk("down", range(k, -1, -1)), walk("up", range(k, n))


# ------------------------------------------------------------ worst corner


def box_corners(r: float) -> list[tuple[float, float, float]]:
    """The distinct corners ``(f_mp, f_mc, f_L)`` of the relative box ``r``:
    each factor ``1 - r`` or ``1 + r``, 8 corners for ``0 < r < 1`` (one, the
    nominal plant, at ``r = 0``), in ``itertools.product`` order."""
    if not isinstance(r, (int, float, np.integer, np.floating)) or not 0.0 <= r < 1.0:
        raise ValueError(f"r must be a number in [0, 1), got {r!r}")
    corners = itertools.product((1.0 - r, 1.0 + r), repeat=3)
    return list(dict.fromkeys(tuple(float(f) for f in c) for c in corners))


def worst_corner(r: float, evaluate: Callable[[tuple[float, float, float]], Mapping[str, Any]],
                 metric: str = "rmse_x_mean") -> tuple[tuple[float, float, float], Mapping[str, Any]]:
    """The worst corner of the box ``r`` and its evaluation.

    Args:
        r: the relative box.
        evaluate: ``corner -> row`` with ``"success"`` (a rate) and ``metric``.
        metric: the tie-breaker, higher is worse (NaN counts as best).

    Returns:
        ``(corner, row)`` of the lowest success rate, then the highest
        ``metric``; the first such corner in :func:`box_corners` order.
    """
    best: tuple[tuple[float, float, float], Mapping[str, Any]] | None = None
    best_key: tuple[float, float] | None = None
    for corner in box_corners(r):
        row = evaluate(corner)
        value = float(row[metric])
        key = (float(row["success"]), -value if not math.isnan(value) else math.inf)
        if best_key is None or key < best_key:
            best, best_key = (corner, row), key
    assert best is not None
    return best


def corner_label(corner: tuple[float, float, float]) -> str:
    """``"m_p*0.5 m_c*1.5 L*0.5"``."""
    return " ".join(f"{name}*{f:.6g}" for name, f in zip(("m_p", "m_c", "L"), corner))


# ------------------------------------------------------------ the harness


def _full_record_summary(r: Any) -> CellEpisodes:
    """:class:`EpisodeSummaries`'s result from a full :class:`~smc_gym.rollouts.Rollouts`."""
    rows = np.arange(r.n_episodes)
    final = r.state[rows, r.length]
    error = final[:, 2] - r.reference[rows, r.length, 0]
    in_band = ~r.terminated & (np.abs(error) <= SETTLE_POSITION) & (np.abs(final[:, 0]) <= SETTLE_ANGLE)
    return CellEpisodes(metrics=episode_metrics(r), in_band=in_band, steps=np.asarray(r.length, dtype=np.int64))


RECORDS = ("summaries", "rollouts")
MAX_BATCH_ENVS = 4096
"""At most this many envs in one batch of :func:`run_cells` with
:class:`EpisodeSummaries` (~150 bytes per env whatever the horizon): past a few
thousand envs a step's fixed cost (the policy call, the loop) is a small share
of its time. More cells run as several batches; no number depends on it (tested)."""
BATCH_ENV_STEPS = 3_000_000
"""At most this many env-steps (envs x steps per episode) in one batch of
:func:`run_cells` with the full record (~100 bytes per env-step, so a batch
stays under ~300 MB)."""


def _cell_batches(n_cells: int, n_seeds: int, max_steps: int, record: str = "summaries") -> list[range]:
    """Consecutive cells grouped so that each batch holds at most :data:`MAX_BATCH_ENVS` envs
    (the full record: at most :data:`BATCH_ENV_STEPS` env-steps)."""
    if record == "summaries":
        per_batch = max(1, MAX_BATCH_ENVS // max(1, n_seeds))
    else:
        per_batch = max(1, BATCH_ENV_STEPS // max(1, n_seeds * max_steps))
    return [range(k, min(n_cells, k + per_batch)) for k in range(0, n_cells, per_batch)]


def run_cells(policy: Any, task: str, settings: Sequence[Mapping[str, Any]], seeds: Sequence[int],
              initial_states: np.ndarray | None = None, record: str = "summaries") -> list[CellEpisodes]:
    """Run cells that share a policy, a task and the reset seeds: ``policy``
    on ``task`` with each of the env ``settings`` (CartPoleEnv keyword
    arguments over the nominal scenario), every one on the same ``seeds``.

    Every setting x seed runs in one :func:`smc_gym.evaluation.run_batch`
    (one vector env whose envs differ in their settings, the policy called
    once per step for all of them); more than :data:`MAX_BATCH_ENVS` envs run
    as several batches. Settings may therefore differ only in what a vector
    env's envs may (plant, disturbance, parameter noise, sensors, actuator).
    Settings whose configurations are equal (the nominal level of several
    sweeps, say) run once: the same configuration and seeds give the same episodes.

    Args:
        policy: a built policy (``predict``), already made from the nominal model, or a policy
            spec (:mod:`smc_gym.policy_spec`: ``"lqr"``, ``"mypkg.control:make_pd"``, a checkpoint
            folder), built here (:func:`build_policy`).
        task: a task name.
        settings: one mapping of env keyword arguments per cell (a sweep level's, a corner's).
        seeds: consecutive reset seeds, one per episode.
        initial_states: ``(len(seeds), 4)`` initial states (the seeds then fix
            only the parameters and the disturbance), or ``None``: each seed's draw.
        record: ``"summaries"`` (:class:`EpisodeSummaries`, the default) or
            ``"rollouts"`` (the full record, then its metrics): the same results.

    Returns:
        One :class:`CellEpisodes` per setting, in order.
    """
    if record not in RECORDS:
        raise ValueError(f"record must be one of {RECORDS}, got {record!r}")
    from .policy_spec import PolicySpec

    if isinstance(policy, (str, PolicySpec)):
        policy = build_policy("", task, spec=policy)
    seeds = [int(s) for s in seeds]
    if not seeds or seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError(f"seeds must be non-empty and consecutive, got {seeds[:5]}...")
    if initial_states is not None:
        initial_states = np.asarray(initial_states, dtype=np.float64)
        if initial_states.shape != (len(seeds), 4):
            raise ValueError(f"initial_states must have shape ({len(seeds)}, 4), got {initial_states.shape}")
    wanted = [EnvConfig(**env_kwargs_of(task, "nominal", **dict(env_kwargs))) for env_kwargs in settings]
    configs = list(dict.fromkeys(wanted))
    cells: list[CellEpisodes] = []
    n = len(seeds)
    for batch in _cell_batches(len(configs), n, configs[0].max_steps if configs else 1, record):
        k = len(batch)
        options = None if initial_states is None else {"state": np.tile(initial_states, (k, 1))}
        recorder = EpisodeSummaries() if record == "summaries" else RecordRollouts(task=task, diagnostics=False)
        ran = run_batch({"policy": policy}, [configs[j] for j in batch], seeds, recorder=recorder, options=options)
        episodes = ran.result if record == "summaries" else _full_record_summary(ran.result)
        cells.extend(episodes.block(j * n, (j + 1) * n) for j in range(k))
    by_config = dict(zip(configs, cells))
    return [by_config[config] for config in wanted]


# The metric columns of a cell (success has its own columns).
METRIC_COLUMNS: tuple[str, ...] = tuple(f"{m}_{a}" for m in (*METRICS, *DERIVED) if m != "success"
                                        for a in ("mean", "worst10"))
CELL_COLUMNS: tuple[str, ...] = ("episodes", "successes", "success", "success_lo", "success_hi", *METRIC_COLUMNS)


def cell_row(episodes: CellEpisodes) -> dict[str, Any]:
    """The summary of a cell: episodes, successes, the success rate with its
    Wilson 95 % interval, and :data:`METRIC_COLUMNS` (:func:`smc_gym.metrics.aggregate`)."""
    success = np.asarray(episodes.metrics["success"])
    n, k = int(success.size), int(np.sum(success == 1.0))
    lo, hi = wilson_interval(k, n)
    summary = aggregate(episodes.metrics)
    return {"episodes": n, "successes": k, "success": k / n, "success_lo": lo, "success_hi": hi,
            **{c: summary[c] for c in METRIC_COLUMNS}}


# ----------------------------------------------------------------- policies

def build_policy(name: str, task: str, checkpoint: str | None = None, trust: bool = False,
                 spec: str | None = None) -> Any:
    """The policy ``name`` for ``task``, from the nominal model: a baseline of
    :data:`smc_gym.controllers.BASELINES`, the RL checkpoint folder ``checkpoint``
    (:func:`smc_gym.checkpoints.load` with ``trust``: one load per worker process and checkpoint; a
    policy is pure, its state travels in predict's state argument, so sharing it between cells is safe),
    or the policy spec ``spec`` (:func:`smc_gym.policy_spec.build`: a ``module:callable`` is imported
    here, in the worker, from its text; a checkpoint folder; ``name`` is then its label only)."""
    from .controllers import BASELINES
    from .evaluation import make_env

    if spec is not None:
        from .policy_spec import build, parse_spec

        parsed = parse_spec(spec)
        if parsed.kind == "folder":
            import torch

            torch.set_num_threads(1)
        return build(parsed, task, make_env(task), trust=trust)
    if checkpoint is not None:
        # One torch thread per worker: the workers are the parallelism, and a
        # batch of a few hundred observations gains nothing from more threads.
        import torch

        from .checkpoints import load

        torch.set_num_threads(1)
        return load(checkpoint, trust=trust)
    if name not in BASELINES:
        raise ValueError(f"policy must be one of {tuple(BASELINES)} or come with a checkpoint, got {name!r}")
    return BASELINES[name](make_env(task))


# --------------------------------------------------------------------- jobs


def sweeps_job(task: str, policy: str, sweeps: Sequence[tuple[str, Sequence[float]]], seeds: tuple[int, ...],
               checkpoint: str | None = None, trust: bool = False, spec: str | None = None) -> list[dict[str, Any]]:
    """One row per level of several sweeps (``(sweep, levels)`` pairs) on one
    task and policy, in that order: labels, ``detail`` (the worst corner, for a
    corner sweep) and :func:`cell_row`. Every episode of every level (every
    corner of every level, for a corner sweep) runs in the batches of one
    :func:`run_cells` call, which runs a configuration that several sweeps
    share (the nominal plant) once. A pure function of its arguments (worker
    processes run it); ``seeds`` as from :func:`smc_gym.evaluation.episode_seeds`; ``trust`` and
    ``spec`` as :func:`build_policy`'s."""
    built = build_policy(policy, task, checkpoint, trust, spec)
    # Per sweep and level: the settings of its cells (a corner sweep: its corners').
    plan = []
    for sweep, levels in sweeps:
        s = SWEEPS[sweep]
        for level in levels:
            corners = box_corners(level) if s.corners else None
            plan.append((sweep, level, corners, [s.env_kwargs(c) for c in corners] if s.corners
                         else [s.env_kwargs(level)]))
    cells = iter(run_cells(built, task, [kwargs for *_, settings in plan for kwargs in settings], seeds))
    rows = []
    for sweep, level, corners, _ in plan:
        if corners is None:
            detail, row = "", cell_row(next(cells))
        else:
            by_corner = {c: cell_row(next(cells)) for c in corners}
            corner, row = worst_corner(level, by_corner.__getitem__)
            detail = corner_label(corner)
        rows.append({"sweep": sweep, "task": task, "policy": policy, "level": float(level), "detail": detail, **row})
    return rows


def roa_job(grid_name: str, policy: str, points: int, first_row: int, n_rows: int, seed: int,
            checkpoint: str | None = None, trust: bool = False, spec: str | None = None) -> np.ndarray:
    """Rows ``first_row .. first_row + n_rows - 1`` of a region-of-attraction
    grid of ``points x points``: ``(n_rows, points)`` bool, True where the
    episode from that initial state succeeds inside the settling band.
    Grid point ``k`` (flat, row-major) runs on reset seed ``seed + k``; ``trust`` and ``spec`` as
    :func:`build_policy`'s."""
    roa = ROA_GRIDS[grid_name]
    states = roa.initial_states(points)[first_row * points:(first_row + n_rows) * points]
    built = build_policy(policy, roa.task, checkpoint, trust, spec)
    first = seed + first_row * points
    (cell,) = run_cells(built, roa.task, [{"disturbance": "none"}], range(first, first + len(states)), states)
    return cell.in_band.reshape(n_rows, points)
