"""The JSON API's contract: shapes of api.md and the OpenAPI document, and clear 4xx errors."""

from __future__ import annotations

import io
import threading

import pytest

from probes import HANG_S, run_restricted, wait_until


def test_openapi_describes_the_endpoints(client):
    doc = client.get("/api/openapi.json").get_json()
    assert doc["openapi"].startswith("3.1")
    assert {"/api/infer", "/api/vocabulary", "/api/openapi.json"} <= set(doc["paths"])
    from jsonschema import Draft202012Validator

    for schema in doc["components"]["schemas"].values():
        Draft202012Validator.check_schema(schema)


def test_vocabulary_matches_its_schema(client, validate):
    body = client.get("/api/vocabulary").get_json()
    validate(body, "Vocabulary")
    types = {i["label"]: i["type"] for i in body["ingredients"]}
    assert types["cow milk"] == "LiquidIngredient"
    assert types["onion"] == "SolidIngredient"
    tasks = {"MixingTask", "StirringTask", "BeatingTask", "WhiskingTask", "FoldingTask"}
    assert {t["name"] for t in body["tasks"]} == tasks
    whisk = next(t for t in body["tools"] if t["name"] == "Whisk")
    assert whisk["dimensions"] == [0.11, 0.08, 0.31]


def test_the_api_md_example(client, validate):
    body = client.post("/api/infer", json={
        "task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot",
        "tool_dimensions": [0.11, 0.08, 0.31], "container_dimensions": [0.31, 0.37, 0.11],
    }).get_json()
    validate(body, "InferResponse")
    assert body["task"]["iri"] == "http://www.ease-crc.org/ont/mixing#StirringTask"
    assert body["tool"]["iri"].endswith("#Whisk")
    assert body["signature"] == ["LiquidIngredient", "PowderIngredient"]
    assert body["motions"][0]["action_radius"] == {"upper": 0.0745, "lower": 0.0}


BAD = [
    ("not json", "invalid_json"),
    ("[1, 2]", "invalid_request"),
    ('"stir"', "invalid_request"),
    ("{}", "invalid_request"),
    ('{"task": "stir"}', "invalid_request"),
    ('{"ingredients": ["milk"]}', "invalid_request"),
    ('{"task": "stir", "ingredients": []}', "invalid_request"),
    ('{"task": "stir", "ingredients": "milk"}', "invalid_request"),
    ('{"task": 5, "ingredients": ["milk"]}', "invalid_request"),
    ('{"task": "", "ingredients": ["milk"]}', "invalid_request"),
    ('{"task": "stir", "ingredients": [null]}', "invalid_request"),
    ('{"task": "stir", "ingredients": [["milk"]]}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "tool": 3}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [1, 2]}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [0.1, -2, 0.3]}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [0.1, true, 0.3]}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "container_dimensions": "big"}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "reasoner": "pellet"}', "invalid_request"),
    ('{"task": "stir", "ingredient": ["milk"]}', "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "extra": 1}', "invalid_request"),
    ('{"task": "' + "x" * 500 + '", "ingredients": ["milk"]}', "invalid_request"),
    ('{"task": "stir", "ingredients": [' + ",".join(['"milk"'] * 51) + "]}", "invalid_request"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [1e400, 1, 1]}', "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [NaN, 1, 1]}', "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [-Infinity, 1, 1]}', "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [' + "1" * 5000 + ", 1, 1]}", "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [1.' + "5" * 5000 + ", 1, 1]}", "invalid_json"),
    ('{"task": "stir", "ingredients": [' + "[" * 5000 + "]" * 5000 + "]}", "invalid_json"),
    ('{"task": "\\ud800", "ingredients": ["milk"]}', "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk", "\\udfff"]}', "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk"], "\\udbff": 1}', "invalid_json"),
    ('{"task": "stir", "ingredients": ["milk"], "tool": "\\ude00\\ud83d"}', "invalid_json"),
    ('"\\ud800"', "invalid_json"),
]


@pytest.mark.parametrize("body, code", BAD, ids=[b[:40] for b, _ in BAD])
def test_bad_requests_get_a_clear_400(client, validate, body, code):
    response = client.post("/api/infer", data=body, content_type="application/json")
    assert response.status_code == 400
    payload = response.get_json()
    validate(payload, "Error")
    assert payload["error"]["code"] == code
    assert payload["error"]["message"].endswith(".") or payload["error"]["message"]


