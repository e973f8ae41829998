# --- Ray: one runtime per test session (used by test_runner, test_report, test_scripts) ---------
# Self-contained (its own imports, noqa: a block appended after other fixtures).
import os as _os  # noqa: E402
from pathlib import Path as _Path  # noqa: E402

import pytest as _pytest  # noqa: E402


@_pytest.fixture(scope="session")
def ray_runtime():
    """One local Ray runtime for the session (Ray takes seconds to start). The test folder and
    the repository go on the workers' path so that they import this checkout's modules; a
    script run in a subprocess joins it with ``RAY_ADDRESS=ray_runtime.get_runtime_context().gcs_address``."""
    ray = _pytest.importorskip("ray")
    if ray.is_initialized():
        yield ray
        return
    root = _Path(__file__).resolve().parents[1]
    path = _os.pathsep.join(p for p in (str(root / "tests"), str(root), _os.environ.get("PYTHONPATH")) if p)
    ray.init(address="local", num_cpus=2, include_dashboard=False, runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray
    ray.shutdown()
