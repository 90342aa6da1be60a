"""Parts of the graph from the compact triple index: the top of the hierarchy, neighbourhoods, the query builder.

Expected nodes are read from the files with rdflib, by the rule the API documents, never from the output.
"""

from __future__ import annotations

import random

import pytest
import rdflib
from rdflib import OWL, RDF, RDFS, BNode, URIRef

from conftest import data_path
from mixing_kb.core.errors import RequestError
from mixing_kb.core.ontologies.graph import THING, build_graph
from mixing_kb.core.ontologies.loading import load_bytes
from mixing_kb.core.ontologies.neighbourhood import Neighbourhood, PartQueryBuilder, TripleIndex, skeleton
from mixing_kb.core.ontologies.query_builder import QueryBuilder
from mixing_kb.core.ontologies.synthetic import generate

SOMA = "http://www.ease-crc.org/ont/SOMA.owl#"
CUT = "http://www.ease-crc.org/ont/food_cutting#"
HIERARCHY = (RDFS.subClassOf, OWL.equivalentClass)
NOT_NODES = (OWL.onProperty, RDF.type, RDF.rest)
OPERATORS = {OWL.intersectionOf: "AND", OWL.unionOf: "OR", OWL.complementOf: "NOT"}


def _triples(data: bytes, name: str):
    return load_bytes(data, filename=name).triples


@pytest.fixture(scope="module")
def food_cutting():
    path = data_path("ontologies", "food_cutting.owl")
    rdf = rdflib.Graph()
    rdf.parse(path, format="xml")
    triples = _triples(path.read_bytes(), path.name)
    return rdf, triples, Neighbourhood(TripleIndex(triples))


# ---- what the file says, with rdflib


def _closure(rdf: rdflib.Graph, top: BNode) -> tuple[set[URIRef], list[str]]:
    """The named terms an expression shows as nodes, and its operators, walking its blank nodes."""
    named, operators, stack, seen = set(), [], [top], set()
    while stack:
        b = stack.pop()
        if b in seen:
            continue
        seen.add(b)
        for p, o in rdf.predicate_objects(b):
            if p in OPERATORS:
                operators.append(OPERATORS[p])
            if isinstance(o, BNode):
                stack.append(o)
            elif isinstance(o, URIRef) and p not in NOT_NODES:
                named.add(o)
    return named, operators


def _mentions(rdf: rdflib.Graph, top: BNode, cls: URIRef) -> bool:
    return cls in _closure(rdf, top)[0]


def _own_named(rdf: rdflib.Graph, cls: URIRef) -> set[URIRef]:
    """The named terms that the class expressions of cls show."""
    named: set[URIRef] = set()
    for p in HIERARCHY:
        for top in rdf.objects(cls, p):
            if isinstance(top, BNode):
                named |= _closure(rdf, top)[0]
    return named


def _ancestors(rdf: rdflib.Graph, cls: URIRef) -> set[URIRef]:
    out, stack = set(), [cls]
    while stack:
        for o in rdf.objects(stack.pop(), RDFS.subClassOf):
            if isinstance(o, URIRef) and o not in out and o != cls and str(o) != THING:
                out.add(o)
                stack.append(o)
    return out


def _expected_depth_1(rdf: rdflib.Graph, cls: URIRef) -> set[str]:
    """Within one hop: the superclasses, subclasses, the classes its expressions name and the classes
    whose expressions name it (with those expressions); the expressions of the classes one hop away
    (but of those that name it, only the one that does); and the path up to the root."""
    supers = {o for p in HIERARCHY for o in rdf.objects(cls, p) if isinstance(o, URIRef) and o != cls}
    subs = {s for p in HIERARCHY for s in rdf.subjects(p, cls) if isinstance(s, URIRef) and s != cls}
    own = _own_named(rdf, cls)
    named = {cls} | supers | subs | own
    users = set()
    for s, p, top in rdf:
        if p in HIERARCHY and isinstance(s, URIRef) and isinstance(top, BNode) and s != cls \
                and _mentions(rdf, top, cls):
            users.add(s)
            named |= {s} | _closure(rdf, top)[0]
    for m in (supers | subs | own) - users:
        named |= _own_named(rdf, m)
    named |= _ancestors(rdf, cls)
    if not any(isinstance(o, URIRef) and o != cls for o in rdf.objects(cls, RDFS.subClassOf)):
        named.add(URIRef(THING))  # a class without a named superclass hangs from Thing
    return {str(n) for n in named}


def _named_ids(part: dict) -> set[str]:
    return {n["id"] for n in part["nodes"] if not n["id"].startswith(("x:", "v:"))}


# ---- neighbourhoods


@pytest.mark.parametrize("local", [SOMA + "Cutting", CUT + "FoodPart", CUT + "Slice", CUT + "CuttingTask"])
def test_the_neighbourhood_of_a_class_is_what_the_file_says(food_cutting, local):
    rdf, _, hood = food_cutting
    part = hood.around(local, depth=1)
    assert _named_ids(part) == _expected_depth_1(rdf, URIRef(local))
    assert part["partial"] is True and part["focus"] == local and part["depth"] == 1


