"""The rules of the house that a reader of the code can check by eye, checked here by the code's own syntax.

- No import cycle between the package's modules (an arrow points from the importer to what it imports;
  the four layers of docs/architecture.md point down only).
- No function over 60 lines and no class over 300, not counting their docstrings (an env's docstring is its
  documentation page, Gymnasium's sections, and may be long); the compiled kernel's inner loop, which reads
  top to bottom, is the listed exception.
- No module reads another module's private names (``from .x import _y`` or ``x._y`` for an imported ``x``).

Each rule is also applied to a small planted example, so a rule that stopped detecting anything would fail.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "smc_gym"
MAX_FUNCTION_LINES = 60
MAX_CLASS_LINES = 300
# Compiled inner loops: one numba function each, read top to bottom (docs/architecture.md).
LONG_BY_DESIGN = {("kernel.py", "_step_range")}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def sources() -> dict[str, tuple[Path, ast.Module]]:
    return {module_name(p): (p, ast.parse(p.read_text(), str(p))) for p in sorted(PACKAGE.rglob("*.py"))}


def resolve(importer: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute module a (possibly relative) ``from ... import`` names."""
    if level == 0:
        return target or ""
    base = importer.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def import_edges(modules: dict[str, tuple[Path, ast.Module]]) -> dict[str, set[str]]:
    """importer -> the package modules it imports, at any depth of its code (lazy imports count too)."""
    edges: dict[str, set[str]] = {name: set() for name in modules}
    for name, (path, tree) in modules.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = resolve(name, is_package, node.level, node.module)
                targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
            for target in targets:
                if target in modules and target != name:
                    edges[name].add(target)
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each a cycle of imports.

    A package's ``__init__`` importing its own submodules is not a cycle a reader trips over, so an edge from
    a submodule to its own package's ``__init__`` is not counted.
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if v.startswith(w + "."):
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return found


def code_lines(node: ast.AST) -> int:
    """The lines a definition spans, less its docstring's."""
    lines = node.end_lineno - node.lineno + 1
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        lines -= body[0].end_lineno - body[0].lineno + 1
    return lines


def oversized(tree: ast.Module, file_name: str) -> list[str]:
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        lines = code_lines(node)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and lines > MAX_FUNCTION_LINES:
            if (file_name, node.name) not in LONG_BY_DESIGN:
                out.append(f"{file_name}:{node.lineno} function {node.name} has {lines} lines")
        elif isinstance(node, ast.ClassDef) and lines > MAX_CLASS_LINES:
            out.append(f"{file_name}:{node.lineno} class {node.name} has {lines} lines")
    return out


def private_reads(name: str, path: Path, tree: ast.Module, modules: dict) -> list[str]:
    """``from .x import _y`` and ``x._y`` where ``x`` is a package module imported by name."""
    is_package = path.name == "__init__.py"
    imported_modules: set[str] = set()
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = resolve(name, is_package, node.level, node.module)
            for alias in node.names:
                full = f"{base}.{alias.name}"
                if full in modules:
                    imported_modules.add(alias.asname or alias.name)
                elif base in modules and alias.name.startswith("_") and not alias.name.startswith("__"):
                    out.append(f"{path.name}:{node.lineno} imports {base}.{alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in modules and alias.asname:
                    imported_modules.add(alias.asname)
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in imported_modules
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            out.append(f"{path.name}:{node.lineno} reads {node.value.id}.{node.attr}")
    return out


def test_no_import_cycle():
    modules = sources()
    assert cycles(import_edges(modules)) == []


def test_the_cycle_finder_finds_a_planted_cycle():
    edges = {"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": {"p.a"}, "p.d": {"p.a"}}
    assert cycles(edges) == [["p.a", "p.b", "p.c"]]


def test_no_oversized_function_or_class():
    problems = [line for name, (path, tree) in sources().items() for line in oversized(tree, path.name)]
    assert problems == []


def test_the_size_rule_finds_a_planted_long_function_and_skips_its_docstring():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    docstring = '    """' + "\n" * 20 + '    """\n'
    assert oversized(ast.parse(f"def long():\n{body}\n"), "planted.py") == [
        f"planted.py:1 function long has {MAX_FUNCTION_LINES + 1} lines"]
    assert oversized(ast.parse(f"def documented():\n{docstring}{body[: body.rfind(chr(10))]}\n"), "planted.py") == []


def test_no_module_reads_another_modules_private_names():
    modules = sources()
    problems = [line for name, (path, tree) in modules.items() for line in private_reads(name, path, tree, modules)]
    assert problems == []


@pytest.mark.parametrize("code, expected", [
    ("from .env import _secret\n", "planted.py:1 imports smc_gym.env._secret"),
    ("from . import env\nenv._secret\n", "planted.py:2 reads env._secret"),
])
def test_the_private_rule_finds_planted_reads(code, expected):
    modules = sources()
    path = PACKAGE / "planted.py"
    assert private_reads("smc_gym.planted", path, ast.parse(code), modules) == [expected]
