"""Hostile and broken input through the HTTP API: a clear 4xx in bounded memory, no local file read, nothing fetched."""

from __future__ import annotations

import gzip
import io
import json
import multiprocessing
import multiprocessing.connection
import os
import random
import re
import resource
import signal
import socket
import socketserver
import sys
import threading
import time
import tracemalloc
import zipfile
from contextlib import contextmanager
from pathlib import Path

import pyhornedowl
import pyoxigraph as ox
import pytest
from werkzeug.test import EnvironBuilder, run_wsgi_app

from app import create_app
from chromium import serve
from conftest import data_path
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY
from mixing_kb.core.ontologies.loading import FORMATS, MAX_NESTING, MAX_TERM_BYTES, MAX_XML_ATTRIBUTES, load_bytes
from probes import HANG_S, cpu_seconds, parser_calls, wait_until
from syntaxes import in_every_syntax

RDF_ROOT = '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:owl="http://www.w3.org/2002/07/owl#">'
SECRET = "TOP-SECRET-6f1c"


# ---- what the tests watch: connections, file opens, access times


class CountingServer:
    """A TCP server on 127.0.0.1 that counts every connection made to it, whatever protocol follows."""

    def __init__(self) -> None:
        self.connections: list[bytes] = []
        seen = self.connections

        class Handler(socketserver.BaseRequestHandler):
            def handle(self):
                self.request.settimeout(1)
                try:
                    seen.append(self.request.recv(200))
                except OSError:
                    seen.append(b"")

        self.server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.port = self.server.server_address[1]
        self.url = f"http://127.0.0.1:{self.port}"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()


class Watch:
    """The files opened and the sockets connected from Python code while active (sys.addaudithook)."""

    active: Watch | None = None

    def __init__(self) -> None:
        self.opened: list[str] = []
        self.network: list[tuple] = []

    @staticmethod
    def hook(event: str, args: tuple) -> None:
        watch = Watch.active
        if watch is None:
            return
        if event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
            watch.opened.append(os.fsdecode(args[0]))
        elif event in ("socket.connect", "socket.getaddrinfo", "urllib.Request"):
            watch.network.append((event, args[1:2]))


sys.addaudithook(Watch.hook)  # an audit hook stays for the process; it does nothing while no Watch is active


@contextmanager
def watching():
    watch = Watch()
    Watch.active = watch
    try:
        yield watch
    finally:
        Watch.active = None


def test_the_watch_sees_file_opens_and_connections_and_the_server_counts_them(tmp_path):
    probe, other = tmp_path / "probe.txt", CountingServer()
    probe.write_text("x")
    try:
        with watching() as watch:
            probe.read_text()
            socket.create_connection(("127.0.0.1", other.port), timeout=2).close()
        wait_until(lambda: other.connections, "the counting server's record of the connection")
    finally:
        other.server.shutdown()
    assert str(probe) in watch.opened and any(event == "socket.connect" for event, _ in watch.network)
    assert len(other.connections) == 1


@pytest.fixture(scope="module")
def server():
    s = CountingServer()
    yield s
    s.server.shutdown()


@pytest.fixture
def secret(tmp_path):
    """A local file that must never be read: its content must not show and its access time must not move."""
    path = tmp_path / "secret.txt"
    path.write_text(f"{SECRET}\nroot:x:0:0:root:/root:/bin/bash\n")
    past = time.time() - 3600
    os.utime(path, (past, time.time()))  # atime before mtime: any read moves it, even under relatime
    probe = tmp_path / "probe.txt"
    probe.write_text("x")
    os.utime(probe, (past, time.time()))
    probe.read_text()
    tracked = os.stat(probe).st_atime > past + 1
    yield path
    if tracked:
        assert os.stat(path).st_atime == pytest.approx(past, abs=1), "the secret file was read"


@pytest.fixture
def hostile(tmp_path):
    """An app with a small upload limit, as a test client."""
    app = create_app({
        "TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "instance"),
        "MAX_UPLOAD_BYTES": 2 * 1024 * 1024,
    })
    yield app.test_client()
    app.extensions["sparql_runner"].close()


def upload(client, data: bytes, name: str = "upload.owl"):
    return client.post("/api/ontologies", data={"file": (io.BytesIO(data), name)}, content_type="multipart/form-data")


def _maxrss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def refused(
    client, data: bytes, name: str, status: int, code: str, *, python_mb: float = 32, rss_mb: float = 256
) -> dict:
    """Upload, assert a 4xx with a clear message in bounded memory, then that the app still answers."""
    rss = _maxrss_mb()
    tracemalloc.start()
    try:
        response = upload(client, data, name)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert response.status_code == status, response.get_json()
    assert peak < python_mb * 2**20 + 4 * len(data), f"{peak / 2**20:.1f} MB in Python"
    assert _maxrss_mb() - rss < rss_mb
    error = response.get_json()["error"]
    assert error["code"] == code and error["message"].endswith(".") and len(error["message"]) > 30
    assert client.get("/api/vocabulary").status_code == 200
    return error


def _assert_untouched(watch: Watch, secret: Path, *texts: str) -> None:
    assert not [p for p in watch.opened if p in (str(secret), "/etc/passwd", "/etc/hosts")], watch.opened
    assert not watch.network, watch.network
    for text in texts:
        assert SECRET not in text and "root:x:0:0" not in text


