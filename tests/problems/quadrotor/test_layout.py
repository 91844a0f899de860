"""The layout of problems.quadrotor: staged sub-packages, one-way imports, faces.

Read from the source (``ast``), not from imports, so a lazy import inside a function counts
as well as one at the top of a module.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PACKAGE = "problems.quadrotor"

#: The stages, lowest first: a module imports its own stage or a lower one, never a higher.
STAGES = ("physics", "fuzzy", "solve", "scoring")
TOP = len(STAGES)  # problem.py, assessment.py, cases.py, ... beside the sub-packages

#: Code outside the package, which may import only the faces' names.
OUTSIDE = ("evo", "experiments", "benchmarks", "problems", "scripts", "tests")
#: Unit tests of the package's own modules (they test below the faces on purpose).
OWN_TESTS = Path("tests/problems/quadrotor")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported(path: Path) -> list[tuple[str, list[str], int]]:
    """``(module, names, line)`` of every import in ``path`` (relative ones resolved)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                base = module_name(path).split(".")
                if path.name != "__init__.py":
                    base.pop()
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, module] if module else base)
            found.append((module, [a.name for a in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            found.extend((a.name, [], node.lineno) for a in node.names)
    return found


def package_files() -> dict[str, Path]:
    return {module_name(p): p for p in sorted((ROOT / "problems/quadrotor").rglob("*.py"))}


def targets(module: str, names: list[str], modules: dict[str, Path]) -> set[str]:
    """The package modules an import statement loads (``from pkg import submodule`` too)."""
    hit = {f"{module}.{n}" for n in names if f"{module}.{n}" in modules}
    if module in modules:
        hit.add(module)
    return hit


def import_graph() -> dict[str, set[str]]:
    modules = package_files()
    graph = {}
    for name, path in modules.items():
        deps = set()
        for module, names, _ in imported(path):
            if module.startswith(PACKAGE):
                deps |= targets(module, names, modules)
        # a module's parent packages are loaded first by Python, not by this module
        graph[name] = {d for d in deps if d != name and not name.startswith(d + ".")}
    return graph


def stage(module: str) -> int:
    parts = module.split(".")
    if len(parts) > 2 and parts[2] in STAGES:
        return STAGES.index(parts[2])
    return TOP


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` as a path (first node repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                return [*path[path.index(dep) :], dep]
            if dep not in state and (cycle := visit(dep)) is not None:
                return cycle
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)) is not None:
            return cycle
    return None


def import_levels(graph: dict[str, set[str]]) -> int:
    """The longest chain of imports (1: a module importing nothing of the package)."""
    level: dict[str, int] = {}

    def depth(node: str) -> int:
        if node not in level:
            level[node] = 1 + max((depth(d) for d in graph[node]), default=0)
        return level[node]

    return max(depth(n) for n in graph)


def test_find_cycle_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
    assert import_levels({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == 3


def test_the_package_has_no_import_cycle():
    graph = import_graph()
    assert len(graph) > 20  # the walk found the package
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))
    assert import_levels(graph) <= 12


def test_imports_run_one_way_between_stages():
    wrong = [
        f"{name} ({STAGES[stage(name)] if stage(name) < TOP else 'top'}) imports {dep}"
        for name, deps in import_graph().items()
        for dep in sorted(deps)
        if stage(dep) > stage(name)
    ]
    assert not wrong, "\n".join(wrong)


def faces() -> dict[str, set[str]]:
    """Each face of the package and the names it offers: a sub-package's ``__all__``, or a
    top-level module's public names."""
    offered = {}
    for name, path in package_files().items():
        if name == PACKAGE:
            continue
        depth = name.count(".")
        if depth == 2:  # a sub-package's __init__ or a top-level module
            module = importlib.import_module(name)
            if path.name == "__init__.py":
                offered[name] = set(module.__all__)
            else:
                offered[name] = {n for n in vars(module) if not n.startswith("_")}
    return offered


@pytest.mark.parametrize("sub", STAGES)
def test_each_face_exports_names_its_modules_define(sub):
    face = importlib.import_module(f"{PACKAGE}.{sub}")
    for name in face.__all__:
        value = getattr(face, name)
        home = getattr(value, "__module__", None)
        if home is not None and isinstance(value, type | type(len) | type(stage)):
            assert home.startswith(f"{PACKAGE}.{sub}."), f"{sub}.{name} comes from {home}"


def outside_files() -> list[Path]:
    files = []
    for top in OUTSIDE:
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT)
            if rel.parts[:2] == ("problems", "quadrotor") or rel.is_relative_to(OWN_TESTS):
                continue
            files.append(path)
    return files


def test_nothing_outside_imports_below_a_face():
    offered = faces()
    wrong = []
    for path in outside_files():
        rel = path.relative_to(ROOT)
        for module, names, line in imported(path):
            if not module.startswith(PACKAGE + ".") and module != PACKAGE:
                continue
            where = f"{rel}:{line}"
            if module not in offered:
                wrong.append(f"{where} imports {module}, below a face")
                continue
            for n in names:
                if n not in offered[module]:
                    wrong.append(f"{where} imports {n} from {module}, which does not export it")
    assert not wrong, "\n".join(wrong)


def test_no_private_name_crosses_a_module_boundary_outside_tests():
    project = ("evo", "experiments", "benchmarks", "problems", "scripts")
    wrong = []
    for top in project:
        for path in sorted((ROOT / top).rglob("*.py")):
            for module, names, line in imported(path):
                if module.split(".")[0] not in project:
                    continue
                private = [n for n in names if n.startswith("_") and n != "__version__"]
                if private:
                    wrong.append(f"{path.relative_to(ROOT)}:{line} imports {private} from {module}")
    assert not wrong, "\n".join(wrong)