@pytest.mark.parametrize("body, where", [
    ('{"task": "\\ud800", "ingredients": ["milk"]}', "at task"),
    ('{"task": "stir", "ingredients": ["milk", "x\\udc00y"]}', "at ingredients[1]"),
    ('{"task": "stir", "ingredients": ["milk"], "settings": {"\\ud800": 1}}', "in a key of the object at settings"),
    ('{"\\ud800": 1}', "in a key of the body's object"),
])
def test_a_lone_surrogate_is_invalid_json_saying_where(client, body, where):
    response = client.post("/api/infer", data=body, content_type="application/json")
    assert response.status_code == 400
    error = response.get_json()["error"]
    assert error["code"] == "invalid_json"
    assert "surrogate" in error["message"] and where in error["message"]


def test_a_surrogate_pair_is_one_character_and_no_error(client):
    body = '{"task": "stir", "ingredients": ["milk", "\\ud83e\\udd5b"]}'  # 🥛, escaped as JSON does
    response = client.post("/api/infer", data=body, content_type="application/json")
    assert response.status_code == 422
    assert response.get_json()["error"]["input"] == "\N{GLASS OF MILK}"


def test_an_empty_body_is_a_clear_400(client):
    response = client.post("/api/infer", content_type="application/json")
    assert response.status_code == 400
    assert "empty" in response.get_json()["error"]["message"]


def test_a_body_without_json_content_type_is_415(client):
    response = client.post("/api/infer", data='{"task": "stir", "ingredients": ["milk"]}', content_type="text/plain")
    assert response.status_code == 415
    assert response.get_json()["error"]["code"] == "unsupported_media_type"
    charset = client.post("/api/infer", data='{"task": "stir", "ingredients": ["milk"]}',
                          content_type="application/json; charset=utf-8")
    assert charset.status_code == 200


@pytest.mark.parametrize(
    "body, field",
    [
        ({"task": "dance", "ingredients": ["milk"]}, "task"),
        ({"task": "stir", "ingredients": ["milk", "gravel"]}, "ingredient"),
        ({"task": "stir", "ingredients": ["milk"], "tool": "hammer"}, "tool"),
        ({"task": "stir", "ingredients": ["milk"], "container": "bucketful"}, "container"),
    ],
)
def test_unknown_names_get_422_with_suggestions(client, validate, body, field):
    response = client.post("/api/infer", json=body)
    assert response.status_code == 422
    payload = response.get_json()
    validate(payload, "Error")
    assert payload["error"]["code"] == "unknown_name"
    assert payload["error"]["field"] == field
    assert payload["error"]["suggestions"]


def test_no_rule_names_signature_and_supported(client, validate):
    response = client.post("/api/infer", json={"task": "whisk", "ingredients": ["bacon", "milk"]})
    assert response.status_code == 422
    err = response.get_json()["error"]
    validate(response.get_json(), "Error")
    assert err["code"] == "no_rule"
    assert err["signature"] == ["LiquidIngredient", "SolidIngredient"]
    assert ["LiquidIngredient"] in err["supported"]


def test_unknown_api_path_is_json_404(client):
    response = client.get("/api/nothing-here")
    assert response.status_code == 404
    assert response.get_json()["error"]["code"] == "not_found"


def test_wrong_method_is_json_405(client):
    response = client.get("/api/infer")
    assert response.status_code == 405
    assert response.get_json()["error"]["code"] == "method_not_allowed"
    assert "POST" in response.headers["Allow"]


def test_oversized_body_is_json_413(tmp_path):
    from app import create_app

    small = create_app({"TESTING": True, "MAX_CONTENT_LENGTH": 1000})
    response = small.test_client().post("/api/infer", data="{" + " " * 5000 + "}", content_type="application/json")
    assert response.status_code == 413
    assert response.get_json()["error"]["code"] == "request_entity_too_large"


def test_the_page_serves_html_with_its_script_and_vis_network(client):
    response = client.get("/")
    assert response.status_code == 200
    assert b"OWL visualiser" in response.data
    assert b'data-testid="graph"' in response.data
    assert b"/vendor/vis-network/standalone/umd/vis-network.min.js" in response.data


def test_vendor_serves_the_npm_package_and_nothing_else(client):
    response = client.get("/vendor/vis-network/standalone/umd/vis-network.min.js")
    assert response.status_code == 200 and b"vis" in response.data[:2000]
    assert client.get("/vendor/left-pad/index.js").status_code == 404
    assert client.get("/vendor/vis-network/../../app.py").status_code == 404


