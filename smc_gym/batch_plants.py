"""Each env's true plant in a batch: configured, set by the user, drawn per episode.

:class:`BatchPlants` holds the plants of ``n`` envs as arrays, one per field of
:class:`~smc_gym.dynamics.CartPoleParams` (so a new field is carried without
a change here), and the kernel's view of them, one
:class:`~smc_gym.dynamics.Plant` per env as a column (:attr:`BatchPlants.columns`).
Three layers, as the single env has them: each env's configured (nominal)
plant; the plant :meth:`BatchPlants.set_next` sets from the next episode on
(RRLS's ``set_params``); the current episode's plant, which is one of those,
scaled by the episode's parameter draw, or set for this episode alone
(:meth:`BatchPlants.set_now`). :class:`PerEnvParams` is the vector env's
API over them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from .config import EnvConfig
from .dynamics import SCALED_FIELDS, CartPoleParams, Plant
from .env import check_params, checked_plant
from .validation import check_number

PARAM_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(CartPoleParams))
"""The fields of :class:`~smc_gym.dynamics.CartPoleParams`, in order."""

PER_ENV_ATTRIBUTES = frozenset({"get_params", "params", "state", "time"})
"""What a vector env's ``call``/``get_attr`` return one per env (the others are shared by all envs)."""


def params_arrays(params: Sequence[CartPoleParams]) -> dict[str, np.ndarray]:
    """One float64 array per field of ``params`` (one value per env)."""
    return {name: np.array([getattr(p, name) for p in params], dtype=np.float64) for name in PARAM_FIELDS}


class BatchPlants:
    """The plants of ``n`` envs (see the module docstring).

    Args:
        nominal: each env's configured plant.
        sign: the model's centrifugal sign (:func:`smc_gym.dynamics.centrifugal_sign`), shared.
        previous: the plants of the configuration before, whose :meth:`set_next` plants go on.
    """

    def __init__(self, nominal: Sequence[CartPoleParams], sign: float, previous: BatchPlants | None = None) -> None:
        self.n = len(nominal)
        self.nominal = tuple(nominal)
        self.sign = sign
        self._nominal = params_arrays(self.nominal)
        # set_next's plants; None: the nominal ones.
        self._next: dict[str, np.ndarray] | None = None if previous is None else previous._next
        self.current = params_arrays(self.nominal)  # the current episodes' plants, by field
        self._params: tuple[CartPoleParams, ...] | None = self.nominal  # current as objects; None: not made yet
        self.columns = np.array(Plant.of(SimpleNamespace(**self.current), np.full(self.n, sign)))
        """float64 ``(len(Plant._fields), n)``: each env's current :class:`~smc_gym.dynamics.Plant`, a column."""

    @property
    def params(self) -> tuple[CartPoleParams, ...]:
        """The current episodes' plants, one per env."""
        if self._params is None:
            self._params = tuple(CartPoleParams(**{name: float(self.current[name][i]) for name in PARAM_FIELDS})
                                 for i in range(self.n))
        return self._params

    def next_base(self, i: int) -> CartPoleParams:
        """Env ``i``'s plant of the next episodes before their parameter draw."""
        if self._next is None:
            return self.nominal[i]
        return CartPoleParams(**{name: float(self._next[name][i]) for name in PARAM_FIELDS})

    @property
    def drawn_per_episode(self) -> bool:
        """Whether a new episode's plant is not the one its env has now (a set plant to start from)."""
        return self._next is not None

    def set_next(self, index: np.ndarray, plants: Sequence[CartPoleParams]) -> None:
        """The plants of the envs ``index`` from their next episode on."""
        if self._next is None:
            self._next = {name: values.copy() for name, values in self._nominal.items()}
        for name, values in params_arrays(plants).items():
            self._next[name][index] = values

    def set_now(self, index: np.ndarray, plants: Sequence[CartPoleParams]) -> None:
        """The plants of the envs ``index`` for their current episodes."""
        self._write(index, params_arrays(plants))

    def start_episodes(self, index: np.ndarray, factors: np.ndarray | None) -> None:
        """The plants of new episodes in the envs ``index``: the next plants
        (:meth:`set_next`'s, else the nominal ones), each field of
        :data:`~smc_gym.dynamics.SCALED_FIELDS` multiplied by its column of
        ``factors`` ``(k, 3)`` (the products of ``CartPoleParams.scaled``,
        for ``k`` envs at once; ``None``: no parameter noise)."""
        if factors is None and self._next is None:
            return  # the current plants are the nominal ones already
        base = self._nominal if self._next is None else self._next
        plants = {name: base[name][index] for name in PARAM_FIELDS}
        if factors is not None:
            for column, name in enumerate(SCALED_FIELDS):
                plants[name] = plants[name] * factors[:, column]
        self._write(index, plants)

    def _write(self, index: np.ndarray, plants: dict[str, np.ndarray]) -> None:
        for name in PARAM_FIELDS:
            self.current[name][index] = plants[name]
        self.columns[:, index] = np.array(Plant.of(SimpleNamespace(**plants), np.full(len(index), self.sign)))
        self._params = None