def test_cutting_by_hand(food_cutting):
    _, _, hood = food_cutting
    part = hood.around(SOMA + "Cutting", depth=1)
    # read off the file: its superclass, the classes its restrictions name, and its subclasses
    for iri in (CUT + "CuttingTask", CUT + "Food", CUT + "FoodPart", CUT + "Slice", CUT + "SlicingPosition",
                CUT + "Carving", CUT + "Paring", CUT + "Sawing"):
        assert iri in _named_ids(part)
    labels = {e["label"] for e in part["edges"] if e["from"] == SOMA + "Cutting"}
    assert "affordsPosition some" in labels and "subClassOf" in labels


def test_class_expressions_are_operator_nodes_never_blank_nodes(food_cutting):
    rdf, _, hood = food_cutting
    cls = URIRef(SOMA + "Cutting")
    part = hood.around(str(cls), depth=1)
    ids = {n["id"] for n in part["nodes"]}
    assert not any(i.startswith("_:") for i in ids)
    assert all(e["from"] in ids and e["to"] in ids for e in part["edges"])
    expected = sorted(op for p in HIERARCHY for top in rdf.objects(cls, p) if isinstance(top, BNode)
                      for op in _closure(rdf, top)[1])
    own = _expression_nodes_under(part, str(cls))
    assert sorted(n["label"] for n in own) == expected == ["AND", "OR"]
    assert all(n["kind"] == "expression" and "x" in n and "y" in n for n in own)


def _expression_nodes_under(part: dict, owner: str) -> list[dict]:
    nodes = {n["id"]: n for n in part["nodes"]}
    out, stack, seen = [], [owner], set()
    while stack:
        cur = stack.pop()
        for e in part["edges"]:
            if e["from"] == cur and nodes[e["to"]]["kind"] == "expression" and e["to"] not in seen:
                seen.add(e["to"])
                out.append(nodes[e["to"]])
                stack.append(e["to"])
    return out


def test_a_deeper_neighbourhood_holds_the_shallower_one(food_cutting):
    _, _, hood = food_cutting
    one, two = (hood.around(SOMA + "Cutting", depth=d) for d in (1, 2))
    assert {n["id"] for n in one["nodes"]} < {n["id"] for n in two["nodes"]}


def test_the_limit_keeps_the_focus_and_counts_the_rest(food_cutting):
    rdf, _, hood = food_cutting
    cls = URIRef(SOMA + "Cutting")
    part = hood.around(str(cls), depth=1, limit=1)
    own = {str(n) for p in HIERARCHY for top in rdf.objects(cls, p) if isinstance(top, BNode)
           for n in _closure(rdf, top)[0]}
    supers = {o for p in HIERARCHY for o in rdf.objects(cls, p) if isinstance(o, URIRef) and o != cls}
    subs = {s for p in HIERARCHY for s in rdf.subjects(p, cls) if isinstance(s, URIRef) and s != cls}
    users = {s for s, p, top in rdf if p in HIERARCHY and isinstance(s, URIRef) and isinstance(top, BNode)
             and s != cls and _mentions(rdf, top, cls)}
    # the classes one hop away and the path up to the root, but the classes they bring
    neighbours = {str(n) for n in supers | subs | users | _ancestors(rdf, cls)} | own
    assert part["left_out"]["over_limit"] == len(neighbours - {str(cls), THING})
    assert CUT + "Carving" not in _named_ids(part)  # a subclass: kept out by the limit
    assert own <= _named_ids(part)  # the focus's own expressions are drawn whole


def test_an_unknown_focus_is_a_request_error(food_cutting):
    _, _, hood = food_cutting
    with pytest.raises(RequestError, match="no class"):
        hood.around("http://example.org/nothing-here")
    with pytest.raises(RequestError):
        hood.around(CUT + "hasInputObject")  # a property, not a class


def test_parts_use_the_ids_of_the_whole_graph(food_cutting):
    _, triples, hood = food_cutting
    whole = build_graph(triples)
    for node in whole.classes():
        part = hood.around(node.id)
        assert {n["id"] for n in part["nodes"]} <= set(whole.nodes)
        out = {whole.edges[i].id for i in whole.out_edges[node.id]}
        assert out <= {e["id"] for e in part["edges"]}, node.id


# ---- the top of the hierarchy


