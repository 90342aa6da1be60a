"""The layers, read from the source: core knows nothing of the web or the simulation, sim nothing of the web, no cycles.

An import edge A -> B means that a statement in A names module B: `import B`, `from B import x`, or `from P import B`
where P.B is a module (then the edge goes to P.B alone, as P itself need only have started initialising). The parent
packages Python initialises on the way are not edges: otherwise every module would sit in a cycle with a package
__init__ that re-exports it. A package's __init__ importing its own submodules is an edge like any other.

An import is module-level when it runs as the module is imported (at the top, or in a class body, `if` or `try` there);
one inside a function or method runs only when that is called, and one under `if TYPE_CHECKING:` never runs. An import
cycle is a strongly connected component of more than one module in the graph of module-level edges.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mixing_kb"
WEB_ONLY = {"flask", "werkzeug", "gunicorn"}
SIM_ONLY = {"pybullet", "pybullet_data", "pybullet_utils"}


@dataclass(frozen=True)
class Import:
    source: str  # the importing module
    target: str  # the imported module, absolute
    line: int
    kind: str  # "module", "function" or "typing"


def modules(package: Path) -> dict[str, Path]:
    """Every module of the package folder, by dotted name."""
    found = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _statements(node: ast.AST, kind: str = "module"):
    """(import statement, kind) for every import in node, with where it runs."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child, kind
        elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            yield from _statements(child, "function" if kind == "module" else kind)
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for stmt in child.body:
                yield from _statements(ast.Module(body=[stmt], type_ignores=[]), "typing")
            for stmt in child.orelse:
                yield from _statements(ast.Module(body=[stmt], type_ignores=[]), kind)
        else:
            yield from _statements(child, kind)


def imports(package: Path) -> list[Import]:
    """Every import statement of every module of the package, resolved to absolute module names."""
    known = modules(package)
    found = []
    for name, path in known.items():
        # the package a relative import starts from: the module's own for an __init__, else its parent
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for stmt, kind in _statements(ast.parse(path.read_bytes(), str(path))):
            if isinstance(stmt, ast.Import):
                targets = [alias.name for alias in stmt.names]
            else:
                if stmt.level:
                    base = here.split(".")
                    if stmt.level - 1 >= len(base):
                        raise AssertionError(f"{path}:{stmt.lineno}: relative import beyond the top package")
                    base = base[: len(base) - (stmt.level - 1)]
                    origin = ".".join(base + ([stmt.module] if stmt.module else []))
                else:
                    origin = stmt.module
                submodules = [f"{origin}.{alias.name}" for alias in stmt.names if f"{origin}.{alias.name}" in known]
                targets = submodules + ([origin] if len(submodules) < len(stmt.names) else [])
            found.extend(Import(name, target, stmt.lineno, kind) for target in targets)
    return found


def graph(found: list[Import], package: str, kinds=("module",)) -> dict[str, set[str]]:
    """The edges between the package's own modules, of the given kinds of import."""
    edges: dict[str, set[str]] = {}
    for imp in found:
        if imp.kind in kinds and (imp.target == package or imp.target.startswith(package + ".")):
            edges.setdefault(imp.source, set()).add(imp.target)
    return edges


