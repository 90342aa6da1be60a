"""The explorer: whole graphs for small ontologies, parts for big ones, caches within their byte budgets."""

from __future__ import annotations

import gc
import weakref

import orjson
import pytest

from conftest import data_path
from mixing_kb.core.ontologies.explorer import Explorer
from mixing_kb.core.ontologies.neighbourhood import PartQueryBuilder
from mixing_kb.core.ontologies.store import OntologyStore
from mixing_kb.core.ontologies.synthetic import generate

SYNTHETIC = "http://example.org/synthetic#"


@pytest.fixture
def store(tmp_path):
    return OntologyStore(tmp_path / "ontologies")


def test_an_ontology_over_the_threshold_is_explored_in_parts(store):
    record = store.add(generate(1500, seed=3), filename="big.owl")
    assert record.stats["triples"] > 5000
    explorer = Explorer(store, max_triples=5000)
    explored = explorer.get(record.id)
    assert explored.partial and explored.graph is None
    assert isinstance(explored.builder, PartQueryBuilder)
    top = orjson.loads(explored.graph_json())
    assert top["partial"] is True and len([n for n in top["nodes"] if n["kind"] == "class"]) <= 299
    assert top["stats"]["classes"] == 1500
    near = orjson.loads(explored.graph_json(focus=SYNTHETIC + "C7", depth=2))
    assert near["focus"] == SYNTHETIC + "C7" and SYNTHETIC + "C7" in {n["id"] for n in near["nodes"]}
    # search and the query builder, without the whole graph
    hits = explored.index.search("class 7")
    assert hits[0]["id"] == SYNTHETIC + "C7"
    subjects = explored.builder.subjects(q="class 7")
    assert subjects[0]["id"] == SYNTHETIC + "C7"
    predicates = explored.builder.predicates(SYNTHETIC + "C7")
    assert predicates and all(p["objects"] >= 1 for p in predicates)


def test_a_small_ontology_is_whole_and_answers_a_focus_too(store):
    path = data_path("ontologies", "food_cutting.owl")
    record = store.add(path.read_bytes(), filename=path.name)
    explored = Explorer(store).get(record.id)
    assert not explored.partial
    whole = orjson.loads(explored.graph_json())
    assert whole["partial"] is False
    focus = "http://www.ease-crc.org/ont/SOMA.owl#Cutting"
    part = orjson.loads(explored.graph_json(focus=focus))
    assert part["partial"] is True and {n["id"] for n in part["nodes"]} < {n["id"] for n in whole["nodes"]}
    groups = {n["id"]: n["group"] for n in whole["nodes"]}
    assert all(n["group"] == groups[n["id"]] for n in part["nodes"]), "the same colours as the whole graph"


def test_the_graph_cache_stays_within_its_byte_budget(store):
    ids = [store.add(generate(300, seed=s), filename=f"s{s}.owl").id for s in range(6)]
    explorer = Explorer(store, max_bytes=8 << 20)
    sizes = []
    for oid in ids:
        explored = explorer.get(oid)
        explored.graph_json()
        sizes.append(explored.nbytes)
        assert explorer._cache.weight <= explorer._cache.maxweight
        assert explorer._json.weight <= explorer._json.maxweight
    assert max(sizes) < explorer._cache.maxweight < sum(sizes), "the budget has to drop some of them"
    assert len(explorer._cache) < len(ids)


def test_forget_drops_everything_of_an_ontology(store):
    keep = store.add(generate(200, seed=1), filename="keep.owl")
    gone = store.add(generate(200, seed=2), filename="gone.owl")
    explorer = Explorer(store)
    for oid in (keep.id, gone.id):
        explorer.get(oid).graph_json()
        explorer.get(oid).graph_json(("classes", "individuals"))
    assert explorer.holds(gone.id)
    store.delete(gone.id)
    explorer.forget(gone.id)
    assert not explorer.holds(gone.id) and explorer.holds(keep.id)
    assert not any(key.startswith(gone.id) for key in store._cache.keys())


def test_what_is_forgotten_or_dropped_is_freed_at_once_without_a_collection(store):
    # the cyclic collector is off: only what refers back to itself would outlive its last reference, and an
    # upload's graph left to the collector is not collected for a long while (it joins the oldest generation)
    ids = [store.add(generate(300, seed=s), filename=f"s{s}.owl").id for s in range(4)]
    explorer = Explorer(store, max_bytes=6 << 20)
    enabled = gc.isenabled()
    gc.disable()
    try:
        kept = []
        for oid in ids:
            explored = explorer.get(oid)
            explored.graph_json()
            assert explored.hierarchy.children()["items"]  # what tells the cache the entry grew
            # what holds the graph (compiled, it takes no weak reference): the entry, its search index, its index
            kept.append((oid, weakref.ref(explored), [weakref.ref(explored.index), weakref.ref(explored.hood)]))
            del explored
        held = {key[0] for key in explorer._cache.keys()}
        dropped = [(ref, parts) for oid, ref, parts in kept if oid not in held]
        assert dropped, "the budget has to drop some of them"
        assert all(ref() is None and all(part() is None for part in parts) for ref, parts in dropped)
        last, ref, parts = kept[-1]
        assert last in held and ref() is not None
        explorer.forget(last)
        assert ref() is None and all(part() is None for part in parts)
    finally:
        if enabled:
            gc.enable()


def test_a_worker_drops_what_another_worker_deleted(tmp_path):
    # two workers: two stores and explorers over one folder, as two gunicorn processes have
    one, two = OntologyStore(tmp_path / "o"), OntologyStore(tmp_path / "o")
    record = one.add(generate(200, seed=2), filename="gone.owl")
    first, second = Explorer(one), Explorer(two)
    for explorer in (first, second):
        explorer.get(record.id).graph_json()
    second.get("mixing")
    one.delete(record.id)
    first.forget(record.id)
    assert second.holds(record.id)
    second.sweep()
    assert not second.holds(record.id) and second.holds("mixing")
