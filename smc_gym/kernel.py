"""The compiled step: one control period of a batch of envs in one call.

The definition of a batch's step is the env-by-env loop
:func:`smc_gym.batch_physics.reference_step`: for each env, the single env's
Python step (:func:`smc_gym.dynamics.advance`, then
:func:`smc_gym.tasks.failure_code`, :func:`smc_gym.tasks.step_reward` and
the observation). Read that first; this module is its optimisation, and gives
its bits (``tests/test_kernel.py`` steps random batches through both, serial
and threaded, and compares every array with ``np.array_equal``).

:func:`step_envs` takes the envs in blocks of :data:`BLOCK`, each in three
passes: each env's start (delay line, force, the kept sine and cosine, below)
gathered into a thread's :class:`Scratch`; the RK4 stages one stage at a time
over the block (:func:`_rk4_substep`, whose loops LLVM vectorises); the
reward, failure and observation env by env. :func:`single_step` is the single
env's step, one env given as Python floats. The Python functions of
:data:`COMPILED` are compiled by numba as they are (plain float arithmetic,
``math.sin``/``math.cos``): there is no second copy of the equations. Without
``fastmath`` numba keeps IEEE semantics (no reassociation, no fused
multiply-add) and calls the same libm ``sin``/``cos`` as Python's ``math``
module (or libm's ``sincos`` for a sine and a cosine of one angle, which
gives their bits), so a compiled step gives the bits of the Python one.
Physics and integrator: ``docs/physics.md``.

The inputs are named structures: :class:`BatchState`, :class:`Restarts`,
:class:`Signals`, the :class:`~smc_gym.dynamics.Plant` of each env,
:class:`~smc_gym.config.StepSettings`, :class:`~smc_gym.config.TaskLimits`,
:class:`~smc_gym.actuator.ActuatorAndSensors`, and the outputs a
:class:`StepResult`. They cross into the compiled function as plain tuples
(numba dispatches a named tuple about 2.5 us slower than a plain one, a fifth
of a 16-env step) and are named again on its first line.

Each env's angle at the end of a step, with its sine and cosine, stays in an
array the vector env keeps (``pole_trig``): the reward takes that cosine, and
the env's next step starts its first RK4 stage from the pair instead of
calling libm again (:func:`smc_gym.dynamics.rk4_step_from_trig`): one of
the step's nine sine or cosine calls fewer.

What does not depend on the state comes in precomputed: the disturbance at
the RK4 stage times and the reference ``(x_d, x_dot_d)``, either tabulated on
the step grid (one column per step index, shared by every env: a sine, a
square wave) or evaluated for this step (one column per env: a random
disturbance such as ``BoundedNoise``, or a horizon too long to tabulate).

Batches of at least :data:`PARALLEL_MIN_ENVS` envs run on numba's threads
(``prange``; see there for when not to); each env's arithmetic is independent
of the others', so the results never depend on the number of threads.

A new episode (Gymnasium's autoreset) starts inside the kernel too: a
restarted env takes the next of its initial states drawn ahead
(:class:`smc_gym.episode_draws.EpisodeDraws`), at time 0, with an empty delay
line; :class:`smc_gym.batch_physics.BatchPhysics` prepares in Python only what
a new episode draws beyond that (a plant, a disturbance realisation).

This module imports numba; :mod:`smc_gym` imports it only when an env steps
for the first time (or a vector env is built). Compiled code is cached on disk
(``cache=True``, in ``__pycache__`` beside this file): the first run after an
edit compiles, later runs load it (``benchmarks/run.py``, row "kernel first
run vs cached run", measures both).
"""

from __future__ import annotations

import hashlib
import inspect
import math
import time
from typing import Any, NamedTuple

import numba
import numpy as np
from numba.extending import register_jitable

from . import actuator, dynamics, tasks
from .actuator import ActuatorAndSensors
from .batch_step import BatchState, Restarts, Signals, StepResult
from .config import StepSettings, TaskLimits
from .dynamics import Plant

# The smallest batch that may run on numba's threads (prange), if numba may
# use more than one (NUMBA_NUM_THREADS, default: the CPU count); None: never.
# Measured on the 2-core benchmark machine, idle (benchmarks/run.py --profile):
# the kernel at 1024 envs takes about 46 us on two threads against 74 us on
# one; below about 512 envs the threads' start eats their gain.
PARALLEL_MIN_ENVS: int | None = 512

# Read once: numba.get_num_threads() costs 0.6 us, 5 % of a 16-env step.
_MAX_THREADS: int = numba.config.NUMBA_NUM_THREADS


