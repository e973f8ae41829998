"""A Stable-Baselines3 ``VecEnv`` on the batched cart-pendulum physics.

:class:`SmcSB3VecEnv` runs :class:`smc_gym.vector_env.CartPoleVectorEnv`
(numpy, all envs in one set of array operations) behind SB3's ``VecEnv`` API,
so ``PPO("MlpPolicy", SmcSB3VecEnv("SmcCartPole-track-v0", 16, seed=0))``
trains without one Python ``step`` per env. It gives the same transitions as
SB3's ``DummyVecEnv`` over ``gym.make(env_id, **env_kwargs)`` single envs
seeded ``seed, seed + 1, ...`` (observations, float32 rewards, dones, infos):
an env that ends is reset within the same step, its last observation in
``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` set for a
horizon truncation; the env's own info keys (``time``, ``state``,
``reference``, ``disturbance``, ``force``, ``failure``) are there with the
single env's values and types (numpy numbers and float arrays; ``failure``
the int64 code of ``smc_gym.FAILURE_NAMES``). ``tests/test_sb3_vec_env.py`` checks it.

There are no Gymnasium wrappers inside: wrap it in ``VecMonitor`` for episode
statistics (``rollout/ep_rew_mean``, ``evaluate_policy``), as SB3 does for
any native VecEnv.

This module imports Stable-Baselines3; ``import smc_gym`` does not import it.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from .config import make_config
from .extras import require
from .validation import is_integer
from .vector_env import CartPoleVectorEnv

with require("rl", "smc_gym.sb3_vec_env (SmcSB3VecEnv)"):
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

VECTOR_ENTRY_POINT = "smc_gym.vector_env:CartPoleVectorEnv"


class SmcSB3VecEnv(VecEnv):
    """``num_envs`` copies of a registered smc-gym env as one SB3 ``VecEnv``.

    Args:
        env_id: a registered smc-gym id, e.g. ``"SmcCartPole-stabilise-v0"``
            (any id whose ``vector_entry_point`` is ``CartPoleVectorEnv``).
        num_envs: number of envs, ``>= 1``.
        seed: env ``i`` is seeded ``seed + i`` at the first reset (as
            ``make_vec_env(..., seed=seed)``); ``None`` leaves them random
            until :meth:`seed` is called (SB3 algorithms call it with their
            own ``seed``).
        env_kwargs: keyword arguments of :class:`smc_gym.env.CartPoleEnv`
            (``disturbance``, ``param_noise``, ...), as for ``gym.make``.

    Raises:
        TypeError: an argument of the wrong type (the message names it).
        ValueError: an unknown id, an id of another env, ``num_envs < 1`` or
            an invalid env argument (the message names it).
    """

    def __init__(self, env_id: str, num_envs: int, seed: int | None = None,
                 env_kwargs: dict[str, Any] | None = None) -> None:
        if not isinstance(env_id, str):
            raise TypeError(f"env_id must be a registered env id string, got {env_id!r}")
        try:
            spec = gym.spec(env_id)
        except gym.error.Error as exc:
            raise ValueError(f"env_id {env_id!r} is not registered ({exc}); import smc_gym registers "
                             f"the SmcCartPole ids") from None
        if spec.vector_entry_point != VECTOR_ENTRY_POINT:
            raise ValueError(f"env_id must be an smc-gym id (vector entry point {VECTOR_ENTRY_POINT}), "
                             f"got {env_id!r}")
        if env_kwargs is not None and not isinstance(env_kwargs, dict):
            raise TypeError(f"env_kwargs must be a dict or None, got {env_kwargs!r}")
        if seed is not None and not is_integer(seed):
            raise TypeError(f"seed must be an int or None, got {seed!r}")
        kwargs = {**spec.kwargs, **(env_kwargs or {})}
        for key in ("num_envs", "autoreset_mode"):
            if key in kwargs:
                raise ValueError(f"env_kwargs must not contain {key!r}; it is set by SmcSB3VecEnv")
        self.env_id = env_id
        self.vector_env = CartPoleVectorEnv(num_envs, config=make_config(None, kwargs, "SmcSB3VecEnv env_kwargs"),
                                            autoreset_mode=AutoresetMode.SAME_STEP)
        vec = self.vector_env
        super().__init__(vec.num_envs, vec.single_observation_space, vec.single_action_space)
        self.metadata = {**self.vector_env.metadata, **self.metadata}
        self._actions: np.ndarray | None = None
        if seed is not None:
            self.seed(int(seed))

    # ----------------------------------------------------------------- VecEnv

    def reset(self) -> VecEnvObs:
        """Reset every env (with the seeds of :meth:`seed` and the options of
        :meth:`set_options`, used once, as in ``DummyVecEnv``)."""
        options = self._options
        if any(options):
            if any(o != options[0] for o in options):
                raise ValueError("SmcSB3VecEnv takes the same reset options for every env; got different ones: "
                                 f"{options!r}")
            venv_options: dict[str, Any] | None = dict(options[0])
        else:
            venv_options = None
        obs, infos = self.vector_env.reset(seed=list(self._seeds), options=venv_options)
        self.reset_infos = _info_list(infos)
        self._reset_seeds()
        self._reset_options()
        return np.ascontiguousarray(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_async(actions) must be called before step_wait()")
        actions = np.asarray(self._actions)
        if actions.shape == (self.num_envs,):
            actions = actions.reshape(self.num_envs, 1)  # SB3 squeezes nothing, but users may
        obs, rewards, terminated, truncated, infos = self.vector_env.step(actions)
        self._actions = None
        dones = terminated | truncated
        # The envs that go on: their step info; the ended ones: their reset info, which
        # becomes their reset_infos entry, their step info being in final_info.
        time_limit = (truncated & ~terminated).tolist()
        info_list = _info_list(infos, time_limit)
        if "final_obs" in infos:
            final_obs, final_info = infos["final_obs"], infos["final_info"]
            for i in np.flatnonzero(dones).tolist():
                reset_info = info_list[i]
                del reset_info["TimeLimit.truncated"]
                self.reset_infos[i] = reset_info
                info_list[i] = _info_at(final_info, i)
                info_list[i]["terminal_observation"] = final_obs[i]
                info_list[i]["TimeLimit.truncated"] = time_limit[i]
        return np.ascontiguousarray(obs), rewards.astype(np.float32), dones, info_list

    def close(self) -> None:
        self.vector_env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of each env: per-env ``params``, else the shared value
        of the vector env (``nominal_params``, ``dt``, ``max_force``, ...)."""
        index = list(self._get_indices(indices))
        if attr_name == "params":
            params = self.vector_env.params
            return [params[i] for i in index]
        value = getattr(self.vector_env, attr_name)
        return [value for _ in index]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set a shared attribute (all envs share one vector env; ``indices``
        must be ``None`` or cover every env). A keyword of
        :class:`~smc_gym.config.EnvConfig` (``max_force``, ``disturbance``, ...)
        changes the configuration, validated, for the steps and episodes to come."""
        index = set(self._get_indices(indices))
        if index != set(range(self.num_envs)):
            raise ValueError(f"set_attr sets {attr_name!r} for all envs at once (they share one vector env); "
                             f"indices must be None or all of range({self.num_envs}), got {indices!r}")
        vec = self.vector_env
        if attr_name in vec.config.kwargs():
            vec.set_config(vec.config.replace(**{attr_name: value}))
        else:
            setattr(vec, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """``"render"`` (the frames of :meth:`get_images`), ``"get_params"``
        (each env's true plant) and ``"set_params"`` (the true plant of the
        envs ``indices`` from their next reset on, as
        :meth:`smc_gym.env.CartPoleEnv.set_params`); the envs are rows of
        arrays, not objects with other methods."""
        index = list(self._get_indices(indices))
        if method_name == "render":
            images = self.get_images()
            return [images[i] for i in index]
        if method_name == "get_params":
            params = self.vector_env.get_params()
            return [params[i] for i in index]
        if method_name == "set_params":
            if len(method_args) > 1 or (method_args and method_kwargs):
                raise TypeError("env_method('set_params', ...) takes one CartPoleParams or mapping, or field "
                                "keywords")
            self.vector_env.set_params(method_args[0] if method_args else method_kwargs, indices=index)
            return [None for _ in index]
        raise NotImplementedError(f"SmcSB3VecEnv has no per-env objects to call {method_name!r} on; use "
                                  f"get_attr/set_attr, or DummyVecEnv of single envs")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """Always ``False``: there are no Gymnasium wrappers inside (use ``VecMonitor``)."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            warnings.warn(f"The render mode is {self.render_mode}, but this method assumes it is `rgb_array` "
                          f"to obtain images.", stacklevel=2)
            return [None for _ in range(self.num_envs)]
        frames = self.vector_env.render()
        return list(frames) if frames is not None else [None for _ in range(self.num_envs)]


