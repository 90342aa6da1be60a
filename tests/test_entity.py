"""The details of one node: annotations, hierarchy, axioms and uses in Manchester syntax, expression owners;
for whole graphs and for ontologies explored in parts."""

from __future__ import annotations

import numpy as np
import orjson
import pytest

from mixing_kb.core.errors import OntologyNotFoundError
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.core.ontologies import entity
from mixing_kb.core.ontologies.explorer import Explorer
from mixing_kb.core.ontologies.store import OntologyStore

EX = "http://example.org/d#"
MIX = "http://www.ease-crc.org/ont/mixing#"
TTL = b"""@prefix : <http://example.org/d#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .
@prefix skos: <http://www.w3.org/2004/02/skos/core#> .
@prefix obo: <http://purl.obolibrary.org/obo/> .
@prefix oio: <http://www.geneontology.org/formats/oboInOwl#> .
<http://example.org/d> a owl:Ontology .
:A a owl:Class ; rdfs:label "apple"@en , "Apfel"@de ; rdfs:comment "A fruit." ;
   obo:IAO_0000115 "The fruit of the apple tree." ; skos:definition "A pome." ;
   oio:hasExactSynonym "malus fruit" ; rdfs:seeAlso <http://example.org/elsewhere> ;
   owl:deprecated true .
:B a owl:Class ; rdfs:label "basket" ; rdfs:subClassOf :Container ,
   [ a owl:Restriction ; owl:onProperty :holds ;
     owl:someValuesFrom [ a owl:Restriction ; owl:onProperty :grownOn ; owl:allValuesFrom :A ] ] .
:C a owl:Class ; rdfs:label "crate" ; owl:equivalentClass [ a owl:Class ; owl:intersectionOf ( :A
   [ a owl:Restriction ; owl:onProperty :weight ; owl:hasValue "0.140"^^xsd:decimal ] ) ] .
:Container a owl:Class ; rdfs:label "container" .
:holds a owl:ObjectProperty , owl:FunctionalProperty ; rdfs:label "holds" ;
   rdfs:domain :Container ; rdfs:range [ a owl:Class ; owl:unionOf ( :A :B ) ] ; owl:inverseOf :heldBy .
:heldBy a owl:ObjectProperty .
:grownOn a owl:ObjectProperty .
:weight a owl:DatatypeProperty ; rdfs:range [ a rdfs:Datatype ; owl:onDatatype xsd:decimal ;
   owl:withRestrictions ( [ xsd:minInclusive "0"^^xsd:decimal ] ) ] .
:bob a owl:NamedIndividual , :A ; rdfs:label "bob" ; :heldBy :alice ; :weight "0.2"^^xsd:decimal .
:alice a owl:NamedIndividual .
"""


@pytest.fixture
def store(tmp_path):
    return OntologyStore(tmp_path / "ontologies")


def _explored(store, data: bytes, name: str, **options):
    record = store.add(data, filename=name)
    explored = Explorer(store, **options).get(record.id)
    return explored, explored.details(store.ntriples_path(record.id))


@pytest.fixture
def whole(store):
    return _explored(store, TTL, "d.ttl")


def test_annotations_of_every_property_and_language(whole):
    _, details = whole
    a = details.entity(EX + "A")
    assert a["kind"] == "class" and a["label"] == "apple"
    shown = {(n["name"], n["value"], n["lang"]) for n in a["annotations"]}
    assert shown == {
        ("label", "apple", "en"), ("label", "Apfel", "de"), ("comment", "A fruit.", None),
        ("definition", "The fruit of the apple tree.", None), ("definition", "A pome.", None),
        ("exact synonym", "malus fruit", None), ("see also", "http://example.org/elsewhere", None),
        ("deprecated", "true", None),
    }
    assert a["annotations"][0]["value"] == "apple"  # labels first, English before the others


def test_superclasses_and_a_nested_restriction_as_what_it_is(whole):
    explored, details = whole
    b = details.entity(EX + "B")
    assert b["parents"] == [{"id": EX + "Container", "label": "container"}]
    assert [s["manchester"] for s in b["superclasses"]] == ["container", "holds some (grownOn only apple)"]
    graph = orjson.loads(explored.graph_json())
    nested = [n for n in graph["nodes"] if n["kind"] == "expression"]
    filler = b["superclasses"][1]["id"]
    assert filler in {n["id"] for n in nested}
    node = details.entity(filler)
    assert node["kind"] == "expression" and node["manchester"] == "grownOn only apple"
    assert node["owner"] == {"id": EX + "B", "label": "basket"}
    assert [u["axiom"] for u in node["used_in"]] == ["basket SubClassOf holds some (grownOn only apple)"]


