"""The compiled kernel against the Python functions it compiles and against
the env-by-env loop it optimises (batch_step.reference_step): the same bits,
for any number of threads."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numba
import numpy as np
import pytest

from smc_gym import kernel
from smc_gym.actuator import ActuatorAndSensors
from smc_gym.batch_plants import params_arrays
from smc_gym.batch_step import BatchState, Restarts, Signals, StepResult, reference_step
from smc_gym.config import StepSettings, TaskLimits
from smc_gym.dynamics import CartPoleParams, Plant, advance, centrifugal_sign, stage_times
from smc_gym.tasks import DIVERGED, FAILURE_NAMES, FALLEN, LOST, TASKS, failure_code, step_reward

P = CartPoleParams()


def _plant_columns(params: list[CartPoleParams], sign: np.ndarray) -> np.ndarray:
    """The kernel's plants: one Plant per env as a column (whatever Plant's fields)."""
    return np.array(Plant.of(SimpleNamespace(**params_arrays(params)), sign))
TASK = TASKS["track"]
LIMITS = TaskLimits(TASK.max_angle, TASK.max_position_error, TASK.position_scale, TASK.control_weight)


def _batch(n: int, seed: int = 0, substeps: int = 1):
    """Random kernel inputs for n envs: states, steps, actions, per-env plants,
    per-env disturbances and references (column i for env i), as
    step_envs's positional arguments."""
    rng = np.random.default_rng(seed)
    # Angles in every range the kernel sorts by (kernel.ANGLE_RANGE_EDGES), some past the fall.
    state = np.column_stack([rng.uniform(-1.6, 1.6, n), rng.uniform(-3, 3, n), rng.uniform(-9, 9, n),
                             rng.uniform(-2, 2, n)])
    steps = rng.integers(0, 50, n)
    actions = rng.uniform(-1.5, 1.5, (n, 1))
    restarted = rng.uniform(size=n) < 0.1
    initial = rng.uniform(-0.5, 0.5, (n, 3, 4))  # the initial states drawn ahead, for the restarts
    cursor = rng.integers(0, 3, n)
    disturbance = rng.uniform(-0.4, 0.4, (3 * substeps, n))
    reference = rng.uniform(-2, 2, (2, n))
    m_p = P.m_p * rng.uniform(0.7, 1.3, n)
    m_c = P.m_c * rng.uniform(0.7, 1.3, n)
    L = P.L * rng.uniform(0.7, 1.3, n)
    plants = _plant_columns([CartPoleParams(m_p=a, m_c=b, L=c) for a, b, c in zip(m_p, m_c, L)],
                            np.full(n, centrifugal_sign("lagrangian")))
    return [BatchState(state, steps, np.zeros((n, 3))), actions, restarted, Restarts(initial, cursor),
            Signals(disturbance, False, reference, False), plants, StepSettings(0.01, substeps, 50.0, 40), LIMITS]


@pytest.mark.slow
@pytest.mark.parametrize(("n", "substeps", "with_held"), [(300, 1, False), (300, 3, True), (7, 1, True),
                                                         (kernel.BLOCK + 1, 2, False)])
