"""What every local worker process of :mod:`smc_gym.runner` finds loaded before its first job.

On Linux the runner forks its worker processes from one *forkserver* process
(:func:`smc_gym.runner.worker_context`), which imports this module once, when
the first pool starts; each worker then starts with all of it in memory
instead of importing it anew: torch, Stable-Baselines3's policies, the
evaluation's and the plotting's modules, and the env kernel loaded from
numba's cache, seconds of CPU a worker would otherwise spend before its first
job. (``torch._dynamo``, which building one of torch's optimisers imports, is
not among them: the safe loader builds no optimiser.)
Nothing here changes what a job computes: it only does earlier, once, what a
job would do the first time.

Safe to fork from because nothing here starts a thread: importing torch does
not start its thread pools (a job sizes them in its worker, e.g.
``torch.set_num_threads(1)``), and the kernel loaded here is the serial build,
run without calling ``numba.get_num_threads`` or ``numba.set_num_threads``
(either launches numba's threading layer, which a fork would break; the
threaded build loads in the worker). numpy's BLAS threads, which do exist,
stop before a fork and restart after it by themselves.
"""

from __future__ import annotations

import matplotlib.backends.backend_agg  # noqa: F401  (each import here is for its side effect: loaded)
import matplotlib.figure  # noqa: F401
import numpy as np
import stable_baselines3.common.policies  # noqa: F401
import stable_baselines3.sac.policies  # noqa: F401
import torch  # noqa: F401

import smc_gym.chapter2  # noqa: F401
import smc_gym.evaluation  # noqa: F401
import smc_gym.plotting  # noqa: F401
import smc_gym.report  # noqa: F401
import smc_gym.robustness  # noqa: F401
import smc_gym.vector_env


def _load_serial_kernel() -> None:
    """One step of one env: numba loads the serial kernel from its on-disk cache (or, after an
    edit of the kernel's sources, compiles it, here once instead of in every worker)."""
    env = smc_gym.vector_env.CartPoleVectorEnv(1)
    env.reset(seed=0)
    env.step(np.zeros((1, 1)))
    env.close()


try:
    _load_serial_kernel()
except Exception:
    # An optimisation only: a failure here would stop the forkserver and every pool with it,
    # with an error naming no job. The first job that steps an env meets the same failure,
    # and the runner reports it with the job's label.
    pass
