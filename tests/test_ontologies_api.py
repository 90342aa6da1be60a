"""The ontology endpoints: upload, list per client, get, delete, JSON errors, restarts."""

from __future__ import annotations

import io

import pytest

from app import create_app
from conftest import data_path
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY

TURTLE = b"""@prefix owl: <http://www.w3.org/2002/07/owl#> .
<http://x.org/o> a owl:Ontology . <http://x.org/o#A> a owl:Class .
"""
REAL = [
    ("SOMA-HOME.owl", "ofn"),
    ("DUL.owl", "ofn"),
    ("general_import.owl", "ofn"),
    ("foodon_siren.owl", "rdfxml"),
    ("food_cutting.owl", "rdfxml"),
    ("reference/mixing-original.owl", "rdfxml"),
]


def upload(client, data: bytes, filename: str = "ontology.ttl"):
    return client.post(
        "/api/ontologies", data={"file": (io.BytesIO(data), filename)}, content_type="multipart/form-data"
    )


def ids(client) -> list[str]:
    response = client.get("/api/ontologies")
    assert response.status_code == 200
    return [o["id"] for o in response.get_json()["ontologies"]]


def error_of(response, status: int, code: str) -> dict:
    assert response.status_code == status
    assert response.is_json
    error = response.get_json()["error"]
    assert error["code"] == code
    assert isinstance(error["message"], str) and error["message"].endswith(".")
    return error


@pytest.mark.parametrize("name, fmt", REAL)
def test_every_real_ontology_uploads(client, validate, name, fmt):
    path = data_path("ontologies", *name.split("/"))
    response = upload(client, path.read_bytes(), path.name)
    assert response.status_code == 201
    body = response.get_json()
    validate(body, "Ontology")
    assert body["name"] == path.name and body["format"] == fmt
    assert body["stats"]["triples"] > 1000 and body["stats"]["classes"] > 50
    assert response.headers["Location"].endswith(f"/api/ontologies/{body['id']}")
    assert client.get(response.headers["Location"]).get_json() == body


def test_soma_home_shows_its_imports(client):
    body = upload(client, data_path("ontologies", "SOMA-HOME.owl").read_bytes(), "SOMA-HOME.owl").get_json()
    assert body["imports"] == ["http://www.ease-crc.org/ont/SOMA-ALL.owl"]
    assert body["ontology_iri"] == "http://www.ease-crc.org/ont/SOMA-HOME.owl"


def test_the_list_shows_mixing_and_only_this_clients_uploads(app, validate):
    alice, bob = app.test_client(), app.test_client()
    mine = upload(alice, TURTLE, "alice.ttl").get_json()["id"]
    theirs = upload(bob, TURTLE, "bob.ttl").get_json()["id"]
    assert ids(alice) == ["mixing", mine]
    assert ids(bob) == ["mixing", theirs]
    assert ids(app.test_client()) == ["mixing"]
    validate(alice.get("/api/ontologies").get_json(), "OntologyList")
    # the id is the key: anyone who has it may read the record
    assert bob.get(f"/api/ontologies/{mine}").status_code == 200


def test_mixing_is_listed_readable_and_locked(client):
    assert ids(client) == ["mixing"]
    mixing = client.get("/api/ontologies/mixing").get_json()
    assert mixing["format"] == "rdfxml" and mixing["stats"]["classes"] > 50
    error = error_of(client.delete("/api/ontologies/mixing"), 409, "ontology_locked")
    assert "mixing" in error["message"]
    assert client.get("/api/ontologies/mixing").status_code == 200


def test_delete_removes_the_upload(client):
    made = upload(client, TURTLE).get_json()["id"]
    response = client.delete(f"/api/ontologies/{made}")
    assert response.status_code == 204 and response.data == b""
    error_of(client.get(f"/api/ontologies/{made}"), 404, "ontology_not_found")
    error_of(client.delete(f"/api/ontologies/{made}"), 404, "ontology_not_found")
    assert ids(client) == ["mixing"]


def test_only_the_session_that_uploaded_may_delete(app):
    alice, bob = app.test_client(), app.test_client()
    mine = upload(alice, TURTLE, "alice.ttl").get_json()["id"]
    upload(bob, TURTLE, "bob.ttl")  # bob has a session, with uploads of his own
    for other in (bob, app.test_client()):
        error = error_of(other.delete(f"/api/ontologies/{mine}"), 403, "not_owner")
        assert error["id"] == mine and "session" in error["message"]
    assert alice.get(f"/api/ontologies/{mine}").status_code == 200 and ids(alice) == ["mixing", mine]
    assert alice.delete(f"/api/ontologies/{mine}").status_code == 204
    error_of(bob.delete(f"/api/ontologies/{mine}"), 404, "ontology_not_found")  # unknown ids stay 404


