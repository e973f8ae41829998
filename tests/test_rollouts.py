"""The Rollouts record: its layout, save/load, select/concatenate, and its
place in the package (below the harness and the metrics: no import circle
anywhere in smc_gym)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from smc_gym.rollouts import CUSTOM, Rollouts

PACKAGE = Path(__file__).resolve().parent.parent / "smc_gym"


def _record(n: int = 3, steps: int = 4) -> Rollouts:
    r = Rollouts.empty(n, steps, 0.5, [10 + i for i in range(n)], policy="p", task="track", scenario="windy")
    for i in range(n):
        r.length[i] = steps - i
        r.state[i, : steps - i + 1] = i + np.arange(steps - i + 1)[:, None]
        r.force[i, : steps - i] = 2.0 * i
    r.terminated[2], r.failure[2] = True, "fallen"
    r.diagnostics["S1"] = np.arange(n * steps, dtype=np.float64).reshape(n, steps)
    r.policy_state = np.full((n, steps), 5.0)
    return r


def test_empty_record_layout() -> None:
    r = Rollouts.empty(2, 3, 0.01, [7, 8])
    assert (r.task, r.scenario, r.policy) == (CUSTOM, CUSTOM, "policy")
    assert r.state.shape == (2, 4, 4) and r.observation.dtype == np.float32 and r.action.shape == (2, 3)
    np.testing.assert_allclose(r.time, [0.0, 0.01, 0.02, 0.03])
    assert np.isnan(r.state).all() and np.isnan(r.force).all() and (r.length == 0).all()
    assert r.seeds.dtype == np.int64 and r.n_episodes == 2 and r.failure.tolist() == ["", ""]


def test_error_is_cart_minus_reference() -> None:
    r = Rollouts.empty(1, 1, 0.1, [0])
    r.state[0, :, 2] = [1.0, 3.0]
    r.reference[0, :, 0] = [0.5, 4.0]
    np.testing.assert_array_equal(r.error, [[0.5, -1.0]])


def test_save_load_keeps_every_field_and_dtype(tmp_path) -> None:
    r = _record()
    back = Rollouts.load(r.save(tmp_path / "r.npz"))
    assert (back.policy, back.task, back.scenario, back.dt) == ("p", "track", "windy", 0.5)
    for name in Rollouts.ARRAYS:
        assert getattr(back, name).dtype == getattr(r, name).dtype, name
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name), err_msg=name)
    np.testing.assert_array_equal(back.diagnostics["S1"], r.diagnostics["S1"])
    np.testing.assert_array_equal(back.policy_state, r.policy_state)
    stateless = Rollouts.empty(1, 2, 0.1, [0])
    assert Rollouts.load(stateless.save(tmp_path / "s.npz")).policy_state is None


def test_select_and_concatenate_are_inverse() -> None:
    r = _record()
    parts = [r.select([0]), r.select([1, 2])]
    assert parts[1].failure.tolist() == ["", "fallen"] and parts[1].length.tolist() == [3, 2]
    parts[0].state[0, 0, 0] = math.pi  # a copy: the original is untouched
    assert r.state[0, 0, 0] == 0.0
    parts[0].state[0, 0, 0] = 0.0
    whole = Rollouts.concatenate(parts)
    for name in Rollouts.ARRAYS:
        np.testing.assert_array_equal(getattr(whole, name), getattr(r, name), err_msg=name)
    np.testing.assert_array_equal(whole.diagnostics["S1"], r.diagnostics["S1"])
    parts[1].diagnostics = {}
    with pytest.raises(ValueError, match="different diagnostics keys"):
        Rollouts.concatenate(parts)
    with pytest.raises(ValueError, match="at least one"):
        Rollouts.concatenate([])


def _imports(path: Path, root: Path) -> set[str]:
    """The smc_gym modules that ``path`` imports anywhere in the file (lazy imports
    and imports for type checkers included: a circle there is still a circle for the reader)."""
    module = ".".join(path.relative_to(root.parent).with_suffix("").parts)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = package
            for _ in range(node.level - 1):
                base = base.rsplit(".", 1)[0]
            target = (f"{base}.{node.module}" if node.module else base) if node.level else (node.module or "")
            names = [f"{target}.{a.name}" for a in node.names]
            found.update(n for n in [target, *names] if n.startswith("smc_gym"))
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("smc_gym"))
    modules = {".".join(p.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__")
               for p in root.rglob("*.py")}
    return {m for m in found if m in modules and m != module.removesuffix(".__init__")}


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """module -> the package's modules it imports."""
    return {".".join(p.relative_to(root.parent).with_suffix("").parts).removesuffix(".__init__"): _imports(p, root)
            for p in root.rglob("*.py")}


def test_no_import_circle_in_the_package() -> None:
    graph = import_graph()
    # the record sits below the harness and the metrics
    assert "smc_gym.rollouts" in graph["smc_gym.evaluation"] and "smc_gym.rollouts" in graph["smc_gym.tables"]
    assert not graph["smc_gym.rollouts"] & {"smc_gym.evaluation", "smc_gym.metrics", "smc_gym.tables"}
    # a package imports its own modules, which import the package's __init__ only as a parent: drop those edges
    for name, targets in graph.items():
        graph[name] = {t for t in targets if not name.startswith(t + ".")}
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                raise AssertionError("import circle: " + " -> ".join([*path[path.index(target):], target]))
            if target not in state:
                visit(target, [*path, target])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
