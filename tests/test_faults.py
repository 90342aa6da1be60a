"""Faults and data: uploads survive a restart, half-written ones are never read, clients never see each other's data."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from urllib.parse import quote

import pytest

from app import create_app
from conftest import ROOT
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from probes import HANG_S, wait_until

OWL = "http://www.w3.org/2002/07/owl#"
CLASSES = "PREFIX owl: <http://www.w3.org/2002/07/owl#> SELECT ?c WHERE { ?c a owl:Class } ORDER BY ?c"


def ontology(name: str, classes: int = 5) -> bytes:
    """A small Turtle ontology of its own namespace: a chain of classes, one restriction, labels with the name."""
    ns = f"http://x.org/{name}#"
    lines = [
        f"@prefix owl: <{OWL}> .", "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .", f"@prefix : <{ns}> .",
        f"<http://x.org/{name}> a owl:Ontology .", ":p a owl:ObjectProperty .",
    ]
    for i in range(classes):
        lines.append(f':C{i} a owl:Class ; rdfs:label "{name} class {i}"@en .')
        if i:
            lines.append(f":C{i} rdfs:subClassOf :C{i - 1} .")
    lines.append(
        f":C{classes - 1} rdfs:subClassOf [ a owl:Restriction ; owl:onProperty :p ; owl:someValuesFrom :C0 ] ."
    )
    return "\n".join(lines).encode()


def make_app(instance, **config):
    return create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(instance), **config})


def upload(client, data: bytes, name: str = "o.ttl") -> dict:
    response = client.post(
        "/api/ontologies", data={"file": (io.BytesIO(data), name)}, content_type="multipart/form-data"
    )
    assert response.status_code == 201, response.get_json()
    return response.get_json()


def sparql(client, oid: str, query: str = CLASSES):
    return client.post(f"/api/ontologies/{oid}/sparql", json={"query": query})


def listed(client) -> list[str]:
    return [o["id"] for o in client.get("/api/ontologies").get_json()["ontologies"]]


@pytest.fixture
def closing():
    """Apps made by a test, their SPARQL workers stopped at its end."""
    apps = []
    yield apps.append
    for app in apps:
        app.extensions["sparql_runner"].close()


# ---- restarts


def test_an_upload_its_graph_and_its_answers_survive_a_restart(tmp_path, closing):
    first = make_app(tmp_path / "instance")
    closing(first)
    client = first.test_client()
    made = upload(client, ontology("kept", 8), "kept.ttl")
    oid = made["id"]
    before = {
        "record": client.get(f"/api/ontologies/{oid}").get_json(),
        "graph": client.get(f"/api/ontologies/{oid}/graph?views=classes,individuals,properties").get_data(),
        "search": client.get(f"/api/ontologies/{oid}/search?q=kept class 3").get_json(),
        "classes": sparql(client, oid).get_json(),
    }
    assert len(before["classes"]["results"]["bindings"]) == 8
    first.extensions["sparql_runner"].close()

    again = make_app(tmp_path / "instance")  # a new process would find exactly this on disk
    closing(again)
    restarted = again.test_client()
    restarted.set_cookie("session", client.get_cookie("session").value)
    assert listed(restarted) == ["mixing", oid]
    assert restarted.get(f"/api/ontologies/{oid}").get_json() == before["record"] == made
    graph = restarted.get(f"/api/ontologies/{oid}/graph?views=classes,individuals,properties")
    assert graph.get_data() == before["graph"]
    assert restarted.get(f"/api/ontologies/{oid}/search?q=kept class 3").get_json() == before["search"]
    assert sparql(restarted, oid).get_json() == before["classes"]


def test_a_deletion_survives_a_restart(tmp_path, closing):
    client = make_app(tmp_path / "instance").test_client()
    kept, gone = upload(client, ontology("kept"))["id"], upload(client, ontology("gone"))["id"]
    assert client.delete(f"/api/ontologies/{gone}").status_code == 204
    again = make_app(tmp_path / "instance")
    closing(again)
    restarted = again.test_client()
    restarted.set_cookie("session", client.get_cookie("session").value)
    assert listed(restarted) == ["mixing", kept]
    assert restarted.get(f"/api/ontologies/{gone}").status_code == 404
    assert sparql(restarted, gone).status_code == 404


# ---- crashes mid-write


def test_half_written_uploads_are_never_listed_or_read_back(tmp_path, closing):
    """Whatever a crash can leave in the store folder answers 404 and stays out of every list."""
    client = make_app(tmp_path / "instance").test_client()
    good = upload(client, ontology("good"))["id"]
    root = tmp_path / "instance" / "ontologies"
    fakes = {
        "tmp": ".tmp-crashed01",                     # the write folder, before its rename into place
        "no_meta": "A" * 22,                         # a complete folder, but its meta.json missing
        "half_meta": "B" * 22,                       # meta.json cut short
        "no_data": "C" * 22,                         # meta.json, but no data.nt
    }
    for name in fakes.values():
        shutil.copytree(root / good, root / name)
        meta = json.loads((root / good / "meta.json").read_text())
        (root / name / "meta.json").write_text(json.dumps({**meta, "id": name}))
    (root / fakes["no_meta"] / "meta.json").unlink()
    (root / fakes["half_meta"] / "meta.json").write_text(json.dumps({**meta, "id": fakes["half_meta"]})[:40])
    (root / fakes["no_data"] / "data.nt").unlink()
    (root / good / ".tmp-data-1234").write_bytes(b"<http://x.org/half")  # a file write that never finished

    again = make_app(tmp_path / "instance")
    closing(again)
    restarted = again.test_client()
    with restarted.session_transaction() as session:
        session["ontologies"] = [good, *fakes.values()]  # as if this client had made them all
    assert listed(restarted) == ["mixing", good]
    assert [r.id for r in again.extensions["ontology_store"].list()] == ["mixing", good]
    for name in fakes.values():
        triples = [{"subject": "a", "predicate": "b", "object": "c"}]
        for response in (restarted.get(f"/api/ontologies/{name}"), restarted.get(f"/api/ontologies/{name}/graph"),
                         restarted.get(f"/api/ontologies/{name}/search?q=good"), sparql(restarted, name),
                         restarted.post(f"/api/ontologies/{name}/query", json={"triples": triples})):
            assert response.status_code == 404, (name, response.request.path, response.get_json())
            assert response.get_json()["error"]["code"] in ("ontology_not_found", "not_found")
    assert len(sparql(restarted, good).get_json()["results"]["bindings"]) == 5
    assert restarted.get(f"/api/ontologies/{good}/graph").status_code == 200


# ---- many clients at once


def test_clients_uploading_and_querying_at_once_never_see_each_others_data(tmp_path, closing):
    app = make_app(tmp_path / "instance", EXPENSIVE_MAX=0)  # isolation, not the limits (tests/test_api.py has those)
    closing(app)
    names = [f"client{i}" for i in range(6)]
    start = threading.Barrier(len(names))

    def one_client(name: str) -> list[str]:
        client = app.test_client()  # its own cookie jar: its own session
        start.wait()
        oid = upload(client, ontology(name, 4), f"{name}.ttl")["id"]
        problems = []
        for _ in range(3):
            if listed(client) != ["mixing", oid]:
                problems.append(f"{name} lists {listed(client)}")
            labels = {n["label"] for n in client.get(f"/api/ontologies/{oid}/graph").get_json()["nodes"]}
            if {label.split()[0] for label in labels if " class " in label} != {name}:
                problems.append(f"{name}'s graph holds {sorted(labels)}")
            classes = {b["c"]["value"] for b in sparql(client, oid).get_json()["results"]["bindings"]}
            if classes != {f"http://x.org/{name}#C{i}" for i in range(4)}:
                problems.append(f"{name}'s SPARQL gives {sorted(classes)}")
            hits = client.get(f"/api/ontologies/{oid}/search?q=class").get_json()["hits"]
            if {h["label"].split()[0] for h in hits} != {name}:
                problems.append(f"{name}'s search finds {[h['label'] for h in hits]}")
        return problems

    with ThreadPoolExecutor(len(names)) as pool:
        problems = [p for found in pool.map(one_client, names) for p in found]
    assert problems == []
    assert listed(app.test_client()) == ["mixing"]


def test_many_requests_to_one_ontology_at_once_give_identical_answers(tmp_path, closing):
    app = make_app(tmp_path / "instance", EXPENSIVE_MAX=0)  # consistency, not the limits
    closing(app)
    # its graph is built by the first request
    oid = upload(app.test_client(), ontology("shared", 30), "shared.ttl")["id"]
    ns = "http://x.org/shared#"
    triple = {"subject": f"{ns}C3", "predicate": "subClassOf", "object": f"{ns}C2"}
    infer = {"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"}
    requests = [
        ("get", f"/api/ontologies/{oid}/graph", None),
        ("get", f"/api/ontologies/{oid}/graph?views=classes,individuals,properties", None),
        ("get", f"/api/ontologies/{oid}/search?q=shared class 1", None),
        ("get", f"/api/ontologies/{oid}/query/subjects", None),
        ("get", f"/api/ontologies/{oid}/query/predicates?subject={quote(ns, safe='')}C3", None),
        ("get", f"/api/ontologies/{oid}/query/objects?subject={quote(ns, safe='')}C3&predicate=subClassOf", None),
        ("post", f"/api/ontologies/{oid}/query", {"triples": [triple]}),
        ("post", f"/api/ontologies/{oid}/sparql", {"query": CLASSES}),
        ("get", "/api/ontologies/mixing/graph", None),
        ("post", "/api/ontologies/mixing/sparql", {"query": "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"}),
        ("post", "/api/infer", infer),
    ]
    start = threading.Barrier(16)

    def one_thread(_) -> list[tuple[int, bytes]]:
        client = app.test_client()
        start.wait()
        answers = []
        for method, url, body in requests:
            response = client.post(url, json=body) if method == "post" else client.get(url)
            answers.append((response.status_code, response.get_data()))
        return answers

    with ThreadPoolExecutor(16) as pool:
        everyone = list(pool.map(one_thread, range(16)))
    first = everyone[0]
    urls = [r[1] for r in requests]
    assert all(status == 200 for status, _ in first), [
        (url, s) for url, (s, _) in zip(urls, first, strict=True) if s != 200
    ]
    for answers in everyone[1:]:
        for url, (status, body), (_, expected) in zip(urls, answers, first, strict=True):
            assert status == 200 and body == expected, url


# ---- real faults in a child process: killed mid-write, a write that fails


CHILD = """
import io, resource, signal, sys
from app import create_app
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
if len(sys.argv) > 2:  # the largest file this process may write, to make its writes fail part way
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), int(sys.argv[2])))
client = create_app({"TESTING": True, "INSTANCE_PATH": sys.argv[1]}).test_client()
data = DEFAULT_ONTOLOGY.read_bytes()
n = 0
while True:
    n += 1  # each upload a file of its own name: the same file again would be answered from the one kept
    print("posting", flush=True)
    response = client.post("/api/ontologies", data={"file": (io.BytesIO(data), f"mixing-{n}.owl")})
    print(response.status_code, (response.get_json().get("id") or response.get_json()["error"]["code"]), flush=True)
    if len(sys.argv) > 2:
        break
