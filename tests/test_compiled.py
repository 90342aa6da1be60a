"""The modules setup.py compiles with mypyc: built where a compiler is, the same graphs as their source, never stale."""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import sysconfig
from pathlib import Path

import orjson
import pytest

from mixing_kb.core.compiled import COMPILED, StaleBuildError, check_fresh, compiler_at_hand, is_compiled
from mixing_kb.core.ontologies.loading import load_bytes
from mixing_kb.core.ontologies.neighbourhood import TripleIndex
from mixing_kb.core.ontologies.synthetic import generate

ROOT = Path(__file__).resolve().parents[1]
ONTOLOGIES = sorted((ROOT / "tests" / "data" / "ontologies").glob("*.owl")) + [ROOT / "ontology" / "mixing.owl"]
SUFFIX = sysconfig.get_config_var("EXT_SUFFIX")


def source_module(name: str):
    """The module's .py run as plain Python, beside the compiled one, under another name of the same package."""
    package, _, short = name.rpartition(".")
    path = Path(importlib.import_module(package).__path__[0]) / f"{short}.py"
    spec = importlib.util.spec_from_file_location(f"{package}._source_{short}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def compiled():
    graph, layout = (importlib.import_module(name) for name in COMPILED)
    if not is_compiled(graph.__file__):
        pytest.skip("installed without compiling (no C compiler, or MIXING_KB_PURE_PYTHON): nothing to compare")
    return graph, layout


@pytest.fixture(scope="module")
def sources(compiled):
    return tuple(source_module(name) for name in COMPILED)


def test_the_install_compiled_the_modules_where_a_compiler_is():
    if os.environ.get("MIXING_KB_PURE_PYTHON") or not compiler_at_hand():
        pytest.skip("no compiling asked for or possible here")
    for name in COMPILED:
        file = importlib.import_module(name).__file__
        assert file is not None and file.endswith(SUFFIX), file


@pytest.mark.parametrize("path", [*ONTOLOGIES, "synthetic"], ids=lambda p: getattr(p, "name", p))
def test_the_compiled_modules_build_the_graph_and_layout_their_source_builds(path, compiled, sources):
    data = generate(600, seed=5, expressions_per_class=0.6, annotations=True) if path == "synthetic" \
        else path.read_bytes()
    loaded = load_bytes(data, filename="x.owl" if path == "synthetic" else path.name)
    index = TripleIndex(loaded.columns if loaded.columns is not None else loaded.triples)
    answers = []
    for graph_module, layout_module in (compiled, sources):
        assert graph_module.__file__.endswith(".py") is (graph_module is sources[0])
        graph = graph_module.build_graph(index)
        positions = layout_module.radial_layout(graph)
        data = graph.to_vis(views=("classes", "individuals", "properties"), positions=positions)
        answers.append(orjson.dumps(data))
        answers.append(orjson.dumps([(e.id, e.via, e.pattern) for e in graph.edges]))
        answers.append(orjson.dumps([graph.parents, graph.children]))
    assert answers[:3] == answers[3:]
    assert len(answers[0]) > 1000  # a real graph, not two empty ones


def _pair(folder: Path, source_age_s: float) -> Path:
    """A module's .py and its build in folder, the .py source_age_s newer than the build; the build's path."""
    source, built = folder / "mod.py", folder / f"mod{SUFFIX}"
    source.write_text("x = 1\n")
    built.write_bytes(b"\x7fELF")
    stamp = built.stat().st_mtime
    os.utime(source, (stamp + source_age_s, stamp + source_age_s))
    return built


def test_a_build_older_than_its_source_is_refused_with_what_to_do(tmp_path):
    built = _pair(tmp_path, 60)
    with pytest.raises(StaleBuildError, match=r"compiled from an older mod\.py: run `pip install -e \.`"):
        check_fresh(str(built))
    assert issubclass(StaleBuildError, ImportError)  # so it stops the import, as a missing build would


def test_a_build_as_new_as_its_source_or_without_one_is_taken(tmp_path):
    built = _pair(tmp_path, 1)  # written by an installer a moment apart
    check_fresh(str(built))
    (tmp_path / "mod.py").unlink()
    check_fresh(str(built))  # a wheel may leave the source out
    check_fresh(str(tmp_path / "other.py"))  # the source itself is always fresh
