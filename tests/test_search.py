"""Search over classes, properties and individuals: kinds, exact matches first, partial mode."""

from __future__ import annotations

import pyoxigraph as ox
import pytest

from mixing_kb.core.ontologies.explorer import Explorer
from mixing_kb.core.ontologies.graph import build_graph
from mixing_kb.core.ontologies.search import ClassIndex
from mixing_kb.core.ontologies.store import OntologyStore

EX = "http://example.org/s#"
TTL = b"""@prefix : <http://example.org/s#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
<http://example.org/s> a owl:Ontology .
:Milk a owl:Class ; rdfs:label "milk" .
:MilkShake a owl:Class ; rdfs:label "milk shake" ; rdfs:subClassOf :Milk .
:Buttermilk a owl:Class ; rdfs:label "buttermilk" ; rdfs:subClassOf :Milk .
:SoyMilk a owl:Class ; rdfs:label "soy milk" ; rdfs:subClassOf :Milk .
:hasMilk a owl:ObjectProperty ; rdfs:label "has milk" .
:milkFat a owl:DatatypeProperty .
:source a owl:AnnotationProperty ; rdfs:label "milk source" .
:daisy a owl:NamedIndividual , :Milk ; rdfs:label "Daisy's milk" .
:m1 a :Milk ; rdfs:label "milk" .
"""


@pytest.fixture(params=["whole", "partial"])
def index(request, tmp_path):
    store = OntologyStore(tmp_path / "ontologies")
    record = store.add(TTL, filename="s.ttl")
    explored = Explorer(store, max_triples=10_000 if request.param == "whole" else 5).get(record.id)
    assert explored.partial == (request.param == "partial")
    return explored.index


def test_every_kind_is_found_with_its_kind(index):
    hits = index.search("milk", limit=20)
    kinds = {h["id"]: h["kind"] for h in hits}
    assert kinds[EX + "Milk"] == "class" and kinds[EX + "hasMilk"] == "property"
    assert kinds[EX + "source"] == "property" and kinds[EX + "daisy"] == "individual"
    assert kinds[EX + "milkFat"] == "property"


def test_exact_matches_come_first_then_prefixes_then_words(index):
    hits = index.search("milk", limit=20)
    assert [h["match"] for h in hits[:2]] == ["exact", "exact"]
    assert {h["id"] for h in hits[:2]} == {EX + "Milk", EX + "m1"}
    order = [h["match"] for h in hits]
    ranks = {"exact": 0, "prefix": 1, "word": 2, "fuzzy": 3}
    assert order == sorted(order, key=ranks.__getitem__)
    assert {h["id"] for h in hits if h["match"] == "prefix"} == {EX + "MilkShake", EX + "milkFat", EX + "source"}
    assert {h["id"] for h in hits if h["match"] == "word"} == {EX + "SoyMilk", EX + "daisy", EX + "hasMilk"}
    # the local name and the IRI match exactly too
    assert index.search("hasMilk")[0]["id"] == EX + "hasMilk"
    by_iri = index.search(EX + "SoyMilk")[0]
    assert by_iri["id"] == EX + "SoyMilk" and by_iri["match"] == "exact"


def test_kinds_narrow_the_search(index):
    assert {h["kind"] for h in index.search("milk", kinds=("property",))} == {"property"}
    assert {h["kind"] for h in index.search("milk", kinds=("individual",))} == {"individual"}
    classes = index.search("milk", kinds=("class",))
    assert {h["kind"] for h in classes} == {"class"}
    assert next(h for h in classes if h["id"] == EX + "MilkShake")["parents"] == [{"id": EX + "Milk",
                                                                                  "label": "milk"}]


def test_a_graph_without_extra_views_searches_classes_alone():
    triples = [q.triple for q in ox.parse(TTL, format=ox.RdfFormat.TURTLE)]
    graph = build_graph(triples)
    graph.extra = {}
    assert {h["kind"] for h in ClassIndex(graph).search("milk")} == {"class"}
