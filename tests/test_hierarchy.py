"""The class hierarchy for the tree: top classes, counts, multiple parents, cycles, paging and paths."""

from __future__ import annotations

import pyoxigraph as ox
import pytest

from mixing_kb.core.errors import RequestError
from mixing_kb.core.ontologies.explorer import Explorer
from mixing_kb.core.ontologies.hierarchy import Hierarchy
from mixing_kb.core.ontologies.neighbourhood import TripleIndex
from mixing_kb.core.ontologies.store import OntologyStore

X = "http://x.org/o#"
PREFIXES = f"""@prefix : <{X}> . @prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
"""
# Animal ─┬─ Bird ── Penguin
#         ├─ Mammal ─┬─ Bat ── FruitBat
#         │          └─ Whale
#         └─ Flyer ── Bat (its second parent)
# Plant ── Tree, and Plant ⊑ hasPart some Leaf (a restriction: no parent)
# Rock ⊑ owl:Thing only; Self ⊑ Self only
# a cycle: Alpha ⊑ Beta ⊑ Gamma ⊑ Alpha, with Delta ⊑ Alpha
SMALL = PREFIXES + """
:Animal a owl:Class ; rdfs:label "animal" .
:Bird rdfs:subClassOf :Animal ; rdfs:label "Bird" .
:Penguin rdfs:subClassOf :Bird .
:Mammal rdfs:subClassOf :Animal ; rdfs:label "mammal" .
:Bat rdfs:subClassOf :Mammal, :Flyer ; rdfs:label "bat" .
:FruitBat rdfs:subClassOf :Bat ; rdfs:label "fruit bat" .
:Whale rdfs:subClassOf :Mammal ; rdfs:label "whale" .
:Flyer rdfs:subClassOf :Animal ; rdfs:label "flyer" .
:Plant a owl:Class ; rdfs:label "plant" ;
    rdfs:subClassOf [ a owl:Restriction ; owl:onProperty :hasPart ; owl:someValuesFrom :Leaf ] .
:Tree rdfs:subClassOf :Plant ; rdfs:label "tree" .
:Rock rdfs:subClassOf owl:Thing ; rdfs:label "rock" .
:Alpha rdfs:subClassOf :Beta ; rdfs:label "alpha" .
:Beta rdfs:subClassOf :Gamma ; rdfs:label "beta" .
:Gamma rdfs:subClassOf :Alpha ; rdfs:label "gamma" .
:Delta rdfs:subClassOf :Alpha ; rdfs:label "delta" .
:Self rdfs:subClassOf :Self ; rdfs:label "self" .
"""


def hierarchy(turtle: str) -> Hierarchy:
    index = TripleIndex(q.triple for q in ox.parse(turtle.encode(), format=ox.RdfFormat.TURTLE))
    labels = {t.subject.value: t.object.value for t in ox.parse(turtle.encode(), format=ox.RdfFormat.TURTLE)
              if t.predicate.value.endswith("#label")}
    return Hierarchy(index, labels)


@pytest.fixture(scope="module")
def small() -> Hierarchy:
    return hierarchy(SMALL)


def labels(page: dict) -> list[str]:
    return [item["label"] for item in page["items"]]


def test_the_top_classes_are_those_without_a_named_superclass_sorted_by_folded_label(small):
    top = small.children()
    # Alpha, Beta and Gamma are a cycle no class is above; Leaf is named only in an expression
    assert labels(top) == ["alpha", "animal", "beta", "gamma", "Leaf", "plant", "rock", "self"]
    assert top["parent"] is None and top["offset"] == 0 and top["total"] == 8
    assert small.children("http://www.w3.org/2002/07/owl#Thing")["items"] == top["items"]


def test_each_class_counts_its_children_distinct_descendants_and_parents(small):
    animal = {i["label"]: i for i in small.children(X + "Animal")["items"]}
    assert labels(small.children(X + "Animal")) == ["Bird", "flyer", "mammal"]
    by_label = {item["label"]: item for item in small.children()["items"]}
    # Animal: Bird, Penguin, Mammal, Bat, FruitBat, Whale, Flyer; Bat under Mammal and Flyer counts once
    assert by_label["animal"] == {"id": X + "Animal", "iri": X + "Animal", "label": "animal",
                                       "children": 3, "descendants": 7, "parents": 0}
    assert (animal["mammal"]["children"], animal["mammal"]["descendants"], animal["mammal"]["parents"]) == (2, 3, 1)
    assert (animal["flyer"]["children"], animal["flyer"]["descendants"]) == (1, 2)
    bat = small.children(X + "Mammal")["items"][0]
    assert (bat["label"], bat["children"], bat["descendants"], bat["parents"]) == ("bat", 1, 1, 2)
    # a restriction is no parent and no child
    assert (by_label["plant"]["children"], by_label["plant"]["descendants"], by_label["plant"]["parents"]) == (1, 1, 0)
    assert by_label["rock"]["parents"] == 0 and by_label["rock"]["descendants"] == 0


def test_a_class_with_two_parents_is_under_both(small):
    assert X + "Bat" in [i["id"] for i in small.children(X + "Mammal")["items"]]
    assert [i["id"] for i in small.children(X + "Flyer")["items"]] == [X + "Bat"]