def test_kernel_step_equals_the_python_functions_bit_for_bit(n: int, substeps: int, with_held: bool) -> None:
    # Several blocks of the kernel's scratch, a last one part full, and a batch smaller than a block.
    inputs = _batch(n, substeps=substeps)
    envs, actions, restarted, (initial, cursor), signals, plants, settings, _ = inputs
    state, steps, disturbance, reference = envs.state, envs.steps, signals.disturbance, signals.reference
    held = np.random.default_rng(9).uniform(size=n) < (0.2 if with_held else 0.0)
    held[0], restarted[1] = with_held, True
    actions[held] = np.nan  # a held env's action is not read
    cursor_before = cursor.copy()
    new_state, new_steps, obs, reward, terminated, truncated, failure, force, d_start, x_ref, time = \
        kernel.step_envs(*inputs, held=held if with_held else None)
    dt, max_force, max_steps = settings.dt, settings.max_force, settings.max_steps
    # A restarted env starts at time 0 from its next initial state drawn ahead, which it uses up.
    assert np.array_equal(cursor, cursor_before + (restarted & ~held))
    for i in range(len(state)):
        a = min(max(float(actions[i, 0]), -1.0), 1.0)
        if held[i]:  # stays where it is, quiet
            assert tuple(new_state[i]) == tuple(state[i]) and new_steps[i] == steps[i] and time[i] == steps[i] * dt
            assert not obs[i].any() and reward[i] == 0.0 and not terminated[i] and not truncated[i]
            assert failure[i] == 0 and force[i] == 0.0 and d_start[i] == 0.0 and not x_ref[i].any()
            continue
        if restarted[i]:
            expected, step, a, u = tuple(initial[i, cursor_before[i]]), 0, 0.0, 0.0
        else:
            u = max_force * a
            plant = Plant(*plants[:, i])
            expected = advance(tuple(state[i]), u, tuple(disturbance[:, i]), dt, substeps, plant)
            step = steps[i] + 1
        assert tuple(new_state[i]) == expected and new_steps[i] == step and force[i] == u
        assert time[i] == step * dt  # as the single env's clock: step index times dt
        error = expected[2] - reference[0, i]
        code = 0 if restarted[i] else failure_code(expected[0], error, all(map(math.isfinite, expected)),
                                                   TASK.max_angle, TASK.max_position_error)
        assert failure[i] == code and terminated[i] == (code != 0)
        assert truncated[i] == (code == 0 and step >= max_steps)
        assert reward[i] == (0.0 if code or restarted[i] else TASK.reward(expected[0], error, a))
        assert obs[i].tolist() == np.array([expected[0], expected[1], error, expected[3] - reference[1, i]],
                                           np.float32).tolist()
        assert d_start[i] == disturbance[0, i] and tuple(x_ref[i]) == tuple(reference[:, i])
    assert (restarted & ~held).any() and (~terminated[~held]).any()
    if n > 100:  # the sort had every range to sort
        assert terminated.any() and set(map(_angle_range, state[~restarted & ~held, 0])) == {0, 1, 2, 3}


def _angle_range(theta: float) -> int:
    return int(np.searchsorted(kernel.ANGLE_RANGE_EDGES, abs(theta), side="right"))


@pytest.mark.slow
def test_the_envs_are_sorted_by_angle_range_in_env_order() -> None:
    rng = np.random.default_rng(4)
    n = 100
    state = np.zeros((n, 4))
    state[:, 0] = rng.choice([0.0, -0.05, 0.126, 0.3, -0.85546875, 1.0, 1.5, -3.0, np.nan], n)
    restarted, held = rng.uniform(size=n) < 0.1, rng.uniform(size=n) < 0.1
    slot_of, next_slot = np.empty(kernel.BLOCK, np.int64), np.empty(5, np.int64)
    lo, hi = 10, 90
    m = numba.njit(kernel.order_by_angle_range)(lo, hi, state, restarted, held, slot_of, next_slot)  # compiled
    integrated = [i for i in range(lo, hi) if not (restarted[i] or held[i])]
    assert m == len(integrated)
    assert all(slot_of[i - lo] < 0 for i in range(lo, hi) if i not in integrated)
    # Range by range (NaN with the smallest), in env order within a range.
    expected = sorted(integrated, key=lambda i: (0 if np.isnan(state[i, 0]) else _angle_range(state[i, 0]), i))
    assert [slot_of[i - lo] for i in expected] == list(range(m))


@pytest.mark.slow
def test_tabulated_columns_are_read_by_step_index() -> None:
    inputs = _batch(50)
    envs, (initial, cursor) = inputs[0], inputs[3]
    table_d = np.random.default_rng(1).uniform(-1, 1, (3, 60))
    table_r = np.random.default_rng(2).uniform(-1, 1, (2, 60))
    start = np.where(inputs[2], 0, envs.steps)  # a restarted env's step is 0
    inputs[3] = Restarts(initial, cursor.copy())
    inputs[4] = Signals(table_d, True, table_r, True)
    by_step = kernel.step_envs(*inputs)
    inputs[0] = envs._replace(pole_trig=np.zeros((50, 3)))
    inputs[3] = Restarts(initial, cursor)
    inputs[4] = Signals(table_d[:, start], False, table_r[:, by_step.steps], False)
    by_env = kernel.step_envs(*inputs)
    for a, b in zip(by_step, by_env):
        assert np.array_equal(a, b)