# ---- entities and DTDs


def rdf_value(value: str, doctype: str = "") -> bytes:
    return (f'<?xml version="1.0"?>{doctype}{RDF_ROOT}<rdf:Description rdf:about="http://x.org/s">'
            f"<rdf:value>{value}</rdf:value></rdf:Description></rdf:RDF>").encode()


def _laughs(levels: int = 10, fan: int = 10) -> str:
    entities = '<!ENTITY l0 "lol">' + "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * fan}">' for i in range(1, levels))
    return f"<!DOCTYPE rdf:RDF [{entities}]>"


BOMBS = {
    "billion laughs": (rdf_value("&l9;", _laughs()), "entity_expansion"),
    "billion laughs in OWL/XML": (
        (f'<?xml version="1.0"?>{_laughs().replace("rdf:RDF", "Ontology")}'
         '<Ontology xmlns="http://www.w3.org/2002/07/owl#" ontologyIRI="http://x.org/o"><Declaration><Class IRI="http://x.org/&l9;"/></Declaration></Ontology>').encode(),
        "entity_expansion",
    ),
    "quadratic blowup": (
        rdf_value("&big;" * 2000, f'<!DOCTYPE rdf:RDF [<!ENTITY big "{"x" * 30000}">]>'), "entity_expansion",
    ),
    "wide fan-out": (rdf_value("&l3;", _laughs(levels=4, fan=400)), "entity_expansion"),
    "deep chain": (rdf_value("&e0;", "<!DOCTYPE rdf:RDF [" + "".join(f'<!ENTITY e{i} "&e{i + 1};">' for i in range(40))
                             + '<!ENTITY e40 "end">]>'), "entity_expansion"),
    "cycle": (rdf_value("&a;", '<!DOCTYPE rdf:RDF [<!ENTITY a "1&b;"><!ENTITY b "2&a;">]>'), "entity_expansion"),
    "parameter entities": (
        rdf_value("x", '<!DOCTYPE rdf:RDF [<!ENTITY % p "<!ENTITY q \'&#37;p;\'>"> %p;]>'), "parameter_entity",
    ),
}


@pytest.mark.parametrize("kind", list(BOMBS))
def test_entity_bombs_are_refused_before_parsing_in_bounded_memory(hostile, kind):
    data, reason = BOMBS[kind]
    assert len(data) < 100_000
    with parser_calls() as parsers:
        error = refused(hostile, data, "bomb.owl", 422, "unsafe_input", python_mb=4)
    assert parsers == [], "the bomb reached a parser"
    assert error["reason"] == reason and "entit" in error["message"]
    assert hostile.get("/api/ontologies").get_json()["ontologies"][1:] == []


def _external(target: str) -> dict[str, bytes]:
    return {
        "SYSTEM entity": rdf_value("&x;", f'<!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "{target}">]>'),
        "PUBLIC entity": rdf_value("&x;", f'<!DOCTYPE rdf:RDF [<!ENTITY x PUBLIC "-//X//EN" "{target}">]>'),
        "unparsed entity": rdf_value("x", f'<!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "{target}" NDATA png>]>'),
        "parameter entity": rdf_value("x", f'<!DOCTYPE rdf:RDF [<!ENTITY % x SYSTEM "{target}"> %x;]>'),
        "SYSTEM DTD": rdf_value("x", f'<!DOCTYPE rdf:RDF SYSTEM "{target}">'),
        "PUBLIC DTD": rdf_value("x", f'<!DOCTYPE rdf:RDF PUBLIC "-//X//DTD//EN" "{target}">'),
        "OWL/XML DTD": (f'<?xml version="1.0"?><!DOCTYPE Ontology SYSTEM "{target}"><Ontology '
                        'xmlns="http://www.w3.org/2002/07/owl#" ontologyIRI="http://x.org/o"/>').encode(),
        "OWL/XML entity": (f'<?xml version="1.0"?><!DOCTYPE Ontology [<!ENTITY x SYSTEM "{target}">]><Ontology '
                           'xmlns="http://www.w3.org/2002/07/owl#" ontologyIRI="http://x.org/&x;"/>').encode(),
    }


def test_external_entities_and_dtds_are_refused_and_neither_read_nor_fetched(hostile, server, secret):
    targets = ["file:///etc/passwd", secret.as_uri(), str(secret), f"{server.url}/dtd", f"http://localhost:{server.port}/x",
               "http://169.254.169.254/latest/meta-data/", "http://10.0.0.1/x.dtd"]
    seen = []
    with watching() as watch:
        for target in targets:
            for kind, data in _external(target).items():
                error = refused(hostile, data, "external.owl", 422, "unsafe_input")
                assert error["reason"] in ("external_entity", "external_dtd", "parameter_entity"), (kind, error)
                seen.append(str(error))
    _assert_untouched(watch, secret, *seen)
    assert server.connections == []


# ---- imports and other references: listed, never fetched