def _info_list(infos: dict[str, Any], time_limit: list[bool] | None = None) -> list[dict[str, Any]]:
    """The per-env info dicts, as the single env gives them (numpy float64
    numbers, float64 state and reference arrays, an int64 failure code), with
    ``"TimeLimit.truncated"`` from ``time_limit`` if given. Each env's state
    and reference are its rows of the vector env's arrays, which are new at
    every step and never written after they are handed out."""
    columns = (infos["time"], infos["state"], infos["reference"], infos["disturbance"], infos["force"],
               infos["failure"].astype(np.int64, copy=False))
    # Iterating an array yields its numpy scalars (or row views), as list() does, with one call fewer.
    if time_limit is None:
        return [{"time": t, "state": s, "reference": r, "disturbance": d, "force": f, "failure": e}
                for t, s, r, d, f, e in zip(*columns)]
    return [{"time": t, "state": s, "reference": r, "disturbance": d, "force": f, "failure": e,
             "TimeLimit.truncated": c} for t, s, r, d, f, e, c in zip(*columns, time_limit)]


def _info_at(infos: dict[str, Any], i: int) -> dict[str, Any]:
    return {"time": np.float64(infos["time"][i]), "state": np.array(infos["state"][i]),
            "reference": np.array(infos["reference"][i]), "disturbance": np.float64(infos["disturbance"][i]),
            "force": np.float64(infos["force"][i]), "failure": np.int64(infos["failure"][i])}
