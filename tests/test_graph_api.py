"""The graph, search and query builder through the HTTP API, on every bundled real ontology."""

from __future__ import annotations

import io

import pytest

from conftest import data_path

FILES = [
    "food_cutting.owl", "foodon_siren.owl", "SOMA-HOME.owl", "DUL.owl", "general_import.owl",
    "reference/mixing-original.owl",
]


def _upload(client, name: str) -> str:
    path = data_path("ontologies", *name.split("/"))
    response = client.post(
        "/api/ontologies", data={"file": (io.BytesIO(path.read_bytes()), path.name)}, content_type="multipart/form-data"
    )
    assert response.status_code == 201, response.get_json()
    return response.get_json()["id"]


def _graph(client, oid: str, views: str | None = None) -> dict:
    response = client.get(f"/api/ontologies/{oid}/graph" + (f"?views={views}" if views else ""))
    assert response.status_code == 200, response.get_json()
    return response.get_json()


def _check(graph: dict) -> None:
    ids = {n["id"] for n in graph["nodes"]}
    assert len(ids) == len(graph["nodes"])
    assert not any(i.startswith("_:") for i in ids)
    for e in graph["edges"]:
        assert e["from"] in ids and e["to"] in ids
    assert all("x" in n and "y" in n for n in graph["nodes"]), "positions come from the server"
    assert graph["groups"] and all(n["group"] in graph["groups"] or n["group"] == "other" for n in graph["nodes"])


@pytest.mark.parametrize("name", FILES)
def test_graph_of_every_real_ontology(client, validate, name):
    oid = _upload(client, name)
    graph = _graph(client, oid)
    validate(graph, "Graph")
    _check(graph)
    assert graph["stats"]["classes"] > 10
    again = _graph(client, _upload(client, name))
    assert {n["id"] for n in again["nodes"]} == {n["id"] for n in graph["nodes"]}, "ids are stable across loads"
    assert {e["id"] for e in again["edges"]} == {e["id"] for e in graph["edges"]}


@pytest.mark.parametrize("name", FILES)
def test_search_finds_a_class_by_its_label(client, validate, name):
    oid = _upload(client, name)
    graph = _graph(client, oid)
    cls = next(n for n in graph["nodes"] if n["kind"] == "class" and len(n["label"]) > 3)
    body = client.get(f"/api/ontologies/{oid}/search", query_string={"q": cls["label"]}).get_json()
    validate(body, "SearchResults")
    assert any(h["id"] == cls["id"] for h in body["hits"][:5])
    kinds = {n["id"]: n["kind"] for n in graph["nodes"]}
    assert all(kinds[h["id"]] == "class" for h in body["hits"])


@pytest.mark.parametrize("name", ["mixing", *FILES])
def test_query_builder_views_ask_true_through_the_sparql_endpoint(client, validate, name):
    oid = "mixing" if name == "mixing" else _upload(client, name)
    graph = _graph(client, oid)
    kinds = {n["id"]: n["kind"] for n in graph["nodes"]}
    # Every expression edge from a class, and a slice of the hierarchy: each view's query must be true.
    picked = [
        e for e in graph["edges"]
        if kinds[e["from"]] == "class" and e["kind"] in ("restriction", "equivalentClass", "subClassOf")
        and kinds[e["to"]] != "class"
    ][:25]
    picked += [e for e in graph["edges"] if e["kind"] == "subClassOf" and kinds[e["to"]] == "class"][:10]
    assert picked
    for edge in picked:
        preds = client.get(f"/api/ontologies/{oid}/query/predicates", query_string={"subject": edge["from"]}).get_json()
        validate(preds, "Predicates")
        predicate = edge["label"]
        assert predicate in {p["predicate"] for p in preds["predicates"]}
        objects = client.get(
            f"/api/ontologies/{oid}/query/objects", query_string={"subject": edge["from"], "predicate": predicate}
        ).get_json()
        validate(objects, "Objects")
        assert edge["to"] in {o["id"] for o in objects["objects"]}
        triple = {"subject": edge["from"], "predicate": predicate, "object": edge["to"]}
        views = client.post(f"/api/ontologies/{oid}/query", json={"triples": [triple]}).get_json()
        validate(views, "QueryViews")
        for view in views["views"]:
            answer = client.post(f"/api/ontologies/{oid}/sparql", json={"query": view["sparql"]}).get_json()
            assert answer == {"head": {}, "boolean": True}, view["sparql"]