def _imports(target: str) -> dict[str, bytes]:
    owl = "http://www.w3.org/2002/07/owl#"
    turtle = (
        f"@prefix owl: <{owl}> .\n<http://x.org/o> a owl:Ontology ; owl:imports <{target}> .\n"
        "<http://x.org/o#A> a owl:Class .\n"
    )
    triples = load_bytes(turtle.encode()).triples
    return {
        "rdfxml": ox.serialize(triples, format=ox.RdfFormat.RDF_XML),
        "turtle": turtle.encode(),
        "ntriples": ox.serialize(triples, format=ox.RdfFormat.N_TRIPLES),
        "n3": ox.serialize(triples, format=ox.RdfFormat.N3, prefixes={"owl": owl}),
        "jsonld": ox.serialize(triples, format=ox.RdfFormat.JSON_LD),
        "trig": (f"@prefix owl: <{owl}> .\n"
                 f"<http://x.org/g> {{ <http://x.org/o> a owl:Ontology ; owl:imports <{target}> . }}\n").encode(),
        "owlxml": (f'<?xml version="1.0"?><Ontology xmlns="{owl}" ontologyIRI="http://x.org/o"><Import>{target}</Import>'
                   '<Declaration><Class IRI="http://x.org/o#A"/></Declaration></Ontology>').encode(),
        "ofn": f"Prefix(:=<http://x.org/o#>)\nOntology(<http://x.org/o>\nImport(<{target}>)\nDeclaration(Class(:A))\n)\n".encode(),
        "omn": f"Prefix: : <http://x.org/o#>\nOntology: <http://x.org/o>\nImport: <{target}>\nClass: :A\n".encode(),
        "obo": f"format-version: 1.2\nontology: food\nimport: {target}\n\n[Term]\nid: FOOD:1\nname: food\n".encode(),
    }


def test_imports_of_local_and_private_addresses_are_listed_and_never_fetched(hostile, server, secret):
    targets = [secret.as_uri(), "file:///etc/passwd", f"{server.url}/imported.owl", f"http://localhost:{server.port}/o.owl",
               f"http://[::1]:{server.port}/o.owl", "http://10.0.0.1/o.owl", "http://192.168.1.1/o.owl",
               "http://169.254.169.254/latest/meta-data/"]
    bodies = []
    with watching() as watch:
        for target in targets:
            for fmt, data in _imports(target).items():
                if fmt == "obo" and not target.startswith("http"):
                    continue  # OBO reads "file:///…" as a prefixed name, not an IRI
                if fmt in ("owlxml", "ofn", "omn", "obo") and "[" in target:
                    # py-horned-owl's IRI grammar has no IPv6 literals: refused, and still nothing fetched
                    refused(hostile, data, f"imports.{fmt}", 422, "parse_error")
                    continue
                response = upload(hostile, data, f"imports.{fmt}")
                assert response.status_code == 201, (fmt, response.get_json())
                made = response.get_json()
                assert made["format"] == fmt and made["imports"] == [target]
                oid = made["id"]
                # nothing that reads the ontology afterwards follows the import either
                for url in (
                    f"/api/ontologies/{oid}/graph?views=classes,individuals,properties",
                    f"/api/ontologies/{oid}/search?q=A",
                    f"/api/ontologies/{oid}/query/subjects",
                ):
                    answer = hostile.get(url)
                    assert answer.status_code == 200
                    bodies.append(answer.get_data(as_text=True))
                sparql = hostile.post(f"/api/ontologies/{oid}/sparql", json={"query": "SELECT * WHERE { ?s ?p ?o }"})
                assert sparql.status_code == 200
                bodies += [response.get_data(as_text=True), sparql.get_data(as_text=True)]
    _assert_untouched(watch, secret, *bodies)
    assert server.connections == []


def test_remote_contexts_stylesheets_and_bases_are_never_fetched(hostile, server, secret):
    refused_cases = [
        f'{{"@context": "{server.url}/context.jsonld", "@id": "http://x.org/s", "p": 1}}',
        f'{{"@context": ["{secret.as_uri()}", {{"p": "http://x.org/p"}}], "@id": "http://x.org/s", "p": 1}}',
        f'{{"@context": {{"@import": "{server.url}/imported.jsonld"}}, "@id": "http://x.org/s", "http://x.org/p": 1}}',
    ]
    accepted = [
        (f'<?xml version="1.0"?><?xml-stylesheet type="text/xsl" href="{server.url}/x.xsl"?>{RDF_ROOT}'
         + f'<rdf:Description rdf:about="{server.url}/s"><rdf:value>1</rdf:value></rdf:Description></rdf:RDF>',
         "rdfxml"),
        (RDF_ROOT[:-1] + f' xml:base="{secret.as_uri()}"><rdf:Description rdf:about="#s">'
         '<rdf:value>1</rdf:value></rdf:Description></rdf:RDF>', "rdfxml"),
        (f'@base <{server.url}/> .\n<s> <p> <{secret.as_uri()}> .\n', "turtle"),
    ]
    seen = []
    with watching() as watch:
        for text in refused_cases:
            error = refused(hostile, text.encode(), "context.jsonld", 422, "unsafe_input")
            assert error["reason"] == "remote_context"
            seen.append(str(error))
        for text, fmt in accepted:
            response = upload(hostile, text.encode(), "references.owl")
            assert response.status_code == 201 and response.get_json()["format"] == fmt
            seen.append(hostile.get(f"/api/ontologies/{response.get_json()['id']}/graph").get_data(as_text=True))
    _assert_untouched(watch, secret, *seen)
    assert server.connections == []


