"""Shared test fixtures: independent references for the physics tests, one Ray runtime per session,
a checkpoint that cannot be loaded, the wheel built once per session."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from smc_gym.dynamics import CartPoleParams


def lagrangian_accelerations(theta: float, theta_dot: float, u: float, params: CartPoleParams) -> tuple[float, float]:
    """``(theta_ddot, x_ddot)`` from the Lagrangian of a cart and a uniform rod,
    solved as the 2x2 mass-matrix system (independent of the closed form in
    smc_gym.dynamics; derivation in docs/physics.md).

    Pole centre at (x - L sin th, L cos th); T = 1/2 m_t xd^2 - m_p L c xd thd
    + 2/3 m_p L^2 thd^2; V = m_p g L c. Lagrange's equations:
        m_t xdd - m_p L c thdd = u - m_p L s thd^2
        -c xdd + 4/3 L thdd    = g s
    """
    s, c = math.sin(theta), math.cos(theta)
    mass = np.array([[params.m_t, -params.m_p * params.L * c], [-c, 4.0 / 3.0 * params.L]])
    rhs = np.array([u - params.m_p * params.L * s * theta_dot**2, params.g * s])
    x_ddot, theta_ddot = np.linalg.solve(mass, rhs)
    return theta_ddot, x_ddot


@pytest.fixture
def lagrangian() -> Callable[[float, float, float, CartPoleParams], tuple[float, float]]:
    """:func:`lagrangian_accelerations`, the mass-matrix reference."""
    return lagrangian_accelerations


# Fixtures whose tests are slow by nature: a real Ray runtime (seconds to start, then whole
# scripts on it), the wheel (a build, then installs). Their tests leave `pytest -m "not slow"`.
SLOW_FIXTURES = ("ray_runtime", "wheel")


@pytest.hookimpl(tryfirst=True)  # before -m deselects by mark
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark ``slow`` every test that uses one of :data:`SLOW_FIXTURES`."""
    for item in items:
        if any(name in getattr(item, "fixturenames", ()) for name in SLOW_FIXTURES):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def ray_runtime():
    """One local Ray runtime for the session (Ray takes seconds to start). The test folder and
    the repository go on the workers' path so that they import this checkout's modules; a
    script run in a subprocess joins it with ``RAY_ADDRESS=ray_runtime.get_runtime_context().gcs_address``."""
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        yield ray
        return
    root = Path(__file__).resolve().parents[1]
    path = os.pathsep.join(p for p in (str(root / "tests"), str(root), os.environ.get("PYTHONPATH")) if p)
    ray.init(address="local", num_cpus=2, include_dashboard=False, runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray
    ray.shutdown()


@pytest.fixture
def broken_checkpoint(tmp_path: Path) -> Callable[[str], Path]:
    """``make(algo)`` writes ``<tmp_path>/models/<algo>/stabilise/seed0/model.zip``: the shipped
    model of ``algo`` (``ppo`` or ``sac``) with weights that are not a torch file. The commands'
    check before any work reads what the network is, not the weights, and passes; the load in a
    cell's job fails (a damaged file), so the job raises. Returns the ``models`` folder."""
    import zipfile

    from smc_gym.checkpoints import SHIPPED_ROOT

    def make(algo: str) -> Path:
        folder = tmp_path / "models" / algo / "stabilise" / "seed0"
        folder.mkdir(parents=True)
        with zipfile.ZipFile(SHIPPED_ROOT / algo / "stabilise" / "seed0" / "model.zip") as shipped, \
                zipfile.ZipFile(folder / "model.zip", "w") as broken:
            for name in shipped.namelist():
                broken.writestr(name, b"not a torch file" if name == "policy.pth" else shipped.read(name))
        return tmp_path / "models"

    return make


@pytest.fixture(scope="session")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """This checkout's wheel, built once per session by ``pip wheel`` with the installed setuptools
    (no build isolation: nothing is downloaded)."""
    pytest.importorskip("setuptools")
    dist = tmp_path_factory.mktemp("dist")
    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist),
                    str(root)], check=True, capture_output=True, timeout=300)
    (path,) = dist.glob("*.whl")
    return path