class ThreadChoice:
    """Whether a large batch runs on the threads: where they pay, as measured
    while the process runs.

    Threads pay on idle cores only. When other processes keep the cores busy,
    a threaded step waits at its end for a worker thread the scheduler has not
    run yet: at load 4-6 on the 2 cores of the benchmark machine, 650- and
    1024-env steps take 6-24 ms on two threads against 50-90 us on one. So
    the serial cost per env is
    measured first (two serial steps per ``substeps``, the first of which
    loads the compiled code and is not counted), and :attr:`LOSSES` threaded
    steps in a row slower than it send the next ``backoff`` steps to one
    thread (two, because the first threaded step after a serial stretch also
    wakes the threads, which costs tens of microseconds even on idle cores),
    the backoff doubling while the threads keep losing (at most
    :attr:`MAX_BACKOFF` steps, a few percent of lost time under steady load)
    and back to :attr:`BASE_BACKOFF` once they win. Either way the results
    are the same bits. (The worker processes of :mod:`smc_gym.runner`, which
    share the cores among themselves, run their kernels on ``job.cpus``
    threads: one, unless a job asks for more; a process whose numba threads
    are set to one runs the serial build, never the threaded one on one
    thread, whatever the mode.)

    ``mode = "always"`` runs every batch of :data:`PARALLEL_MIN_ENVS` envs or
    more on the threads, ``"never"`` none (as ``PARALLEL_MIN_ENVS = None``).
    """

    BASE_BACKOFF = 16
    MAX_BACKOFF = 4096
    LOSSES = 2
    MODES = ("auto", "always", "never")

    def __init__(self, mode: str = "auto") -> None:
        self.mode = mode
        self.serial_cost: dict[int, float] = {}  # substeps -> s per env, a moving average
        self._warmed_up: set[int] = set()  # substeps whose first serial step (with numba's load) is done
        self.skip = 0  # steps left on one thread
        self.losses = 0  # threaded steps in a row slower than one thread
        self.backoff = self.BASE_BACKOFF

    def threaded(self, n: int, substeps: int) -> bool:
        if PARALLEL_MIN_ENVS is None or n < PARALLEL_MIN_ENVS or _MAX_THREADS < 2 or self.mode == "never":
            return False
        # A process limited to one thread (smc_gym.runner's workers) takes the serial
        # build: the threaded one on one thread only adds its launch, and its compile.
        if numba.get_num_threads() < 2:
            return False
        if self.mode == "always":
            return True
        if self.mode != "auto":
            raise ValueError(f"smc_gym.kernel.THREAD_CHOICE.mode must be one of {list(self.MODES)}, "
                             f"got {self.mode!r}")
        if substeps not in self.serial_cost:
            return False
        if self.skip > 0:
            self.skip -= 1
            return False
        return True

    def record(self, threaded: bool, n: int, substeps: int, seconds: float) -> None:
        """The wall time of a step of ``n`` envs (of at least :data:`PARALLEL_MIN_ENVS`)."""
        per_env = seconds / n
        if not threaded and substeps not in self._warmed_up:  # the first call loads the compiled code
            self._warmed_up.add(substeps)
        elif not threaded:
            old = self.serial_cost.get(substeps)
            self.serial_cost[substeps] = per_env if old is None else 0.8 * old + 0.2 * per_env
        elif substeps not in self.serial_cost:  # mode "always": nothing to compare with
            return
        elif per_env > self.serial_cost[substeps]:  # the threads lost: a core was busy elsewhere
            self.losses += 1
            if self.losses >= self.LOSSES:
                self.skip, self.backoff = self.backoff, min(2 * self.backoff, self.MAX_BACKOFF)
                self.losses = 0
        else:
            self.backoff, self.losses = self.BASE_BACKOFF, 0


THREAD_CHOICE = ThreadChoice()


COMPILED = (dynamics.accelerations, dynamics.accelerations_from_trig, dynamics.derivatives,
            dynamics.derivatives_from_trig, dynamics.euler_shift, dynamics.rk4_step, dynamics.rk4_step_from_trig,
            dynamics.rk4_combine, dynamics.advance, tasks.step_reward, tasks.step_reward_from_cos,
            tasks.observable, tasks.failure_code, actuator.saturated_force, actuator.delayed_force)
"""The functions of other modules that the kernels compile (and call)."""
for _function in COMPILED:
    # Compiled as functions the kernels call, which LLVM inlines and optimises
    # across. numba's own IR inlining (inline="always") gives the same speed
    # but a many times longer first compile, growing with the depth of nested
    # calls (benchmarks/run.py's compile row times the first compile).
    register_jitable(inline="never")(_function)