# ---- nesting


def _nested(depth: int) -> dict[str, bytes]:
    """A restriction whose filler is a restriction, depth times, in syntaxes with brackets and without."""
    owl, rdfs = "http://www.w3.org/2002/07/owl#", "http://www.w3.org/2000/01/rdf-schema#"
    flat = [f"<http://x.org/A> <{rdfs}subClassOf> _:b0 .", f"<http://x.org/A> a <{owl}Class> ."]
    for i in range(depth):
        flat += [f"_:b{i} a <{owl}Restriction> .", f"_:b{i} <{owl}onProperty> <http://x.org/p> .",
                 f"_:b{i} <{owl}someValuesFrom> {f'_:b{i + 1}' if i < depth - 1 else '<http://x.org/A>'} ."]
    return {
        "ntriples": "\n".join(flat).encode(),
        "turtle": (f"@prefix owl: <{owl}> .\n<http://x.org/A> a owl:Class ; <{rdfs}subClassOf> "
                   + "[ a owl:Restriction ; owl:onProperty <http://x.org/p> ; owl:someValuesFrom " * depth
                   + "<http://x.org/A>" + " ]" * depth + " .\n").encode(),
        "ofn": ("Prefix(:=<http://x.org/>)\nOntology(<http://x.org/o>\nSubClassOf(:A "
                + "ObjectSomeValuesFrom(:p " * depth + ":A" + ")" * depth + ")\n)\n").encode(),
        "jsonld": ('{"@id": "http://x.org/A", "http://x.org/p": '
                   + '{"http://x.org/p": ' * depth + "1" + "}" * depth + "}").encode(),
    }