def test_chained_triples_give_one_hierarchy_view_and_one_per_expression(client):
    mix = "http://www.ease-crc.org/ont/mixing#"
    wh = mix + "WhirlstormThenHorizontal"
    objects = client.get(
        "/api/ontologies/mixing/query/objects", query_string={"subject": wh, "predicate": "equivalentClass"}
    ).get_json()["objects"]
    (expr,) = objects
    inner = client.get(
        "/api/ontologies/mixing/query/objects", query_string={"subject": expr["id"], "predicate": "hasMotion some"}
    ).get_json()["objects"]
    triples = [
        {"subject": wh, "predicate": "subClassOf", "object": mix + "CompoundMotion"},
        {"subject": mix + "CompoundMotion", "predicate": "subClassOf", "object": mix + "Motion"},
        {"subject": wh, "predicate": "equivalentClass", "object": expr["id"]},
        {"subject": expr["id"], "predicate": "hasMotion some", "object": inner[0]["id"]},
    ]
    views = client.post("/api/ontologies/mixing/query", json={"triples": triples}).get_json()["views"]
    assert [v["kind"] for v in views] == ["hierarchy", "expression"]
    assert len(views[0]["edges"]) == 2
    for view in views:
        answer = client.post("/api/ontologies/mixing/sparql", json={"query": view["sparql"]}).get_json()
        assert answer["boolean"] is True


def test_subjects_are_classes_with_edges(client, validate):
    body = client.get("/api/ontologies/mixing/query/subjects", query_string={"q": "whirl"}).get_json()
    validate(body, "Subjects")
    assert {s["label"] for s in body["subjects"]} == {
        "whirlstorm motion", "whirlstorm then horizontal", "whirlstorm then circular diving to inner",
    }


def test_optional_views_add_individuals_and_properties(client):
    plain = _graph(client, "mixing")
    full = _graph(client, "mixing", "individuals,properties")
    assert not any(n["kind"] == "property" for n in plain["nodes"])
    assert any(n["kind"] == "property" and n["label"] == "has ingredient" for n in full["nodes"])


@pytest.mark.parametrize(
    "url, code",
    [
        ("/api/ontologies/mixing/graph?views=everything", 400),
        ("/api/ontologies/nope/graph", 404),
        ("/api/ontologies/..%2F..%2Fetc/graph", 404),
        ("/api/ontologies/mixing/search?q=" + "x" * 300, 400),
        ("/api/ontologies/mixing/search?q=milk&limit=0", 400),
        ("/api/ontologies/mixing/search?q=milk&limit=ten", 400),
        ("/api/ontologies/mixing/query/predicates", 400),
        ("/api/ontologies/mixing/query/predicates?subject=http://nowhere", 400),
        ("/api/ontologies/mixing/query/objects?subject=http://www.ease-crc.org/ont/mixing%23Motion"
         "&predicate=nothing", 400),
    ],
)
def test_bad_graph_requests_are_clear_4xx(client, validate, url, code):
    response = client.get(url)
    assert response.status_code == code
    validate(response.get_json(), "Error")


@pytest.mark.parametrize("body", [{}, {"triples": []}, {"triples": "x"}, {"triples": [{"subject": 1}]}, [1, 2],
                                  {"triples": [{"subject": "a", "predicate": "b", "object": "c"}]}])
def test_bad_query_bodies_are_400(client, validate, body):
    response = client.post("/api/ontologies/mixing/query", json=body)
    assert response.status_code == 400
    validate(response.get_json(), "Error")


def test_deleting_an_ontology_forgets_its_graph(client):
    oid = _upload(client, "food_cutting.owl")
    assert client.get(f"/api/ontologies/{oid}/graph").status_code == 200
    assert client.delete(f"/api/ontologies/{oid}").status_code == 204
    assert client.get(f"/api/ontologies/{oid}/graph").status_code == 404