# numba's cache is keyed on the file of the compiled function only; the
# kernels below capture this digest of the functions they compile from other
# modules and of the Plant whose fields they read from a column, so an edit
# there compiles them anew instead of loading stale code.
SOURCE_DIGEST = hashlib.sha256("".join(inspect.getsource(f) for f in (*COMPILED, Plant)).encode()).hexdigest()


# Envs per block: the kernel gathers a block's integrated envs into a thread's
# scratch rows (about 35 floats each) that stay in the L1 cache while its RK4
# stages pass over them.
BLOCK = 128


class Scratch(NamedTuple):
    """One thread's working memory for a block of envs, column ``j`` the
    ``j``-th integrated env of the block: named views of its rows of a
    :class:`ScratchMemory` (:func:`thread_scratch`).

    Attributes:
        start: ``(4, BLOCK)``, the state at an RK4 step's start, the new state at its end.
        rates: ``(3, 4, BLOCK)``, the stage rates k1, k2, k3.
        angle: the next stage's angle; sin, cos: its sine and cosine (on
            entry to an RK4 step: of ``start``'s angle; on exit: of the new state's).
        force: the applied force, N. applied: the clipped action.
        plant: ``(len(Plant._fields), BLOCK)``, each env's
            :class:`~smc_gym.dynamics.Plant` as a column.
        dist: ``(3 substeps, BLOCK)``, the stage disturbances.
        slot_of: int64 ``(BLOCK,)``, each env's column (negative: not integrated).
        next_slot: int64 ``(5,)``, the sort's counts (:func:`order_by_angle_range`).
    """

    start: np.ndarray
    rates: np.ndarray
    angle: np.ndarray
    sin: np.ndarray
    cos: np.ndarray
    force: np.ndarray
    applied: np.ndarray
    plant: np.ndarray
    dist: np.ndarray
    slot_of: np.ndarray
    next_slot: np.ndarray


class ScratchMemory(NamedTuple):
    """The kernel's working memory, one C block of rows per numba thread
    (the first axis): ``floats`` ``(threads, SCRATCH_ROWS + 3 substeps,
    BLOCK)`` and ``ints`` ``(threads, BLOCK + 5)``. Two arrays, not the
    eleven views of :class:`Scratch`: numba's dispatch costs about 0.25 us
    per array argument (2.5 us, a fifth of a 16-env step, for the views), so
    the compiled code makes the views (:func:`thread_scratch`)."""

    floats: np.ndarray
    ints: np.ndarray


# The fields of a Plant, a compile-time constant of the kernels (a plant's column has this many rows).
PLANT_SIZE = len(Plant._fields)

# The rows of a thread's floats, in order, by the Scratch field they hold (dist
# last: 3 rows per substep), and the first row of each (compile-time constants).
SCRATCH_LAYOUT = (("start", 4), ("rates", 12), ("angle", 1), ("sin", 1), ("cos", 1), ("force", 1),
                  ("applied", 1), ("plant", PLANT_SIZE))
SCRATCH_ROWS = sum(rows for _, rows in SCRATCH_LAYOUT)
START, RATES, ANGLE, SIN, COS, FORCE, APPLIED, PLANT = (sum(rows for _, rows in SCRATCH_LAYOUT[:k])
                                                        for k in range(len(SCRATCH_LAYOUT)))


def new_scratch(substeps: int) -> ScratchMemory:
    """Working memory for :func:`step_envs` with ``substeps``, for each of numba's threads."""
    return ScratchMemory(np.empty((_MAX_THREADS, SCRATCH_ROWS + 3 * substeps, BLOCK)),
                         np.empty((_MAX_THREADS, BLOCK + 5), np.int64))


@register_jitable(inline="never")
def thread_scratch(floats: np.ndarray, ints: np.ndarray, part: int) -> Scratch:
    """Thread ``part``'s rows of a :class:`ScratchMemory`, named (the one place
    that knows :data:`SCRATCH_LAYOUT`'s offsets)."""
    w = floats[part]
    return Scratch(start=w[START:START + 4], rates=w[RATES:RATES + 12].reshape((3, 4, BLOCK)), angle=w[ANGLE],
                   sin=w[SIN], cos=w[COS], force=w[FORCE], applied=w[APPLIED], plant=w[PLANT:PLANT + PLANT_SIZE],
                   dist=w[SCRATCH_ROWS:], slot_of=ints[part, :BLOCK], next_slot=ints[part, BLOCK:])


