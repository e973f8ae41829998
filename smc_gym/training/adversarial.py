"""Robust adversarial RL (RARL, Pinto et al. 2017): PPO against a disturbance adversary of the same bound.

``--algo ppo-rarl`` trains two PPO agents on the same task. The *protagonist*
applies the cart force, as every other agent here. The *adversary* chooses the
disturbance ``d`` of the next control period (m/s^2, added to both
accelerations, as every disturbance of the study), ``|d| <= D`` where ``D``
is the task's own disturbance bound (``0.4`` for the chapter III tasks:
``disturbance_bound`` of the nominal env), and is rewarded with the negative
of the protagonist's reward: it learns to push the pole over. They train in
turn (``adversary.protagonist_steps`` steps of the protagonist with the
adversary fixed, then ``adversary.adversary_steps`` of the adversary with the
protagonist fixed), each on its own envs; the fixed player acts by sampling
its policy, as in RARL. Only the protagonist is evaluated, on the nominal
task, and shipped (``model.zip``, ``vecnormalize.npz``); the adversary is
saved beside it in ``adversary/`` (repository only, never in the wheel).

Each agent's envs are :class:`TwoPlayerVecEnv`: an
:class:`~smc_gym.sb3_vec_env.SmcSB3VecEnv` whose disturbance is an
:class:`AdversaryDisturbance` and which asks the other player for its half of
each step. The config's ``adversary`` section (``smc_gym/training/configs/
ppo-rarl/<task>.yaml``) sets ``bound`` (``null``: the task's), the two step
counts and the adversary's own ``ppo`` and ``policy_kwargs`` (default: the
protagonist's).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from smc_gym.disturbances import BatchRealisation, Disturbance
from smc_gym.extras import require

with require("rl", "smc_gym.training.adversarial"):
    from stable_baselines3.common.vec_env import VecMonitor

from smc_gym.sb3_vec_env import SmcSB3VecEnv
from smc_gym.validation import check_number

# The adversary's envs are seeded from training seed + this offset (env i: + i), so that
# its episodes are not the protagonist's (seeds 0..7 of seed 0).
ADVERSARY_SEED_OFFSET = 100
ADVERSARY_DIR = "adversary"
ROLES = ("protagonist", "adversary")
# An opponent: raw observations (n, 4) -> actions (n, 1) in [-1, 1].
Opponent = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class AdversaryDisturbance(Disturbance):
    """A disturbance set by the caller before each control period, held over it.

    ``set(values)`` clips the ``n`` envs' values to ``[-bound, bound]``, so
    ``|d| <= bound`` holds whatever the caller asks. Compared by identity: two
    of them are two channels even with equal fields.

    Args:
        bound: ``D`` in m/s^2, ``>= 0`` and finite.
        n: number of envs it serves.
    """

    bound: float
    n: int
    values: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "bound", check_number("AdversaryDisturbance.bound", self.bound, low=0))
        object.__setattr__(self, "n", check_number("AdversaryDisturbance.n", self.n, low=1, integer=True))
        object.__setattr__(self, "values", np.zeros(self.n))

    def set(self, values: np.ndarray) -> None:
        """The disturbance of the next control period, env by env (clipped to the bound)."""
        np.clip(np.asarray(values, dtype=np.float64).reshape(self.n), -self.bound, self.bound, out=self.values)

    def realise(self, rng: np.random.Generator) -> Callable[[float], float]:
        return partial(_first_value, self.values)

    def batch(self, n: int) -> BatchRealisation:
        if n != self.n:
            raise ValueError(f"AdversaryDisturbance serves {self.n} envs, asked for a batch of {n}")
        return _AdversaryBatch(self, n)


def _first_value(values: np.ndarray, t: float) -> float:
    return float(values[0])


class _AdversaryBatch(BatchRealisation):
    """The channel's current values at every stage time of the step (piecewise constant)."""

    draws = False

    def redraw(self, index: int, rng: np.random.Generator) -> None:
        pass  # nothing is drawn: the adversary sets the values

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self.disturbance.values.copy()  # type: ignore[attr-defined]

    def at_times(self, times: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.disturbance.values, times.shape).copy()  # type: ignore[attr-defined]


class TwoPlayerVecEnv(SmcSB3VecEnv):
    """One player's training envs: the task with an :class:`AdversaryDisturbance`, the other player inside.

    ``role="protagonist"``: the actions are cart forces; before each step the
    adversary (``opponent``) sets the disturbance from the current
    observations. ``role="adversary"``: the actions, times ``bound``, are the
    disturbance; the protagonist (``opponent``) chooses the force; the reward
    is the negative of the protagonist's.

    Args:
        env_id, num_envs, seed, env_kwargs: as :class:`~smc_gym.sb3_vec_env.SmcSB3VecEnv`
            (``env_kwargs`` must not set ``disturbance``: this env's is the adversary).
        role: one of :data:`ROLES`.
        bound: the disturbance bound ``D``, m/s^2.
    """

    def __init__(self, env_id: str, num_envs: int, seed: int | None, env_kwargs: dict[str, Any], role: str,
                 bound: float) -> None:
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        if "disturbance" in env_kwargs:
            raise ValueError(f"env_kwargs must not set 'disturbance' ({env_kwargs['disturbance']!r}): a "
                             f"TwoPlayerVecEnv's disturbance is the adversary")
        self.role, self.channel = role, AdversaryDisturbance(float(bound), int(num_envs))
        self.opponent: Opponent | None = None
        self._last_obs: np.ndarray | None = None
        super().__init__(env_id, num_envs, seed=seed, env_kwargs={**env_kwargs, "disturbance": self.channel})

    def reset(self) -> np.ndarray:
        self._last_obs = super().reset()
        return self._last_obs

    def step_async(self, actions: np.ndarray) -> None:
        if self.opponent is None or self._last_obs is None:
            raise RuntimeError("TwoPlayerVecEnv needs its opponent set and a reset before it steps")
        other = self.opponent(self._last_obs)
        if self.role == "protagonist":
            self.channel.set(self.channel.bound * np.clip(other, -1.0, 1.0))
            super().step_async(actions)
        else:
            self.channel.set(self.channel.bound * np.clip(actions, -1.0, 1.0))
            super().step_async(other)

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = super().step_wait()
        self._last_obs = obs
        return obs, (-rewards if self.role == "adversary" else rewards), dones, infos