@pytest.mark.parametrize("bad", ["nope", "x" * 300, ".tmp-x", "..", "%2E%2E"])
def test_unknown_and_hostile_ids_are_404_json(client, bad):
    error_of(client.get(f"/api/ontologies/{bad}"), 404, "ontology_not_found")
    error_of(client.delete(f"/api/ontologies/{bad}"), 404, "ontology_not_found")


@pytest.mark.parametrize("bad", ["..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd", "../../etc/passwd"])
def test_ids_with_slashes_match_no_route_and_are_404_json(client, bad):
    # the slash splits the path, so no ontology view sees these at all
    error_of(client.get(f"/api/ontologies/{bad}"), 404, "not_found")


def test_a_missing_file_field_is_400(client):
    error = error_of(client.post("/api/ontologies", data={"other": "x"}), 400, "invalid_request")
    assert error["field"] == "file"
    error_of(client.post("/api/ontologies", json={"url": "http://x.org/o.owl"}), 400, "invalid_request")


def _raw_form(client, disposition: bytes, extra: bytes = b""):
    body = (b"--XyZ\r\nContent-Disposition: form-data; " + disposition + b"\r\nContent-Type: text/turtle\r\n\r\n"
            + TURTLE + b"\r\n" + extra + b"--XyZ--\r\n")
    return client.post("/api/ontologies", data=body, content_type="multipart/form-data; boundary=XyZ")


@pytest.mark.parametrize("disposition, shown", [
    (b"name=\"file\"; filename*=UTF-8''%ED%A0%80x.ttl", "\ufffd\ufffd\ufffdx.ttl"),  # a lone surrogate, encoded
    (b"name=\"file\"; filename*=UTF-8''%FF%FE.ttl", "\ufffd\ufffd.ttl"),
    (b"name=\"file\"; filename=\"\x00\x01\xe2\x80\xaeevil.ttl\"", "evil.ttl"),  # NUL, control, RTL override
])
def test_odd_file_names_are_shown_as_text(client, disposition, shown):
    response = _raw_form(client, disposition)
    assert response.status_code == 201
    body = response.get_json()
    assert body["name"] == shown
    assert client.get(f"/api/ontologies/{body['id']}").get_json()["name"] == shown


@pytest.mark.parametrize("disposition, extra", [
    (b'name="file"; filename="\xed\xa0\x80.ttl"', b""),  # a surrogate in UTF-8's form, which is no UTF-8
    (b'name="file"; filename="caf\xe9.ttl"', b""),  # Latin-1
    (b'name="file"; filename="a.ttl"', b'--XyZ\r\nContent-Disposition: form-data; name="\xff"\r\n\r\nx\r\n'),
])
def test_a_form_whose_names_are_not_utf8_is_a_clear_400(client, disposition, extra):
    error = error_of(_raw_form(client, disposition, extra), 400, "invalid_request")
    assert error["field"] == "file" and "UTF-8" in error["message"]
    assert ids(client) == ["mixing"]


def test_an_unsupported_file_is_415(client):
    error = error_of(upload(client, bytes(range(256)) * 4, "image.png"), 415, "unsupported_format")
    assert "binary" in error["message"]
    error_of(upload(client, b"Just some words.\n", "notes.txt"), 415, "unsupported_format")


def test_a_broken_file_is_422_with_format_and_line(client):
    broken = b"@prefix : <http://x.org/> .\n:a :b :c .\n:a :b .\n"
    error = error_of(upload(client, broken, "broken.ttl"), 422, "parse_error")
    assert error["format"] == "turtle" and error["line"] == 3 and "turtle" in error["tried"]


def test_an_empty_file_is_422(client):
    error = error_of(upload(client, b"", "empty.owl"), 422, "parse_error")
    assert "empty" in error["message"]