def _plant_at_source() -> str:
    columns = ", ".join(f"rows[{f}, j]" for f in range(PLANT_SIZE))
    return (f"def plant_at(rows, j):\n"
            f"    \"\"\"The Plant in column ``j`` of ``rows`` (a row per field, in Plant's order).\"\"\"\n"
            f"    return Plant({columns})\n")


# plant_at(rows, j) is Plant(rows[0, j], rows[1, j], ...), one element per field
# of Plant, written out here when the module loads, so that a new field needs no
# edit of this file. (Element by element: a column view per env and RK4 stage,
# Plant(*to_fixed_tuple(rows[:, j], PLANT_SIZE)), costs 7 % of the kernel at 1024 envs.)
_namespace: dict[str, Any] = {"Plant": Plant}
exec(_plant_at_source(), _namespace)  # noqa: S102  (our own source, from Plant's field count)
plant_at = register_jitable(inline="never")(_namespace["plant_at"])


# glibc's sin, cos and sincos branch on the range of |x|: a Taylor polynomial
# below 0.126, a table below 0.855, then the same two on pi/2 - |x| (a
# Taylor polynomial again above pi/2 - 0.126). Envs in random order across
# these ranges mispredict those branches: 10.7 ns a sincos call against 6.5 ns
# for angles of one range (4096 angles spread over +-1.5 rad, as random actions
# leave them). So the kernel keeps a block's envs grouped by the range of their
# angle, which a step changes rarely: it orders them, it does not change them.
ANGLE_RANGE_EDGES = (0.126, 0.85546875, math.pi / 2 - 0.126)


@register_jitable(inline="never")
def _angle_range(theta: float) -> int:
    """The range of ``|theta|`` among :data:`ANGLE_RANGE_EDGES` (0 to 3; 0 for NaN), without a branch."""
    a = abs(theta)
    low, middle, high = ANGLE_RANGE_EDGES
    return np.int64(a >= low) + np.int64(a >= middle) + np.int64(a >= high)


@register_jitable(inline="never")
def order_by_angle_range(lo: int, hi: int, state: np.ndarray, restarted: np.ndarray, held: Any,
                         slot_of: np.ndarray, next_slot: np.ndarray) -> int:
    """The scratch columns of envs ``lo`` to ``hi - 1`` that the step integrates
    (``slot_of[i - lo]``; negative for a held or restarted env), grouped by the
    range of their angle: ``0..m-1`` for the ``m`` returned, range by range and
    in env order within a range (a counting sort; ``next_slot``: 5 ints of
    scratch)."""
    next_slot[:] = 0
    for i in range(lo, hi):
        skip = restarted[i]
        if held is not None:
            skip = skip | held[i]
        code = 4 if skip else _angle_range(state[i, 0])  # 4: not integrated
        slot_of[i - lo] = code
        next_slot[code] += 1
    integrated = next_slot[0] + next_slot[1] + next_slot[2] + next_slot[3]
    next_slot[3] = next_slot[0] + next_slot[1] + next_slot[2]  # where each range starts
    next_slot[2] = next_slot[0] + next_slot[1]
    next_slot[1] = next_slot[0]
    next_slot[0] = 0
    next_slot[4] = -(hi - lo)
    for k in range(hi - lo):
        code = slot_of[k]
        slot_of[k] = next_slot[code]
        next_slot[code] += 1
    return integrated


@register_jitable(inline="never")
def _trig_pass(m: int, angle: np.ndarray, sin: np.ndarray, cos: np.ndarray) -> None:
    """``sin[j], cos[j]`` of ``angle[j]`` for the first ``m`` envs of a block
    (libm: one sincos call per env; a loop of its own, so that the stages'
    arithmetic around it has no call in its loops)."""
    for j in range(m):
        sin[j], cos[j] = math.sin(angle[j]), math.cos(angle[j])


