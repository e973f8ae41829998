"""Throughput benchmarks of smc-gym, each a ratio against a peer measured in the same process.

    python benchmarks/run.py            # the full table (about 2 minutes on 2 cores)
    python benchmarks/run.py --quick    # a short smoke run (the test suite runs it)
    python benchmarks/run.py --out results.json

Rows (``ratio`` = our rate / the peer's rate, higher is better for us):

* single env ``gym.make`` steps/s against Gymnasium's ``CartPole-v1`` (``gym.make``);
* the native vector env (``gym.make_vec``) at 1, 16, 64, 1024 and 4096 envs
  against Gymnasium's ``CartPoleVectorEnv`` (as a user gets both: our kernel
  on numba's threads from ``smc_gym.kernel.PARALLEL_MIN_ENVS`` envs on), at 1,
  64 and 1024 against ``SyncVectorEnv`` of our env, and at 1024 and 4096 with
  the kernel on one thread;
* what numba's threads give on the machine at the time: a compute loop (a
  libm sine per element) on all of numba's threads against one thread (what
  the 1024- and 4096-env rows can gain from threads at most);
* the kernel's compile cost: a first run with an empty numba cache against a
  run that loads the cache (fresh processes; ``--quick``: both cached);
* ``AdaptiveDecoupledSMC.predict`` cost per env-step at 1 and 1024 envs,
  against the native env's step at the same number of envs;
* ``AdaptiveDecoupledSMC.predict`` (the compiled law) per env-step at 80 and
  1000 envs, against the numpy law it copies (``Controller.predict``, which
  runs ``compute_action``) on the same observations; the same at 1000 envs for
  ``SuperTwistingSMC`` and ``NonsingularTerminalSMC`` (``sta``, ``ntsmc``);
* the output-feedback baselines' ``predict`` per env-step at 1000 envs (``asmc-levant``,
  ``lqg``: the observer, compiled, and the law behind it) against the full-state law alone
  (``asmc``, ``lqr``) on the same observations;
* the linear MPC's ``predict`` per env-step at 1000 envs against LQR's and against its 100 us
  budget, and the nonlinear MPC's at 4 envs against the linear MPC's (:func:`bench_mpc`);
* the evaluation harness on 100 seeds, its vector env backend against the
  lockstep loop over single envs;
* a robustness sweep's cells (8 levels x 20 seeds) run as one batch of envs
  with different settings against one run per level;
* the worst-case search (:mod:`smc_gym.worstcase`, ``robustness.py --sweeps
  worst-disturbance``): SMC on the square task at D = 0.4, the default budget's
  batch (12 candidates of the sines family x 50 seeds, 60 s episodes: the
  anchors with one CMA-ES generation: 750 envs), against the bare vector env of
  the task with as many envs (``gym.make_vec``, random actions); its target is a
  rate, 10^6 env-steps/s of wall time;
* PPO training steps/s with 16 envs: the native SB3 VecEnv against
  ``DummyVecEnv`` of our env, and against PPO on Gymnasium's ``Pendulum-v1``;
  and the rollout collection alone (PPO's part that steps the envs).

The machine is shared, so timings are noisy: the two sides of a row run in
alternating short blocks, several rounds, in two separate passes (PPO: one),
and each side's best block counts (the least-disturbed estimate of its
speed). Only the ratios are meant to be compared across machines.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import smc_gym
from smc_gym.commands.common import entry_point
from smc_gym.io import atomic_write_text

ENV_ID = "SmcCartPole-stabilise-v0"  # default kwargs: sine disturbance, nominal plant

# PPO with the hyperparameters of smc_gym/training/configs/*/*.yaml (MLP 64x64, minibatches
# of 256, 10 epochs) and 16 envs; 256 steps per env and rollout (the configs
# take 512) so that one measured block, a rollout and its update, is short and
# the alternating rounds can be many.
PPO_ENVS = 16
PPO_KWARGS: dict[str, Any] = {"n_steps": 256, "batch_size": 256, "n_epochs": 10}
PPO_QUICK_KWARGS: dict[str, Any] = {"n_steps": 16, "batch_size": 64, "n_epochs": 1}

# Targets (ratio >= target), by row label; PPO's end-to-end ratio is bounded
# by SB3's update and is reported, not targeted.
TARGETS: dict[str, float] = {
    "single env vs CartPole-v1": 1.0,
    "vector 1024 envs vs CartPoleVectorEnv": 1.0,
    "vector 4096 envs vs CartPoleVectorEnv": 1.0,
    "vector 1024 envs vs SyncVectorEnv(ours)": 20.0,
    "PPO 16 envs rollouts native vs DummyVecEnv": 1.5,
    "LMPC predict 1000 envs vs 100 us budget": 1.0,
}
# Targets on our rate itself (units/s), by row label.
RATE_TARGETS: dict[str, float] = {"worst-case search vs bare vector env": 1e6}
VECTOR_SIZES = (1, 16, 64, 1024, 4096)
SYNC_SIZES = (1, 64, 1024)  # SyncVectorEnv of 4096 single envs would take minutes per row
THREADED_SIZES = (1024, 4096)
COMPILED_LAW_SIZES = (80, 1000)  # the evaluation's and a robustness sweep's batches of a policy
# Each observer-based baseline against the full-state law it wraps.
OUTPUT_FEEDBACK_PEERS = (("asmc-levant", "asmc"), ("lqg", "lqr"))


@dataclass
class Row:
    label: str
    ours: float  # rate (units/s) or cost (us per env-step), see unit
    peer: float
    unit: str
    ratio: float  # ours relative to peer, > 1 = we are faster
    target: float | None = None
    rate_target: float | None = None  # ours >= this (in unit), judged besides the ratio's target

    @property
    def met(self) -> bool | None:
        checks = ([] if self.target is None else [self.ratio >= self.target]) + (
            [] if self.rate_target is None else [self.ours >= self.rate_target])
        return all(checks) if checks else None


def best_interleaved(blocks: list[Callable[[], int]], rounds: int) -> list[float]:
    """Each block's best time per unit (s), the blocks run alternately ``rounds`` times.

    A block runs some work and returns how many units (env-steps) it did.
    """
    best = [float("inf")] * len(blocks)
    for _ in range(rounds):
        for k, block in enumerate(blocks):
            start = time.perf_counter()
            units = block()
            elapsed = time.perf_counter() - start
            best[k] = min(best[k], elapsed / units)
    return best


def best_of_passes(blocks: list[Callable[[], int]], rounds: int, passes: int = 2) -> list[float]:
    """:func:`best_interleaved` in ``passes`` separate passes, each block's best
    over all: a disturbance that hits one side through a whole pass (a burst of
    load from another process) cannot decide a ratio alone."""
    best = [float("inf")] * len(blocks)
    for _ in range(passes):
        best = [min(a, b) for a, b in zip(best, best_interleaved(blocks, rounds))]
    return best


# ----------------------------------------------------------------- env blocks


def single_env_block(env: gym.Env, actions: list[Any], steps: int) -> Callable[[], int]:
    env.reset(seed=0)
    m = len(actions)

    def block() -> int:
        step, reset = env.step, env.reset
        for k in range(steps):
            _, _, terminated, truncated, _ = step(actions[k % m])
            if terminated or truncated:
                reset()
        return steps

    return block


def vector_env_block(env: gym.vector.VectorEnv, actions: list[np.ndarray], steps: int) -> Callable[[], int]:
    env.reset(seed=0)
    m = len(actions)
    n = env.num_envs

    def block() -> int:
        step = env.step
        for k in range(steps):
            step(actions[k % m])
        return steps * n

    return block


def continuous_actions(n: int | None, count: int = 64) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    shape = (1,) if n is None else (n, 1)
    return [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(count)]


def discrete_actions(n: int | None, count: int = 64) -> list[Any]:
    rng = np.random.default_rng(0)
    if n is None:
        return [int(a) for a in rng.integers(0, 2, count)]
    return [rng.integers(0, 2, n) for _ in range(count)]


def _work(quick: bool, n: int) -> int:
    """Vector steps per block: a few ms of work, so that many rounds fit (quick: a few steps)."""
    if quick:
        return 3
    return {1: 200, 16: 120, 64: 60, 80: 60, 1024: 20, 4096: 6}.get(n, 20)


def bench_single(quick: bool, rounds: int) -> Row:
    ours = gym.make(ENV_ID)
    peer = gym.make("CartPole-v1")
    steps = 30 if quick else 2000
    t_ours, t_peer = best_of_passes([single_env_block(ours, continuous_actions(None), steps),
                                     single_env_block(peer, discrete_actions(None), steps)], rounds)
    label = "single env vs CartPole-v1"
    return Row(label, 1 / t_ours, 1 / t_peer, "steps/s", t_peer / t_ours, TARGETS.get(label))


def bench_vector(n: int, quick: bool, rounds: int) -> list[Row]:

    ours = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    cartpole = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
    steps = _work(quick, n)
    ours_block = vector_env_block(ours, continuous_actions(n), steps)
    cartpole_block = vector_env_block(cartpole, discrete_actions(n), steps)
    peers = [("CartPoleVectorEnv", cartpole_block)]
    if n in SYNC_SIZES:
        sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync")
        peers.append(("SyncVectorEnv(ours)", vector_env_block(sync, continuous_actions(n),
                                                              max(1, steps * 4 // n) if not quick else 1)))
    # Two passes against CartPoleVectorEnv with the SyncVectorEnv pass between
    # them; our best over all of them.
    t_ours1, t_cartpole1 = best_interleaved([ours_block, cartpole_block], rounds)
    t_peers = {"CartPoleVectorEnv": t_cartpole1}
    t_ours = [t_ours1]
    if n in SYNC_SIZES:
        t_ours2, t_peers["SyncVectorEnv(ours)"] = best_of_passes([ours_block, peers[1][1]], rounds)
        t_ours.append(t_ours2)
    t_ours3, t_cartpole2 = best_interleaved([ours_block, cartpole_block], rounds)
    t_ours.append(t_ours3)
    t_peers["CartPoleVectorEnv"] = min(t_cartpole1, t_cartpole2)
    best = min(t_ours)
    rows = []
    for peer, t_peer in t_peers.items():
        label = f"vector {n} envs vs {peer}"
        rows.append(Row(label, 1 / best, 1 / t_peer, "env-steps/s", t_peer / best, TARGETS.get(label)))
    if n in THREADED_SIZES:
        from smc_gym import kernel

        default = kernel.THREAD_CHOICE.mode
        kernel.THREAD_CHOICE.mode = "never"  # one thread
        try:
            t_serial, t_cartpole3 = best_of_passes([ours_block, cartpole_block], rounds)
        finally:
            kernel.THREAD_CHOICE.mode = default
        rows.append(Row(f"vector {n} envs one thread vs CartPoleVectorEnv", 1 / t_serial,
                        1 / t_cartpole3, "env-steps/s", t_cartpole3 / t_serial))
    ours.close()
    cartpole.close()
    return rows


def _libm_loop() -> Callable[..., None]:
    import numba

    @numba.njit(parallel=True, cache=True)
    def libm_loop(values: np.ndarray, out: np.ndarray, repeats: int, chunks: int) -> None:
        # Per element a libm sine and a few flops, as the kernel's mix is; one
        # chunk of the array per thread.
        n = values.shape[0]
        for chunk in numba.prange(chunks):
            part = np.int64(chunk)
            for _ in range(repeats):
                for i in range(n * part // chunks, n * (part + 1) // chunks):
                    out[i] = math.sin(values[i]) + 0.5 * out[i]

    return libm_loop


def bench_threads(quick: bool, rounds: int) -> Row:
    """What numba's threads give on this machine at the time: one compute loop
    (a libm sine per element, 4096 elements) run on all of numba's threads
    against the same loop on one thread. The vector rows at 1024 and 4096 envs
    can gain from threads only what this row shows; a shared host whose cores
    are busy elsewhere (or are two hyperthreads of one core) shows well under
    ``numba.get_num_threads()`` here."""
    import numba

    loop = _libm_loop()
    values = np.random.default_rng(0).uniform(-1.5, 1.5, 4096)
    out = np.zeros_like(values)
    threads = numba.get_num_threads()
    repeats = 1 if quick else 20

    def on(count: int) -> Callable[[], int]:
        def block() -> int:
            numba.set_num_threads(count)
            try:
                loop(values, out, repeats, threads)
            finally:
                numba.set_num_threads(threads)
            return repeats * len(values)

        return block

    on(1)()  # compiles or loads the loop
    on(threads)()  # starts numba's thread pool
    t_all, t_one = best_of_passes([on(threads), on(1)], rounds)
    return Row(f"numba {threads} threads vs one thread, libm loop", 1 / t_all, 1 / t_one, "sines/s",
               t_one / t_all)


COMPILE_PROBE = """
import time
start = time.perf_counter()
import gymnasium as gym, numpy as np, smc_gym
for n in (16, 1024):
    env = gym.make_vec("{env_id}", num_envs=n, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    env.step(np.zeros((n, 1), np.float32))
single = gym.make("{env_id}")
single.reset(seed=0)
single.step(np.zeros(1, np.float32))
print(time.perf_counter() - start)
"""


def bench_compile(quick: bool) -> Row:
    """Seconds from ``import smc_gym`` to the first steps of a 16-env, a 1024-env
    vector env and a single env, in a fresh process: with an empty numba cache
    (the first run on a machine compiles the kernels) against a warm one."""
    import tempfile

    probe = COMPILE_PROBE.format(env_id=ENV_ID)

    def seconds(cache_dir: str | None) -> float:
        env = {**os.environ, **({"NUMBA_CACHE_DIR": cache_dir} if cache_dir else {})}
        out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=900,
                             check=True)
        return float(out.stdout.strip().splitlines()[-1])

    with tempfile.TemporaryDirectory() as cache:
        first = seconds(None if quick else cache)  # quick: the default cache, warm after the test suite
        cached = seconds(None if quick else cache)
    return Row("kernel first run vs cached run", cached, first, "s to 1st step", first / cached)


def _predict_block(predict: Callable[..., tuple[np.ndarray, Any]], observations: list[np.ndarray],
                   steps: int) -> Callable[[], int]:
    """A timed block: ``steps`` calls of ``predict`` on the observations in turn, its state carried
    from call to call as an episode's; returns the env-steps it acted for."""
    n = len(observations[0])
    episode_start = np.zeros(n, dtype=bool)

    def run() -> int:
        state = None
        for k in range(steps):
            _, state = predict(observations[k % len(observations)], state, episode_start, True)
        return steps * n
    return run


def _asmc_observations(n: int, baseline: str = "asmc") -> tuple[Any, Any, list[np.ndarray]]:
    """A native vector env of ``n`` envs, a baseline (ASMC) built from it, and 16 steps' observations
    under random forces."""
    from smc_gym.controllers import BASELINES

    env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    policy = BASELINES[baseline](env)
    obs, _ = env.reset(seed=0)
    observations = []
    for action in continuous_actions(n, 16):
        observations.append(obs)
        obs, *_ = env.step(action)
    return env, policy, observations


def bench_predict(n: int, quick: bool, rounds: int) -> Row:
    """ASMC's batched predict per env-step, against the native env's step per env-step."""
    env, policy, observations = _asmc_observations(n)
    steps = _work(quick, n)
    episode_start = np.zeros(n, dtype=bool)

    def predict_block() -> int:
        state = None
        m = len(observations)
        for k in range(steps):
            _, state = policy.predict(observations[k % m], state, episode_start, deterministic=True)
        return steps * n

    t_predict, t_env = best_of_passes([predict_block, vector_env_block(env, continuous_actions(n), steps)],
                                      rounds)
    # Cost per env-step: a ratio > 1 means predict costs less than a step of the env.
    return Row(f"ASMC predict {n} envs vs native env step", t_predict * 1e6, t_env * 1e6, "us/env-step",
               t_env / t_predict)


def bench_compiled_law(n: int, quick: bool, rounds: int, baseline: str = "asmc") -> Row:
    """A baseline's (ASMC's) ``predict`` (the compiled law) against the numpy law through the same
    checks (``Controller.predict``, which runs ``compute_action``), on the same observations."""
    from smc_gym.controllers import Controller

    env, policy, observations = _asmc_observations(n, baseline)
    env.close()
    block = partial(_predict_block, observations=observations, steps=_work(quick, n))

    policy.predict(observations[0])  # numba's load (or compile) is not timed
    t_compiled, t_numpy = best_of_passes([block(policy.predict), block(partial(Controller.predict, policy))], rounds)
    return Row(f"{policy.name} compiled law {n} envs vs numpy law", t_compiled * 1e6, t_numpy * 1e6,
               "us/env-step", t_numpy / t_compiled)


def bench_output_feedback(n: int, quick: bool, rounds: int, baseline: str, peer: str) -> Row:
    """An observer-based baseline's ``predict`` (``asmc-levant``: the compiled observer, then the
    compiled law it wraps) against the full-state law alone (``asmc``), on the same observations
    (the output-feedback policy reads their columns 0 and 2): what the observer and its wrapping cost."""
    env, policy, observations = _asmc_observations(n, baseline)
    env.close()
    _, full_state, _ = _asmc_observations(n, peer)
    block = partial(_predict_block, observations=observations, steps=_work(quick, n))

    policy.predict(observations[0])  # numba's load (or compile) is not timed
    full_state.predict(observations[0])
    t_observer, t_full = best_of_passes([block(policy.predict), block(full_state.predict)], rounds)
    return Row(f"{policy.name} predict {n} envs vs {full_state.name}", t_observer * 1e6, t_full * 1e6,
               "us/env-step", t_full / t_observer)


def bench_evaluation(quick: bool, rounds: int) -> Row:
    """The evaluation's rollout loop on 100 seeds (2 s episodes, ASMC with its diagnostics recorded):
    on the native vector env against Gymnasium's SyncVectorEnv of single envs."""
    from functools import partial

    from gymnasium.vector import SyncVectorEnv

    from smc_gym.controllers import BASELINES
    from smc_gym.env import CartPoleEnv
    from smc_gym.evaluation import env_kwargs_of, episode_seeds, rollout
    from smc_gym.vector_env import CartPoleVectorEnv

    episodes = 16 if quick else 100
    kwargs = env_kwargs_of("stabilise", "nominal", horizon=0.05 if quick else 2.0)
    seeds = episode_seeds(episodes)

    def block(make_venv: Callable[[], Any]) -> Callable[[], int]:
        def run() -> int:
            venv = make_venv()
            try:
                r = rollout(BASELINES["asmc"](CartPoleEnv(**kwargs)), venv, seeds)
            finally:
                venv.close()
            return int(r.length.sum())

        return run

    vector_backend = partial(CartPoleVectorEnv, num_envs=episodes, **kwargs)
    lockstep_backend = partial(SyncVectorEnv, [partial(CartPoleEnv, **kwargs)] * episodes)
    t_vector, t_lockstep = best_of_passes([block(vector_backend), block(lockstep_backend)], rounds)
    return Row("evaluation harness vector vs lockstep backend", 1 / t_vector, 1 / t_lockstep, "env-steps/s",
               t_lockstep / t_vector)


def bench_sweep_batch(quick: bool, rounds: int) -> Row:
    """A robustness sweep's cells (8 sine amplitudes x 20 seeds, ASMC, 2 s
    episodes): ``run_cells`` with every level in one batch of envs that differ
    in their settings, against one ``run_cells`` call (one vector env) per level."""
    from smc_gym.evaluation import episode_seeds
    from smc_gym.robustness import SWEEP_SEED, build_policy, run_cells

    policy = build_policy("asmc", "stabilise")
    seeds = episode_seeds(4 if quick else 20, SWEEP_SEED)
    horizon = 0.05 if quick else 2.0
    settings = [{"disturbance": {"kind": "sine", "amplitude": a}, "horizon": horizon}
                for a in np.linspace(0.4, 16.0, 8)]

    def batched() -> int:
        cells = run_cells(policy, "stabilise", settings, seeds)
        return sum(int(np.sum(c.metrics["success"] >= 0)) for c in cells)

    def per_level() -> int:
        return sum(int(np.sum(c.metrics["success"] >= 0)) for s in settings
                   for c in run_cells(policy, "stabilise", [s], seeds))

    t_batch, t_loop = best_of_passes([batched, per_level], rounds)
    return Row("robustness sweep one batch vs one run per level", 1 / t_batch, 1 / t_loop, "episodes/s",
               t_loop / t_batch)


def bench_sweep_record(quick: bool, rounds: int) -> Row:
    """A robustness sweep's cells (4 sine amplitudes x 50 seeds, SMC, 10 s of
    the square task): ``run_cells`` keeping per-episode summaries against the
    full trajectory record (the same numbers, tested)."""
    from smc_gym.evaluation import episode_seeds
    from smc_gym.robustness import SWEEP_SEED, build_policy, run_cells

    policy = build_policy("smc", "square")
    seeds = episode_seeds(4 if quick else 50, SWEEP_SEED)
    horizon = 0.05 if quick else 10.0
    settings = [{"disturbance": {"kind": "sine", "amplitude": a}, "horizon": horizon} for a in (0.4, 4.0, 8.0, 12.0)]

    def block(record: str) -> Callable[[], int]:
        def run() -> int:
            cells = run_cells(policy, "square", settings, seeds, record=record)
            return sum(int(c.metrics["success"].size) for c in cells)
        return run

    t_summary, t_full = best_of_passes([block("summaries"), block("rollouts")], rounds)
    return Row("robustness sweep summaries vs full record", 1 / t_summary, 1 / t_full, "episodes/s",
               t_full / t_summary)


def bench_worst_case_search(quick: bool, rounds: int) -> Row:
    """The worst-case search's evaluations in env-steps/s of wall time (SMC, square task, D = 0.4,
    the sines family; the anchors then one generation of the default budget's 12 candidates, 50
    seeds, the task's 60 s episodes: policy, summaries, CMA-ES and scoring included) against the
    bare vector env of the task with as many envs (the 750 of the batch with the anchors),
    random actions."""
    from smc_gym.commands.worstcase import DEFAULT_POPULATION
    from smc_gym.config import EnvConfig
    from smc_gym.evaluation import env_kwargs_of, episode_seeds
    from smc_gym.robustness import SWEEP_SEED, build_policy, run_cells
    from smc_gym.worstcase import Budget, make_space, score, search

    task, level = "square", 0.4
    population, episodes = (2, 2) if quick else (DEFAULT_POPULATION, 50)
    horizon = 0.05 if quick else None  # None: the task's
    extra = {} if horizon is None else {"horizon": horizon}
    policy = build_policy("smc", task)
    space = make_space("worst-disturbance", "sines")
    seeds = episode_seeds(episodes, SWEEP_SEED)
    max_steps = EnvConfig(**env_kwargs_of(task, **extra)).max_steps

    def evaluate(xs: list[np.ndarray]) -> list[Any]:
        cells = run_cells(policy, task, [{**space.settings(x, level), **extra} for x in xs], seeds)
        return [score(c, max_steps) for c in cells]

    def searched() -> int:
        return search(space, level, evaluate, Budget(population, 1), seed=0).env_steps

    # The peer: the native vector env of the task with as many envs (gym.make_vec, its default
    # sine), random actions, as the "vector N envs" rows step it.
    bare = gym.make_vec(f"SmcCartPole-{task}-v0", num_envs=(population + len(space.anchors(level))) * episodes,
                        vectorization_mode="vector_entry_point", **extra)
    bare_block = vector_env_block(bare, continuous_actions(bare.num_envs), 3 if quick else 600)
    t_search, t_bare = best_of_passes([searched, bare_block], max(1, rounds))
    bare.close()
    label = "worst-case search vs bare vector env"
    return Row(label, 1 / t_search, 1 / t_bare, "env-steps/s", t_bare / t_search, TARGETS.get(label),
               RATE_TARGETS.get(label))


# The linear MPC's per-step budget (issue 25): us per env-step, batched at MPC_ENVS envs.
LMPC_BUDGET_US = 100.0
MPC_ENVS = 1000
NMPC_ENVS = 4  # one CasADi solve per env: a few envs are enough to time it


def bench_mpc(quick: bool, rounds: int) -> list[Row]:
    """The model predictive controllers' ``predict`` per env-step on the observations of
    :func:`_asmc_observations` (the stabilise task's first 16 steps under random forces, where the
    force bound binds on a third to a half of the linear MPC's plans: its expensive case): ``lmpc`` at
    1000 envs against ``lqr`` at 1000 envs (the same weights; LQR is one matrix product), the same
    ``lmpc`` time against its budget of :data:`LMPC_BUDGET_US` (a fixed number, not a peer), and
    ``nmpc`` (one SQP per env, warm-started by shifting) against ``lmpc`` at :data:`NMPC_ENVS` envs."""
    from smc_gym.controllers import BASELINES

    env, lmpc, observations = _asmc_observations(MPC_ENVS, "lmpc")
    lqr, nmpc = BASELINES["lqr"](env), BASELINES["nmpc"](env)
    env.close()
    steps = 1 if quick else 4
    episode_start = np.zeros(MPC_ENVS, dtype=bool)

    def block(policy: Any, n: int) -> Callable[[], int]:
        def run() -> int:
            state = None
            for k in range(steps):
                obs = observations[k % len(observations)][:n]
                _, state = policy.predict(obs, state, episode_start[:n], True)
            return steps * n
        return run

    lmpc.predict(observations[0][:1])  # the solver object is made at the first call, not timed
    nmpc.predict(observations[0][:1])
    t_lmpc, t_lqr = best_of_passes([block(lmpc, MPC_ENVS), block(lqr, MPC_ENVS)], rounds)
    t_nmpc, t_lmpc_few = best_of_passes([block(nmpc, NMPC_ENVS), block(lmpc, NMPC_ENVS)], max(1, rounds // 5))
    us = 1e6
    budget = f"LMPC predict {MPC_ENVS} envs vs {LMPC_BUDGET_US:g} us budget"
    return [Row(f"LMPC predict {MPC_ENVS} envs vs LQR predict", t_lmpc * us, t_lqr * us, "us/env-step",
                t_lqr / t_lmpc),
            Row(budget, t_lmpc * us, LMPC_BUDGET_US, "us/env-step", LMPC_BUDGET_US / (t_lmpc * us),
                TARGETS.get(budget)),
            Row(f"NMPC predict {NMPC_ENVS} envs vs LMPC predict", t_nmpc * us, t_lmpc_few * us, "us/env-step",
                t_lmpc_few / t_nmpc)]


def bench_trained_predict(quick: bool, rounds: int) -> Row:
    """The shipped PPO (square task) on a batch of 700 observations (a sweep's
    batch): TrainedPolicy's direct forward pass against SB3's ``model.predict``
    (the same actions, tested)."""
    from smc_gym.checkpoints import pretrained

    policy = pretrained("square")
    obs = policy.normalize(np.random.default_rng(0).normal(size=(700, 4)))
    calls = 5 if quick else 200

    def direct() -> int:
        for _ in range(calls):
            policy.forward(obs)
        return calls

    def sb3() -> int:
        for _ in range(calls):
            policy.model.predict(obs, deterministic=True)
        return calls

    t_direct, t_sb3 = best_of_passes([direct, sb3], rounds)
    return Row("PPO predict 700 obs direct vs SB3 predict", 1 / t_direct, 1 / t_sb3, "calls/s", t_sb3 / t_direct)


# ------------------------------------------------------------------------ PPO


def rollout_timer() -> Any:
    """An SB3 callback whose ``seconds`` add up the time spent collecting rollouts
    (SB3 is imported here, when a PPO row runs)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class RolloutTimer(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.seconds = 0.0
            self._start = 0.0

        def _on_rollout_start(self) -> None:
            self._start = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.seconds += time.perf_counter() - self._start

        def _on_step(self) -> bool:
            return True

    return RolloutTimer()


def bench_ppo(quick: bool, rounds: int) -> list[Row]:
    """PPO ``learn`` steps/s (a rollout and its update per block) and, from
    the same runs, the rollout-collection steps/s alone (where the env is)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    torch.set_num_threads(1)  # the same for every side; the machine is shared
    kwargs = PPO_QUICK_KWARGS if quick else PPO_KWARGS
    total = PPO_ENVS * kwargs["n_steps"]  # one rollout and one update per block
    envs = {
        "native": VecMonitor(SmcSB3VecEnv(ENV_ID, PPO_ENVS, seed=0)),
        "dummy": make_vec_env(ENV_ID, n_envs=PPO_ENVS, seed=0),  # Monitor-wrapped, as SB3 users get it
        "pendulum": make_vec_env("Pendulum-v1", n_envs=PPO_ENVS, seed=0),
    }
    models = {name: PPO("MlpPolicy", venv, seed=0, device="cpu", **kwargs) for name, venv in envs.items()}
    rollout_best = {name: float("inf") for name in envs}

    def learn(name: str) -> Callable[[], int]:
        def block() -> int:
            timer = rollout_timer()
            models[name].learn(total_timesteps=total, callback=timer, reset_num_timesteps=True)
            rollout_best[name] = min(rollout_best[name], timer.seconds / total)
            return total

        return block

    t_native, t_dummy, t_pendulum = best_interleaved([learn("native"), learn("dummy"), learn("pendulum")],
                                                     rounds)
    rows = []
    for peer, t_peer in (("DummyVecEnv", t_dummy), ("PPO on Pendulum-v1", t_pendulum)):
        label = f"PPO {PPO_ENVS} envs native vs {peer}"
        rows.append(Row(label, 1 / t_native, 1 / t_peer, "steps/s", t_peer / t_native, TARGETS.get(label)))
    r_native, r_dummy = rollout_best["native"], rollout_best["dummy"]
    label = f"PPO {PPO_ENVS} envs rollouts native vs DummyVecEnv"
    rows.append(Row(label, 1 / r_native, 1 / r_dummy, "steps/s", r_dummy / r_native, TARGETS.get(label)))
    for venv in envs.values():
        venv.close()
    return rows


# -------------------------------------------------------------------- profile


def profile_vector_step(quick: bool, rounds: int, n: int) -> list[str]:
    """Where a native step at ``n`` envs goes, against CartPoleVectorEnv's whole step."""
    import numba

    from smc_gym import kernel

    env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    cartpole = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
    venv = env.unwrapped
    steps = _work(quick, n)
    ours_block = vector_env_block(env, continuous_actions(n, 20), steps)
    # The kernel timed inside the env's own steps (its inputs are the env's
    # states, with their kept sines and cosines, and its autoresets).
    kernel_seconds = [0.0]
    step_envs = venv.physics.step_kernel

    def timed_kernel(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        result = step_envs(*args, **kwargs)
        kernel_seconds[0] += time.perf_counter() - start
        return result

    venv.physics.step_kernel = timed_kernel

    best_kernel = {"never": float("inf"), "always": float("inf")}  # s per env-step

    def block(mode: str) -> Callable[[], int]:
        def run() -> int:
            default = kernel.THREAD_CHOICE.mode
            kernel.THREAD_CHOICE.mode = mode
            kernel_seconds[0] = 0.0
            try:
                units = ours_block()
            finally:
                kernel.THREAD_CHOICE.mode = default
            best_kernel[mode] = min(best_kernel[mode], kernel_seconds[0] / units)
            return units

        return run

    t_step, _, t_cartpole = (t * n * 1e6 for t in best_of_passes(
        [block("always"), block("never"), vector_env_block(cartpole, discrete_actions(n), steps)], rounds))
    t_kernel_threads, t_kernel = best_kernel["always"] * n * 1e6, best_kernel["never"] * n * 1e6
    venv.physics.step_kernel = step_envs
    env.close()
    cartpole.close()
    return [
        f"profile: native step at {n} envs on {numba.get_num_threads()} threads {t_step:.0f} us = kernel "
        f"{t_kernel_threads:.0f} us ({100 * t_kernel_threads / t_step:.0f}%; {t_kernel:.0f} us on one thread) + "
        f"{t_step - t_kernel_threads:.0f} us of glue (action conversion, autoresets, infos)",
        f"profile: CartPoleVectorEnv step at {n} envs {t_cartpole:.0f} us (one Euler step: 2 trig calls and ~25 "
        f"operations per env, no disturbance, no infos); our kernel does one RK4 step (3 sine-cosine "
        f"pairs: the first stage's is kept from the last step; ~100 operations per env), reward, failure and "
        f"observation",
    ]


def profile_ppo(quick: bool, rounds: int) -> list[str]:
    """PPO learn time split: rollouts (and the env steps inside them) and the update."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    class StepTimer(VecEnvWrapper):
        def __init__(self, venv: Any) -> None:
            super().__init__(venv)
            self.seconds = 0.0

        def reset(self) -> Any:
            return self.venv.reset()

        def step_wait(self) -> Any:
            start = time.perf_counter()
            result = self.venv.step_wait()
            self.seconds += time.perf_counter() - start
            return result

    torch.set_num_threads(1)
    kwargs = PPO_QUICK_KWARGS if quick else PPO_KWARGS
    total = PPO_ENVS * kwargs["n_steps"]
    timers = {"native": StepTimer(VecMonitor(SmcSB3VecEnv(ENV_ID, PPO_ENVS, seed=0))),
              "DummyVecEnv": StepTimer(make_vec_env(ENV_ID, n_envs=PPO_ENVS, seed=0))}
    models = {name: PPO("MlpPolicy", venv, seed=0, device="cpu", **kwargs) for name, venv in timers.items()}
    best: dict[str, tuple[float, float, float]] = {}
    for _ in range(rounds):
        for name, model in models.items():
            split, timer = rollout_timer(), timers[name]
            timer.seconds = 0.0
            start = time.perf_counter()
            model.learn(total_timesteps=total, callback=split, reset_num_timesteps=True)
            elapsed = time.perf_counter() - start
            previous = best.get(name, (float("inf"),) * 3)
            # Each part's best: the update does the same work on both sides.
            best[name] = (min(previous[0], timer.seconds), min(previous[1], split.seconds - timer.seconds),
                          min(previous[2], elapsed - split.seconds))
    lines = []
    for name, (env_s, policy_s, update_s) in best.items():
        whole = env_s + policy_s + update_s
        lines.append(f"profile: PPO {PPO_ENVS} envs {name}, {total} steps: env steps {1e3 * env_s:.0f} ms "
                     f"({100 * env_s / whole:.0f}%) + rest of the rollout {1e3 * policy_s:.0f} ms + update "
                     f"{1e3 * update_s:.0f} ms ({100 * update_s / whole:.0f}%)")
    env_d, policy_d, update_d = best["DummyVecEnv"]
    whole_d = env_d + policy_d + update_d
    lines.append(f"profile: with an env that cost nothing PPO would run at most {whole_d / (whole_d - env_d):.2f}x "
                 f"the DummyVecEnv rate (the end-to-end ratio is bounded by the update)")
    return lines


# ----------------------------------------------------------------------- main


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    import stable_baselines3
    import torch

    return (f"{model}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {np.__version__}, "
            f"gymnasium {gym.__version__}, stable-baselines3 {stable_baselines3.__version__}, "
            f"torch {torch.__version__}")


def format_row(row: Row, quick: bool = False) -> str:
    verdict = "(quick run)" if quick else ("met" if row.met else "MISSED")
    wanted = ([] if row.target is None else [f">= {row.target:g}x"]) + (
        [] if row.rate_target is None else [f">= {row.rate_target:g} {row.unit}"])
    target = f"{' and '.join(wanted)} {verdict}" if wanted else ""
    # A ratio far below 1 (the MPCs against LQR) keeps its digits in scientific notation.
    ratio = f"{row.ratio:>8.3f}" if row.ratio >= 0.01 else f"{row.ratio:>8.2e}"
    return (f"{row.label:42s} {row.ours:>13.4g} {row.peer:>13.4g} {row.unit:12s} "
            f"{ratio}x  {target}")


HEADER = f"{'benchmark':42s} {'ours':>13s} {'peer':>13s} {'unit':12s} {'ratio':>9s}  target"


def benchmarks(quick: bool, rounds: int) -> list[tuple[str, Callable[[], Row | list[Row]]]]:
    """``(name, job)`` of every benchmark, in the table's order (``--only`` takes the names)."""
    return [
        ("single env", lambda: bench_single(quick, rounds)),
        *[(f"vector {n}", lambda n=n: bench_vector(n, quick, rounds)) for n in VECTOR_SIZES],
        ("threads", lambda: bench_threads(quick, rounds)),
        ("compile", lambda: bench_compile(quick)),
        *[(f"predict {n}", lambda n=n: bench_predict(n, quick, rounds)) for n in (1, 1024)],
        *[(f"compiled law {n}", lambda n=n: bench_compiled_law(n, quick, rounds)) for n in COMPILED_LAW_SIZES],
        *[(f"{b} compiled law 1000", lambda b=b: bench_compiled_law(1000, quick, rounds, b)) for b in ("sta", "ntsmc")],
        *[(f"{b} predict 1000", lambda b=b, p=p: bench_output_feedback(1000, quick, rounds, b, p))
          for b, p in OUTPUT_FEEDBACK_PEERS],
        ("MPC", lambda: bench_mpc(quick, max(1, rounds // 3))),
        ("evaluation", lambda: bench_evaluation(quick, max(1, rounds // 3))),
        ("sweep batch", lambda: bench_sweep_batch(quick, max(1, rounds // 3))),
        ("sweep record", lambda: bench_sweep_record(quick, max(1, rounds // 3))),
        ("trained predict", lambda: bench_trained_predict(quick, max(1, rounds // 3))),
        # A search block is seconds long (4.5 * 10^6 env-steps): few rounds.
        ("worst-case search", lambda: bench_worst_case_search(quick, max(1, rounds // 5))),
        # As many rounds as the other rows: a PPO block is long, but its rollouts' times spread
        # the widest (74-135 ms for one side within one run), so its best needs the samples.
        ("PPO", lambda: bench_ppo(quick, rounds)),
    ]


def run(quick: bool, rounds: int, only: list[str] | None = None) -> list[Row]:
    from tqdm import tqdm

    jobs = [(name, job) for name, job in benchmarks(quick, rounds) if only is None or name in only]
    rows: list[Row] = []
    print(HEADER, flush=True)
    with tqdm(jobs, desc="benchmarks", unit="row", file=sys.stderr, disable=quick) as bar:
        for name, job in bar:
            bar.set_postfix_str(name)
            result = job()
            for row in result if isinstance(result, list) else [result]:
                rows.append(row)
                tqdm.write(format_row(row, quick), file=sys.stdout)
    return rows


@entry_point("run.py")
def main(argv: list[str] | None, prog: str) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a few steps per row (a smoke run, not a measurement)")
    parser.add_argument("--rounds", type=int, default=None,
                        help="alternating measurement rounds per row (default 15; quick 1)")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows as JSON to this file")
    parser.add_argument("--profile", action="store_true",
                        help="also show where the time goes in the 1024- and 4096-env steps and in PPO's learn")
    parser.add_argument("--only", type=lambda text: [v.strip() for v in text.split(",") if v.strip()], default=None,
                        help="comma-separated benchmarks to run, by name (default: all: "
                             f"{', '.join(name for name, _ in benchmarks(True, 1))})")
    args = parser.parse_args(argv)
    names = [name for name, _ in benchmarks(True, 1)]
    unknown = [name for name in args.only or [] if name not in names]
    if unknown or args.only == []:
        parser.exit(2, f"{parser.prog}: error: --only must name benchmarks of {', '.join(names)}, got "
                       f"{', '.join(map(repr, unknown)) or repr('')}\n")
    rounds = args.rounds if args.rounds is not None else (1 if args.quick else 15)
    if rounds < 1:
        parser.exit(2, f"{parser.prog}: error: --rounds must be >= 1, got {rounds}\n")
    if args.out is not None and not args.out.parent.is_dir():
        parser.exit(2, f"{parser.prog}: error: --out directory {args.out.parent} does not exist\n")
    print(f"smc-gym {smc_gym.__version__} benchmarks ({'quick' if args.quick else 'full'}, "
          f"{rounds} rounds); {machine()}", flush=True)
    rows = run(args.quick, rounds, args.only)
    missed = [r.label for r in rows if r.met is False]
    if args.quick:
        print("targets: not judged (a quick run is a smoke test, not a measurement)")
    else:
        print(f"targets: {sum(r.met is True for r in rows)} met, {len(missed)} missed" +
              (f" ({'; '.join(missed)})" if missed else ""))
    profile: list[str] = []
    if args.profile:
        for lines in (*(profile_vector_step(args.quick, rounds, n) for n in THREADED_SIZES),
                      profile_ppo(args.quick, max(1, rounds // 2))):
            for line in lines:
                print(line, flush=True)
            profile.extend(lines)
    if args.out is not None:
        payload = {"machine": machine(), "quick": args.quick, "rounds": rounds,
                   "rows": [{**asdict(r), "met": r.met} for r in rows], "profile": profile}
        atomic_write_text(args.out, json.dumps(payload, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