def task_bound(env_id: str, env_kwargs: dict[str, Any]) -> float:
    """The disturbance bound of the task's own env (with the training ``env_kwargs``)."""
    import gymnasium as gym

    env = gym.make(env_id, **env_kwargs)
    try:
        return float(env.unwrapped.disturbance_bound)
    finally:
        env.close()


def make_player_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], role: str,
                    bound: float) -> Any:
    """A player's training envs under ``VecMonitor`` (the chain of every other run's training env)."""
    return VecMonitor(TwoPlayerVecEnv(env_id, n_envs, seed, env_kwargs, role, bound))


def opponent(model: Any, vec_normalize: Any) -> Opponent:
    """The player ``model`` as an opponent: its policy sampled on its own normalisation of the observations."""
    def act(obs: np.ndarray) -> np.ndarray:
        seen = vec_normalize.normalize_obs(obs) if vec_normalize is not None else obs
        return model.predict(seen, deterministic=False)[0]

    return act


def player_env(vec_env: Any) -> TwoPlayerVecEnv:
    """The :class:`TwoPlayerVecEnv` under a player's wrappers."""
    while not isinstance(vec_env, TwoPlayerVecEnv):
        vec_env = vec_env.venv
    return vec_env


@dataclass(frozen=True)
class Schedule:
    """The alternation: ``iterations`` rounds of ``protagonist_steps`` then ``adversary_steps``."""

    protagonist_steps: int
    adversary_steps: int
    iterations: int

    @classmethod
    def of(cls, section: dict[str, Any], remaining: int) -> Schedule:
        p, a = int(section["protagonist_steps"]), int(section["adversary_steps"])
        return cls(p, a, max(0, -(-remaining // p)))


def learn_alternating(protagonist: Any, adversary: Any, schedule: Schedule, callbacks: list[Any],
                      progress: bool) -> None:
    """Train the two players in turn (``callbacks``: the protagonist's: evaluation, checkpoints)."""
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=schedule.iterations, desc="rarl rounds", unit="round")
    for _ in range(schedule.iterations):
        protagonist.learn(total_timesteps=schedule.protagonist_steps, callback=callbacks, reset_num_timesteps=False,
                          tb_log_name="ppo-rarl")
        adversary.learn(total_timesteps=schedule.adversary_steps, reset_num_timesteps=False,
                        tb_log_name="ppo-rarl-adversary")
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()


@dataclass
class Players:
    """Both players of a run: each model with its training env and its ``VecNormalize`` (or ``None``)."""

    protagonist: Any
    protagonist_env: Any
    protagonist_normalize: Any
    adversary: Any
    adversary_env: Any
    adversary_normalize: Any
    bound: float

    def close(self) -> None:
        self.protagonist_env.close()
        self.adversary_env.close()


def build_players(env_id: str, seed: int, cfg: dict[str, Any], cls: type, protagonist_kwargs: dict[str, Any],
                  adversary_kwargs: dict[str, Any], tensorboard: str | None) -> Players:
    """The two players of a fresh run, each on its own :class:`TwoPlayerVecEnv`, the other set as its opponent.

    Args:
        env_id: the task's env id.
        seed: the training seed (the protagonist's; the adversary's is ``seed + ADVERSARY_SEED_OFFSET``).
        cfg: the run's resolved config (``n_envs``, ``env_kwargs``, ``normalize``, ``policy``,
            ``policy_kwargs``, ``adversary``).
        cls: the SB3 class of both players.
        protagonist_kwargs, adversary_kwargs: their SB3 keyword arguments (schedules parsed).
        tensorboard: the TensorBoard folder, or ``None``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    section, n_envs, env_kwargs = cfg["adversary"], int(cfg["n_envs"]), dict(cfg["env_kwargs"])
    bound = float(section["bound"]) if section["bound"] is not None else task_bound(env_id, env_kwargs)
    built = []
    for role, role_seed, kwargs, policy_kwargs in (
            ("protagonist", seed, protagonist_kwargs, cfg["policy_kwargs"]),
            ("adversary", seed + ADVERSARY_SEED_OFFSET, adversary_kwargs, section["policy_kwargs"])):
        env = normalize = make_player_env(env_id, n_envs, role_seed, env_kwargs, role, bound)
        if cfg["normalize"] is not None:
            env = normalize = VecNormalize(env, **cfg["normalize"])
        else:
            normalize = None
        model = cls(cfg["policy"], env, seed=role_seed, device="cpu", verbose=0, policy_kwargs=dict(policy_kwargs),
                    tensorboard_log=tensorboard, **kwargs)
        built.append((model, env, normalize))
    (p_model, p_env, p_norm), (a_model, a_env, a_norm) = built
    player_env(p_env).opponent = opponent(a_model, a_norm)
    player_env(a_env).opponent = opponent(p_model, p_norm)
    return Players(p_model, p_env, p_norm, a_model, a_env, a_norm, bound)