@register_jitable(inline="never")
def _rk4_substep(m: int, k: int, h: float, work: Scratch) -> None:
    """One RK4 step of length ``h`` (the ``k``-th of a control period) for the
    first ``m`` envs of a block, in place in ``work`` (one thread's rows):
    ``dynamics.rk4_step_from_trig`` stage by stage over the envs instead of
    env by env. Each stage's loop is call-free arithmetic on contiguous rows,
    which LLVM vectorises (4 envs per instruction on AVX2; without fastmath
    each lane does the scalar IEEE operations, so the bits are the scalar
    step's), and the sines and cosines the next stage needs come from a libm
    pass between them. (Env by env, a step is one long dependent chain per env
    that the CPU cannot overlap.)"""
    start, rates, angle, sin, cos, force, plant = work.start, work.rates, work.angle, work.sin, work.cos, \
        work.force, work.plant
    d_start, d_mid, d_end = work.dist[3 * k], work.dist[3 * k + 1], work.dist[3 * k + 2]
    half = 0.5 * h
    for j in range(m):
        s = (start[0, j], start[1, j], start[2, j], start[3, j])
        r = dynamics.derivatives_from_trig(s, sin[j], cos[j], force[j], d_start[j], plant_at(plant, j))
        rates[0, 0, j], rates[0, 1, j], rates[0, 2, j], rates[0, 3, j] = r
        angle[j] = dynamics.euler_shift(s, r, half)[0]
    _trig_pass(m, angle, sin, cos)
    for stage in range(1, 3):  # k2 from k1's shift, k3 from k2's: both at the middle, k3 shifted a whole step
        shift = half if stage == 1 else h
        for j in range(m):
            s = (start[0, j], start[1, j], start[2, j], start[3, j])
            p = dynamics.euler_shift(s, (rates[stage - 1, 0, j], rates[stage - 1, 1, j], rates[stage - 1, 2, j],
                                         rates[stage - 1, 3, j]), half)
            r = dynamics.derivatives_from_trig(p, sin[j], cos[j], force[j], d_mid[j], plant_at(plant, j))
            rates[stage, 0, j], rates[stage, 1, j], rates[stage, 2, j], rates[stage, 3, j] = r
            angle[j] = dynamics.euler_shift(s, r, shift)[0]
        _trig_pass(m, angle, sin, cos)
    for j in range(m):
        s = (start[0, j], start[1, j], start[2, j], start[3, j])
        k1 = (rates[0, 0, j], rates[0, 1, j], rates[0, 2, j], rates[0, 3, j])
        k2 = (rates[1, 0, j], rates[1, 1, j], rates[1, 2, j], rates[1, 3, j])
        k3 = (rates[2, 0, j], rates[2, 1, j], rates[2, 2, j], rates[2, 3, j])
        k4 = dynamics.derivatives_from_trig(dynamics.euler_shift(s, k3, h), sin[j], cos[j], force[j], d_end[j],
                                            plant_at(plant, j))
        start[0, j], start[1, j], start[2, j], start[3, j] = dynamics.rk4_combine(s, k1, k2, k3, k4, h)
        angle[j] = start[0, j]
    _trig_pass(m, angle, sin, cos)


@register_jitable(inline="never")
def _first_bad_action(actions: np.ndarray, restarted: np.ndarray, held: Any) -> int:
    """The first env neither held nor restarted (whose actions are not read)
    whose action is NaN or infinite, or -1 (a count first, which LLVM vectorises)."""
    n = actions.shape[0]
    bad = 0
    for i in range(n):
        bad += np.int64(not np.isfinite(actions[i, 0]))
    if bad > 0:
        for i in range(n):
            if (held is None or not held[i]) and not restarted[i] and not np.isfinite(actions[i, 0]):
                return i
    return -1


