"""The core install: the wheel alone in a fresh venv (its dependencies from the package registry)
has neither torch nor matplotlib, and plays the thesis's tracking task with the adaptive SMC."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from core_episode import ASMC_RAMP_EPISODE

pytestmark = pytest.mark.slow

EPISODE = textwrap.dedent("""
    import importlib.util
    import smc_gym

    print(smc_gym.__file__)
    print([m for m in ("torch", "matplotlib", "stable_baselines3", "ray", "yaml") if importlib.util.find_spec(m)])
""") + ASMC_RAMP_EPISODE + textwrap.dedent("""
    try:
        smc_gym.pretrained("square")
    except ImportError as error:
        print(type(error).__name__, error)
""")


def test_the_core_wheel_in_a_fresh_venv_has_no_torch_and_tracks_the_ramp(tmp_path: Path, wheel: Path) -> None:
    """``pip install <wheel>`` in a new venv installs the core only; an episode of
    ``SmcCartPole-track-v0`` (x_d = t for 30 s, thesis III.6.1) with the adaptive SMC runs to the
    horizon, the cart within 0.1 m of the ramp over the last 5 s (0.032 m for seed 3). A shipped
    agent then asks for the ``rl`` extra."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True, timeout=300, env=env)
    python = venv / "bin" / "python"
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", str(wheel)],
                             capture_output=True, text=True, timeout=1200, env=env, cwd=tmp_path)
    assert install.returncode == 0, install.stdout + install.stderr
    result = subprocess.run([str(python), "-c", EPISODE], capture_output=True, text=True, timeout=600, env=env,
                            cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    location, extras, episode, agent = result.stdout.strip().splitlines()[-4:]
    assert location.startswith(str(venv))
    assert extras == "[]"
    steps, terminated, truncated, error = episode.split()
    assert (steps, terminated, truncated) == ("3000", "False", "True")
    assert float(error) < 0.1
    assert agent.startswith("MissingExtraError ") and 'pip install "smc-gym[rl]"' in agent
