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
    other = client.application.test_client()  # another session: its upload of the same file is its own
    again = _graph(other, _upload(other, name))
    assert {n["id"] for n in again["nodes"]} == {n["id"] for n in graph["nodes"]}, "ids are stable across loads"
    assert {e["id"] for e in again["edges"]} == {e["id"] for e in graph["edges"]}


@pytest.mark.parametrize("name", FILES)
def test_search_finds_a_class_by_its_label(client, validate, name):
    oid = _upload(client, name)
    graph = _graph(client, oid)
    cls = next(n for n in graph["nodes"] if n["kind"] == "class" and len(n["label"]) > 3)
    body = client.get(f"/api/ontologies/{oid}/search", query_string={"q": cls["label"], "kinds": "class"}).get_json()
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


# ---- ontologies too big to show whole, and neighbourhoods


@pytest.fixture
def big_client(tmp_path):
    from app import create_app
    from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY

    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "big"),
                      "GRAPH_MAX_TRIPLES": 5000})
    return app, app.test_client()


def _upload_bytes(client, data: bytes, name: str) -> dict:
    response = client.post("/api/ontologies", data={"file": (io.BytesIO(data), name)},
                           content_type="multipart/form-data")
    assert response.status_code == 201, response.get_json()
    return response.get_json()


def test_a_graph_over_the_threshold_answers_with_the_top_of_its_hierarchy(big_client, validate):
    import rdflib
    from rdflib import OWL, RDF, RDFS, URIRef

    from mixing_kb.core.ontologies.synthetic import generate

    _, client = big_client
    data = generate(2000, seed=5)
    rdf = rdflib.Graph()
    rdf.parse(data=data, format="xml")
    classes = {s for s in rdf.subjects(RDF.type, OWL.Class) if isinstance(s, URIRef)}
    roots = {c for c in classes if not any(isinstance(o, URIRef) and o != c for o in rdf.objects(c, RDFS.subClassOf))}
    children = {s for r in roots for s in rdf.subjects(RDFS.subClassOf, r) if s in classes and s != r}
    oid = _upload_bytes(client, data, "big.owl")["id"]
    graph = _graph(client, oid)
    validate(graph, "Graph")
    _check(graph)
    shown = {n["id"] for n in graph["nodes"] if n["kind"] == "class"}
    assert graph["partial"] is True and shown == {str(c) for c in roots | children}  # within 300 nodes
    assert graph["left_out"] == {"classes": len(classes) - len(shown),
                                 "over_limit": len(roots | children) - len(shown)}
    small = client.get(f"/api/ontologies/{oid}/graph?limit=20").get_json()
    assert len(small["nodes"]) == 20 and {n["id"] for n in small["nodes"] if n["kind"] == "class"} <= {
        str(r) for r in roots}


def test_focus_and_depth_through_the_api(big_client, validate):
    from mixing_kb.core.ontologies.synthetic import generate

    _, client = big_client
    oid = _upload_bytes(client, generate(2000, seed=5), "big.owl")["id"]
    assert client.get(f"/api/ontologies/{oid}/graph").get_json()["partial"] is True
    focus = "http://example.org/synthetic#C12"
    parts = []
    for depth in (1, 2, 3):
        response = client.get(f"/api/ontologies/{oid}/graph", query_string={"focus": focus, "depth": depth})
        assert response.status_code == 200
        part = response.get_json()
        validate(part, "Graph")
        _check(part)
        assert part["focus"] == focus and part["depth"] == depth and focus in {n["id"] for n in part["nodes"]}
        parts.append({n["id"] for n in part["nodes"]})
    assert parts[0] < parts[1] <= parts[2]
    # search and the query builder work on it without the whole graph
    hits = client.get(f"/api/ontologies/{oid}/search", query_string={"q": "class 12"}).get_json()["hits"]
    assert hits[0]["id"] == focus
    preds = client.get(f"/api/ontologies/{oid}/query/predicates", query_string={"subject": focus}).get_json()
    validate(preds, "Predicates")
    from mixing_kb.core.ontologies.graph import build_graph
    from mixing_kb.core.ontologies.loading import load_bytes
    from mixing_kb.core.ontologies.query_builder import QueryBuilder

    whole = QueryBuilder(build_graph(load_bytes(generate(2000, seed=5), filename="big.owl").triples))
    assert preds["predicates"] == whole.predicates(focus)  # as the whole graph would answer


def test_a_small_ontology_answers_a_focus_too(client, validate):
    mix = "http://www.ease-crc.org/ont/mixing#"
    whole = _graph(client, "mixing")
    part = client.get("/api/ontologies/mixing/graph", query_string={"focus": mix + "CompoundMotion"}).get_json()
    validate(part, "Graph")
    _check(part)
    assert whole["partial"] is False and part["partial"] is True
    assert mix + "WhirlstormThenHorizontal" in {n["id"] for n in part["nodes"]}  # a subclass
    assert mix + "Motion" in {n["id"] for n in part["nodes"]}  # its superclass


@pytest.mark.parametrize("query, code", [
    ("focus=http://nowhere/x", 400), ("focus=http://www.ease-crc.org/ont/mixing%23Motion&depth=4", 400),
    ("focus=http://www.ease-crc.org/ont/mixing%23Motion&depth=0", 400), ("depth=two", 400), ("limit=0", 400),
    ("limit=100000", 400), ("focus=", 400),
])
def test_bad_focus_depth_and_limit_are_400(client, validate, query, code):
    response = client.get(f"/api/ontologies/mixing/graph?{query}")
    assert response.status_code == code, response.get_json()
    validate(response.get_json(), "Error")


def test_after_delete_no_cache_holds_anything_of_the_upload(big_client):
    from mixing_kb.core.ontologies.synthetic import generate

    app, client = big_client
    small = _upload(client, "food_cutting.owl")
    big = _upload_bytes(client, generate(2000, seed=6), "big.owl")["id"]
    for oid in (small, big):
        assert client.get(f"/api/ontologies/{oid}/graph").status_code == 200
    explorer, store = app.extensions["ontology_explorer"], app.extensions["ontology_store"]
    assert explorer.holds(small) and explorer.holds(big)
    for oid in (small, big):
        assert client.delete(f"/api/ontologies/{oid}").status_code == 204
        assert not explorer.holds(oid)
        assert not any(key.startswith(oid) for key in store._cache.keys())


def test_the_openapi_document_shows_focus_depth_limit_and_the_partial_form(openapi):
    operation = openapi["paths"]["/api/ontologies/{id}/graph"]["get"]
    names = {p["name"] for p in operation["parameters"]}
    assert {"views", "focus", "depth", "limit"} <= names
    graph = openapi["components"]["schemas"]["Graph"]["properties"]
    assert {"partial", "focus", "depth", "left_out"} <= set(graph)
    assert "250,000" in operation["description"]
