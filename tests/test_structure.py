"""The package's shape: no import cycles, a core free of Flask and pybullet, the error tree as drawn."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from mixing_kb.core import errors

PACKAGE = Path(__file__).resolve().parents[1] / "mixing_kb"


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> tuple[set[str], set[str]]:
    """The package's modules and the outside top-level packages that a module imports, anywhere in it."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    inside, outside = set(), set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            targets = [(module, a.name) for a in node.names]
        else:
            continue
        for module, member in targets:
            if member is not None and f"{module}.{member}" in modules:
                inside.add(f"{module}.{member}")
            elif module in modules:
                inside.add(module)
            else:
                outside.add(module.split(".")[0])
    return inside, outside


def test_no_module_of_the_package_imports_itself_round_a_cycle():
    modules = _modules()
    graph = {name: _imports(name, path, modules)[0] - {name} for name, path in modules.items()}
    cycles, state = [], {}

    def visit(name: str, trail: list[str]) -> None:
        state[name] = "open"
        for other in sorted(graph[name]):
            if state.get(other) == "open":
                cycles.append(" -> ".join(trail[trail.index(other):] + [other]))
            elif other not in state:
                visit(other, trail + [other])
        state[name] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not cycles


def test_the_core_imports_neither_flask_nor_pybullet_nor_the_layers_above_it():
    modules = _modules()
    found = {}
    for name, path in modules.items():
        if name.startswith("mixing_kb.core"):
            inside, outside = _imports(name, path, modules)
            bad = (outside & {"flask", "werkzeug", "pybullet"}) | {m for m in inside if not m.startswith("mixing_kb.core")}
            if bad:
                found[name] = bad
    assert not found


def _drawn_tree() -> list[tuple[int, str, str]]:
    """(depth, class name, what the closing parentheses say) for each line of the errors docstring's tree."""
    out = []
    for line in errors.__doc__.splitlines():
        found = re.match(r"^[ │├└─]*?([A-Z]\w*Error)\b", line)
        if found:
            note = re.search(r"\(([^()]*)\)\s*$", line)
            out.append(((found.start(1) - 4) // 4, found[1], note[1] if note else ""))
    return out


def test_the_error_tree_in_the_docstring_is_the_class_tree():
    drawn = _drawn_tree()
    assert drawn[0][:2] == (0, "MixingError")
    parents: list[str] = []
    for depth, name, _ in drawn:
        cls = getattr(errors, name)
        del parents[depth:]
        assert len(parents) == depth, name
        if parents:
            assert cls.__bases__ == (getattr(errors, parents[-1]),), name
        parents.append(name)
    assert sorted(name for _, name, _ in drawn) == sorted(errors.__all__)


@pytest.mark.parametrize("name, note", [(name, note) for _, name, note in _drawn_tree() if note])
def test_each_drawn_status_and_code_is_the_classes(name, note):
    cls = getattr(errors, name)
    head = note.split(",")[0].split()
    if head and head[0].isdigit():
        assert cls.status == int(head.pop(0))
    if head:
        assert cls.code == head[0]