def test_a_cycle_counts_each_class_once_and_ends(small):
    by_label = {item["label"]: item for item in small.children()["items"]}
    # Alpha reaches Gamma, Beta (the cycle) and Delta; itself not
    assert by_label["alpha"]["descendants"] == 3 and by_label["beta"]["descendants"] == 3
    assert by_label["alpha"]["parents"] == 1 and by_label["alpha"]["children"] == 2  # Gamma and Delta
    assert labels(small.children(X + "Alpha")) == ["delta", "gamma"]
    # a class that is its own superclass only: no parent, no child
    assert (by_label["self"]["children"], by_label["self"]["parents"], by_label["self"]["descendants"]) == (0, 0, 0)
    # a path ends at the first top class it meets
    assert [[step["label"] for step in p] for p in small.paths(X + "Delta")["paths"]] == [["alpha", "delta"]]


def test_paths_run_from_a_top_class_down_shortest_first(small):
    paths = small.paths(X + "FruitBat")
    assert paths["iri"] == X + "FruitBat" and paths["truncated"] is False
    # through Mammal and through Flyer, as long as each other: the parents in label order
    assert [[s["id"] for s in p] for p in paths["paths"]] == [
        [X + "Animal", X + "Flyer", X + "Bat", X + "FruitBat"],
        [X + "Animal", X + "Mammal", X + "Bat", X + "FruitBat"],
    ]
    assert paths["paths"][0][0] == {"id": X + "Animal", "label": "animal"}
    assert small.paths(X + "Animal")["paths"] == [[{"id": X + "Animal", "label": "animal"}]]
    assert [len(p) for p in small.paths(X + "Penguin")["paths"]] == [3]


def test_at_most_ten_paths_shortest_first_and_truncated_says_so():
    # a ladder: L0 ⊑ A0, B0; each An and Bn ⊑ An+1 and Bn+1 ... 2^k paths from the top down to L0
    rungs = 6
    lines = [":L0 rdfs:subClassOf :A0, :B0 ."]
    for i in range(rungs):
        lines.append(f":A{i} rdfs:subClassOf :A{i + 1}, :B{i + 1} .")
        lines.append(f":B{i} rdfs:subClassOf :A{i + 1}, :B{i + 1} .")
    lines.append(f":L0 rdfs:subClassOf :Short . :Short rdfs:subClassOf :A{rungs} .")
    h = hierarchy(PREFIXES + "\n".join(lines))
    paths = h.paths(X + "L0")
    assert paths["truncated"] is True and len(paths["paths"]) == 10
    lengths = [len(p) for p in paths["paths"]]
    assert lengths == sorted(lengths)
    assert [s["id"] for s in paths["paths"][0]] == [X + f"A{rungs}", X + "Short", X + "L0"]
    assert all(len(p) == rungs + 2 for p in paths["paths"][1:])  # L0, then one of An, Bn for each n
    # L0's ancestors: A0..A6, B0..B6, Short
    top = {i["id"]: i for i in h.children()["items"]}
    assert set(top) == {X + f"A{rungs}", X + f"B{rungs}"}
    assert top[X + f"A{rungs}"]["descendants"] == 2 * rungs + 2  # A0..A5, B0..B5, Short, L0


def test_children_come_by_page(small):
    page = small.children(offset=2, limit=3)
    assert labels(page) == ["beta", "gamma", "Leaf"] and page["total"] == 8 and page["offset"] == 2
    assert small.children(offset=8)["items"] == [] and small.children(offset=7)["items"][0]["label"] == "self"


def test_unknown_classes_are_request_errors_on_their_field(small):
    with pytest.raises(RequestError) as error:
        small.children(X + "Nothing")
    assert error.value.fields["field"] == "parent"
    with pytest.raises(RequestError) as error:
        small.paths(X + "Nothing")
    assert error.value.fields["field"] == "iri"


def test_a_partial_ontology_has_the_same_tree(tmp_path):
    # enough classes that the explorer, with a small max_triples, keeps no whole graph
    body = [PREFIXES, ":C0 a owl:Class ; rdfs:label \"root\" ."]
    for i in range(1, 400):
        body.append(f":C{i} rdfs:subClassOf :C{(i - 1) // 3} ; rdfs:label \"class {i}\" .")
    body.append(":C399 rdfs:subClassOf :C1 .")  # a second parent, one that already is an ancestor
    store = OntologyStore(tmp_path / "ontologies")
    record = store.add("\n".join(body).encode(), filename="ternary.ttl")
    explored = Explorer(store, max_triples=500).get(record.id)
    assert explored.partial
    tree = explored.hierarchy
    top = tree.children()
    assert labels(top) == ["root"] and top["items"][0]["descendants"] == 399 and top["items"][0]["children"] == 3
    # C1's children C4, C5, C6 and C399; its descendants: the ternary subtree below it, C399 once
    one = tree.children(X + "C1")
    assert [i["id"] for i in one["items"]] == [X + "C399", X + "C4", X + "C5", X + "C6"]  # "class 399" < "class 4"
    # below C1 in a full ternary tree of 400 nodes: 4-12, 13-39, 40-120, 121-363, then 364-399 under C121..C132
    below = {i for i in range(2, 400) if _ancestor(1, i)}
    assert tree.children()["items"][0]["descendants"] == 399
    assert {i["label"]: i["descendants"] for i in tree.children(X + "C0")["items"]}["class 1"] == len(below)
    assert [[s["label"] for s in p] for p in tree.paths(X + "C399")["paths"]] == [
        ["root", "class 1", "class 399"],
        ["root", "class 1", "class 4", "class 14", "class 43", "class 132", "class 399"]]
    assert explored.hierarchy is tree  # built once


def _ancestor(a: int, i: int) -> bool:
    """Whether C_a is above C_i (or is it) in the ternary tree where C_i's parent is C_(i-1)//3."""
    while i > a:
        i = (i - 1) // 3
    return i == a