def test_unsafe_xml_is_422(client):
    data = (b'<?xml version="1.0"?><!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            b'<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"><rdf:Description rdf:about="http://x.org/s">'
            b"<rdf:value>&x;</rdf:value></rdf:Description></rdf:RDF>")
    error = error_of(upload(client, data, "passwd.owl"), 422, "unsafe_input")
    assert error["reason"] == "external_entity" and "root:" not in error["message"]
    assert ids(client) == ["mixing"]


def test_an_upload_over_the_limit_is_413_too_large(tmp_path):
    small = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "i"),
                        "MAX_UPLOAD_BYTES": 1000})
    client = small.test_client()
    just_over = error_of(upload(client, TURTLE + b"#" * 1000), 413, "too_large")
    far_over = error_of(upload(client, b"#" * 200_000), 413, "too_large")
    assert just_over["limit_bytes"] == far_over["limit_bytes"] == 1000
    assert upload(client, TURTLE).status_code == 201


def test_the_file_name_is_display_only(client, app, tmp_path):
    body = upload(client, TURTLE, "../../../escape.ttl").get_json()
    assert body["name"] == "escape.ttl"
    assert not (tmp_path / "escape.ttl").exists()
    assert {p.name for p in (tmp_path / "instance" / "ontologies").iterdir()} - {"mixing"} == {body["id"]}