def cycles(edges: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[set[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(edges.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(component)

    for node in sorted(set(edges) | {t for ts in edges.values() for t in ts}):
        if node not in index:
            visit(node)
    return found


def violations(found: list[Import], layer: str, forbidden_modules: set[str], forbidden_packages: tuple[str, ...]):
    """The imports (of any kind) from a layer's modules of forbidden third-party modules or of forbidden packages."""
    return [
        f"{imp.source}:{imp.line} ({imp.kind}) imports {imp.target}"
        for imp in found
        if (imp.source == layer or imp.source.startswith(layer + "."))
        and (imp.target.split(".")[0] in forbidden_modules
             or any(imp.target == p or imp.target.startswith(p + ".") for p in forbidden_packages))
    ]


@pytest.fixture(scope="module")
def found() -> list[Import]:
    return imports(PACKAGE)


# ---- the walker, on graphs and packages whose answer is known

def test_cycles_finds_the_strongly_connected_components():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": {"e"}, "e": {"d"}, "f": {"a", "f"}}
    assert sorted(map(sorted, cycles(edges))) == [["a", "b", "c"], ["d", "e"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "d": {"c"}}) == []


@pytest.fixture
def toy(tmp_path) -> Path:
    """A package with a module-level cycle through relative imports, and one closed only inside a function."""
    files = {
        "__init__.py": "from .x import f\n",
        "x.py": "from . import y\n\ndef f():\n    from .lazy import g\n    return g\n",
        "y.py": "import os\nfrom .x import f\nfrom typing import TYPE_CHECKING\n"
                "if TYPE_CHECKING:\n    from .sub import deep\n",
        "lazy.py": "from .x import f\n\ng = 1\n",
        "sub/__init__.py": "",
        "sub/deep.py": "from .. import y\nfrom ..sub import deep as self_again\nimport flask.json\n",
    }
    for name, text in files.items():
        (tmp_path / "toy" / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "toy" / name).write_text(text)
    return tmp_path / "toy"


def test_imports_resolves_relative_imports_and_tells_where_they_run(toy):
    got = {(i.source, i.target, i.kind) for i in imports(toy)}
    assert got == {
        ("toy", "toy.x", "module"),
        ("toy.x", "toy.y", "module"),
        ("toy.x", "toy.lazy", "function"),
        ("toy.y", "os", "module"),
        ("toy.y", "toy.x", "module"),
        ("toy.y", "typing", "module"),
        ("toy.y", "toy.sub.deep", "typing"),
        ("toy.lazy", "toy.x", "module"),
        ("toy.sub.deep", "toy.y", "module"),
        ("toy.sub.deep", "toy.sub.deep", "module"),
        ("toy.sub.deep", "flask.json", "module"),
    }


def test_a_cycle_counts_only_through_module_level_imports(toy):
    found = imports(toy)
    assert cycles(graph(found, "toy")) == [{"toy.x", "toy.y"}]
    assert sorted(map(sorted, cycles(graph(found, "toy", kinds=("module", "function", "typing"))))) == [
        ["toy.lazy", "toy.sub.deep", "toy.x", "toy.y"]]
    assert violations(found, "toy.sub", {"flask"}, ()) == ["toy.sub.deep:3 (module) imports flask.json"]
    assert violations(found, "toy.y", set(), ("toy.sub",)) == ["toy.y:5 (typing) imports toy.sub.deep"]


# ---- mixing_kb

def test_the_walk_sees_every_layer(found):
    sources = {i.source for i in found}
    assert {"mixing_kb", "mixing_kb.core.knowledge.base", "mixing_kb.sim.scene", "mixing_kb.web.app"} <= sources
    assert any(i.target == "flask" for i in found)  # the web layer's imports are read, so the checks below can fail
    assert any(i.target.startswith("pybullet") for i in found)


def test_the_top_package_and_core_import_neither_web_nor_sim_nor_their_libraries(found):
    forbidden = WEB_ONLY | SIM_ONLY
    bad = violations(found, "mixing_kb.core", forbidden, ("mixing_kb.web", "mixing_kb.sim"))
    top = [f"{i.source}:{i.line} imports {i.target}" for i in found if i.source in ("mixing_kb", "mixing_kb.ontology")
           and (i.target.split(".")[0] in forbidden or i.target.startswith(("mixing_kb.web", "mixing_kb.sim")))]
    assert bad + top == []


def test_sim_imports_nothing_of_the_web(found):
    assert violations(found, "mixing_kb.sim", WEB_ONLY, ("mixing_kb.web",)) == []


def test_no_import_cycle_among_the_modules(found):
    assert cycles(graph(found, "mixing_kb")) == []


def test_no_import_cycle_even_through_imports_inside_functions(found):
    assert cycles(graph(found, "mixing_kb", kinds=("module", "function", "typing"))) == []


def _import_in_a_fresh_interpreter(names: list[str]) -> set[str]:
    """The modules a new interpreter has loaded after importing names from this source tree."""
    code = (
        "import importlib, sys\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        "import mixing_kb\n"
        f"assert mixing_kb.__file__.startswith({str(PACKAGE)!r}), mixing_kb.__file__\n"
        "print('\\n'.join(sys.modules))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return set(done.stdout.split())


def test_importing_core_loads_no_web_or_sim_library():
    names = ["mixing_kb"] + [m for m in modules(PACKAGE) if m.startswith(("mixing_kb.core", "mixing_kb.ontology"))]
    loaded = _import_in_a_fresh_interpreter(names)
    assert {"mixing_kb.core.knowledge.inference", "mixing_kb.core.ontologies.store"} <= loaded
    assert {m for m in loaded if m.split(".")[0] in WEB_ONLY | SIM_ONLY} == set()
    assert {m for m in loaded if m.startswith(("mixing_kb.web", "mixing_kb.sim"))} == set()


def test_importing_sim_loads_no_web_library():
    names = [m for m in modules(PACKAGE) if m.startswith("mixing_kb.sim")]
    loaded = _import_in_a_fresh_interpreter(names)
    assert {"mixing_kb.sim.jobs", "mixing_kb.sim.scene", "pybullet"} <= loaded
    assert {m for m in loaded if m.split(".")[0] in WEB_ONLY or m.startswith("mixing_kb.web")} == set()


def test_inferring_loads_none_of_the_ontology_parsers():
    code = (
        "import sys, mixing_kb\n"
        f"assert mixing_kb.__file__.startswith({str(PACKAGE)!r}), mixing_kb.__file__\n"
        "mixing_kb.infer(task='mix', ingredients=['milk'])\n"
        "print('\\n'.join(sys.modules))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    loaded = {m.split(".")[0] for m in done.stdout.split()}
    assert "rdflib" in loaded and "pydantic" in loaded  # the knowledge base and its schema did load
    assert loaded & {"pyoxigraph", "pyhornedowl", "lxml", "flask", "pybullet"} == set()