"""


def _child(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", CHILD, *args], cwd=ROOT, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


class Uploader:
    """The child's upload loop, its stdout read line by line as it comes, so that a test can kill it on an event."""

    def __init__(self, instance) -> None:
        self.process = _child(str(instance))
        self.lines: list[list[str]] = []
        self.changed = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            with self.changed:
                self.lines.append(line.split())
                self.changed.notify_all()
        with self.changed:
            self.lines.append(["exited"])
            self.changed.notify_all()

    def finished(self) -> list[str]:
        return [words[1] for words in self.lines if words[0] == "201"]

    def wait_for(self, condition, what: str) -> None:
        with self.changed:
            if not self.changed.wait_for(lambda: condition() or ["exited"] in self.lines, timeout=HANG_S):
                pytest.fail(f"the uploading child never {what} within the {HANG_S:g} s hang guard: {self.lines}")
            assert ["exited"] not in self.lines or condition(), f"the child exited before it {what}: {self.lines}"

    def kill(self) -> list[str]:
        """SIGKILL the child now; the uploads it reported finished."""
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=HANG_S)
        self.reader.join(HANG_S)
        self.process.stdout.close()
        return self.finished()


def test_a_process_killed_mid_upload_leaves_only_whole_uploads(tmp_path, closing):
    instance = tmp_path / "instance"
    root = instance / "ontologies"
    done: list[str] = []
    # each child finishes two uploads; then one is killed as its next upload starts (while it is parsed),
    # the other as soon as that upload's write folder appears in the store (while its files are written)
    for kill_when in ("the next upload started", "a write folder appeared"):
        earlier = set(root.glob(".tmp-*"))  # what an earlier kill left, kept until it is old
        child = Uploader(instance)
        child.wait_for(lambda child=child: len(child.finished()) >= 2, "finished two uploads")
        if kill_when == "the next upload started":
            child.wait_for(lambda child=child: child.lines[-1] == ["posting"], "started its next upload")
        else:
            wait_until(
                lambda earlier=earlier: set(root.glob(".tmp-*")) - earlier, "a new write folder in the store",
                every_s=0.0005,
            )
        finished = child.kill()
        assert len(finished) >= 2, child.lines
        done += finished
    app = make_app(instance)
    closing(app)
    store = app.extensions["ontology_store"]
    records = store.list()[1:]
    assert set(done) <= {r.id for r in records}
    client = app.test_client()
    for record in records:
        assert len(store.triples(record.id)) == record.stats["triples"]
    for record in records[-3:]:  # the newest, written as the kill came
        answer = sparql(client, record.id, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }").get_json()
        assert int(answer["results"]["bindings"][0]["n"]["value"]) == record.stats["triples"]
    leftovers = [p for p in (instance / "ontologies").iterdir() if p.name not in {"mixing", *(r.id for r in records)}]
    assert all(p.name.startswith(".tmp-") for p in leftovers), leftovers


def test_a_write_that_fails_part_way_leaves_nothing_and_the_app_answers(tmp_path, closing):
    instance = tmp_path / "instance"
    make_app(instance).test_client().get("/api/ontologies")  # the key and the bundled cache, written without a limit
    size = DEFAULT_ONTOLOGY.stat().st_size
    out, _ = _child(str(instance), str(size // 2)).communicate(timeout=60)
    status, code = out.splitlines()[-1].split()
    assert status == "507" and code == "storage_unavailable"  # the disk refused the write: said so, and logged
    app = make_app(instance)
    closing(app)
    assert [r.id for r in app.extensions["ontology_store"].list()] == ["mixing"]
    assert sorted(os.listdir(instance / "ontologies")) == ["mixing"]
    assert upload(app.test_client(), ontology("after"))["stats"]["classes"] == 5
