"""Throughput benchmarks of smc-gym, each a ratio against a peer measured in the same process.

    python benchmarks/run.py            # the full table (about 2 minutes on 2 cores)
    python benchmarks/run.py --quick    # a short smoke run (the test suite runs it)
    python benchmarks/run.py --out results.json

Rows (``ratio`` = our rate / the peer's rate, higher is better for us):

* single env ``gym.make`` steps/s against Gymnasium's ``CartPole-v1`` (``gym.make``);
* the native vector env (``gym.make_vec``) at 1, 64 and 1024 envs against
  Gymnasium's ``CartPoleVectorEnv`` and against ``SyncVectorEnv`` of our env;
* ``AdaptiveDecoupledSMC.predict`` cost per env-step at 1 and 1024 envs,
  against the native env's step at the same number of envs;
* the evaluation harness on 100 seeds, its vector env backend against the
  lockstep loop over single envs;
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
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import smc_gym
from smc_gym.io import atomic_write_text

ENV_ID = "SmcCartPole-stabilise-v0"  # default kwargs: sine disturbance, nominal plant

# PPO with the hyperparameters of train/configs/*.yaml (MLP 64x64, minibatches
# of 256, 10 epochs) and 16 envs; 256 steps per env and rollout (the configs
# take 512) so that one measured block, a rollout and its update, is short and
# the alternating rounds can be many.
PPO_ENVS = 16
PPO_KWARGS: dict[str, Any] = {"n_steps": 256, "batch_size": 256, "n_epochs": 10}
PPO_QUICK_KWARGS: dict[str, Any] = {"n_steps": 16, "batch_size": 64, "n_epochs": 1}

# Targets of issue 6 (ratio >= target), by row label.
TARGETS: dict[str, float] = {
    "single env vs CartPole-v1": 0.7,
    "vector 1024 envs vs CartPoleVectorEnv": 0.4,
    "vector 1024 envs vs SyncVectorEnv(ours)": 20.0,
    "PPO 16 envs native vs DummyVecEnv": 1.15,
}


@dataclass
class Row:
    label: str
    ours: float  # rate (units/s) or cost (us per env-step), see unit
    peer: float
    unit: str
    ratio: float  # ours relative to peer, > 1 = we are faster
    target: float | None = None

    @property
    def met(self) -> bool | None:
        return None if self.target is None else self.ratio >= self.target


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
    return {1: 200, 64: 60, 1024: 20}.get(n, 20)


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
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync")
    steps = _work(quick, n)
    sync_steps = max(1, steps * 4 // n) if not quick else 1
    ours_block = vector_env_block(ours, continuous_actions(n), steps)
    cartpole_block = vector_env_block(cartpole, discrete_actions(n), steps)
    sync_block = vector_env_block(sync, continuous_actions(n), sync_steps)
    # Two passes against each peer, the SyncVectorEnv pass between the two
    # CartPole ones; our best over all of them.
    t_ours1, t_cartpole1 = best_interleaved([ours_block, cartpole_block], rounds)
    t_ours2, t_sync = best_of_passes([ours_block, sync_block], rounds)
    t_ours3, t_cartpole2 = best_interleaved([ours_block, cartpole_block], rounds)
    t_ours, t_cartpole = min(t_ours1, t_ours2, t_ours3), min(t_cartpole1, t_cartpole2)
    rows = []
    for peer, t_peer in (("CartPoleVectorEnv", t_cartpole), ("SyncVectorEnv(ours)", t_sync)):
        label = f"vector {n} envs vs {peer}"
        rows.append(Row(label, 1 / t_ours, 1 / t_peer, "env-steps/s", t_peer / t_ours, TARGETS.get(label)))
    for env in (ours, cartpole, sync):
        env.close()
    return rows


def bench_predict(n: int, quick: bool, rounds: int) -> Row:
    """ASMC's batched predict per env-step, against the native env's step per env-step."""
    from smc_gym.controllers import AdaptiveDecoupledSMC

    env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    policy = AdaptiveDecoupledSMC.from_env(env)
    obs, _ = env.reset(seed=0)
    observations = []
    for action in continuous_actions(n, 16):
        observations.append(obs)
        obs, *_ = env.step(action)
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


def bench_evaluation(quick: bool, rounds: int) -> Row:
    """The evaluation harness on 100 seeds (2 s episodes, ASMC with its diagnostics recorded): the
    native vector env backend against lockstep single envs (the harness's default below 16 seeds)."""
    from smc_gym.controllers import BASELINES
    from smc_gym.evaluation import lockstep_backend, run_rollouts, vector_backend

    episodes = 16 if quick else 100
    env_kwargs = {"horizon": 0.05 if quick else 2.0}

    def block(backend: Callable[..., Any]) -> Callable[[], int]:
        def run() -> int:
            r = run_rollouts(BASELINES["asmc"], "stabilise", "nominal", episodes, backend=backend,
                             env_kwargs=env_kwargs)
            return int(r.length.sum())

        return run

    t_vector, t_lockstep = best_of_passes([block(vector_backend), block(lockstep_backend)], rounds)
    return Row("evaluation harness vector vs lockstep backend", 1 / t_vector, 1 / t_lockstep, "env-steps/s",
               t_lockstep / t_vector)


# ------------------------------------------------------------------------ PPO


def bench_ppo(quick: bool, rounds: int) -> list[Row]:
    """PPO ``learn`` steps/s (a rollout and its update per block) and, from
    the same runs, the rollout-collection steps/s alone (where the env is)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    from smc_gym.sb3_vec_env import SmcSB3VecEnv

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
            timer = RolloutTimer()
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
    rows.append(Row(f"PPO {PPO_ENVS} envs rollouts native vs DummyVecEnv", 1 / r_native, 1 / r_dummy, "steps/s",
                    r_dummy / r_native))
    for venv in envs.values():
        venv.close()
    return rows


# -------------------------------------------------------------------- profile


def profile_vector_step(quick: bool, rounds: int) -> list[str]:
    """Where a native step at 1024 envs goes, against CartPoleVectorEnv's whole step."""
    from smc_gym.dynamics import integrate

    n = 1024
    env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    cartpole = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
    venv = env.unwrapped
    actions = continuous_actions(n, 20)
    steps = 3 if quick else 20
    ours_block = vector_env_block(env, actions, steps)
    for action in actions:  # a typical mix of states, some episodes ended
        env.step(action)
    state, t0, dist = venv._state, venv.time, venv._dist
    force = venv.max_force * actions[0][:, 0].astype(np.float64)
    plant = (venv._m_p, venv._m_t, venv._L, venv.nominal_params.g, venv._sign)
    x = state[0].copy()

    def integrate_block() -> int:
        for _ in range(steps):
            integrate(state, force, t0, venv.dt, venv.substeps, dist, *plant, np.sin, np.cos)
        return steps * n

    def multiply_block() -> int:
        for _ in range(steps * 10):
            x * x
        return steps * 10 * n

    def sin_block() -> int:
        for _ in range(steps * 10):
            np.sin(x)
        return steps * 10 * n

    t_step, t_integrate, t_cartpole, t_mul, t_sin = (
        t * n * 1e6 for t in best_of_passes(
            [ours_block, integrate_block, vector_env_block(cartpole, discrete_actions(n), steps), multiply_block,
             sin_block], rounds))
    return [
        f"profile: native step at {n} envs {t_step:.0f} us = dynamics.integrate {t_integrate:.0f} us "
        f"({100 * t_integrate / t_step:.0f}%) + {t_step - t_integrate:.0f} us for the rest (action check, resets, "
        f"reference, reward, failure, observation, infos)",
        f"profile: CartPoleVectorEnv step at {n} envs {t_cartpole:.0f} us (one Euler step, no disturbance, no "
        f"infos); integrate alone costs {t_integrate / t_cartpole:.2f}x that, 0.4x needs the whole step "
        f"<= {t_cartpole / 0.4:.0f} us",
        f"profile: one RK4 step is 4 evaluations of the accelerations x (18 array ops + sin + cos) and 34 stage "
        f"and combination ops; the integrate line above also evaluates the disturbance at the 3 stage times, which "
        f"the env's step reads from a per-step table instead; at {n} envs one float64 multiply costs {t_mul:.2f} us, "
        f"one np.sin "
        f"{t_sin:.2f} us (libm-exact, the same bits as math.sin)",
    ]


def profile_ppo(quick: bool, rounds: int) -> list[str]:
    """PPO learn time split: rollouts (and the env steps inside them) and the update."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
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

    class Split(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rollout = 0.0
            self._start = 0.0

        def _on_rollout_start(self) -> None:
            self._start = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.rollout += time.perf_counter() - self._start

        def _on_step(self) -> bool:
            return True

    torch.set_num_threads(1)
    kwargs = PPO_QUICK_KWARGS if quick else PPO_KWARGS
    total = PPO_ENVS * kwargs["n_steps"]
    timers = {"native": StepTimer(VecMonitor(SmcSB3VecEnv(ENV_ID, PPO_ENVS, seed=0))),
              "DummyVecEnv": StepTimer(make_vec_env(ENV_ID, n_envs=PPO_ENVS, seed=0))}
    models = {name: PPO("MlpPolicy", venv, seed=0, device="cpu", **kwargs) for name, venv in timers.items()}
    best: dict[str, tuple[float, float, float]] = {}
    for _ in range(rounds):
        for name, model in models.items():
            split, timer = Split(), timers[name]
            timer.seconds = 0.0
            start = time.perf_counter()
            model.learn(total_timesteps=total, callback=split, reset_num_timesteps=True)
            elapsed = time.perf_counter() - start
            previous = best.get(name, (float("inf"),) * 3)
            # Each part's best: the update does the same work on both sides.
            best[name] = (min(previous[0], timer.seconds), min(previous[1], split.rollout - timer.seconds),
                          min(previous[2], elapsed - split.rollout))
    lines = []
    for name, (env_s, policy_s, update_s) in best.items():
        whole = env_s + policy_s + update_s
        lines.append(f"profile: PPO {PPO_ENVS} envs {name}, {total} steps: env steps {1e3 * env_s:.0f} ms "
                     f"({100 * env_s / whole:.0f}%) + rest of the rollout {1e3 * policy_s:.0f} ms + update "
                     f"{1e3 * update_s:.0f} ms ({100 * update_s / whole:.0f}%)")
    env_d, policy_d, update_d = best["DummyVecEnv"]
    whole_d = env_d + policy_d + update_d
    lines.append(f"profile: with an env that cost nothing PPO would run at most {whole_d / (whole_d - env_d):.2f}x "
                 f"the DummyVecEnv rate (1.15x needs the env to be >= {100 * (1 - 1 / 1.15):.0f}% of the "
                 f"DummyVecEnv run and nearly free natively)")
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
    target = "" if row.target is None else f">= {row.target:g}x {verdict}"
    return (f"{row.label:42s} {row.ours:>13.4g} {row.peer:>13.4g} {row.unit:12s} "
            f"{row.ratio:>8.3f}x  {target}")


HEADER = f"{'benchmark':42s} {'ours':>13s} {'peer':>13s} {'unit':12s} {'ratio':>9s}  target"


def run(quick: bool, rounds: int) -> list[Row]:
    from tqdm import tqdm

    jobs: list[tuple[str, Callable[[], Row | list[Row]]]] = [
        ("single env", lambda: bench_single(quick, rounds)),
        *[(f"vector {n}", lambda n=n: bench_vector(n, quick, rounds)) for n in (1, 64, 1024)],
        *[(f"predict {n}", lambda n=n: bench_predict(n, quick, rounds)) for n in (1, 1024)],
        ("evaluation", lambda: bench_evaluation(quick, max(1, rounds // 3))),
        ("PPO", lambda: bench_ppo(quick, max(1, rounds // 2))),
    ]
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a few steps per row (a smoke run, not a measurement)")
    parser.add_argument("--rounds", type=int, default=None,
                        help="alternating measurement rounds per row (default 15, PPO half as many; quick 1)")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows as JSON to this file")
    parser.add_argument("--profile", action="store_true",
                        help="also show where the time goes in the 1024-env step and in PPO's learn")
    args = parser.parse_args(argv)
    rounds = args.rounds if args.rounds is not None else (1 if args.quick else 15)
    if rounds < 1:
        parser.exit(2, f"{parser.prog}: error: --rounds must be >= 1, got {rounds}\n")
    if args.out is not None and not args.out.parent.is_dir():
        parser.exit(2, f"{parser.prog}: error: --out directory {args.out.parent} does not exist\n")
    print(f"smc-gym {smc_gym.__version__} benchmarks ({'quick' if args.quick else 'full'}, "
          f"{rounds} rounds); {machine()}", flush=True)
    rows = run(args.quick, rounds)
    missed = [r.label for r in rows if r.met is False]
    if args.quick:
        print("targets: not judged (a quick run is a smoke test, not a measurement)")
    else:
        print(f"targets: {sum(r.met is True for r in rows)} met, {len(missed)} missed" +
              (f" ({'; '.join(missed)})" if missed else ""))
    profile: list[str] = []
    if args.profile:
        for lines in (profile_vector_step(args.quick, rounds), profile_ppo(args.quick, max(1, rounds // 2))):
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