def test_used_in_lists_the_axioms_of_other_entities(whole):
    _, details = whole
    a = details.entity(EX + "A")
    assert [u["axiom"] for u in a["used_in"]] == [
        "basket SubClassOf holds some (grownOn only apple)",
        "bob Type apple",
        "crate EquivalentTo apple and (weight value 0.140)",
        "holds Range apple or basket",
    ]
    assert a["used_in_total"] == 4
    assert [u["id"] for u in a["used_in"]] == [EX + "B", EX + "bob", EX + "C", EX + "holds"]
    # direct subclasses are children, not uses
    container = details.entity(EX + "Container")
    assert container["children"] == {"total": 1, "items": [{"id": EX + "B", "label": "basket"}]}
    assert [u["axiom"] for u in container["used_in"]] == ["holds Domain container"]


def test_every_expression_and_value_node_of_the_graph_has_text_and_owner(whole):
    explored, details = whole
    graph = orjson.loads(explored.graph_json())
    nodes = [n for n in graph["nodes"] if n["kind"] in ("expression", "value")]
    answers = {n["id"]: details.entity(n["id"]) for n in nodes}
    texts = {a["manchester"]: a["owner"]["id"] for a in answers.values()}
    assert texts == {"grownOn only apple": EX + "B", "apple and (weight value 0.140)": EX + "C", "0.140": EX + "C"}
    assert {a["kind"] for a in answers.values() if a["manchester"] == "0.140"} == {"value"}
    crate = details.entity(EX + "C")
    conjunction = next(i for i, a in answers.items() if a["manchester"].startswith("apple and"))
    assert crate["equivalent"] == [{"manchester": "apple and (weight value 0.140)", "id": conjunction}]


def test_properties_and_individuals(whole):
    _, details = whole
    holds = details.entity(EX + "holds")
    assert holds["kind"] == "property"
    assert holds["property"] == {"kinds": ["object property"], "domain": ["container"], "range": ["apple or basket"],
                                 "inverse": [{"id": EX + "heldBy", "label": "heldBy"}],
                                 "characteristics": ["Functional"]}
    assert [u["axiom"] for u in holds["used_in"]] == ["basket SubClassOf holds some (grownOn only apple)"]
    assert details.entity("p:" + EX + "holds")["id"] == "p:" + EX + "holds"  # the properties view's id
    weight = details.entity(EX + "weight")
    # "0" alone would read back as an integer, so the decimal keeps its type
    assert weight["property"]["range"] == ['xsd:decimal[>= "0"^^xsd:decimal]']
    bob = details.entity(EX + "bob")
    assert bob["kind"] == "individual" and bob["types"] == [{"id": EX + "A", "label": "apple"}]
    assert {(f["property"]["id"], f["value"], f["id"]) for f in bob["facts"]} == {
        (EX + "heldBy", "alice", EX + "alice"), (EX + "weight", "0.2", None)}
    alice = details.entity(EX + "alice")
    assert [u["axiom"] for u in alice["used_in"]] == ["bob Facts: heldBy alice"]


def test_unknown_ids_raise_not_found(whole):
    _, details = whole
    for bad in (EX + "Nothing", "x:0123456789abcdef", "v:0123456789abcdef"):
        with pytest.raises(OntologyNotFoundError):
            details.entity(bad)


def test_loading_in_small_blocks_gives_the_same_answers(store, whole, monkeypatch):
    _, details = whole
    monkeypatch.setattr(entity, "_CHUNK", 64)  # many blocks, cut inside lines
    _, small = _explored(store, TTL, "again.ttl")
    for iri in (EX + "A", EX + "B", EX + "C", EX + "holds", EX + "bob"):
        assert small.entity(iri) == details.entity(iri)


def test_the_key_of_a_text_is_the_key_its_line_is_filed_under():
    texts = [b"", b"<a>", b"_:b1", b'"0.30"^^<http://www.w3.org/2001/XMLSchema#decimal>', b"<http://example.org/d#A>",
             "\"\u00e9t\u00e9\"@fr".encode(), b"x" * 7, b"y" * 8, b"z" * 9, bytes(range(256))]
    buf = b" ".join(texts) + b"\n"
    starts = np.cumsum([0] + [len(t) + 1 for t in texts[:-1]])
    filed = entity._keys(buf, len(buf), starts, starts + np.array([len(t) for t in texts]))
    assert [entity._key(t) for t in texts] == filed.tolist()
    assert len(set(filed.tolist())) == len(texts)


def test_lines_whose_keys_collide_are_told_apart_by_their_text(store, whole, monkeypatch):
    _, details = whole
    same = {iri: details.entity(iri) for iri in (EX + "A", EX + "B", EX + "C", EX + "holds", EX + "bob")}
    monkeypatch.setattr(entity, "_keys", lambda buf, size, start, end: np.zeros(len(start), dtype=np.uint64))
    monkeypatch.setattr(entity, "_key", lambda text: 0)
    _, colliding = _explored(store, TTL, "colliding.ttl")
    assert len(set(colliding.lines._s_keys.tolist())) == 1  # every line under one key
    for iri, answer in same.items():
        assert colliding.entity(iri) == answer