# ---- a disk that refuses writes: 507 storage_unavailable, nothing half written, nothing lost

STIR = {"task": "stir", "ingredients": ["milk"], "tool": "wooden spoon", "container": "salad bowl"}
TURTLE = b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n<http://x.org/o> a owl:Ontology .\n"
WRITES = """
import io
from app import create_app
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": ARGS["instance"]})
client = app.test_client()
client.set_cookie("session", ARGS["cookie"])
data = ARGS["turtle"].encode() + b"#" * ARGS["padding"] + b"\\n"
answers = {
    "upload": client.post("/api/ontologies", data={"file": (io.BytesIO(data), "o.ttl")}),
    "simulate": client.post("/api/simulations", json=ARGS["stir"]),
    "delete": client.delete("/api/ontologies/" + ARGS["kept"]),
    "read": client.get("/api/ontologies/" + ARGS["kept"]),
}
app.extensions["simulation_jobs"].close()
app.extensions["sparql_runner"].close()
print(json.dumps({k: [r.status_code, r.get_json()] for k, r in answers.items()}))
"""


def _instance_with_an_upload(instance):
    from app import create_app
    from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY

    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(instance)})
    client = app.test_client()
    made = client.post("/api/ontologies", data={"file": (io.BytesIO(TURTLE), "kept.ttl")})
    assert made.status_code == 201
    app.extensions["simulation_jobs"].close()
    app.extensions["sparql_runner"].close()
    return made.get_json()["id"], client.get_cookie("session").value


def _files(folder) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"" for p in sorted(folder.rglob("*"))}


def test_a_read_only_instance_answers_507_and_keeps_everything(tmp_path):
    instance = tmp_path / "instance"
    kept, cookie = _instance_with_an_upload(instance)
    before = _files(instance)
    args = {"instance": str(instance), "cookie": cookie, "kept": kept, "stir": STIR, "turtle": TURTLE.decode(),
            "padding": 0}
    answers = run_restricted(WRITES, args, read_only=str(instance))
    for name in ("upload", "simulate", "delete"):
        status, body = answers[name]
        assert status == 507, (name, body)
        assert body["error"]["code"] == "storage_unavailable" and body["error"]["reason"] == "EROFS"
        assert "cannot write" in body["error"]["message"]
    assert answers["read"][0] == 200 and answers["read"][1]["id"] == kept  # reading goes on
    assert _files(instance) == before  # no job folder, no temporary, the upload whole


def test_a_full_disk_answers_507_to_an_upload_and_leaves_nothing(tmp_path):
    instance = tmp_path / "instance"
    kept, cookie = _instance_with_an_upload(instance)
    before = _files(instance)
    args = {"instance": str(instance), "cookie": cookie, "kept": "no-such-id-0123456789ab", "stir": STIR,
            "turtle": TURTLE.decode(), "padding": 200_000}
    # the kernel refuses to grow any file of the server's process past 64 KB: a real EFBIG, as a full disk does
    answers = run_restricted(WRITES, args, max_file_bytes=64 * 1024)
    status, body = answers["upload"]
    assert status == 507 and body["error"]["code"] == "storage_unavailable" and body["error"]["reason"] == "EFBIG"
    assert answers["delete"][0] == 404
    after = _files(instance)
    simulations = {k for k in after if k.startswith("simulations/")}
    assert {k: v for k, v in after.items() if k not in simulations} == before  # the small job files still fit
    assert simulations and answers["simulate"][0] == 202


# ---- admission: graph builds and uploads never hold up cheap requests


def _call(url: str, method: str = "GET", body: dict | None = None, *, data: bytes | None = None,
          content_type: str = "application/json") -> tuple[int, dict, object]:
    """One request to a live server: status, headers, JSON body (None for an empty one)."""
    import json
    import urllib.error
    import urllib.request

    if body is not None:
        data = json.dumps(body).encode()
    asked = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": content_type})
    try:
        with urllib.request.urlopen(asked, timeout=HANG_S) as response:
            return response.status, dict(response.headers), json.loads(response.read() or b"null")
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), json.loads(exc.read() or b"null")


def _upload(url: str, data: bytes, name: str) -> tuple[int, dict, object]:
    boundary = "----mixing-test-boundary"
    form = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{name}\"\r\n"
            "Content-Type: application/rdf+xml\r\n\r\n").encode() + data + f"\r\n--{boundary}--\r\n".encode()
    return _call(f"{url}/api/ontologies", "POST", data=form, content_type=f"multipart/form-data; boundary={boundary}")