def test_a_restarted_app_finds_the_upload_by_id(tmp_path):
    config = {"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "instance")}
    first = create_app(config).test_client()
    made = upload(first, TURTLE, "kept.ttl").get_json()
    again = create_app(config).test_client()
    assert again.get(f"/api/ontologies/{made['id']}").get_json() == made
    # the session key survived too, so the same browser still sees its upload in the list
    again.set_cookie("session", first.get_cookie("session").value)
    assert ids(again) == ["mixing", made["id"]]


def test_the_session_key_is_made_once_and_kept_private(tmp_path):
    config = {"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "instance")}
    key = create_app(config).config["SECRET_KEY"]
    path = tmp_path / "instance" / "secret_key"
    assert path.stat().st_mode & 0o777 == 0o600
    assert create_app(config).config["SECRET_KEY"] == key and len(key) >= 32
    assert create_app({**config, "SECRET_KEY": "given"}).config["SECRET_KEY"] == "given"


def test_the_openapi_document_describes_the_ontology_endpoints(openapi):
    paths = openapi["paths"]
    assert set(paths["/api/ontologies"]) == {"get", "post"}
    assert set(paths["/api/ontologies/{id}"]) >= {"get", "delete"}
    post = paths["/api/ontologies"]["post"]
    assert "multipart/form-data" in post["requestBody"]["content"]
    assert {"201", "400", "413", "415", "422"} <= set(post["responses"])
    assert {"403", "404", "409", "507"} <= set(paths["/api/ontologies/{id}"]["delete"]["responses"])
    assert {"403", "507"} <= set(post["responses"])


# ---- the class tree

SHELF = b"""@prefix : <http://example.org/shelf#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
:Utensil a owl:Class ; rdfs:label "utensil" .
:Ladle rdfs:subClassOf :Utensil ; rdfs:label "ladle" .
:SoupLadle rdfs:subClassOf :Ladle ; rdfs:label "soup ladle" .
:Spatula rdfs:subClassOf :Utensil, :Tool ; rdfs:label "spatula" .
:Tool a owl:Class ; rdfs:label "Tool" .
:Soup a owl:Class ; rdfs:label "soup" .
"""
SH = "http://example.org/shelf#"
MIXING = "http://www.ease-crc.org/ont/mixing#"


def test_the_tree_lists_top_classes_then_children_with_counts(client, validate):
    oid = upload(client, SHELF, "shelf.ttl").get_json()["id"]
    top = client.get(f"/api/ontologies/{oid}/tree")
    assert top.status_code == 200
    body = top.get_json()
    validate(body, "Tree")
    assert body["parent"] is None and body["offset"] == 0 and body["total"] == 3
    assert [(i["label"], i["children"], i["descendants"], i["parents"]) for i in body["items"]] == [
        ("soup", 0, 0, 0), ("Tool", 1, 1, 0), ("utensil", 2, 3, 0)]
    assert body["items"][2]["id"] == body["items"][2]["iri"] == SH + "Utensil"
    kids = client.get(f"/api/ontologies/{oid}/tree", query_string={"parent": SH + "Utensil", "limit": 1, "offset": 1})
    body = kids.get_json()
    validate(body, "Tree")
    assert body["parent"] == SH + "Utensil" and body["total"] == 2 and body["offset"] == 1
    assert [(i["label"], i["parents"]) for i in body["items"]] == [("spatula", 2)]


def test_the_paths_to_a_class_run_from_the_top_down(client, validate):
    oid = upload(client, SHELF, "shelf.ttl").get_json()["id"]
    answer = client.get(f"/api/ontologies/{oid}/tree/paths", query_string={"iri": SH + "Spatula"})
    body = answer.get_json()
    validate(body, "TreePaths")
    assert body == {"iri": SH + "Spatula", "truncated": False, "paths": [
        [{"id": SH + "Tool", "label": "Tool"}, {"id": SH + "Spatula", "label": "spatula"}],
        [{"id": SH + "Utensil", "label": "utensil"}, {"id": SH + "Spatula", "label": "spatula"}]]}
    mixing = client.get("/api/ontologies/mixing/tree/paths", query_string={"iri": f"{MIXING}Whisk"}).get_json()
    assert [[s["id"] for s in p] for p in mixing["paths"]] == [
        ["http://www.ease-crc.org/ont/SOMA.owl#DesignedTool", f"{MIXING}KitchenTool", f"{MIXING}Whisk"]]





@pytest.mark.parametrize("path, params, field", [
    ("tree", {"parent": "http://example.org/none"}, "parent"),
    ("tree", {"parent": f"{MIXING}hasIngredient"}, "parent"),  # a property is no class
    ("tree", {"limit": 1001}, "limit"),
    ("tree", {"limit": 0}, "limit"),
    ("tree", {"offset": -1}, "offset"),
    ("tree", {"offset": "first"}, "offset"),
    ("tree/paths", {}, "iri"),
    ("tree/paths", {"iri": "x:00ff"}, "iri"),
])
def test_bad_tree_requests_are_400_json_on_their_field(client, path, params, field):
    error = error_of(client.get(f"/api/ontologies/mixing/{path}", query_string=params), 400, "invalid_request")
    assert error["field"] == field


@pytest.mark.parametrize("path", ["tree", "tree/paths?iri=x"])
def test_the_tree_of_an_unknown_ontology_is_404_json(client, path):
    error_of(client.get(f"/api/ontologies/AAAAAAAAAAAAAAAAAAAAAA/{path}"), 404, "ontology_not_found")


def test_the_openapi_document_describes_the_tree(openapi):
    tree = openapi["paths"]["/api/ontologies/{id}/tree"]["get"]
    assert {p["name"] for p in tree["parameters"]} == {"id", "parent", "offset", "limit"}
    assert {"200", "400", "404"} <= set(tree["responses"])
    paths = openapi["paths"]["/api/ontologies/{id}/tree/paths"]["get"]
    assert [p["name"] for p in paths["parameters"] if p["required"]] == ["id", "iri"]
    limit = next(p for p in tree["parameters"] if p["name"] == "limit")
    assert limit["schema"]["maximum"] == 1000
# ---- entity details and search kinds

ENTITY_TTL = b"""@prefix : <http://example.org/e#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
<http://example.org/e> a owl:Ontology .
:A a owl:Class ; rdfs:label "A" . :B a owl:Class ; rdfs:label "B" .
:p a owl:ObjectProperty . :q a owl:ObjectProperty .
:B rdfs:subClassOf [ a owl:Restriction ; owl:onProperty :p ;
    owl:someValuesFrom [ a owl:Restriction ; owl:onProperty :q ; owl:allValuesFrom :A ] ] .
:bob a owl:NamedIndividual , :A ; rdfs:label "bob" .
"""


def test_entity_answers_a_class_in_manchester_syntax(client, validate):
    oid = upload(client, ENTITY_TTL, "e.ttl").get_json()["id"]
    answer = client.get(f"/api/ontologies/{oid}/entity", query_string={"id": "http://example.org/e#B"})
    assert answer.status_code == 200
    body = answer.get_json()
    validate(body, "Entity")
    assert body["kind"] == "class" and body["label"] == "B"
    assert [s["manchester"] for s in body["superclasses"]] == ["p some (q only A)"]
    a = client.get(f"/api/ontologies/{oid}/entity", query_string={"id": "http://example.org/e#A"}).get_json()
    assert [u["axiom"] for u in a["used_in"]] == ["B SubClassOf p some (q only A)", "bob Type A"]
    # the filler's node in the graph is the nested restriction, written as what it is
    graph = client.get(f"/api/ontologies/{oid}/graph").get_json()
    expressions = [n["id"] for n in graph["nodes"] if n["kind"] == "expression"]
    assert len(expressions) == 1
    node = client.get(f"/api/ontologies/{oid}/entity", query_string={"id": expressions[0]}).get_json()
    validate(node, "Entity")
    assert node["kind"] == "expression" and node["manchester"] == "q only A"
    assert node["owner"] == {"id": "http://example.org/e#B", "label": "B"}
    assert body["superclasses"][0]["id"] == expressions[0]


def test_entity_of_an_unknown_id_is_404_and_a_missing_id_400(client):
    error = error_of(client.get("/api/ontologies/mixing/entity?id=http://example.org/nothing"), 404,
                     "ontology_not_found")
    assert error["id"] == "http://example.org/nothing"
    error_of(client.get("/api/ontologies/mixing/entity?id=x:0000000000000000"), 404, "ontology_not_found")
    assert error_of(client.get("/api/ontologies/mixing/entity"), 400, "invalid_request")["field"] == "id"
    error_of(client.get("/api/ontologies/nope/entity?id=x"), 404, "ontology_not_found")


def test_search_has_kinds_and_refuses_unknown_ones(client, validate):
    body = client.get("/api/ontologies/mixing/search?q=has motion").get_json()
    validate(body, "SearchResults")
    assert body["hits"][0]["kind"] == "property" and body["hits"][0]["match"] == "exact"
    classes = client.get("/api/ontologies/mixing/search?q=has motion&kinds=class").get_json()["hits"]
    assert classes and {h["kind"] for h in classes} == {"class"}
    assert error_of(client.get("/api/ontologies/mixing/search?q=x&kinds=class,colour"), 400,
                    "invalid_request")["field"] == "kinds"


def test_the_openapi_document_describes_entity(openapi):
    entity = openapi["paths"]["/api/ontologies/{id}/entity"]["get"]
    assert {"200", "400", "404"} <= set(entity["responses"])
    assert any(p["name"] == "kinds" for p in openapi["paths"]["/api/ontologies/{id}/search"]["get"]["parameters"])
# ---- the same file twice, one count of classes, a leaf's neighbourhood


def test_the_same_file_uploaded_twice_is_listed_once(client, app):
    first = upload(client, TURTLE, "a.ttl")
    assert first.status_code == 201
    again = upload(client, TURTLE, "a.ttl")
    assert again.status_code == 200 and again.get_json() == first.get_json()
    assert ids(client) == ["mixing", first.get_json()["id"]]
    other = app.test_client()  # another session's upload of the same bytes is its own, as it may delete it
    theirs = upload(other, TURTLE, "a.ttl")
    assert theirs.status_code == 201 and theirs.get_json()["id"] != first.get_json()["id"]
    assert ids(client) == ["mixing", first.get_json()["id"]]


@pytest.mark.parametrize("name", ["foodon_siren.owl", "SOMA-HOME.owl"])
def test_the_list_and_the_graph_give_one_count_of_classes(client, name):
    record = upload(client, data_path("ontologies", name).read_bytes(), name).get_json()
    listed = next(o for o in client.get("/api/ontologies").get_json()["ontologies"] if o["id"] == record["id"])
    graph = client.get(f"/api/ontologies/{record['id']}/graph").get_json()
    classes = sum(1 for n in graph["nodes"] if n["kind"] == "class")
    assert listed["stats"]["classes"] == graph["stats"]["classes"] == classes


def test_the_neighbourhood_of_a_leaf_of_the_bundled_ontology_has_its_parent_above_it(client):
    yogurt, parent = "http://purl.obolibrary.org/obo/FOODON_00001014", "http://www.ease-crc.org/ont/mixing#SemiLiquidIngredient"
    body = client.get("/api/ontologies/mixing/graph", query_string={"focus": yogurt, "depth": 1}).get_json()
    at = {n["id"]: (n["x"], n["y"]) for n in body["nodes"]}
    assert at[yogurt] == (0, 0) and at[parent][1] < 0
    assert any(e["from"] == yogurt and e["to"] == parent and e["label"] == "subClassOf" for e in body["edges"])
    # and up to the root: semi-liquid ingredient, wet ingredient, ingredient
    mix = "http://www.ease-crc.org/ont/mixing#"
    assert {mix + "WetIngredient", mix + "Ingredient"} <= set(at)