@pytest.mark.slow
def test_results_do_not_depend_on_the_number_of_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    inputs = _batch(2048, seed=3)
    envs, (initial, cursor) = inputs[0], inputs[3]

    def step() -> tuple[np.ndarray, ...]:
        inputs[0] = envs._replace(pole_trig=np.zeros((2048, 3)))
        inputs[3] = Restarts(initial, cursor.copy())  # each call uses up the restarted envs' draws
        return kernel.step_envs(*inputs)

    monkeypatch.setattr(kernel, "PARALLEL_MIN_ENVS", None)
    serial = step()
    monkeypatch.setattr(kernel, "PARALLEL_MIN_ENVS", 1)
    monkeypatch.setattr(kernel.THREAD_CHOICE, "mode", "always")
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = step()
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = step()
    finally:
        numba.set_num_threads(before)
    for a, b, c in zip(one, two, serial):
        assert np.array_equal(a, b) and np.array_equal(a, c)


@pytest.mark.slow
@pytest.mark.parametrize("disturbance", ["sine", "noise"])
def test_large_batches_use_threads_by_default_with_the_same_episodes(monkeypatch: pytest.MonkeyPatch,
                                                                     disturbance: str) -> None:
    import gymnasium as gym

    # The default: threads may run batches of PARALLEL_MIN_ENVS envs and more
    # ("always" here: whether they pay on this machine now does not matter).
    assert kernel.PARALLEL_MIN_ENVS is not None and kernel.PARALLEL_MIN_ENVS <= 1024
    assert kernel.THREAD_CHOICE.mode == "auto"
    monkeypatch.setattr(kernel.THREAD_CHOICE, "mode", "always")
    n = kernel.PARALLEL_MIN_ENVS
    threaded = gym.make_vec("SmcCartPole-track-v0", num_envs=n, vectorization_mode="vector_entry_point",
                            disturbance=disturbance)
    plain = gym.make_vec("SmcCartPole-track-v0", num_envs=n, vectorization_mode="vector_entry_point",
                         disturbance=disturbance)
    actions = np.random.default_rng(0).uniform(-1, 1, (n, 1))  # random forces: many episodes end and restart
    for env in (plain, threaded):
        env.reset(seed=5)
    restarts = 0
    for _ in range(80):
        b = threaded.step(actions)
        with monkeypatch.context() as m:
            m.setattr(kernel, "PARALLEL_MIN_ENVS", None)
            a = plain.step(actions)
        for x, y in zip(a[:4], b[:4]):
            assert np.array_equal(x, y)
        assert np.array_equal(a[4]["state"], b[4]["state"])
        restarts += int((a[2] | a[3]).sum())
    assert restarts > 0


def test_single_env_step_is_the_python_step_bit_for_bit() -> None:
    # kernel.single_step (the single env's step) against the Python functions
    # it compiles: the state, the failure code and the reward, also on states
    # that fall (|theta| up to 2 rad) or get lost (x up to 12 m).
    rng = np.random.default_rng(4)
    limits = (TASK.max_angle, TASK.max_position_error, TASK.position_scale, TASK.control_weight)
    codes = set()
    for substeps in (1, 2):
        for _ in range(300):
            state = tuple(rng.uniform([-2, -2, -12, -2], [2, 2, 12, 2]).tolist())
            u, a = float(rng.uniform(-50, 50)), float(rng.uniform(-1, 1))
            d = tuple(0.4 * math.sin(t) for t in stage_times(float(rng.uniform(0, 10)), 0.01, substeps))
            plant = tuple(Plant.of(CartPoleParams(m_p=0.1 * float(rng.uniform(0.8, 1.2))), -1.0))
            x_d, x_dot_d = float(rng.uniform(-1, 1)), 1.0
            new, code, reward = kernel.single_step(state, u, d, 0.01, substeps, plant, x_d, x_dot_d, a, limits)
            expected = advance(state, u, d, 0.01, substeps, Plant(*plant))
            assert new == expected
            finite = all(map(math.isfinite, expected))
            assert code == failure_code(expected[0], expected[2] - x_d, finite, TASK.max_angle,
                                        TASK.max_position_error)
            assert reward == (0.0 if code else TASK.reward(expected[0], expected[2] - x_d, a))
            codes.add(code)
    assert codes == {0, 1, 2}  # the cases above reach every finite outcome


