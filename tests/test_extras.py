"""The core runs without the extras, and a feature whose extra is missing names it (smc_gym.extras).

Each check runs in a subprocess in which a meta-path finder makes the listed modules fail to
import exactly as an absent package does (``ModuleNotFoundError: No module named ...``), so the
package meets a real missing module, not a mock of one.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from core_episode import ASMC_RAMP_EPISODE

from smc_gym.extras import EXTRAS, MissingExtraError, require

ROOT = Path(__file__).resolve().parents[1]

BLOCKER = """
import importlib.abc, sys

BLOCKED = {blocked!r}

class Absent(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None

sys.meta_path.insert(0, Absent())
"""


def run_without(blocked: tuple[str, ...], code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter (this checkout's smc_gym) in which ``blocked`` cannot be imported."""
    script = BLOCKER.format(blocked=set(blocked)) + textwrap.dedent(code)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


EXPECT_MISSING = """
from smc_gym.extras import MissingExtraError
try:
    {call}
except MissingExtraError as error:
    assert isinstance(error, ImportError)
    print(error.extra, "|", error.name, "|", error)
else:
    raise SystemExit("no MissingExtraError")
"""


@pytest.mark.parametrize("blocked, call, extra, module", [
    (("torch",), "import smc_gym; smc_gym.pretrained('square')", "rl", "torch"),
    (("stable_baselines3",), "import smc_gym; smc_gym.pretrained('track', algo='sac')", "rl", "stable_baselines3"),
    # Stable-Baselines3, and so torch, load before the checkpoint's model.yaml is read: the slow case.
    pytest.param(("yaml",), "import smc_gym; smc_gym.pretrained('square')", "rl", "yaml", marks=pytest.mark.slow),
    (("stable_baselines3",), "from smc_gym.sb3_vec_env import SmcSB3VecEnv", "rl", "stable_baselines3"),
    (("matplotlib",), "from smc_gym.plotting import plot_metric_bars; "
                      "plot_metric_bars([{'task': 'track', 'policy': 'asmc', 'scenario': 'none'}], ['success'])",
     "study", "matplotlib"),
    (("ray",), "from smc_gym.runner import Job, run_jobs; run_jobs([Job(abs, (-1,))], backend='ray')",
     "ray", "ray"),
    (("yaml",), "import smc_gym.training.train", "rl", "yaml"),
    (("tqdm",), "from smc_gym.runner import Job, run_jobs; run_jobs([Job(abs, (-1,))], progress=True)",
     "study", "tqdm"),
    (("PIL",), "from smc_gym.rendering import write_gif; write_gif('never-written.gif', [], 10)", "render", "PIL"),
])
def test_a_missing_dependency_names_its_extra_and_the_command(blocked, call, extra, module) -> None:
    result = run_without(blocked, EXPECT_MISSING.format(call=call))
    assert result.returncode == 0, result.stdout + result.stderr
    got_extra, got_module, message = result.stdout.strip().split(" | ", 2)
    assert (got_extra, got_module) == (extra, module)
    assert f'pip install "smc-gym[{extra}]"' in message and f"No module named '{module}'" in message


CORE = ASMC_RAMP_EPISODE + """
import numpy as np

venv = gym.make_vec("SmcCartPole-stabilise-v0", num_envs=8)
policy = AdaptiveDecoupledSMC.from_env(venv)
obs, _ = venv.reset(seed=3)
state = None
for k in range(300):
    action, state = policy.predict(obs, state, np.full(8, k == 0))
    obs, reward, terminated, truncated, info = venv.step(action)
print(type(venv).__name__, int(terminated.sum()), float(np.abs(obs[:, 0]).max()))
"""

EXTRA_MODULES = ("torch", "stable_baselines3", "matplotlib", "ray", "tqdm", "rich", "yaml", "PIL", "pygame",
                 "moviepy")


def test_the_core_plays_the_env_the_vector_env_and_the_adaptive_smc_without_any_extra() -> None:
    """The thesis's adaptive SMC tracks the ramp x_d = t (III.6.1): the cart stays within centimetres
    of it; over the last 5 s of the 30 s episode |x - x_d| < 0.1 m (0.032 m for seed 3), and
    on the vector env the pendulum settles near upright in 3 s from every start."""
    result = run_without(EXTRA_MODULES, CORE)
    assert result.returncode == 0, result.stdout + result.stderr
    episode, vector = result.stdout.strip().splitlines()[-2:]
    steps, terminated, truncated, error = episode.split()
    assert (steps, terminated, truncated) == ("3000", "False", "True") and float(error) < 0.1
    name, n_terminated, theta = vector.split()
    assert (name, n_terminated) == ("CartPoleVectorEnv", "0") and float(theta) < 0.1


def test_extras_are_those_of_pyproject() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert tuple(extras) == EXTRAS


def test_require_refuses_an_unknown_extra_and_passes_other_errors_through() -> None:
    with pytest.raises(ValueError, match=r"^extra must be one of \('rl', .*'all'\), got 'torch'$"):
        with require("torch", "x"):
            pass
    with pytest.raises(KeyError):
        with require("rl", "x"):
            raise KeyError("not an import")
    with pytest.raises(MissingExtraError, match=r'^a feature needs smc_gym_no_such_module .* "render" extra'):
        with require("render", "a feature"):
            import smc_gym_no_such_module  # noqa: F401