@pytest.mark.parametrize("fmt", ["ntriples", "turtle", "ofn", "jsonld"])
def test_nesting_past_the_limit_is_refused_in_every_syntax_and_within_it_is_served(hostile, fmt):
    error = refused(hostile, _nested(5000)[fmt], f"deep.{EXTENSION[fmt]}", 422, "unsafe_input")
    assert error["reason"] == "nesting" and error["limit_depth"] == MAX_NESTING
    response = upload(hostile, _nested(MAX_NESTING // 2 - 2)[fmt], f"deep.{EXTENSION[fmt]}")
    assert response.status_code == 201, response.get_json()
    oid = response.get_json()["id"]
    for url in (
        f"/api/ontologies/{oid}/graph", f"/api/ontologies/{oid}/search?q=A", f"/api/ontologies/{oid}/query/subjects"
    ):
        assert hostile.get(url).status_code == 200, url


# ---- shapes that once took minutes, terms that could not be read back

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
MiB = 1024 * 1024
SLOW_OR_UNREADABLE = {
    "60000 attributes on one element": (
        (f'<rdf:RDF xmlns:rdf="{RDF}" xmlns:ex="http://x.org/">\n<rdf:Description rdf:about="http://x.org/s" '
         + " ".join(f'ex:a{i}="v"' for i in range(60_000)) + "/>\n</rdf:RDF>").encode(),
        "slow.rdf", 422, "unsafe_input", "attributes",
    ),
    "a literal of 3.5 M control characters": (
        b'@prefix ex: <http://x.org/> .\nex:s ex:p "' + b"\x01" * 3_500_000 + b'" .\n',
        "control.ttl", 413, "too_large", "term_too_long",
    ),
    "a 17 MB RDF/XML literal": (
        f'<rdf:RDF xmlns:rdf="{RDF}" xmlns:ex="http://x.org/"><rdf:Description rdf:about="http://x.org/s"><ex:p>'.encode()
        + b"a" * 17_000_000 + b"</ex:p></rdf:Description></rdf:RDF>",
        "long.rdf", 413, "too_large", "term_too_long",
    ),
    "a 17 MiB Turtle literal": (
        b'@prefix ex: <http://x.org/> .\nex:s ex:p "' + b"a" * (17 * MiB) + b'" .\n',
        "long.ttl", 413, "too_large", "token_too_long",
    ),
    "a 17 MiB N-Triples IRI": (
        b"<http://x.org/s> <http://x.org/p> <http://x.org/" + b"a" * (17 * MiB) + b"> .\n",
        "long.nt", 413, "too_large", "token_too_long",
    ),
    "a 17 MiB JSON-LD string": (
        b'{"@id": "http://x.org/s", "http://x.org/p": "' + b"a" * (17 * MiB) + b'"}',
        "long.jsonld", 413, "too_large", "token_too_long",
    ),
}


@pytest.mark.parametrize("kind", list(SLOW_OR_UNREADABLE))
def test_files_once_slow_or_unreadable_are_a_clear_4xx_and_leave_nothing(client, kind):
    data, name, status, code, reason = SLOW_OR_UNREADABLE[kind]
    response = upload(client, data, name)
    assert response.status_code == status, response.get_json()
    error = response.get_json()["error"]
    assert error["code"] == code and error["reason"] == reason and error["message"].endswith(".")
    if reason == "attributes":
        assert error["limit"] == MAX_XML_ATTRIBUTES and error["line"] == 2
    if reason == "term_too_long":
        assert error["term"] == "object" and error["term_bytes"] > error["limit_bytes"] == MAX_TERM_BYTES
    assert [o["id"] for o in client.get("/api/ontologies").get_json()["ontologies"]] == ["mixing"]


def test_an_upload_just_within_the_term_limit_is_served_by_sparql_graph_and_search(app, client):
    # the stored line: <http://x.org/C> <http://www.w3.org/2000/01/rdf-schema#comment> "\u0001aaa…" .
    line = '<http://x.org/C> <http://www.w3.org/2000/01/rdf-schema#comment> "\\u0001" .'
    length = MAX_TERM_BYTES - len(line)
    data = (b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
            b"@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n"
            b'<http://x.org/C> a owl:Class ; rdfs:label "Cake" ; rdfs:comment "\x01' + b"a" * length + b'" .\n')
    response = upload(client, data, "edge.ttl")
    assert response.status_code == 201, response.get_json()
    oid = response.get_json()["id"]
    try:
        query = "SELECT (STRLEN(?c) AS ?n) WHERE { ?s <http://www.w3.org/2000/01/rdf-schema#comment> ?c }"
        sparql = client.post(f"/api/ontologies/{oid}/sparql", json={"query": query})
        assert sparql.status_code == 200, sparql.get_json()
        assert [b["n"]["value"] for b in sparql.get_json()["results"]["bindings"]] == [str(length + 1)]
        graph = client.get(f"/api/ontologies/{oid}/graph")
        assert graph.status_code == 200 and "http://x.org/C" in graph.get_data(as_text=True)
        search = client.get(f"/api/ontologies/{oid}/search?q=Cake")
        assert search.status_code == 200 and "http://x.org/C" in search.get_data(as_text=True)
    finally:
        app.extensions["sparql_runner"].close()


# ---- broken and odd files


def _garbage() -> dict[str, bytes]:
    rng = random.Random(6)
    turtle = b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n<http://x.org/A> a owl:Class .\n"
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("ontology.ttl", turtle)
    return {
        "random bytes": rng.randbytes(64 * 1024),
        "random high bytes": bytes(rng.randrange(128, 256) for _ in range(4096)),
        "zeros": bytes(100_000),
        "PNG": b"\x89PNG\r\n\x1a\n" + rng.randbytes(2000),
        "ELF": b"\x7fELF\x02\x01\x01" + bytes(9) + rng.randbytes(2000),
        "gzip": gzip.compress(turtle),
        "ZIP": archive.getvalue(),
        "PDF": b"%PDF-1.7\n" + rng.randbytes(2000),
        "UTF-16": turtle.decode().encode("utf-16"),
        "Latin-1": "@prefix : <http://x.org/> . :a :b \"caf\xe9\" .".encode("latin-1"),
    }


@pytest.mark.parametrize("kind", list(_garbage()))
@pytest.mark.parametrize("name", ["garbage.owl", "garbage.ttl", "garbage.bin"])
def test_binary_garbage_is_415_under_any_name(hostile, kind, name):
    error = refused(hostile, _garbage()[kind], name, 415, "unsupported_format")
    assert re.search(r"binary|compressed|ZIP|PDF|UTF", error["message"]), error["message"]


@pytest.fixture(scope="module")
def every_syntax():
    """A real ontology in every syntax: mixing through pyoxigraph and py-horned-owl, FoodOn's import file as OBO."""
    data = DEFAULT_ONTOLOGY.read_bytes()
    out = in_every_syntax(data, load_bytes(data, filename="mixing.owl").triples)
    general = pyhornedowl.open_ontology_from_string(data_path("ontologies", "general_import.owl").read_text(), "ofn")
    # py-horned-owl writes an idspace line with an empty prefix that its own OBO reader refuses
    out["obo"] = re.sub(r"^idspace:  .*\n", "", general.save_to_string("obo"), flags=re.M).encode()
    assert set(out) == set(FORMATS)
    return out


EXTENSION = {"rdfxml": "rdf", "turtle": "ttl", "ntriples": "nt", "n3": "n3", "jsonld": "jsonld", "trig": "trig",
             "owlxml": "owx", "ofn": "ofn", "omn": "omn", "obo": "obo"}


def test_every_syntax_of_a_real_ontology_uploads_whole(hostile, every_syntax, validate):
    for fmt, data in every_syntax.items():
        response = upload(hostile, data, f"whole.{EXTENSION[fmt]}")
        assert response.status_code == 201, (fmt, response.get_json())
        validate(response.get_json(), "Ontology")
        assert response.get_json()["format"] == fmt and response.get_json()["stats"]["classes"] > 50


@pytest.mark.parametrize("fmt", list(EXTENSION))
def test_a_truncated_file_of_every_syntax_is_422_wherever_it_is_cut(hostile, every_syntax, fmt):
    data = every_syntax[fmt]
    # cut inside a token, so that no cut leaves a shorter but complete document
    marker, into = (b"\nid: ", 5) if fmt == "obo" else (b"http://", 9)
    for fraction in (0.05, 0.3, 0.5, 0.7, 0.95):
        cut = data.index(marker, int(len(data) * fraction)) + into
        error = refused(hostile, data[:cut], f"cut.{EXTENSION[fmt]}", 422, "parse_error")
        assert error["format"] == fmt and fmt in error["tried"] and FORMATS[fmt] in error["message"], error
    assert hostile.get("/api/ontologies").get_json()["ontologies"][1:] == []


@pytest.mark.parametrize("fmt, name", [
    ("turtle", "ontology.owl"), ("rdfxml", "ontology.ttl"), ("ofn", "ontology.jsonld"), ("jsonld", "ontology.obo"),
    ("obo", "ontology.owl"), ("omn", "ontology.png"), ("ntriples", "ontology.exe"), ("owlxml", "ontology"),
])
def test_content_wins_over_a_wrong_extension(hostile, every_syntax, fmt, name):
    response = upload(hostile, every_syntax[fmt], name)
    assert response.status_code == 201, response.get_json()
    assert response.get_json()["format"] == fmt and response.get_json()["name"] == name


@pytest.mark.parametrize("data, name, status, code", [
    (b"Dear reader, this is a letter and not an ontology.\n", "letter.txt", 415, "unsupported_format"),
    # .owl: read as RDF/XML
    (b"Dear reader, this is a letter and not an ontology.\n", "letter.owl", 422, "parse_error"),
    (b"<!DOCTYPE html><html><body>Not found</body></html>", "ontology.ttl", 415, "unsupported_format"),
    (b'{"title": "not linked data", "items": [1, 2, 3]}', "ontology.jsonld", 422, "parse_error"),
    (b"<?xml version='1.0'?><note><to>you</to></note>", "ontology.rdf", 415, "unsupported_format"),
    (b"@prefix : <http://x.org/> .\n# nothing here\n", "ontology.ttl", 422, "parse_error"),
])
def test_what_is_no_ontology_under_an_ontology_name_is_a_clear_4xx(hostile, data, name, status, code):
    refused(hostile, data, name, status, code)


# ---- sizes and the multipart envelope


class Endless(io.RawIOBase):
    """A request body that never ends: a multipart head, then '#' for ever; counts what the server read."""

    def __init__(self) -> None:
        self.head = b'--B\r\nContent-Disposition: form-data; name="file"; filename="huge.ttl"\r\n\r\n'
        self.read = 0

    def readable(self) -> bool:
        return True

    def tell(self) -> int:  # the test client asks for the length this way; the environ below gives it instead
        return 0

    def seek(self, *args) -> int:
        return 0

    def readinto(self, buffer) -> int:
        size = len(buffer)
        chunk = self.head[self.read:self.read + size]
        buffer[:size] = chunk + b"#" * (size - len(chunk))
        self.read += size
        return size


@pytest.fixture
def tiny(tmp_path):
    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "tiny"),
                      "MAX_UPLOAD_BYTES": 64 * 1024})
    return app