@pytest.mark.slow
def test_failure_codes_and_rewards_are_the_task_rules() -> None:
    rng = np.random.default_rng(0)
    theta = np.concatenate([rng.uniform(-2, 2, 200), [math.pi / 2, -math.pi / 2, np.nan, 0.0, np.inf]])
    error = np.concatenate([rng.uniform(-12, 12, 200), [0.0, 10.0, 0.0, -np.inf, 0.0]])
    finite = np.isfinite(theta) & np.isfinite(error)
    compiled_code = numba.njit(failure_code)
    codes = [compiled_code(float(a), float(b), bool(c), TASK.max_angle, TASK.max_position_error)
             for a, b, c in zip(theta, error, finite)]
    names = [TASK.failure(float(a), float(b), bool(c)) for a, b, c in zip(theta, error, finite)]
    assert [FAILURE_NAMES[c] for c in codes] == names
    assert {FALLEN, LOST, DIVERGED, None} <= set(names)
    action = rng.uniform(-1, 1, theta.size)
    compiled_reward = numba.njit(step_reward)
    ok = [c == 0 for c in codes]
    rewards = [compiled_reward(float(a), float(b), float(c), TASK.position_scale, TASK.control_weight)
               for a, b, c, keep in zip(theta, error, action, ok) if keep]
    assert rewards == [TASK.reward(float(a), float(b), float(c))
                       for a, b, c, keep in zip(theta, error, action, ok) if keep]


def test_the_kernel_is_keyed_on_the_sources_it_compiles() -> None:
    import hashlib
    import inspect
    import re

    from smc_gym import actuator, dynamics, tasks

    # Every function of another module that the kernels call, and those they call in turn.
    modules = {"dynamics": dynamics, "tasks": tasks, "actuator": actuator}
    pending = [(modules[module], name)
               for module, name in re.findall(r"\b(dynamics|tasks|actuator)\.(\w+)\(", inspect.getsource(kernel))]
    functions: set = set()
    while pending:
        module, name = pending.pop()
        function = getattr(module, name)
        if function not in functions:
            functions.add(function)
            pending += [(module, callee) for callee in re.findall(r"(?<![.\w])(\w+)\(", inspect.getsource(function))
                        if inspect.isfunction(getattr(module, callee, None)) and callee != name]
    assert {dynamics.rk4_combine, dynamics.derivatives_from_trig, tasks.step_reward_from_cos,
            dynamics.accelerations_from_trig} <= functions
    assert functions <= set(kernel.COMPILED)
    digest = hashlib.sha256("".join(inspect.getsource(f) for f in (*kernel.COMPILED, Plant)).encode()).hexdigest()
    assert kernel.SOURCE_DIGEST == digest
    assert digest in [cell.cell_contents for cell in kernel.SERIAL_KERNEL.py_func.__closure__]


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                    reason="the threaded build needs two numba threads (NUMBA_NUM_THREADS is 1 here)")
def test_threads_give_way_to_one_thread_while_they_lose() -> None:
    # ThreadChoice on made-up timings (s per step of 1000 envs): serial first,
    # then threads while they win; two losses in a row send 16, then 32 steps
    # to one thread; a single loss (the threads' wake-up) does not.
    choice = kernel.ThreadChoice()
    n, substeps = 1000, 1
    win, loss = 50e-6, 6e-3
    assert not choice.threaded(n, substeps)  # no serial cost measured yet
    choice.record(False, n, substeps, 0.2)  # the first call loads the compiled code: not a cost
    assert not choice.threaded(n, substeps)
    choice.record(False, n, substeps, 90e-6)
    assert choice.threaded(n, substeps)
    choice.record(True, n, substeps, loss)  # one loss: the threads woke up
    assert choice.threaded(n, substeps)
    choice.record(True, n, substeps, win)
    choice.record(True, n, substeps, loss)
    assert choice.threaded(n, substeps)  # the win in between: still one loss in a row
    choice.record(True, n, substeps, loss)  # two in a row: a busy core
    assert [choice.threaded(n, substeps) for _ in range(17)] == [False] * 16 + [True]
    choice.record(True, n, substeps, loss)
    choice.record(True, n, substeps, loss)  # losing again: twice as long
    assert [choice.threaded(n, substeps) for _ in range(33)] == [False] * 32 + [True]
    choice.record(True, n, substeps, win)  # a win resets the backoff
    choice.record(True, n, substeps, loss)
    choice.record(True, n, substeps, loss)
    assert [choice.threaded(n, substeps) for _ in range(17)] == [False] * 16 + [True]
    assert not choice.threaded(n, 2)  # another substeps: its own serial cost first
    if numba.config.NUMBA_NUM_THREADS >= 2:  # a process set to one thread takes the serial build
        before = numba.get_num_threads()
        try:
            numba.set_num_threads(1)
            choice.mode = "always"
            assert not choice.threaded(n, substeps)
        finally:
            numba.set_num_threads(before)
        assert choice.threaded(n, substeps)
    choice.mode = "never"
    assert not choice.threaded(n, substeps)
    choice.mode = "sometimes"
    with pytest.raises(ValueError, match="mode must be one of"):
        choice.threaded(n, substeps)