class PerEnvParams:
    """The parameter API of :class:`~smc_gym.vector_env.CartPoleVectorEnv`
    over its :attr:`physics`' :class:`BatchPlants`: ``get_params``,
    ``set_params`` and Gymnasium's vector ``call``/``get_attr``/``set_attr``."""

    num_envs: int
    config: EnvConfig
    nominal_params: CartPoleParams
    param_noise: float
    physics: Any

    def get_params(self) -> tuple[CartPoleParams, ...]:
        """The current episodes' true plants, one per env (``params``)."""
        return self.physics.plants.params

    def set_params(self, params: Any, indices: Sequence[int] | None = None) -> None:
        """Set the true plant of the envs ``indices`` (all by default) from
        their next reset on, as :meth:`smc_gym.env.CartPoleEnv.set_params`
        does for one env: ``params`` a :class:`~smc_gym.dynamics.CartPoleParams`
        or a mapping of its fields for every one of them, or a list of those, one
        per index. ``g`` is shared by the envs: it must stay ``nominal_params.g``."""
        index = np.arange(self.num_envs) if indices is None else np.asarray(
            [check_number("indices", i, low=0, high=self.num_envs - 1, integer=True) for i in indices],
            dtype=np.int64)
        self.physics.plants.set_next(index, self.checked_plants("params", params, index, self.param_noise))

    def checked_plants(self, name: str, value: Any, index: np.ndarray, param_noise: float) -> list[CartPoleParams]:
        """One true plant for every env of ``index`` from ``value`` (one plant
        or a list of them, one per env; see :meth:`set_params`), checked
        against the env's step (``ValueError`` naming ``name``)."""
        values = list(value) if isinstance(value, (list, tuple)) else [value] * len(index)
        if len(values) != len(index):
            raise ValueError(f"{name} must be one plant or a list of {len(index)} (one per env), "
                             f"got {len(values)}: {value!r}")
        plants = []
        for i, v in zip(index.tolist(), values):
            plant = checked_plant(name, check_params(name, v, self.physics.plants.next_base(i)), self.config,
                                  param_noise)
            if plant.g != self.nominal_params.g:
                raise ValueError(f"{name}: the envs of a vector env share g = {self.nominal_params.g}; got "
                                 f"g={plant.g} (make the env with params=CartPoleParams(g=...))")
            plants.append(plant)
        return plants

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Gymnasium's vector ``call``: the method ``name`` called (or the
        attribute read) once for all envs; per-env values (``get_params``,
        ``params``, ``state``, ``time``) come one per env, others repeated."""
        value = getattr(self, name)
        result = value(*args, **kwargs) if callable(value) else value
        if name in PER_ENV_ATTRIBUTES:
            return tuple(result)
        return (result,) * self.num_envs

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Gymnasium's vector ``get_attr``: :meth:`call` without arguments."""
        return self.call(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Gymnasium's vector ``set_attr``: ``"params"`` (one plant, or a list of
        one per env) sets the current episodes' true plants now, as setting
        ``params`` on single envs does (:meth:`set_params` sets the next
        episodes'); a keyword of :class:`~smc_gym.config.EnvConfig` (one
        value, or a list of equal values: the envs share one configuration)
        changes the configuration for the episodes to come."""
        if name == "params":
            index = np.arange(self.num_envs)
            self.physics.plants.set_now(index, self.checked_plants("params", values, index, 0.0))
            return
        if name not in self.config.kwargs():
            raise ValueError(f"set_attr sets 'params' or a keyword of EnvConfig {sorted(self.config.kwargs())}, "
                             f"got {name!r}")
        if isinstance(values, (list, tuple)):
            if len(values) != self.num_envs or any(v != values[0] for v in values):
                raise ValueError(f"set_attr({name!r}, ...): the envs share one configuration; give one value "
                                 f"or a list of {self.num_envs} equal ones, got {values!r}")
            values = values[0]
        self.set_config(self.config.replace(**{name: values}))  # type: ignore[attr-defined]