@pytest.mark.parametrize("length", ["50000000", "99999999999999", None])
def test_an_absurd_body_is_413_before_it_is_read(tiny, length):
    body = Endless()
    environ = EnvironBuilder(method="POST", path="/api/ontologies", input_stream=body,
                             content_type="multipart/form-data; boundary=B").get_environ()
    if length:
        environ["CONTENT_LENGTH"] = length
    else:  # a chunked body: no length, the server reads until the stream ends
        del environ["CONTENT_LENGTH"]
        environ["wsgi.input_terminated"] = True
    # straight to the WSGI app: the test client would measure the stream and set a length of its own
    body_iter, status, headers = run_wsgi_app(tiny, environ, buffered=True)
    assert status.startswith("413") and headers["Content-Type"] == "application/json"
    error = json.loads(b"".join(body_iter))["error"]
    assert error["code"] == "too_large" and error["limit_bytes"] == 64 * 1024 and "64 KB" in error["message"]
    # a declared length is refused unread; without one, reading stops just past the limit
    assert body.read == 0 if length else body.read <= 4 * 64 * 1024


def test_a_live_server_answers_413_while_the_client_has_sent_only_the_headers(tiny):
    head = Endless().head
    with serve(tiny) as url:
        port = int(url.rsplit(":", 1)[1])
        with socket.create_connection(("127.0.0.1", port), timeout=HANG_S) as conn:
            conn.sendall(b"POST /api/ontologies HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 50000000000\r\n"
                         b"Content-Type: multipart/form-data; boundary=B\r\n\r\n" + head)
            answer = b""
            try:
                while b"too_large" not in answer:  # the rest of the 50 GB is never sent
                    chunk = conn.recv(4096)
                    if not chunk:
                        break
                    answer += chunk
            except TimeoutError:
                pytest.fail(f"no answer within the {HANG_S:g} s hang guard: the server waits for the body")
    assert answer.startswith(b"HTTP/1.1 413") and b'"too_large"' in answer


def test_form_fields_beside_the_file_are_bounded_with_their_own_message(hostile):
    turtle = b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n<http://x.org/A> a owl:Class .\n"
    big = hostile.post("/api/ontologies", data={"note": "x" * 1_000_000, "file": (io.BytesIO(turtle), "a.ttl")})
    parts = b"".join(b'--B\r\nContent-Disposition: form-data; name="f%d"\r\n\r\nx\r\n' % i for i in range(3000))
    file_part = b'--B\r\nContent-Disposition: form-data; name="file"; filename="a.ttl"\r\n\r\n' + turtle
    file_part += b"\r\n--B--\r\n"
    many = hostile.post("/api/ontologies", data=parts + file_part, content_type="multipart/form-data; boundary=B")
    for response in (big, many):
        assert response.status_code == 413
        error = response.get_json()["error"]
        assert error["code"] == "too_large" and "field other than 'file'" in error["message"]
    assert upload(hostile, turtle, "a.ttl").status_code == 201