def test_libm_sincos_gives_the_bits_of_sin_and_cos() -> None:
    # LLVM compiles a sine and a cosine of one float into one sincos call
    # (kernel.ERROR_MODEL): the compiled step has Python's bits only if libm's
    # sincos gives sin's and cos's, checked here on angles of every range the
    # kernel meets (small, near pi/2 where glibc changes method, large).
    import ctypes
    import ctypes.util

    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    if not hasattr(libm, "sincos"):
        pytest.skip("this libm has no sincos: LLVM cannot call it")
    double = ctypes.c_double
    libm.sincos.argtypes = (double, ctypes.POINTER(double), ctypes.POINTER(double))
    libm.sincos.restype = None

    @numba.njit(error_model="numpy")
    def compiled_pair(x):
        return math.sin(x), math.cos(x)

    rng = np.random.default_rng(7)
    angles = np.concatenate([rng.uniform(-0.9, 0.9, 4000), rng.uniform(-2.5, 2.5, 4000), rng.uniform(-40, 40, 2000),
                             rng.uniform(-1e6, 1e6, 500), [0.0, -0.0, 1e-300, 0.855469, 2.426265, math.pi / 2]])
    s, c = double(), double()
    for x in angles.tolist():
        libm.sincos(x, ctypes.byref(s), ctypes.byref(c))
        expected = (math.sin(x), math.cos(x))
        assert (s.value, c.value) == expected and compiled_pair(x) == expected
        assert math.copysign(1.0, s.value) == math.copysign(1.0, expected[0])  # -0.0 stays -0.0


def test_the_kept_sine_and_cosine_change_no_bit() -> None:
    # step_envs keeps each env's angle with its sine and cosine (pole_trig) for
    # its next step; a kept pair is used only for the angle it belongs to. Three
    # steps with the pairs kept, with a fresh array each time, and with wrong
    # pairs for other angles (as after a reset; among them 0.0's for angles of
    # -0.0, which the kernel never takes, sin(-0.0) being -0.0) give the same bits.
    inputs = _batch(400, seed=5)
    initial, cursor = inputs[3]
    state0 = inputs[0].state.copy()
    state0[:5, 0] = -0.0
    steps0 = inputs[0].steps

    def run(trig: np.ndarray | None) -> list[bytes]:
        inputs[3] = Restarts(initial, cursor.copy())
        state, steps = state0, steps0
        results = []
        for _ in range(3):
            envs = BatchState(state, steps, np.zeros((400, 3)) if trig is None else trig)
            out = kernel.step_envs(envs, *inputs[1:])
            results += [a.tobytes() for a in out]
            state, steps = out.state, out.steps
        return results

    kept = np.zeros((400, 3))
    stale = np.column_stack([state0[:, 0] + 1e-3, np.ones(400), np.zeros(400)])
    stale[:5] = (0.0, 0.0, 1.0)  # the pair of +0.0 where the angle is -0.0
    fresh = run(None)
    assert run(kept) == fresh and run(stale) == fresh
    assert np.array_equal(kept[:, 1], np.sin(kept[:, 0])) and np.array_equal(kept[:, 2], np.cos(kept[:, 0]))


# --------------------------------------------- the kernel against the definition


def _random_envs(n: int, rng: np.random.Generator, substeps: int, by_step: bool):
    """Random inputs of step_envs for n envs of random configurations: plants,
    actuator limits, delays, observation noise, disturbance tables side by side
    (by step) or this step's values (by env), a task's limits, restarts."""
    state = np.column_stack([rng.uniform(-1.6, 1.6, n), rng.uniform(-3, 3, n), rng.uniform(-9, 9, n),
                             rng.uniform(-2, 2, n)])
    state[rng.uniform(size=n) < 0.05, 0] = rng.choice([0.0, -0.0])  # the kept sine of -0.0 is never 0.0's
    envs = BatchState(state, rng.integers(0, 40, n), np.zeros((n, 3)))
    restarts = Restarts(rng.uniform(-0.5, 0.5, (n, 8, 4)), rng.integers(0, 2, n))
    factors = rng.uniform(0.6, 1.4, (n, 3))
    plants = _plant_columns([P.scaled(*f) for f in factors.tolist()], np.full(n, rng.choice([-1.0, 1.0])))
    groups = rng.integers(0, 3, n)
    sensors = ActuatorAndSensors(
        force_limit=np.where(rng.uniform(size=n) < 0.5, np.inf, rng.uniform(5, 50, n)),
        delay=rng.integers(0, 4, n), delay_line=np.zeros((n, 3)), noise=np.zeros((n, 4)),
        noisy=rng.uniform(size=n) < 0.3, disturbance_offset=groups * 61 if by_step else np.zeros(n, np.int64))
    task = TASKS[str(rng.choice(list(TASKS)))]
    limits = TaskLimits(task.max_angle, task.max_position_error, task.position_scale, task.control_weight)
    settings = StepSettings(float(rng.choice([0.01, 0.02])), substeps, 50.0, 45)
    return envs, restarts, plants, sensors, limits, settings


