"""Each env's random streams and the draws of its next episodes, made ahead.

A vector env's env ``i`` must draw what ``CartPoleEnv.reset(seed=s + i)`` and
its later seedless resets draw: the same streams
(:func:`smc_gym.env.episode_streams`), the same numbers in the same order.
:class:`EpisodeDraws` draws them for many episodes at once, one generator call
per stream, so that an autoreset of ``k`` envs is a few array operations (and
the kernel can start new episodes by itself, :class:`smc_gym.kernel.Restarts`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .env import STREAM_INITIAL_STATE, STREAM_OBS_NOISE, STREAM_PARAMS, episode_streams

# Episodes' initial states and parameter factors are drawn up to this many
# episodes ahead per env, in one call per stream: the same numbers, in the
# same order, as the single env's one call per reset, and an autoreset of k
# envs becomes a few array operations instead of 2 k generator calls (a
# generator call costs ~1 us: with random actions at 1024 envs about ten
# episodes end per step, which would cost ~20 us of a ~60 us step, see the
# "vector 1024" row of benchmarks/run.py). Fewer ahead for very many envs (at
# most DRAWS_BUFFER floats per stream).
DRAWS_AHEAD = 128
DRAWS_BUFFER = 1 << 22


class EpisodeDraws:
    """Each env's random streams (:func:`smc_gym.env.episode_streams`) and the
    initial states and plant factors of its next episodes, drawn ahead."""

    def __init__(self, n: int, low: Sequence[float], high: Sequence[float], param_noise: float | np.ndarray,
                 previous: EpisodeDraws | None = None, obs_noise_std: np.ndarray | None = None) -> None:
        self.streams: list[list[np.random.Generator] | None] = [None] * n if previous is None else previous.streams
        self.low, self.high = np.asarray(low), np.asarray(high)
        self.param_noise = np.broadcast_to(np.asarray(param_noise, dtype=np.float64), (n,))  # per env
        self.any_param_noise = bool(np.any(self.param_noise > 0))
        self.ahead = max(1, min(DRAWS_AHEAD, DRAWS_BUFFER // (4 * n)))
        self._states = np.zeros((n, self.ahead, 4))
        self._factors = np.ones((n, self.ahead, 3))
        self._cursor = np.full(n, self.ahead, dtype=np.int64)  # nothing drawn ahead yet
        # A lower bound on the draws ahead left to any env: the kernel may start
        # that many more episodes in each env (one per step at most) before
        # prepare() must refill. 0: unknown, prepare() first.
        self.restarts_left = 0
        self._init_noise(n, obs_noise_std, previous)

    def seeded(self, i: int) -> bool:
        return self.streams[i] is not None

    def seed(self, i: int, root: int) -> None:
        """New streams for env ``i`` from the seed ``root``."""
        self.streams[i] = episode_streams(root)
        self._cursor[i] = self.ahead  # the draws ahead belong to the old streams
        self.restarts_left = 0
        self._noise_cursor[i] = self.ahead

    def stream(self, i: int, which: int) -> np.random.Generator:
        return self.streams[i][which]  # type: ignore[index]

    def next(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The next episode's initial states ``(k, 4)`` of the envs ``index``
        and their plant factors ``(k, 3)`` (``None`` without parameter noise)."""
        cursor = self._cursor[index]
        exhausted = cursor >= self.ahead
        if exhausted.any():
            for i in index[exhausted].tolist():
                self._refill(i)
            cursor = self._cursor[index]
        self._cursor[index] = cursor + 1
        self.restarts_left = 0
        factors = self._factors[index, cursor] if self.any_param_noise else None
        return self._states[index, cursor], factors

    @property
    def ahead_states(self) -> tuple[np.ndarray, np.ndarray]:
        """``(states, cursor)``: the initial states drawn ahead ``(n, ahead, 4)``
        and each env's next one, for the kernel's restarts (which advance the
        cursor; :meth:`prepare` first if :attr:`restarts_left` is 0)."""
        return self._states, self._cursor

    def prepare(self, index: np.ndarray) -> np.ndarray | None:
        """Refill every env whose draws ahead ran out (the next numbers of its
        streams, as its next reset would draw them), so that each has the next
        episode's draws at its cursor; the plant factors there of the envs
        ``index`` (``None`` without parameter noise)."""
        for i in np.flatnonzero(self._cursor >= self.ahead).tolist():
            if self.seeded(i):
                self._refill(i)
        self.restarts_left = int(self.ahead - self._cursor.max())
        return self._factors[index, self._cursor[index]] if self.any_param_noise else None

    def _refill(self, i: int) -> None:
        # One call per stream for the episodes ahead: the same numbers in the
        # same order as the single env's one call per reset.
        self._states[i] = self.stream(i, STREAM_INITIAL_STATE).uniform(self.low, self.high, (self.ahead, 4))
        r = float(self.param_noise[i])
        if r > 0:
            self._factors[i] = self.stream(i, STREAM_PARAMS).uniform(1.0 - r, 1.0 + r, (self.ahead, 3))
        self._cursor[i] = 0

    # The observation noise: one standard normal 4-vector per observation of
    # a noisy env, drawn ahead from its fourth stream in blocks (numpy's
    # standard_normal((k, 4)) gives the numbers of k calls standard_normal(4)).

    def _init_noise(self, n: int, std: np.ndarray | None, previous: EpisodeDraws | None) -> None:
        self.noise_std = np.zeros((n, 4)) if std is None else std
        self.noisy = np.any(self.noise_std > 0, axis=1)
        self.any_noisy = bool(self.noisy.any())
        if previous is not None and previous._noise.shape == (n, self.ahead, 4):
            # The same streams go on: keep the normals drawn ahead from them.
            self._noise, self._noise_cursor = previous._noise, previous._noise_cursor
        else:  # nothing drawn from the noise streams yet: a buffer once some env is noisy
            self._noise = np.zeros((n, self.ahead, 4)) if self.any_noisy else np.zeros((n, 1, 4))
            self._noise_cursor = np.full(n, self.ahead, dtype=np.int64)
        self.zero_noise = np.zeros((n, 4))

    def noise(self, index: np.ndarray | None) -> np.ndarray:
        """The scaled observation noise ``(n, 4)`` of one observation of the
        noisy envs among ``index`` (``None``: all), zero in the other rows."""
        if not self.any_noisy:
            return self.zero_noise
        chosen = np.flatnonzero(self.noisy) if index is None else index[self.noisy[index]]
        cursor = self._noise_cursor[chosen]
        exhausted = cursor >= self.ahead
        if exhausted.any():
            for i in chosen[exhausted].tolist():
                self._noise[i] = self.stream(i, STREAM_OBS_NOISE).standard_normal((self.ahead, 4))
                self._noise_cursor[i] = 0
            cursor = self._noise_cursor[chosen]
        self._noise_cursor[chosen] = cursor + 1
        noise = np.zeros((len(self.noisy), 4))
        noise[chosen] = self.noise_std[chosen] * self._noise[chosen, cursor]
        return noise