@register_jitable(inline="never")
def _step_range(first: int, last: int, envs: Any, actions: np.ndarray, restarted: np.ndarray, held: Any,
                restarts: Any, signals: Any, plants: np.ndarray, settings: Any, limits: Any, sensors: Any, out: Any,
                scratch: Any, part: int) -> None:
    """Envs ``first`` to ``last - 1`` (thread ``part``'s chunk), block by
    block, in the three passes of the module docstring: the kernel's inner
    loop, one function that reads top to bottom (each pass a compiled
    function of its own, passed the named structures, makes the first compile
    longer: benchmarks/run.py's compile row). The inputs come as plain tuples
    (numba's parallel build passes no named tuple to its threads) and are
    named here."""
    envs, restarts, signals = BatchState(*envs), Restarts(*restarts), Signals(*signals)
    settings, limits, sensors, out = StepSettings(*settings), TaskLimits(*limits), ActuatorAndSensors(*sensors), \
        StepResult(*out)
    state, steps, pole_trig = envs
    work = thread_scratch(scratch[0], scratch[1], part)
    h = settings.dt / settings.substeps
    for lo in range(first, last, BLOCK):
        hi = min(lo + BLOCK, last)
        # Pass 1, over envs lo to hi - 1: a held env stays where it is, quiet
        # (no step, no reward, no termination); a restarted one starts a new
        # episode at time 0 from its next draw ahead, no force in flight; each
        # other one's start (force, state, sine and cosine, plant, stage
        # disturbances) is gathered into work, grouped by the range of its
        # angle (see _angle_range) and in env order within a range.
        m = order_by_angle_range(lo, hi, state, restarted, held, work.slot_of, work.next_slot)
        for i in range(lo, hi):
            # held is None (numba then compiles the check away) unless some env is held.
            if held is not None and held[i]:
                for q in range(4):
                    out.state[i, q] = state[i, q]
                    out.obs[i, q] = 0.0
                out.steps[i] = steps[i]
                out.time[i] = steps[i] * settings.dt
                out.reward[i], out.terminated[i], out.truncated[i], out.failure[i] = 0.0, False, False, 0
                out.force[i], out.d_start[i] = 0.0, 0.0
                out.reference[i, 0], out.reference[i, 1] = 0.0, 0.0
            elif restarted[i]:
                c = restarts.cursor[i]
                restarts.cursor[i] = c + 1
                for q in range(4):
                    out.state[i, q] = restarts.initial[i, c, q]
                out.steps[i] = 0
                for slot in range(sensors.delay_line.shape[1]):
                    sensors.delay_line[i, slot] = 0.0
                column = sensors.disturbance_offset[i] if signals.disturbance_by_step else i
                out.d_start[i] = signals.disturbance[0, column]
                out.force[i] = 0.0
            else:
                j = work.slot_of[i - lo]
                theta = state[i, 0]
                step = steps[i]
                column = sensors.disturbance_offset[i] + step if signals.disturbance_by_step else i
                out.d_start[i] = signals.disturbance[0, column]
                a = min(max(actions[i, 0], -1.0), 1.0)
                out.force[i] = actuator.delayed_force(sensors.delay_line, i, sensors.delay[i], step,
                                                      actuator.saturated_force(a, settings.max_force,
                                                                               sensors.force_limit[i]))
                for q in range(4):
                    work.start[q, j] = state[i, q]
                # The sine and cosine of the angle the step starts from: those the env's
                # last step left, where they are this angle's, else new. (Equal floats
                # have equal bits, except 0.0 and -0.0, whose sines differ.)
                if pole_trig[i, 0] == theta and theta != 0.0:
                    work.sin[j], work.cos[j] = pole_trig[i, 1], pole_trig[i, 2]
                else:
                    work.sin[j], work.cos[j] = math.sin(theta), math.cos(theta)
                work.force[j] = out.force[i]
                for f in range(PLANT_SIZE):
                    work.plant[f, j] = plants[f, i]
                for row in range(3 * settings.substeps):
                    work.dist[row, j] = signals.disturbance[row, column]
                work.applied[j] = a
                out.steps[i] = step + 1
        # Pass 2: the integrated envs' control period, stage by stage.
        for k in range(settings.substeps):
            _rk4_substep(m, k, h, work)
        # Pass 3, over the envs not held: the new state, the kept sine and
        # cosine, the reward, failure and observation.
        for i in range(lo, hi):
            if held is not None and held[i]:
                continue
            if restarted[i]:
                theta, theta_dot, x, x_dot = out.state[i, 0], out.state[i, 1], out.state[i, 2], out.state[i, 3]
                sin_theta, cos_theta = math.sin(theta), math.cos(theta)
                a = 0.0
            else:
                j = work.slot_of[i - lo]
                theta, theta_dot, x, x_dot = work.start[0, j], work.start[1, j], work.start[2, j], work.start[3, j]
                sin_theta, cos_theta = work.sin[j], work.cos[j]
                a = work.applied[j]
            # Kept for the env's next step, whose first RK4 stage needs them.
            pole_trig[i, 0], pole_trig[i, 1], pole_trig[i, 2] = theta, sin_theta, cos_theta
            step = out.steps[i]
            out.time[i] = step * settings.dt
            column = step if signals.reference_by_step else i
            x_d, x_dot_d = signals.reference[0, column], signals.reference[1, column]
            error = x - x_d
            finite = tasks.observable(theta, theta_dot, x, x_dot)
            code = 0 if restarted[i] else tasks.failure_code(theta, error, finite, limits.max_angle,
                                                             limits.max_position_error)
            out.failure[i] = code
            out.terminated[i] = code != 0
            out.truncated[i] = code == 0 and step >= settings.max_steps
            out.reward[i] = 0.0 if code != 0 or restarted[i] else tasks.step_reward_from_cos(
                cos_theta, error, a, limits.position_scale, limits.control_weight)
            out.state[i, 0], out.state[i, 1], out.state[i, 2], out.state[i, 3] = theta, theta_dot, x, x_dot
            noise = sensors.noise
            if sensors.noisy[i]:
                out.obs[i, 0], out.obs[i, 1] = theta + noise[i, 0], theta_dot + noise[i, 1]
                out.obs[i, 2], out.obs[i, 3] = error + noise[i, 2], (x_dot - x_dot_d) + noise[i, 3]
            else:
                out.obs[i, 0], out.obs[i, 1], out.obs[i, 2], out.obs[i, 3] = theta, theta_dot, error, x_dot - x_dot_d
            out.reference[i, 0], out.reference[i, 1] = x_d, x_dot_d


