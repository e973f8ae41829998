"""smc-gym: the cart with an inverted pendulum under bounded disturbances, as
Gymnasium environments, with the thesis's sliding-mode controllers as policies.

``import smc_gym`` registers the environments::

    SmcCartPole-stabilise-v0   x_d = 0, 20 s          (thesis III.3.1)
    SmcCartPole-track-v0       ramp x_d = t, 30 s     (thesis III.6.1)
    SmcCartPole-square-v0      square wave +-2 m, 60 s (thesis III.7.1)
    SmcCartPole-balance-v0     the pendulum alone, the cart free, 20 s (thesis II.9)

``smc_gym.pretrained("square", algo="sac", seed=1)`` loads a shipped
checkpoint (package data, so it works from an installed wheel) as a policy
with the SB3 ``predict`` contract.

It stays light: ``pip install smc-gym`` gives the environments and the
classical controllers (gymnasium, numpy, numba, scipy), and ``import smc_gym``
imports none of torch, Stable-Baselines3, matplotlib, Ray or numba (numba
loads at the first env step); the trained agents, the studies, Ray and the
renderers are extras (``rl``, ``study``, ``ray``, ``render``). The
documentation: ``docs/`` (``docs/index.md``; the physics and conventions in
``docs/physics.md``).
"""

from gymnasium.envs.registration import register as _register

from .config import EnvConfig
from .disturbances import BoundedNoise, Disturbance, FunctionDisturbance, NoDisturbance, Sine
from .dynamics import CartPoleParams
from .env import CartPoleEnv
from .references import Constant, Ramp, Square
from .tasks import FAILURE_NAMES, TASKS, Task, env_id

__version__ = "0.1.0"

ENV_IDS: tuple[str, ...] = tuple(env_id(name) for name in TASKS)

for _name in TASKS:
    _register(id=env_id(_name), entry_point="smc_gym.env:CartPoleEnv", kwargs={"task": _name},
              vector_entry_point="smc_gym.vector_env:CartPoleVectorEnv")



def __getattr__(name: str):
    # smc_gym.pretrained, without importing the loader (or torch) at package import.
    # (The data folder smc_gym/pretrained/ has no __init__.py: it is never imported as a module.)
    if name == "pretrained":
        from .checkpoints import pretrained

        return pretrained
    raise AttributeError(f"module 'smc_gym' has no attribute {name!r}")


__all__ = [
    "ENV_IDS", "FAILURE_NAMES", "TASKS", "BoundedNoise", "CartPoleEnv", "CartPoleParams", "Constant", "Disturbance",
    "EnvConfig", "FunctionDisturbance", "NoDisturbance", "Ramp", "Sine", "Square", "Task", "env_id", "pretrained",
]