def _gate(obj, name: str) -> tuple[threading.Event, threading.Event]:
    """Hold every call of obj.name at its start until the returned 'go' is set; 'entered' tells one began."""
    entered, go, real = threading.Event(), threading.Event(), getattr(obj, name)

    def gated(*args, **kwargs):
        entered.set()
        go.wait(HANG_S)
        return real(*args, **kwargs)

    setattr(obj, name, gated)
    return entered, go


INFER = {"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"}


def test_uncached_graph_builds_past_their_queue_are_refused_while_cached_ones_answer(tmp_path):
    from app import create_app
    from chromium import serve
    from mixing_kb.core.ontologies.synthetic import generate

    app = create_app({"INSTANCE_PATH": str(tmp_path / "instance"), "GRAPH_RUNNING": 1, "GRAPH_WAITING": 1,
                      "GRAPH_WAIT_S": HANG_S})
    graphs = app.extensions["admission"]["graph"]
    answers: list = []
    with serve(app) as url:
        assert _call(f"{url}/api/ontologies/mixing/graph")[0] == 200  # built and cached before the attack
        ids = []
        for seed in range(3):
            status, _, record = _upload(url, generate(800, seed=seed), f"big-{seed}.owl")
            assert status == 201, record
            ids.append(record["id"])
        entered, go = _gate(app.extensions["ontology_store"], "index")  # a build's first step

        def build(ontology_id: str) -> None:
            answers.append(_call(f"{url}/api/ontologies/{ontology_id}/graph"))

        clients = [threading.Thread(target=build, args=(i,)) for i in ids[:2]]
        try:
            clients[0].start()
            assert entered.wait(HANG_S)
            clients[1].start()
            wait_until(lambda: answers or graphs.queued == 1, "a second build waiting for the first")
            status, headers, refused = _call(f"{url}/api/ontologies/{ids[2]}/graph")
            assert answers == []  # refused at once, while the admitted build is still inside
            assert status == 503 and refused["error"]["code"] == "busy" and refused["error"]["kind"] == "graph"
            assert headers["Retry-After"] == str(refused["error"]["retry_after_s"])
            status, _, cached = _call(f"{url}/api/ontologies/mixing/graph")
            assert status == 200 and cached["nodes"]
            assert _call(f"{url}/api/ontologies/mixing/search?q=whisk")[0] == 200
            assert _call(f"{url}/api/infer", "POST", INFER)[0] == 200
            assert _call(f"{url}/api/ontologies/{ids[2]}")[0] == 200  # its record is cheap
            assert answers == [] and graphs.in_use == 1 and graphs.queued == 1
        finally:
            go.set()
            for client in clients:
                client.join(HANG_S)
    assert sorted(status for status, _, _ in answers) == [200, 200]


def test_uploads_past_their_queue_are_refused_while_reads_answer(tmp_path):
    from app import create_app
    from chromium import serve
    from mixing_kb.core.ontologies.synthetic import generate

    app = create_app({"INSTANCE_PATH": str(tmp_path / "instance"), "UPLOAD_RUNNING": 1, "UPLOAD_WAITING": 0})
    entered, go = _gate(app.extensions["ontology_store"], "add")
    data = generate(200)
    answers: list = []
    with serve(app) as url:
        first = threading.Thread(target=lambda: answers.append(_upload(url, data, "first.owl")))
        try:
            first.start()
            assert entered.wait(HANG_S)
            status, headers, refused = _upload(url, data, "second.owl")
            assert answers == []
            assert status == 503 and refused["error"]["kind"] == "upload" and "Retry-After" in headers
            assert _call(f"{url}/api/ontologies")[0] == 200
            assert _call(f"{url}/api/infer", "POST", INFER)[0] == 200
        finally:
            go.set()
            first.join(HANG_S)
    assert answers[0][0] == 201


def test_expensive_max_zero_turns_admission_off(tmp_path):
    from app import create_app

    app = create_app({"INSTANCE_PATH": str(tmp_path / "instance"), "EXPENSIVE_MAX": 0})
    kinds = app.extensions["admission"]
    assert set(kinds) == {"sparql", "graph", "hermit", "upload"}
    assert all(a.running is None and a.within is None for a in kinds.values())
    on = create_app({"INSTANCE_PATH": str(tmp_path / "other")}).extensions["admission"]
    assert all(a.within is on["sparql"].within and a.within.running == 4 for a in on.values())