def _kernel(source_digest: str, threaded: bool) -> Any:
    # A closure over the digest and the flag: numba keys its cache on closure
    # variables (not on globals), so the threaded and the serial build, and any
    # edit of the compiled sources, each get their own cache entry.

    def kernel(envs, actions, restarted, held, restarts, signals, plants, settings, limits, sensors, out, chunks,
               scratch):
        _ = (source_digest, threaded)
        # Before anything is written, so that a bad action leaves every env as it was.
        bad = _first_bad_action(actions, restarted, held)
        if bad >= 0:
            return bad
        n = actions.shape[0]
        # One chunk of envs per thread (prange is range in the serial build), with its own
        # scratch; each env reads and writes only its own rows.
        for chunk in numba.prange(chunks):
            part = np.int64(chunk)  # unsigned, as prange's index is
            _step_range(n * part // chunks, n * (part + 1) // chunks, envs, actions, restarted, held, restarts,
                        signals, plants, settings, limits, sensors, out, scratch, part)
        return -1

    return kernel


# numba's parallel build compiles the loop body with numpy's error model
# whatever it is asked, and so do the others: no divisor of these equations can
# be zero (L > 0; D = (4/3) m_t - m_p cos^2 >= m_p / 3 > 0; position_scale > 0;
# 1 + e^2 >= 1; the delay's modulus is taken only when it is not 0), so Python's
# ZeroDivisionError checks are dead branches, which would split each RK4 stage
# into several blocks (7 % of the serial kernel at 4096 envs on the benchmark
# machine). Without them, LLVM turns the sine and the cosine of one angle into
# one libm sincos call; its bits are those of sin and cos (tests/test_kernel.py
# checks libm's on ~10,000 angles of every range).
#
# The kernels allocate nothing (their inputs and outputs come in, the scratch
# views are views), so they are built without numba's reference counting
# (_nrt=False): with it, each named structure of arrays passed to a compiled
# helper is counted in and out at every call, about 2.5 us per step (a tenth
# of a 16-env step; numba 0.68 on the benchmark machine).
ERROR_MODEL = "numpy"
_serial = numba.njit(cache=True, error_model=ERROR_MODEL, _nrt=False)(_kernel(SOURCE_DIGEST, False))
_threaded = numba.njit(cache=True, parallel=True, error_model=ERROR_MODEL, _nrt=False)(_kernel(SOURCE_DIGEST, True))
SERIAL_KERNEL = _serial
"""The serial build of the compiled step (its ``py_func`` is the Python source)."""


def _single_step(source_digest: str) -> Any:
    # A closure over the digest, as _kernel is (numba's cache keys on it).

    def single_step(state, force, disturbances, dt, substeps, plant, x_d, x_dot_d, action, limits):
        _ = source_digest
        plant, limits = Plant(*plant), TaskLimits(*limits)
        theta, theta_dot, x, x_dot = state = dynamics.advance(state, force, disturbances, dt, substeps, plant)
        error = x - x_d
        finite = tasks.observable(theta, theta_dot, x, x_dot)
        code = tasks.failure_code(theta, error, finite, limits.max_angle, limits.max_position_error)
        reward = 0.0 if code != 0 else tasks.step_reward(theta, error, action, limits.position_scale,
                                                          limits.control_weight)
        return state, code, reward

    return single_step


single_step = numba.njit(cache=True, error_model=ERROR_MODEL)(_single_step(SOURCE_DIGEST))
"""The single env's step: ``single_step(state, force, disturbances, dt,
substeps, plant, x_d, x_dot_d, action, limits) -> (state, failure code,
reward)``, :func:`smc_gym.dynamics.advance` then the failure check and the
reward of the kernel's loop, for one env given as Python floats (``plant`` a
:class:`~smc_gym.dynamics.Plant` and ``limits`` a
:class:`~smc_gym.config.TaskLimits`, each as a plain ``tuple``, which numba
dispatches faster than a named one; one call: boxing a ``(1, 4)`` array
through :func:`step_envs` costs more than the whole step)."""