def test_the_top_of_a_synthetic_ontology_is_its_roots_then_their_children():
    data = generate(3000, seed=4)
    rdf = rdflib.Graph()
    rdf.parse(data=data, format="xml")
    classes = {s for s in rdf.subjects(RDF.type, OWL.Class) if isinstance(s, URIRef)}
    roots = {c for c in classes
             if not any(isinstance(o, URIRef) and o != c for o in rdf.objects(c, RDFS.subClassOf))}
    children = {s for r in roots for s in rdf.subjects(RDFS.subClassOf, r) if s in classes and s != r}
    hood = Neighbourhood(TripleIndex(_triples(data, "s.owl")))
    limit = len(roots) + 1 + 10
    part = hood.top(limit=limit)
    shown = {n["id"] for n in part["nodes"] if n["kind"] == "class"}
    assert {str(r) for r in roots} <= shown
    assert len(shown) == limit - 1 and shown <= {str(c) for c in roots | children}
    assert part["partial"] is True and part["focus"] is None and part["depth"] == 0
    assert part["left_out"] == {"classes": len(classes) - len(shown), "over_limit": len(roots | children) - len(shown)}
    assert part["stats"]["classes"] == len(classes) and part["stats"]["nodes"] == len(part["nodes"])
    implicit = {e["from"] for e in part["edges"] if e["kind"] == "implicit"}
    assert implicit == {str(r) for r in roots}


# ---- the query builder, one class at a time


@pytest.mark.parametrize("name", ["food_cutting.owl", "general_import.owl"])
def test_the_part_query_builder_answers_as_the_whole_one(name):
    path = data_path("ontologies", name)
    triples = _triples(path.read_bytes(), path.name)
    whole = QueryBuilder(build_graph(triples))
    index = TripleIndex(triples)
    classes = skeleton(index)
    part = PartQueryBuilder(Neighbourhood(index, whole=classes), classes)
    subjects = whole.subjects(limit=5000)
    assert part.subjects(limit=5000) == subjects
    expressions = [n for n in whole.graph.nodes if n.startswith("x:")]
    for subject in [s["id"] for s in random.Random(2).sample(subjects, 25)] + expressions[:25]:
        predicates = whole.predicates(subject)
        assert part.predicates(subject) == predicates, subject
        for p in predicates:
            assert part.objects(subject, p["predicate"]) == whole.objects(subject, p["predicate"])
    edge = next(e for e in whole.graph.edges if e.kind == "restriction" and e.source in whole.graph.nodes
                and whole.graph.nodes[e.source].kind == "class")
    chosen = [{"subject": edge.source, "predicate": edge.label, "object": edge.target}]
    assert part.views(chosen) == whole.views(chosen)


# ---- a leaf's neighbourhood, laid out around it

LEAF = b"""@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix : <http://x.org/o#> .
:hasPart a owl:ObjectProperty . :madeFrom a owl:ObjectProperty .
:Thing2 a owl:Class .
:Food a owl:Class ; rdfs:subClassOf :Thing2 ,
    [ a owl:Restriction ; owl:onProperty :hasPart ; owl:someValuesFrom :Part ] .
:Yogurt a owl:Class ; rdfs:label "yogurt" ; rdfs:subClassOf :Food ,
    [ a owl:Restriction ; owl:onProperty :madeFrom ; owl:someValuesFrom :Milk ] .
:GreekYogurt a owl:Class ; rdfs:subClassOf :Yogurt .
:Parfait a owl:Class ; rdfs:subClassOf [ a owl:Restriction ; owl:onProperty :hasPart ; owl:someValuesFrom :Yogurt ] .
:Milk a owl:Class . :Part a owl:Class . :Unrelated a owl:Class .
"""
X = "http://x.org/o#"


@pytest.fixture(scope="module")
def leaf():
    return Neighbourhood(TripleIndex(load_bytes(LEAF, filename="leaf.ttl").triples))


def _edges(part: dict) -> set[tuple[str, str, str]]:
    return {(e["from"].removeprefix(X), e["label"], e["to"].removeprefix(X)) for e in part["edges"]}


def test_a_classs_neighbourhood_holds_its_parent_restrictions_children_and_incoming_references(leaf):
    part = leaf.around(X + "Yogurt", depth=1)
    edges = _edges(part)
    assert ("Yogurt", "subClassOf", "Food") in edges  # its parent
    assert ("GreekYogurt", "subClassOf", "Yogurt") in edges  # its child
    assert ("Yogurt", "madeFrom some", "Milk") in edges  # its own restriction
    assert ("Parfait", "hasPart some", "Yogurt") in edges  # a class whose expression names it
    assert ("Food", "hasPart some", "Part") in edges  # the parent's own restriction
    assert ("Food", "subClassOf", "Thing2") in edges  # the path up to the root
    assert X + "Unrelated" not in {n["id"] for n in part["nodes"]}


def test_a_neighbourhood_is_laid_out_around_its_focus(leaf):
    part = leaf.around(X + "Yogurt", depth=1)
    at = {n["id"].removeprefix(X): (n["x"], n["y"]) for n in part["nodes"]}
    assert at["Yogurt"] == (0, 0)
    assert at["Food"][1] < 0 and at["Thing2"][1] < at["Food"][1]  # parents above, theirs higher
    assert at["GreekYogurt"][1] > 0  # children below
    assert at["Parfait"][0] != 0 and at["Milk"][0] != 0  # the rest beside
    # compact: every node within a few rows and columns of the focus
    assert all(abs(x) < 1500 and abs(y) < 1500 for x, y in at.values())
    assert len(set(at.values())) == len(at), "no two nodes on one spot"
