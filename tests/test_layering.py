"""Who may import whom across the top-level packages (docs/architecture.md, Rules).

Read from the source (``ast``), so a lazy import inside a function counts too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def imports(path: Path) -> list[tuple[str, list[str], int]]:
    """``(module, names, line)`` of every absolute import in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and not node.level:
            found.append((node.module or "", [a.name for a in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            found.extend((a.name, [], node.lineno) for a in node.names)
    return found


def files(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def commands() -> set[str]:
    """The command modules: ``experiments/<name>.py`` that run as ``python -m``."""
    found = set()
    for path in (ROOT / "experiments").glob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        runs = any(
            isinstance(node, ast.If)
            and isinstance(node.test, ast.Compare)
            and isinstance(node.test.left, ast.Name)
            and node.test.left.id == "__name__"
            for node in tree.body
        )
        if runs:
            found.add(f"experiments.{path.stem}")
    return found


def imported_modules(path: Path) -> set[str]:
    """Every module an import in ``path`` names (``from pkg import sub`` gives ``pkg.sub`` too)."""
    out = set()
    for module, names, _ in imports(path):
        out.add(module)
        out.update(f"{module}.{n}" for n in names)
    return out


def test_the_commands_are_found():
    assert {"experiments.identify", "experiments.sweep", "experiments.design_excitation"} <= (
        commands()
    )
    assert "experiments.model_assessment" not in commands()  # a library module


@pytest.mark.parametrize("package", ["benchmarks", "experiments", "problems", "evo", "scripts"])
def test_nothing_but_the_tests_imports_a_command(package):
    cmds = commands()
    bad = [
        f"{path.relative_to(ROOT)} imports {sorted(imported_modules(path) & cmds)}"
        for path in files(package)
        if imported_modules(path) & cmds
    ]
    assert not bad, bad


def test_a_problem_package_never_drives_the_engine():
    bad = []
    for path in files("problems"):
        for module, names, line in imports(path):
            if module == "evo.engine" or (module == "evo" and {"run", "Engine"} & set(names)):
                bad.append(f"{path.relative_to(ROOT)}:{line}")
        calls = [
            node.lineno
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.Attribute)
            and node.attr in ("run", "Engine")
            and isinstance(node.value, ast.Name)
            and node.value.id == "evo"
        ]
        bad += [f"{path.relative_to(ROOT)}:{line} uses evo.run/Engine" for line in calls]
    assert not bad, bad


@pytest.mark.parametrize(
    ("package", "forbidden"),
    [
        ("evo", ("problems", "experiments", "benchmarks")),
        ("problems", ("experiments", "benchmarks")),
    ],
)
def test_the_lower_layers_never_import_the_higher(package, forbidden):
    bad = [
        f"{path.relative_to(ROOT)}:{line} imports {module}"
        for path in files(package)
        for module, _, line in imports(path)
        if module.split(".")[0] in forbidden
    ]
    assert not bad, bad