def step_envs(envs: BatchState, actions: np.ndarray, restarted: np.ndarray, restarts: Restarts, signals: Signals,
              plants: np.ndarray, settings: StepSettings, limits: TaskLimits,
              sensors: ActuatorAndSensors | None = None, held: np.ndarray | None = None,
              scratch: ScratchMemory | None = None) -> StepResult:
    """Advance ``n`` envs by one control period: the optimisation of the
    env-by-env loop :func:`smc_gym.batch_step.reference_step` (the
    definition), which gives its bits (``tests/test_kernel.py``). Each
    structure may also come as a plain tuple of its fields in order (which
    costs nothing to pass on), except ``settings`` and ``scratch``.

    Args:
        envs: each env's state, step index and kept sine and cosine
            (:class:`BatchState`; ``pole_trig`` is updated in place).
        actions: float32 or float64 ``(n, 1)``; clipped to ``[-1, 1]`` here.
        restarted: bool ``(n,)``: envs whose new episode starts at this step:
            not integrated, action ignored, reward 0, never terminated; they
            start at time 0 from their next initial state drawn ahead
            (``restarts``), with no force in flight.
        restarts: the initial states drawn ahead (:class:`Restarts`).
        signals: the disturbance at the stage times and the reference
            (:class:`Signals`).
        plants: float64 ``(len(Plant._fields), n)``, each env's
            :class:`~smc_gym.dynamics.Plant` as a column: ``np.array(Plant.of(p, sign))``
            for ``p`` whose fields are ``(n,)`` arrays (and ``sign`` one too).
        settings: the clock, force scale and truncation step (:class:`~smc_gym.config.StepSettings`).
        limits: the task's failure limits and reward constants (:class:`~smc_gym.config.TaskLimits`).
        sensors: each env's force limit, delay line, observation noise and
            disturbance-table offset (:class:`ActuatorAndSensors`); ``None``:
            none of them (no limit, no delay, no noise, offset 0).
        held: bool ``(n,)``: envs that stay as they are (state and step index;
            observation 0, reward 0, never ended, action not read); ``None``:
            none (a build without the check, 2 % faster at 4096 envs).
        scratch: :func:`new_scratch` for these ``substeps``, which a caller that
            steps often keeps (making it costs 2 % of a 16-env step); ``None``: a new one.

    Returns the new arrays (:class:`StepResult`); raises ``ValueError`` for
    a NaN or infinite action (nothing is changed then).
    """
    n = len(actions)
    # Allocated here, not in the kernel: numba's boxing of eleven returned arrays
    # costs more than the kernel's work at 16 envs. StepResult's fields, in order.
    out = (np.empty((n, 4)), np.empty(n, np.int64), np.empty((n, 4), np.float32), np.empty(n), np.empty(n, np.bool_),
           np.empty(n, np.bool_), np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty((n, 2)), np.empty(n))
    substeps = settings.substeps
    threaded = THREAD_CHOICE.threaded(n, substeps)
    sensors = sensors if sensors is not None else ActuatorAndSensors.none(n)
    if scratch is None:
        scratch = new_scratch(substeps)
    elif scratch.floats.shape != (_MAX_THREADS, SCRATCH_ROWS + 3 * substeps, BLOCK):  # the kernel checks no bounds
        raise ValueError(f"scratch must be new_scratch({substeps}), got float rows of shape {scratch.floats.shape}")
    if plants.shape != (PLANT_SIZE, n):  # the kernel checks no bounds
        raise ValueError(f"plants must have shape ({PLANT_SIZE}, {n}) (Plant's fields x envs), got {plants.shape}")
    start = time.perf_counter()
    bad = (_threaded if threaded else _serial)(
        tuple(envs), actions, restarted, held, tuple(restarts), tuple(signals), plants, tuple(settings),
        tuple(limits), tuple(sensors), out, numba.get_num_threads() if threaded else 1, tuple(scratch))
    if PARALLEL_MIN_ENVS is not None and n >= PARALLEL_MIN_ENVS:
        THREAD_CHOICE.record(threaded, n, substeps, time.perf_counter() - start)
    if bad >= 0:
        raise ValueError(f"actions must be finite, got {float(actions[bad, 0])!r} for env {bad}")
    return StepResult._make(out)