def test_partial_mode_answers_as_the_whole_graph_does(store, whole):
    explored, details = whole
    part, part_details = _explored(store, TTL, "part.ttl", max_triples=5)
    assert part.partial and part.graph is None
    for iri in (EX + "A", EX + "B", EX + "C", EX + "holds", EX + "bob", EX + "Container"):
        assert part_details.entity(iri) == details.entity(iri)
    around = orjson.loads(part.graph_json(focus=EX + "B", depth=1))
    nested = [n["id"] for n in around["nodes"] if n["kind"] == "expression"]
    assert nested and part_details.entity(nested[0])["manchester"] == "grownOn only apple"
    assert part_details.entity(nested[0])["owner"]["id"] == EX + "B"
    # asked first, before its class and before any part showed it: found among the classes' expressions
    _, fresh = _explored(store, TTL, "fresh.ttl", max_triples=5)
    assert fresh.entity(nested[0])["owner"]["id"] == EX + "B"
    assert fresh._searched > 0 and fresh.owners[nested[0]] == EX + "B"


def test_the_mixing_ontology(store):
    explored, details = _explored(store, DEFAULT_ONTOLOGY.read_bytes(), "mixing.owl")
    whirl = details.entity(MIX + "WhirlstormMotion")
    assert {u["id"] for u in whirl["used_in"]} == {MIX + "WhirlstormThenHorizontal",
                                                   MIX + "WhirlstormThenCircularDivingToInner"}
    whisk = details.entity(MIX + "Whisk")
    assert "default_dimension_x value 0.11" in [s["manchester"] for s in whisk["superclasses"]]
    then = details.entity(MIX + "WhirlstormThenHorizontal")
    assert then["equivalent"][0]["manchester"] == (
        "motion and (hasMotion some ('whirlstorm motion' and (followedBy some 'horizontal elliptical motion') "
        "and (followedBy exactly 1 motion)))")
    graph = orjson.loads(explored.graph_json())
    for node in graph["nodes"]:
        if node["kind"] in ("expression", "value"):
            answer = details.entity(node["id"])
            assert answer["owner"] is not None and answer["manchester"]
            assert "?" not in answer["manchester"]


def test_an_expression_node_asked_first_is_found_by_the_part_that_showed_it(store):
    explored, details = _explored(store, TTL, "shown.ttl", max_triples=5)
    around = orjson.loads(explored.graph_json(focus=EX + "C", depth=1))
    shown = {n["id"]: n["kind"] for n in around["nodes"] if n["kind"] in ("expression", "value")}
    assert shown
    for node_id, kind in shown.items():
        answer = details.entity(node_id)
        assert answer["kind"] == kind and answer["owner"]["id"] == EX + "C"
    assert details._searched == 0  # no class's expressions traced to find them
    assert {details.entity(n)["manchester"] for n in shown} == {"apple and (weight value 0.140)", "0.140"}


def test_an_expression_node_of_a_big_ontology_asked_first_in_a_fresh_explorer(store):
    from mixing_kb.core.ontologies.synthetic import generate

    record = store.add(generate(300, seed=4, expressions_per_class=1.0), filename="big.owl")
    shown = Explorer(store, max_triples=1000).get(record.id)
    part = orjson.loads(shown.graph_json(focus="http://example.org/synthetic#C150", depth=1))
    wanted = [n for n in part["nodes"] if n["kind"] in ("expression", "value")]
    assert wanted
    owners = shown._owners
    # another process: nothing drawn yet, the node is asked before its class
    fresh = Explorer(store, max_triples=1000).get(record.id).details(store.ntriples_path(record.id))
    for node in wanted:
        answer = fresh.entity(node["id"])
        assert answer["kind"] == node["kind"] and answer["owner"]["id"] == owners[node["id"]]
        assert answer["manchester"] == shown.details(store.ntriples_path(record.id)).entity(node["id"])["manchester"]
    with pytest.raises(OntologyNotFoundError):
        fresh.entity("x:0123456789abcdef")
    # in another, the class asked first: its part's nodes are found among its neighbours' expressions alone
    again = Explorer(store, max_triples=1000).get(record.id).details(store.ntriples_path(record.id))
    again.entity("http://example.org/synthetic#C150")
    for node in wanted:
        assert again.entity(node["id"])["owner"]["id"] == owners[node["id"]]
    assert again._searched == 0


def test_the_details_count_in_the_explorers_bytes(store):
    from mixing_kb.core.ontologies.synthetic import generate

    record = store.add(generate(400, seed=6), filename="counted.owl")
    explorer = Explorer(store, max_triples=1000)
    explored = explorer.get(record.id)
    before = explored.nbytes
    assert explorer._cache.weight == before
    details = explored.details(store.ntriples_path(record.id))
    assert explored.nbytes == before + details.lines.nbytes > before
    assert explorer._cache.weight == explored.nbytes  # weighed again, not left at what it held when built
    details.entity("http://example.org/synthetic#C3")
    assert explored.nbytes > before + details.lines.nbytes  # what it traced and labelled counts too
    hierarchy = explored.hierarchy
    assert explored.nbytes >= before + details.lines.nbytes + hierarchy.nbytes
    assert explorer._cache.weight == explored.nbytes
