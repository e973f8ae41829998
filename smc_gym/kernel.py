"""The compiled step: one control period of a batch of envs in one call.

:func:`step_envs` advances ``n`` envs by one control period: the RK4 stages
(:func:`smc_gym.dynamics.advance`'s loop), the reward
(:func:`smc_gym.tasks.step_reward`), the failure check
(:func:`smc_gym.tasks.failure_code`) and the observation. It takes the envs
in blocks of :data:`BLOCK`, each in three passes: each env's start (delay
line, force, the kept sine and cosine, below) gathered into a scratch; the
RK4 stages one stage at a time over the block (:func:`_rk4_substep`, whose
loops LLVM vectorises); the reward, failure and observation env by env.
:func:`single_step` does the same for the single env, one env given as
Python floats. Those Python functions are compiled by numba as they are (plain float
arithmetic, ``math.sin``/``math.cos``): there is no second copy of the
equations. Without ``fastmath`` numba keeps IEEE semantics (no reassociation,
no fused multiply-add) and calls the same libm ``sin``/``cos`` as Python's
``math`` module (or libm's ``sincos`` for a sine and a cosine of one angle,
which gives their bits), so a compiled step gives the bits of the Python one
(``tests/test_kernel.py`` checks it). Physics and integrator: ``docs/physics.md``.

Each env's angle at the end of a step, with its sine and cosine, stays in an
array the vector env keeps (``pole_trig``): the reward takes that cosine, and
the env's next step starts its first RK4 stage from the pair instead of
calling libm again (:func:`smc_gym.dynamics.rk4_step_from_trig`), which took
8 % off the kernel at 4096 envs on two threads.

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
(:class:`smc_gym.vector_env.EpisodeDraws`), at time 0, with an empty delay
line; the vector env prepares in Python only what a new episode draws beyond
that (a plant, a disturbance realisation).

This module imports numba; :mod:`smc_gym` imports it only when an env steps
for the first time (or a vector env is built). Compiled code is cached on disk
(``cache=True``, in ``__pycache__`` beside this file): the first run after an
edit compiles (about 3.5-3.8 s to the first steps of a single and two vector
envs on the 2-core benchmark machine; ``benchmarks/run.py``, row "kernel first
run vs cached run"), later runs load it in about 0.6 s.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import time
from typing import Any

import numba
import numpy as np
from numba.extending import register_jitable

from . import actuator, dynamics, tasks
from .actuator import ActuatorAndSensors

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
    1024-env steps took 6-24 ms on two threads against 50-90 us on one (a
    one-sweep robustness run spent 267 s in the threaded kernel, where the
    whole run takes 45 s on one thread). So the serial cost per env is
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


_COMPILED = (dynamics.accelerations, dynamics.accelerations_from_trig, dynamics.derivatives,
             dynamics.derivatives_from_trig, dynamics.euler_shift, dynamics.rk4_step, dynamics.rk4_step_from_trig,
             dynamics.rk4_combine, dynamics.advance, tasks.step_reward, tasks.step_reward_from_cos,
             tasks.failure_code, actuator.saturated_force, actuator.delayed_force)
for _function in _COMPILED:
    # Compiled as functions the kernels call, which LLVM inlines and optimises
    # across. numba's own IR inlining (inline="always") gave the same speed
    # but 14 times the first compile (33 s against 2.4 s to the first steps,
    # benchmarks/run.py): it grows with the depth of nested calls.
    register_jitable(inline="never")(_function)

# numba's cache is keyed on the file of the compiled function only; the
# kernels below capture this digest of the functions they compile from other
# modules, so an edit there compiles them anew instead of loading stale code.
SOURCE_DIGEST = hashlib.sha256("".join(inspect.getsource(f) for f in _COMPILED).encode()).hexdigest()


# Envs per block: the kernel gathers a block's integrated envs into scratch
# rows (about 30 floats each) that stay in the L1 cache while its RK4 stages
# pass over them.
BLOCK = 128

# A block's float rows in the kernel's scratch, beyond the 3 substeps of
# stage disturbances: the state 4, the stage rates k1 to k3 12, the next
# stage's angle 1 with its sine and cosine 2, force and plant 4, the action 1.
SCRATCH_ROWS = 24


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
def _order_by_angle_range(lo: int, hi: int, state: np.ndarray, restarted: np.ndarray, held: Any,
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
def _trig_pass(m: int, angle: np.ndarray, trig: np.ndarray) -> None:
    """``trig[:, j] = sin, cos of angle[j]`` for the first ``m`` envs of a block
    (libm: one sincos call per env; a loop of its own, so that the stages'
    arithmetic around it has no call in its loops)."""
    for j in range(m):
        trig[0, j], trig[1, j] = math.sin(angle[j]), math.cos(angle[j])


@register_jitable(inline="never")
def _rk4_substep(m: int, k: int, h: float, g: float, sign: float, start: np.ndarray, rates: np.ndarray,
                 angle: np.ndarray, trig: np.ndarray, plant: np.ndarray, dist: np.ndarray) -> None:
    """One RK4 step of length ``h`` (the ``k``-th of a control period) for the
    first ``m`` envs of a block, in place: ``dynamics.rk4_step_from_trig``
    stage by stage over the envs instead of env by env. Each stage's loop is
    call-free arithmetic on contiguous rows, which LLVM vectorises (4 envs per
    instruction on AVX2; without fastmath each lane does the scalar IEEE
    operations, so the bits are the scalar step's), and the sines and cosines
    the next stage needs come from a libm pass between them. (Env by env, a
    step is one long dependent chain per env that the CPU cannot overlap:
    stage by stage took the kernel at 4096 envs from 307 to 287 us on one
    thread, in the env, and the sort by angle range to 264 us.)

    Scratch rows, column ``j`` an env: ``start`` (4) the state, ``rates`` (12)
    the stage rates k1, k2, k3, ``angle`` the next stage's angle, ``trig`` (2)
    its sine and cosine (on entry: of ``start``'s angle; on exit: of the new
    state's), ``plant`` (4) force, m_p, m_t, L, ``dist`` (3 substeps) the
    stage disturbances."""
    half = 0.5 * h
    d_start, d_mid, d_end = 3 * k, 3 * k + 1, 3 * k + 2
    for j in range(m):
        s = (start[0, j], start[1, j], start[2, j], start[3, j])
        r = dynamics.derivatives_from_trig(s, trig[0, j], trig[1, j], plant[0, j], dist[d_start, j], plant[1, j],
                                           plant[2, j], plant[3, j], g, sign)
        rates[0, j], rates[1, j], rates[2, j], rates[3, j] = r
        angle[j] = dynamics.euler_shift(s, r, half)[0]
    _trig_pass(m, angle, trig)
    for stage in range(1, 3):  # k2 from k1's shift, k3 from k2's: both at the middle, k3 shifted a whole step
        row, shift = 4 * stage, (half if stage == 1 else h)
        for j in range(m):
            s = (start[0, j], start[1, j], start[2, j], start[3, j])
            p = dynamics.euler_shift(s, (rates[row - 4, j], rates[row - 3, j], rates[row - 2, j], rates[row - 1, j]),
                                     half)
            r = dynamics.derivatives_from_trig(p, trig[0, j], trig[1, j], plant[0, j], dist[d_mid, j], plant[1, j],
                                               plant[2, j], plant[3, j], g, sign)
            rates[row, j], rates[row + 1, j], rates[row + 2, j], rates[row + 3, j] = r
            angle[j] = dynamics.euler_shift(s, r, shift)[0]
        _trig_pass(m, angle, trig)
    for j in range(m):
        s = (start[0, j], start[1, j], start[2, j], start[3, j])
        k1 = (rates[0, j], rates[1, j], rates[2, j], rates[3, j])
        k2 = (rates[4, j], rates[5, j], rates[6, j], rates[7, j])
        k3 = (rates[8, j], rates[9, j], rates[10, j], rates[11, j])
        k4 = dynamics.derivatives_from_trig(dynamics.euler_shift(s, k3, h), trig[0, j], trig[1, j], plant[0, j],
                                            dist[d_end, j], plant[1, j], plant[2, j], plant[3, j], g, sign)
        start[0, j], start[1, j], start[2, j], start[3, j] = dynamics.rk4_combine(s, k1, k2, k3, k4, h)
        angle[j] = start[0, j]
    _trig_pass(m, angle, trig)


def _kernel(source_digest: str, threaded: bool) -> Any:
    # A closure over the digest and the flag: numba keys its cache on closure
    # variables (not on globals), so the threaded and the serial build, and any
    # edit of the compiled sources, each get their own cache entry.

    def kernel(state, steps, actions, restarted, held, initial, cursor, disturbance, disturbance_by_step, reference,
               reference_by_step, m_p, m_t, L, constants, new_state, new_steps, obs, reward, terminated, truncated,
               failure, force, d_start, x_ref, clock, force_limit, delay, delay_line, noise, noisy,
               disturbance_offset, pole_trig, chunks, scratch, scratch_slots):
        _ = (source_digest, threaded)
        g, sign, dt, substeps, max_force, max_steps, position_scale, control_weight, max_angle, \
            max_position_error = constants
        n = state.shape[0]
        # Before anything is written, so that a bad action leaves every env as it was
        # (a count first, which LLVM vectorises: this runs on one thread).
        bad = 0
        for i in range(n):
            bad += np.int64(not np.isfinite(actions[i, 0]))
        if bad > 0:
            for i in range(n):
                if (held is None or not held[i]) and not np.isfinite(actions[i, 0]):
                    return i
        h = dt / substeps
        # One chunk of envs per thread (prange is range in the serial build), with its own
        # scratch; each env reads and writes only its own rows.
        for chunk in numba.prange(chunks):
            part = np.int64(chunk)  # unsigned, as prange's index is
            first, last = n * part // chunks, n * (part + 1) // chunks
            work, slots = scratch[part], scratch_slots[part]  # rows as new_scratch lays them out
            start, rates, angle, trig = work[0:4], work[4:16], work[16], work[17:19]
            plant, applied, dist = work[19:23], work[23], work[SCRATCH_ROWS:]  # applied: each env's clipped action
            slot_of, next_slot = slots[:BLOCK], slots[BLOCK:]  # an integrated env's column; the sort's counts
            for lo in range(first, last, BLOCK):
                hi = min(lo + BLOCK, last)
                # 1. Each env's start; the integrated ones gathered into the scratch, grouped by
                # the range of their angle (see _angle_range) and in env order within a range.
                m = _order_by_angle_range(lo, hi, state, restarted, held, slot_of, next_slot)
                for i in range(lo, hi):
                    # held is None (numba then compiles the check away) unless some env is held.
                    if held is not None and held[i]:  # stays where it is, quiet: no step, no reward, no termination
                        new_state[i, 0], new_state[i, 1], new_state[i, 2], new_state[i, 3] = \
                            state[i, 0], state[i, 1], state[i, 2], state[i, 3]
                        new_steps[i] = steps[i]
                        clock[i] = steps[i] * dt
                        obs[i, 0], obs[i, 1], obs[i, 2], obs[i, 3] = 0.0, 0.0, 0.0, 0.0
                        reward[i], terminated[i], truncated[i], failure[i] = 0.0, False, False, 0
                        force[i], d_start[i] = 0.0, 0.0
                        x_ref[i, 0], x_ref[i, 1] = 0.0, 0.0
                    elif restarted[i]:  # a new episode at time 0 from the next draw ahead, no force in flight
                        c = cursor[i]
                        cursor[i] = c + 1
                        for q in range(4):
                            new_state[i, q] = initial[i, c, q]
                        new_steps[i] = 0
                        for slot in range(delay_line.shape[1]):
                            delay_line[i, slot] = 0.0
                        d_start[i] = disturbance[0, disturbance_offset[i] if disturbance_by_step else i]
                        force[i] = 0.0
                    else:
                        j = slot_of[i - lo]
                        theta = state[i, 0]
                        step = steps[i]
                        column = disturbance_offset[i] + step if disturbance_by_step else i
                        d_start[i] = disturbance[0, column]
                        a = min(max(actions[i, 0], -1.0), 1.0)
                        force[i] = actuator.delayed_force(delay_line, i, delay[i], step,
                                                          actuator.saturated_force(a, max_force, force_limit[i]))
                        for q in range(4):
                            start[q, j] = state[i, q]
                        # The sine and cosine of the angle the step starts from: those the env's
                        # last step left, where they are this angle's, else new. (Equal floats
                        # have equal bits, except 0.0 and -0.0, whose sines differ.)
                        if pole_trig[i, 0] == theta and theta != 0.0:
                            trig[0, j], trig[1, j] = pole_trig[i, 1], pole_trig[i, 2]
                        else:
                            trig[0, j], trig[1, j] = math.sin(theta), math.cos(theta)
                        plant[0, j], plant[1, j], plant[2, j], plant[3, j] = force[i], m_p[i], m_t[i], L[i]
                        for row in range(3 * substeps):
                            dist[row, j] = disturbance[row, column]
                        applied[j] = a
                        new_steps[i] = step + 1
                # 2. The integrated envs' control period, stage by stage over them.
                for k in range(substeps):
                    _rk4_substep(m, k, h, g, sign, start, rates, angle, trig, plant, dist)
                # 3. Reward, failure and observation of each env that is not held.
                for i in range(lo, hi):
                    if held is not None and held[i]:
                        continue
                    if restarted[i]:
                        theta, theta_dot, x, x_dot = new_state[i, 0], new_state[i, 1], new_state[i, 2], new_state[i, 3]
                        sin_theta, cos_theta = math.sin(theta), math.cos(theta)
                        a = 0.0
                    else:
                        j = slot_of[i - lo]
                        theta, theta_dot, x, x_dot = start[0, j], start[1, j], start[2, j], start[3, j]
                        sin_theta, cos_theta = trig[0, j], trig[1, j]
                        a = applied[j]
                    # Kept for the env's next step, whose first RK4 stage needs them.
                    pole_trig[i, 0], pole_trig[i, 1], pole_trig[i, 2] = theta, sin_theta, cos_theta
                    step = new_steps[i]
                    clock[i] = step * dt
                    column = step if reference_by_step else i
                    x_d, x_dot_d = reference[0, column], reference[1, column]
                    error = x - x_d
                    finite = np.isfinite(theta) and np.isfinite(theta_dot) and np.isfinite(x) and np.isfinite(x_dot)
                    code = 0 if restarted[i] else tasks.failure_code(theta, error, finite, max_angle,
                                                                     max_position_error)
                    failure[i] = code
                    terminated[i] = code != 0
                    truncated[i] = code == 0 and step >= max_steps
                    reward[i] = 0.0 if code != 0 or restarted[i] else tasks.step_reward_from_cos(
                        cos_theta, error, a, position_scale, control_weight)
                    new_state[i, 0], new_state[i, 1], new_state[i, 2], new_state[i, 3] = theta, theta_dot, x, x_dot
                    if noisy[i]:
                        obs[i, 0], obs[i, 1] = theta + noise[i, 0], theta_dot + noise[i, 1]
                        obs[i, 2], obs[i, 3] = error + noise[i, 2], (x_dot - x_dot_d) + noise[i, 3]
                    else:
                        obs[i, 0], obs[i, 1], obs[i, 2], obs[i, 3] = theta, theta_dot, error, x_dot - x_dot_d
                    x_ref[i, 0], x_ref[i, 1] = x_d, x_dot_d
        return -1

    return kernel


# numba's parallel build compiles the loop body with numpy's error model
# whatever it is asked, and so do the others: no divisor of these equations can
# be zero (L > 0; D = (4/3) m_t - m_p cos^2 >= m_p / 3 > 0; position_scale > 0;
# 1 + e^2 >= 1; the delay's modulus is taken only when it is not 0), so Python's
# ZeroDivisionError checks are dead branches, which split each RK4 stage into
# several blocks and cost the serial kernel 7% (benchmark machine, 4096 envs).
# With them gone, LLVM turns the sine and the cosine of one angle into one libm
# sincos call, as it always did in the parallel build; its bits are those of
# sin and cos (tests/test_kernel.py checks libm's on ~10,000 angles of every range).
_ERROR_MODEL = "numpy"
_serial = numba.njit(cache=True, error_model=_ERROR_MODEL)(_kernel(SOURCE_DIGEST, False))
_threaded = numba.njit(cache=True, parallel=True, error_model=_ERROR_MODEL)(_kernel(SOURCE_DIGEST, True))


def _single_step(source_digest: str) -> Any:
    # A closure over the digest, as _kernel is (numba's cache keys on it).

    def single_step(state, force, disturbances, dt, substeps, m_p, m_t, L, g, sign, x_d, x_dot_d, action,
                    max_angle, max_position_error, position_scale, control_weight):
        _ = source_digest
        theta, theta_dot, x, x_dot = state = dynamics.advance(state, force, disturbances, dt, substeps, m_p, m_t,
                                                              L, g, sign)
        error = x - x_d
        finite = np.isfinite(theta) and np.isfinite(theta_dot) and np.isfinite(x) and np.isfinite(x_dot)
        code = tasks.failure_code(theta, error, finite, max_angle, max_position_error)
        reward = 0.0 if code != 0 else tasks.step_reward(theta, error, action, position_scale, control_weight)
        return state, code, reward

    return single_step


# The single env's step: dynamics.advance, then the failure check and the
# reward of the kernel's loop, for one env given as Python floats (one call:
# boxing a (1, 4) array through step_envs costs more than the whole step).
single_step = numba.njit(cache=True, error_model=_ERROR_MODEL)(_single_step(SOURCE_DIGEST))


def new_scratch(substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Working memory for :func:`step_envs` with ``substeps``: a block's rows
    (:data:`SCRATCH_ROWS`) and the sort's integers, for each of numba's threads."""
    return (np.empty((_MAX_THREADS, SCRATCH_ROWS + 3 * substeps, BLOCK)),
            np.empty((_MAX_THREADS, BLOCK + 5), np.int64))


def step_envs(state: np.ndarray, steps: np.ndarray, actions: np.ndarray, restarted: np.ndarray,
              restarts: tuple[np.ndarray, np.ndarray], disturbance: np.ndarray, disturbance_by_step: bool,
              reference: np.ndarray, reference_by_step: bool, m_p: np.ndarray, m_t: np.ndarray, L: np.ndarray,
              constants: tuple, actuator_and_sensors: ActuatorAndSensors | None = None,
              pole_trig: np.ndarray | None = None, held: np.ndarray | None = None,
              scratch: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, ...]:
    """Advance ``n`` envs by one control period.

    Args:
        state: float64 ``(n, 4)``, each env's ``[theta, theta_dot, x, x_dot]``.
        steps: int64 ``(n,)``, each env's step index (its time is ``steps * dt``).
        actions: float32 or float64 ``(n, 1)``; clipped to ``[-1, 1]`` here.
        restarted: bool ``(n,)``: envs whose new episode starts at this step:
            not integrated, action ignored, reward 0, never terminated; they
            start at time 0 from ``initial[i, cursor[i]]``, with no force in flight.
        restarts: ``(initial, cursor)``: float64 ``(n, k, 4)`` initial states
            drawn ahead and int64 ``(n,)`` each env's next one; a restarted
            env's cursor is advanced in place.
        disturbance: float64 ``(3 substeps, columns)``, ``d`` at the stage
            times (:func:`smc_gym.dynamics.stage_times`) of a step: column
            ``steps[i]`` if ``disturbance_by_step`` (a table on the step grid),
            else column ``i`` (this step's values, one per env).
        reference: float64 ``(2, columns)``, ``(x_d, x_dot_d)`` at an env's time
            after the step: column = the new step index if ``reference_by_step``,
            else ``i``.
        m_p, m_t, L: float64 ``(n,)``, each env's plant.
        constants: ``(g, sign, dt, substeps, max_force, max_steps,
            position_scale, control_weight, max_angle, max_position_error)``,
            floats except ``substeps`` and ``max_steps`` (ints).
        actuator_and_sensors: each env's force limit, delay line, observation
            noise and disturbance-table offset (:class:`ActuatorAndSensors`);
            ``None``: none of them (no limit, no delay, no noise, offset 0).
        pole_trig: float64 ``(n, 3)``, each env's pole angle with its sine and
            cosine, which its next step's first RK4 stage needs (and the
            reward the cosine of): the kernel writes the new state's there and
            reads them at the next step where they are the angle of ``state``
            (a state written elsewhere, e.g. by a reset, gets its own), so the
            caller keeps this array between steps and never has to clear it.
            ``None``: a new one (nothing kept).
        held: bool ``(n,)``: envs that stay as they are (a harness's ended
            episodes): state and step index unchanged, observation 0, reward
            0, never terminated or truncated, action not read, costing next
            to nothing; ``None``: none (a build of the kernel without the
            check, which costs 2 % at 4096 envs on one thread).
        scratch: the kernel's working memory, :func:`new_scratch` for these
            ``substeps``, which a caller that steps often keeps (allocating it
            costs 2 % of a 16-env step); ``None``: a new one.

    Returns:
        New arrays ``(state, steps, obs, reward, terminated, truncated,
        failure, force, d_start, reference, time)``: the new float64 states,
        step indices, float32 observations ``(n, 4)``, rewards, termination and
        truncation flags, int64 failure codes (``smc_gym.tasks.FAILURE_NAMES``),
        applied forces (N), the disturbance at each step's start, the ``(n, 2)``
        reference at the new time and the new time (s).

    Raises:
        ValueError: an action is NaN or infinite (nothing is changed then).
    """
    n = state.shape[0]
    # Allocated here, not in the kernel: numba's boxing of eleven returned arrays
    # cost more than the kernel's work at 16 envs.
    out = (np.empty((n, 4)), np.empty(n, np.int64), np.empty((n, 4), np.float32), np.empty(n), np.empty(n, np.bool_),
           np.empty(n, np.bool_), np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty((n, 2)), np.empty(n))
    substeps = constants[3]
    threaded = THREAD_CHOICE.threaded(n, substeps)
    extra = actuator_and_sensors if actuator_and_sensors is not None else ActuatorAndSensors.none(n)
    trig = pole_trig if pole_trig is not None else np.zeros((n, 3))
    if scratch is None:
        scratch = new_scratch(substeps)
    elif scratch[0].shape != (_MAX_THREADS, SCRATCH_ROWS + 3 * substeps, BLOCK):  # the kernel checks no bounds
        raise ValueError(f"scratch must be new_scratch({substeps}), got float rows of shape {scratch[0].shape}")
    start = time.perf_counter()
    bad = (_threaded if threaded else _serial)(
        state, steps, actions, restarted, held, *restarts, disturbance, disturbance_by_step, reference,
        reference_by_step, m_p, m_t, L, constants, *out, extra.force_limit, extra.delay, extra.delay_line,
        extra.noise, extra.noisy, extra.disturbance_offset, trig, numba.get_num_threads() if threaded else 1, *scratch)
    if PARALLEL_MIN_ENVS is not None and n >= PARALLEL_MIN_ENVS:
        THREAD_CHOICE.record(threaded, n, substeps, time.perf_counter() - start)
    if bad >= 0:
        raise ValueError(f"actions must be finite, got {float(actions[bad, 0])!r} for env {bad}")
    return out
