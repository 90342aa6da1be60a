"""The bundled ontology: built from its sources, loadable everywhere, consistent, holding the spec."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys

import pytest
from rdflib import Graph, URIRef
from rdflib.namespace import OWL, RDF

import spec
from conftest import ROOT, data_path
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.core.knowledge.base import MIX

SWRL_IMP = URIRef("http://www.w3.org/2003/11/swrl#Imp")


def _load_build():
    s = importlib.util.spec_from_file_location("ontology_build", ROOT / "ontology" / "build.py")
    module = importlib.util.module_from_spec(s)
    s.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def build():
    return _load_build()


@pytest.fixture(scope="module")
def graph():
    return Graph().parse(DEFAULT_ONTOLOGY, format="xml")


def test_committed_file_is_what_the_sources_build(build):
    assert build.is_current(), "ontology/mixing.owl is stale: run python ontology/build.py"


def test_build_check_command_reports_current(build, capsys):
    assert build.main(["--check"]) == 0


@pytest.mark.parametrize("seed", ["1", "2"])
def test_the_build_is_byte_for_byte_reproducible(seed):
    done = subprocess.run(
        [sys.executable, str(ROOT / "ontology" / "build.py"), "--check"],
        env={**os.environ, "PYTHONHASHSEED": seed}, capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr


def test_a_changed_source_is_detected(build, monkeypatch, tmp_path):
    edited = tmp_path / "rules.swrl"
    edited.write_text(build.RULES.read_text().replace("-> CircularMotion", "-> WhirlstormMotion"))
    monkeypatch.setattr(build, "RULES", edited)
    assert not build.is_current()


@pytest.mark.parametrize(
    "text, problem",
    [
        ("Broken: MixingTask(?x) ^ Nonsense(?y) -> WhirlstormMotion(?x)", "names 0 terms"),
        ("NoArrow: MixingTask(?x)", "not a rule"),
        ("BadArgs: MixingTask(x) -> WhirlstormMotion(?x)", "needs one or two ?variables"),
        ("BadAtom: MixingTask ?x -> WhirlstormMotion(?x)", "cannot read atom"),
        ("@colour blue\nR: MixingTask(?x) -> WhirlstormMotion(?x)", "unknown or empty annotation"),
    ],
)
def test_rule_source_errors_are_reported(build, text, problem):
    g = Graph().parse(build.SOURCE, format="turtle")
    with pytest.raises(build.RuleSyntaxError, match=re.escape(problem)):
        build.add_rules(g, text)


def test_duplicate_rule_names_are_refused(build):
    g = Graph().parse(build.SOURCE, format="turtle")
    rule = "R: MixingTask(?x) ^ Motion(?m) ^ performMotion(?x, ?m) -> WhirlstormMotion(?m)"
    with pytest.raises(build.RuleSyntaxError, match="defined twice"):
        build.add_rules(g, rule + "\n" + rule)


def test_loads_in_owlready2_with_every_rule(graph):
    import owlready2

    world = owlready2.World()
    world.get_ontology(DEFAULT_ONTOLOGY.as_uri()).load()
    rules = {r.iri for r in world.rules()}
    assert rules == {str(s) for s in graph.subjects(RDF.type, SWRL_IMP)}
    assert len(rules) >= 29


def test_loads_in_py_horned_owl(graph):
    pyhornedowl = pytest.importorskip("pyhornedowl")
    onto = pyhornedowl.open_ontology_from_file(str(DEFAULT_ONTOLOGY))
    named = {str(c) for c in graph.subjects(RDF.type, OWL.Class) if isinstance(c, URIRef)}
    assert named <= set(onto.get_classes())


@pytest.mark.skipif(shutil.which("java") is None, reason="HermiT needs a Java runtime")
def test_consistent_under_hermit_with_no_unsatisfiable_class():
    import owlready2

    world = owlready2.World()
    world.get_ontology(DEFAULT_ONTOLOGY.as_uri()).load()
    owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    assert list(world.inconsistent_classes()) == []


def test_keeps_every_iri_of_the_published_ontology(graph):
    original = Graph().parse(data_path("ontologies", "reference", "mixing-original.owl"), format="xml")
    kinds = (OWL.Class, OWL.ObjectProperty, OWL.DatatypeProperty)
    for kind in kinds:
        theirs = {s for s in original.subjects(RDF.type, kind) if isinstance(s, URIRef)}
        ours = {s for s in graph.subjects(RDF.type, kind) if isinstance(s, URIRef)}
        assert theirs <= ours, f"missing {kind}: {sorted(theirs - ours)}"
    rules = {s for s in original.subjects(RDF.type, SWRL_IMP)}
    assert rules <= set(graph.subjects(RDF.type, SWRL_IMP))


def test_tasks_have_labels_and_the_spec_verb_forms(kb):
    forms = spec.verb_forms()
    assert set(forms) == {t.name for t in kb.tasks.values()}
    for term in kb.tasks.values():
        assert term.label.endswith("task")
        assert sorted(term.verb_forms) == sorted(forms[term.name])


def test_every_spec_ingredient_is_under_its_type_with_its_foodon_id(kb):
    by_label = {t.label: t for t in kb.ingredients.values()}
    for type_name, items in spec.members().items():
        for label, foodon in items:
            assert label in by_label, f"{label} missing"
            term = by_label[label]
            assert term.type == type_name, f"{label} is {term.type}, spec says {type_name}"
            if foodon:
                assert term.iri == f"http://purl.obolibrary.org/obo/{foodon}"


def test_ingredients_carry_the_synonyms_people_use(kb):
    synonyms = {s for t in kb.ingredients.values() for s in t.synonyms}
    assert {"milk", "eggs", "caster sugar"} <= synonyms


def test_ingredients_outside_foodon_say_so(kb):
    for term in kb.ingredients.values():
        if term.iri.startswith(str(MIX)):
            assert term.comment and "FoodOn" in term.comment, term.label


def test_dimensions_are_those_of_the_spec(kb):
    by_name = {t.name: t for t in [*kb.tools.values(), *kb.containers.values()]}
    for name, dims in spec.dimensions().items():
        if dims == "decision":
            names = ["Mixer", "ElectricMixer", "Handmixer"] if name == "mixers" else [name]
            for n in names:
                term = by_name[n]
                assert term.dimensions and all(d > 0 for d in term.dimensions), n
                decision = list(kb.graph.objects(URIRef(term.iri), MIX.decision))
                assert decision, f"{n}: a chosen size must say so in a decision annotation"
        else:
            assert by_name[name].dimensions == pytest.approx(dims), name


def test_tools_and_containers_sit_under_the_soma_classes(kb):
    soma = "http://www.ease-crc.org/ont/SOMA.owl#"
    designed = URIRef(soma + "DesignedTool")
    for term in [*kb.tools.values(), *kb.containers.values()]:
        assert kb.is_subclass(URIRef(term.iri), designed), term.name
    for name in ("Bowl", "Cup", "Pan", "Pot"):
        assert soma + name in kb.containers
    assert soma + "Spoon" in kb.tools


def test_motion_parameters_are_those_of_the_spec(kb):
    params = spec.motion_parameters()
    for name, expected in params.items():
        motion = kb.motions[str(MIX[name])]
        assert motion.parameters == pytest.approx(expected), name


def test_compound_motions_are_sequences_defined_in_owl(kb):
    wh = kb.motions[str(MIX.WhirlstormThenHorizontal)]
    assert [p.rsplit("#")[-1] for p in wh.parts] == ["WhirlstormMotion", "HorizontalEllipticalMotion"]
    wd = kb.motions[str(MIX.WhirlstormThenCircularDivingToInner)]
    assert [p.rsplit("#")[-1] for p in wd.parts] == ["WhirlstormMotion", "CircularDivingToInnerMotion"]
    assert "followedBy exactly 1 Motion" in wh.definition


def test_every_rule_names_its_source_and_extensions_say_why(kb):
    for rule in kb.rules.rules.values():
        assert rule.source, rule.name
        if any("9.1" in s for s in rule.source):
            assert rule.comment and rule.comment.startswith("Extension"), rule.name