@pytest.mark.parametrize("body, content_type", [
    (b"@prefix : <http://x.org/> .", "text/turtle"),
    (b"--B\r\nContent-Disposition: form-data; name=\"file\"; filename=\"a.ttl\"\r\n\r\n@prefix",
     "multipart/form-data; boundary=B"),
    (b"no boundary at all", "multipart/form-data"),
    (b"", "multipart/form-data; boundary=B"),
])
def test_a_broken_multipart_envelope_is_400_naming_the_field(hostile, body, content_type):
    response = hostile.post("/api/ontologies", data=body, content_type=content_type)
    assert response.status_code == 400
    assert response.get_json()["error"]["code"] == "invalid_request" and response.get_json()["error"]["field"] == "file"


# ---- JSON bodies


JSON_ENDPOINTS = ["/api/infer", "/api/ontologies/mixing/sparql", "/api/ontologies/mixing/query", "/api/simulations"]


def _documented(openapi, url: str, status: int) -> bool:
    path = {
        "/api/ontologies/mixing/sparql": "/api/ontologies/{id}/sparql",
        "/api/ontologies/mixing/query": "/api/ontologies/{id}/query",
    }
    return str(status) in openapi["paths"][path.get(url, url)]["post"]["responses"]


@pytest.mark.parametrize("url", JSON_ENDPOINTS)
@pytest.mark.parametrize("kind, body, status, code", [
    ("deep arrays", "[" * 200_000 + "]" * 200_000, 400, "invalid_json"),
    ("deep objects", '{"a":' * 100_000 + "1" + "}" * 100_000, 400, "invalid_json"),
    ("over the JSON limit", '{"task": "' + "x" * (2 * 1024 * 1024) + '"}', 413, "too_large"),
    ("not UTF-8", b'{"task": "caf\xe9"}', 400, "invalid_json"),
])
def test_hostile_json_bodies_are_a_documented_4xx(hostile, openapi, url, kind, body, status, code):
    response = hostile.post(url, data=body, content_type="application/json")
    assert response.status_code == status and response.get_json()["error"]["code"] == code, response.get_json()
    assert _documented(openapi, url, status)


@pytest.mark.parametrize("url", JSON_ENDPOINTS)
def test_an_endless_json_body_is_413_after_reading_only_the_json_limit(hostile, url):
    body = Endless()
    environ = EnvironBuilder(method="POST", path=url, input_stream=body, content_type="application/json").get_environ()
    del environ["CONTENT_LENGTH"]
    environ["wsgi.input_terminated"] = True
    chunks, status, _ = run_wsgi_app(hostile.application, environ, buffered=True)
    assert status.startswith("413") and json.loads(b"".join(chunks))["error"]["limit_bytes"] == 1024 * 1024
    assert body.read <= 1024 * 1024 + 64 * 1024


# ---- names


HOSTILE_NAMES = ["../../../../../../tmp/escaped.ttl", "..\\..\\..\\escaped.ttl", "/etc/passwd", "a\x00b.ttl", "nul\x00",
                 "x" * 10_000 + ".ttl", "..", ".", "", "\u202egnp.ttl", 'quote".ttl',
                 "file:///etc/passwd", "%2e%2e%2fescaped.ttl", "CON", "\u00e9t\u00e9.ttl"]


def test_hostile_file_names_are_display_only(tmp_path, hostile):
    turtle = b"@prefix owl: <http://www.w3.org/2002/07/owl#> .\n<http://x.org/A> a owl:Class .\n"
    before = set(os.listdir(tmp_path))
    made = []
    for i, name in enumerate(HOSTILE_NAMES):  # distinct bytes: names that show alike are not one file again
        response = upload(hostile, turtle + f"# {i}\n".encode(), name)
        assert response.status_code == 201, (name, response.get_json())
        shown = response.get_json()["name"]
        assert shown and len(shown) <= 200 and shown.isprintable(), shown
        assert "/" not in shown and "\\" not in shown and shown not in (".", "..")
        made.append(response.get_json()["id"])
    assert set(os.listdir(tmp_path)) == before and not Path("/tmp/escaped.ttl").exists()
    store = tmp_path / "instance" / "ontologies"
    assert {p.name for p in store.iterdir()} - {"mixing"} == set(made)
    assert all(sorted(os.listdir(store / oid)) == ["data.nt", "meta.json", "source"] for oid in made)
    assert [o["id"] for o in hostile.get("/api/ontologies").get_json()["ontologies"]] == ["mixing", *made]


@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_a_hostile_name_on_a_broken_file_still_gets_the_clear_4xx(hostile, name):
    error = refused(hostile, b"@prefix : <http://x.org/> .\n:a :b", name, 422, "parse_error")
    assert "\x00" not in error["message"] and len(error["message"]) < 1000


# ---- SPARQL through the endpoint