def _signals(rng: np.random.Generator, n: int, substeps: int, by_step: bool) -> Signals:
    if by_step:  # three groups' tables side by side, 61 steps each
        return Signals(rng.uniform(-2, 2, (3 * substeps, 3 * 61)), True, rng.uniform(-2, 2, (2, 61)), True)
    return Signals(rng.uniform(-2, 2, (3 * substeps, n)), False, rng.uniform(-2, 2, (2, n)), False)


def _copy(inputs):
    """A deep copy of what step_envs writes in place (cursor, delay line)."""
    envs, restarts, plants, sensors, limits, settings = inputs
    return (envs, Restarts(restarts.initial, restarts.cursor.copy()), plants,
            sensors._replace(delay_line=sensors.delay_line.copy()), limits, settings)


@pytest.mark.parametrize("threaded", [False, True])
@pytest.mark.parametrize(("n", "substeps", "by_step"), [(1, 1, True), (kernel.BLOCK - 1, 2, False),
                                                         (kernel.BLOCK + 1, 1, True), (3 * kernel.BLOCK + 5, 1, False),
                                                         (2 * kernel.BLOCK + 3, 3, True)])
def test_the_kernel_is_the_definition_loop_bit_for_bit(monkeypatch: pytest.MonkeyPatch, threaded: bool, n: int,
                                                       substeps: int, by_step: bool) -> None:
    # Several steps of random configurations, actions, restarts and held envs
    # through the kernel (blocked, sorted, threaded) and through the env-by-env
    # loop it optimises (batch_step.reference_step, the single env's Python
    # functions): every output array, the cursor and the delay line have the
    # same bits at every step, each side going on from its own states.
    if threaded and numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread: no threaded build to test")
    monkeypatch.setattr(kernel, "PARALLEL_MIN_ENVS", 1 if threaded else None)
    monkeypatch.setattr(kernel.THREAD_CHOICE, "mode", "always" if threaded else "never")
    rng = np.random.default_rng([n, substeps])
    fast = _random_envs(n, rng, substeps, by_step)
    slow = _copy(fast)
    scratch = kernel.new_scratch(substeps)
    integrated = restarted_count = held_count = 0
    for _ in range(6):
        actions = rng.uniform(-1.5, 1.5, (n, 1)).astype(rng.choice([np.float32, np.float64]))
        restarted = rng.uniform(size=n) < 0.1
        held = rng.uniform(size=n) < 0.1 if rng.uniform() < 0.5 else None
        signals = _signals(rng, n, substeps, by_step)
        noise = rng.normal(0.0, 0.05, (n, 4))
        results = []
        for (envs, restarts, plants, sensors, limits, settings), step in ((fast, kernel.step_envs),
                                                                          (slow, reference_step)):
            extra = {"scratch": scratch} if step is kernel.step_envs else {}
            results.append(step(envs, actions, restarted, restarts, signals, plants, settings, limits,
                                sensors._replace(noise=noise), held, **extra))
        for name, a, b in zip(StepResult._fields, *results):
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
        assert np.array_equal(fast[1].cursor, slow[1].cursor)
        assert fast[3].delay_line.tobytes() == slow[3].delay_line.tobytes()
        quiet = np.zeros(n, bool) if held is None else held
        integrated += int((~restarted & ~quiet).sum())
        restarted_count += int((restarted & ~quiet).sum())
        held_count += int(quiet.sum())
        fast = (fast[0]._replace(state=results[0].state, steps=results[0].steps), *fast[1:])
        slow = (slow[0]._replace(state=results[1].state, steps=results[1].steps), *slow[1:])
    assert integrated > 0 and (n < 20 or (restarted_count > 0 and held_count > 0))