RUNAWAY = {
    "cartesian count": "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }",
    "path over everything": "SELECT (COUNT(*) AS ?n) WHERE { ?a (<x:p>|!<x:p>)* ?b . ?c (<x:p>|!<x:p>)* ?d }",
    "regex over a product": "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f FILTER(REGEX(STR(?c), STR(?f))) }",
    "ordered product": "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i } ORDER BY ?c ?f ?i LIMIT 1",
    "grouped product": "SELECT ?a (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i } GROUP BY ?a",
}


@pytest.fixture(scope="module")
def sparql_app(tmp_path_factory):
    app = create_app({
        "TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path_factory.mktemp("sq")),
        "SPARQL_TIMEOUT_S": 1.0,
    })
    yield app
    app.extensions["sparql_runner"].close()


def _workers() -> set[int]:
    """The process ids of the live SPARQL workers."""
    return {p.pid for p in _worker_processes()}


def _worker_processes() -> list:
    return [p for p in multiprocessing.active_children() if p.name == "sparql-worker"]


def _ask(client) -> None:
    response = client.post("/api/ontologies/mixing/sparql", json={"query": "ASK { ?s ?p ?o }"})
    assert response.status_code == 200 and response.get_json()["boolean"] is True


@pytest.mark.parametrize("kind", list(RUNAWAY))
def test_a_runaway_query_is_cut_off_at_the_configured_limit_and_its_worker_replaced(sparql_app, kind):
    client = sparql_app.test_client()
    _ask(client)
    before = _worker_processes()
    response = client.post("/api/ontologies/mixing/sparql", json={"query": RUNAWAY[kind]})
    assert response.status_code == 422, response.get_json()
    error = response.get_json()["error"]
    assert error["code"] in ("query_timeout", "query_aborted") and error["message"].endswith(".")
    if error["code"] == "query_timeout":
        assert error["limit_s"] == 1.0
    # the answer does not wait for the killed worker's end (a low-priority process on a busy machine is slow to go)
    multiprocessing.connection.wait([p.sentinel for p in before], timeout=60)
    ended = [p for p in before if p.exitcode is not None]
    assert len(ended) == 1, "the runaway's worker was not stopped"
    assert _workers() - {p.pid for p in before}, "the runaway's worker was not replaced"  # a spare may start too
    _ask(client)


def test_a_runaway_query_holds_up_only_its_own_worker(tmp_path):
    # no time limit to race: the runaway runs until the test kills its worker
    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(tmp_path / "instance"),
                      "SPARQL_TIMEOUT_S": HANG_S, "SPARQL_SPARES": 0})
    others = _workers()
    try:
        _ask(app.test_client())  # one worker started, the store loaded, now idle
        (worker,) = _workers() - others
        idle_cpu = cpu_seconds(worker)
        answers = []
        slow = threading.Thread(target=lambda: answers.append(app.test_client().post(
            "/api/ontologies/mixing/sparql", json={"query": RUNAWAY["cartesian count"]})))
        slow.start()
        wait_until(lambda: cpu_seconds(worker) > idle_cpu + 0.2, "the runaway query running in its worker")
        try:
            _ask(app.test_client())
            assert slow.is_alive() and worker in _workers(), "the ASK was answered only after the runaway query"
        finally:
            os.kill(worker, signal.SIGKILL)
            slow.join(HANG_S)
        assert answers[0].status_code == 422 and answers[0].get_json()["error"]["code"] == "query_aborted"
    finally:
        app.extensions["sparql_runner"].close()


@pytest.mark.parametrize("query", [
    "LOAD <{url}/data.ttl>",
    "INSERT DATA {{ <http://x.org/a> <http://x.org/b> <http://x.org/c> }}",
    "DELETE WHERE {{ ?s ?p ?o }}",
    "SELECT * WHERE {{ SERVICE <{url}/sparql> {{ ?s ?p ?o }} }}",
    "SELECT * WHERE {{ service\t<{url}/sparql>{{ ?s ?p ?o }} }}",
    "SELECT * WHERE {{ SERVICE SILENT <{url}/sparql> {{ ?s ?p ?o }} }}",
    "SELECT * WHERE {{ BIND(<{url}/sparql> AS ?e) SERVICE ?e {{ ?s ?p ?o }} }}",
])
def test_updates_and_service_are_refused_and_reach_no_server(sparql_app, server, query):
    client = sparql_app.test_client()
    response = client.post("/api/ontologies/mixing/sparql", json={"query": query.format(url=server.url)})
    assert response.status_code == 400
    error = response.get_json()["error"]
    assert error["code"] == "query_refused" and error["keyword"] and error["message"].endswith(".")
    assert server.connections == []


@pytest.mark.parametrize("query", [
    "SELECT * FROM <{url}/data.ttl> WHERE {{ ?s ?p ?o }}",
    "SELECT * FROM NAMED <{url}/data.ttl> WHERE {{ GRAPH ?g {{ ?s ?p ?o }} }}",
    "ASK {{ <{url}/s> ?p ?o }}",
    "DESCRIBE <{url}/s>",
])
def test_dataset_clauses_and_iris_fetch_nothing(sparql_app, server, query):
    client = sparql_app.test_client()
    response = client.post("/api/ontologies/mixing/sparql", json={"query": query.format(url=server.url)})
    assert response.status_code == 200, response.get_json()
    assert server.connections == []
