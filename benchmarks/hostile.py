"""Hostile input, timed: how soon bombs, deep nesting, endless bodies and runaway SPARQL queries are refused.

The tests check what these refusals do (no parser ran, memory stayed bounded, nothing was read or
fetched, a runaway's worker was stopped and replaced); this script measures how long they take,
against the limits the tests once asserted.

    python3 benchmarks/hostile.py              # every case 3 times, the worst run kept
    python3 benchmarks/hostile.py --repeat 1   # quicker

The loader is timed in-process (load_bytes), uploads and JSON bodies through Flask's test client,
a body that never ends on a real loopback server, SPARQL against real worker processes. There is no
baseline: a parser left to itself expands the bombs, fetches the entities or runs the query for ever.
"""

from __future__ import annotations

import argparse
import io
import multiprocessing
import os
import random
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from werkzeug.test import EnvironBuilder, run_wsgi_app  # noqa: E402

from app import create_app  # noqa: E402
from chromium import serve  # noqa: E402
from goals import report  # noqa: E402
from mixing_kb.core.errors import QueryAbortedError, QueryError, QueryRefusedError, UnsafeInputError  # noqa: E402
from mixing_kb.core.knowledge import DEFAULT_ONTOLOGY  # noqa: E402
from mixing_kb.core.ontologies.loading import load_bytes  # noqa: E402
from mixing_kb.core.ontologies.sparql import MAX_QUERY_BYTES, SparqlRunner, check_query  # noqa: E402

OWL = "http://www.w3.org/2002/07/owl#"
RDF_HEAD = '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:owl="http://www.w3.org/2002/07/owl#">'
CLOSED = "http://127.0.0.1:9"  # the discard port: nothing listens, so a fetch would fail rather than hang
RUNAWAY = {
    "cartesian count": "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }",
    "path over everything": "SELECT (COUNT(*) AS ?n) WHERE { ?a (<x:p>|!<x:p>)* ?b . ?c (<x:p>|!<x:p>)* ?d }",
    "regex over a product": "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f FILTER(REGEX(STR(?c), STR(?f))) }",
    "ordered product": "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i } ORDER BY ?c ?f ?i LIMIT 1",
    "grouped product": "SELECT ?a (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i } GROUP BY ?a",
}
ASK = {"query": "ASK { ?s ?p ?o }"}


# ---- the inputs


def rdf_value(value: str, doctype: str = "") -> bytes:
    return (f'<?xml version="1.0"?>{doctype}{RDF_HEAD}<rdf:Description rdf:about="http://x.org/s">'
            f"<rdf:value>{value}</rdf:value></rdf:Description></rdf:RDF>").encode()


def laughs(levels: int = 10, fan: int = 10) -> str:
    entities = '<!ENTITY l0 "lol">' + "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * fan}">' for i in range(1, levels))
    return f"<!DOCTYPE rdf:RDF [{entities}]>"


BOMBS = {
    "billion laughs": rdf_value("&l9;", laughs()),
    "quadratic blowup": rdf_value("&big;" * 2000, f'<!DOCTYPE rdf:RDF [<!ENTITY big "{"x" * 30000}">]>'),
    "wide fan-out": rdf_value("&l3;", laughs(levels=4, fan=400)),
    "deep chain": rdf_value("&e0;", "<!DOCTYPE rdf:RDF [" + "".join(f'<!ENTITY e{i} "&e{i + 1};">' for i in range(40))
                            + '<!ENTITY e40 "end">]>'),
    "cycle": rdf_value("&a;", '<!DOCTYPE rdf:RDF [<!ENTITY a "1&b;"><!ENTITY b "2&a;">]>'),
    "parameter entities": rdf_value("x", '<!DOCTYPE rdf:RDF [<!ENTITY % p "<!ENTITY q \'&#37;p;\'>"> %p;]>'),
}
EXTERNAL = {
    "SYSTEM entity, a local file": rdf_value("&x;", '<!DOCTYPE rdf:RDF [<!ENTITY x SYSTEM "file:///etc/passwd">]>'),
    "PUBLIC entity": rdf_value("&x;", f'<!DOCTYPE rdf:RDF [<!ENTITY x PUBLIC "-//X//EN" "{CLOSED}/public">]>'),
    "SYSTEM DTD": rdf_value("x", f'<!DOCTYPE rdf:RDF SYSTEM "{CLOSED}/x.dtd">'),
    "PUBLIC DTD": rdf_value("x", f'<!DOCTYPE rdf:RDF PUBLIC "-//X//DTD//EN" "{CLOSED}/y.dtd">'),
    "OWL/XML DTD": (f'<?xml version="1.0"?><!DOCTYPE Ontology SYSTEM "{CLOSED}/owl.dtd">'
                    f'<Ontology xmlns="{OWL}" ontologyIRI="http://x.org/o"/>').encode(),
}


def deep(fmt: str, depth: int = 5000) -> bytes:
    """A document nesting depth levels (far past the loader's 64) in one syntax."""
    text = {
        "ofn": "Prefix(:=<http://x.org/>) Ontology(<http://x.org/o> SubClassOf(:A " + "ObjectIntersectionOf(:B " * depth
               + ":C" + ")" * depth + "))",
        "omn": "Prefix: : <http://x.org/>\nOntology: <http://x.org/o>\nObjectProperty: :p\nClass: :A\n SubClassOf: "
               + ":p some " * depth + ":C\n",
        "owlxml": f'<?xml version="1.0"?><Ontology xmlns="{OWL}" ontologyIRI="http://x.org/o">'
                  '<SubClassOf><Class IRI="http://x.org/A"/>'
                  + '<ObjectIntersectionOf><Class IRI="http://x.org/B"/>' * depth
                  + '<Class IRI="http://x.org/C"/>' + "</ObjectIntersectionOf>" * depth + "</SubClassOf></Ontology>",
        "jsonld": '{"@id": "http://x.org/s", "http://x.org/p": '
                  + '{"http://x.org/p": ' * depth + "1" + "}" * depth + "}",
        "rdfxml": RDF_HEAD[:-1] + ' xmlns:e="http://x.org/"><rdf:Description rdf:about="http://x.org/s">'
                  + "<e:p><rdf:Description>" * depth + "<e:q>1</e:q>" + "</rdf:Description></e:p>" * depth
                  + "</rdf:Description></rdf:RDF>",
        "turtle": f"@prefix owl: <{OWL}> .\n"
                  "<http://x.org/A> a owl:Class ; <http://www.w3.org/2000/01/rdf-schema#subClassOf> "
                  + "[ a owl:Restriction ; owl:onProperty <http://x.org/p> ; owl:someValuesFrom " * depth
                  + "<http://x.org/A>" + " ]" * depth + " .\n",
    }[fmt]
    return text.encode()


def blank_chain(depth: int) -> bytes:
    """N-Triples of a restriction whose filler is a restriction, depth times: nesting without brackets."""
    lines = ["<http://x.org/A> <http://www.w3.org/2000/01/rdf-schema#subClassOf> _:b0 ."]
    for i in range(depth + 1):
        filler = f"_:b{i + 1}" if i < depth else "<http://x.org/A>"
        lines += [f"_:b{i} <{OWL}onProperty> <http://x.org/p> .", f"_:b{i} <{OWL}someValuesFrom> {filler} ."]
    return "\n".join(lines).encode()


def garbage() -> dict[str, bytes]:
    rng = random.Random(6)
    return {"random bytes": rng.randbytes(64 * 1024), "zeros": bytes(100_000),
            "PNG": b"\x89PNG\r\n\x1a\n" + rng.randbytes(2000), "PDF": b"%PDF-1.7\n" + rng.randbytes(2000)}


JSON_BODIES = {
    "deep arrays": "[" * 200_000 + "]" * 200_000,
    "deep objects": '{"a":' * 100_000 + "1" + "}" * 100_000,
    "over the JSON limit": '{"task": "' + "x" * (2 * 1024 * 1024) + '"}',
    "not UTF-8": b'{"task": "caf\xe9"}',
}
JSON_ENDPOINTS = ["/api/infer", "/api/ontologies/mixing/sparql", "/api/ontologies/mixing/query", "/api/simulations"]
HOSTILE_NAMES = ["../../../../../../tmp/escaped.ttl", "/etc/passwd", "a\x00b.ttl", "x" * 10_000 + ".ttl", "..",
                 "\u202egnp.ttl", "file:///etc/passwd", "%2e%2e%2fescaped.ttl", "CON"]
TURTLE = f"@prefix owl: <{OWL}> .\n<http://x.org/A> a owl:Class .\n".encode()


class Endless(io.RawIOBase):
    """A request body that never ends: a multipart head, then '#' for ever."""

    head = b'--B\r\nContent-Disposition: form-data; name="file"; filename="huge.ttl"\r\n\r\n'

    def __init__(self) -> None:
        self.read = 0

    def readable(self) -> bool:
        return True

    def tell(self) -> int:  # werkzeug asks for the length this way; the environ gives it instead
        return 0

    def seek(self, *args) -> int:
        return 0

    def readinto(self, buffer) -> int:
        size = len(buffer)
        chunk = self.head[self.read:self.read + size]
        buffer[:size] = chunk + b"#" * (size - len(chunk))
        self.read += size
        return size


# ---- timing


def worst(run, repeat: int) -> float:
    """The slowest of repeat runs of run(), in seconds; run checks its own outcome."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return max(times)


def refusal(data: bytes, reason: str):
    def run():
        try:
            load_bytes(data)
        except UnsafeInputError as exc:
            assert exc.fields["reason"] == reason, exc.fields
            return
        raise AssertionError("accepted")
    return run


def answered(client, status: int, method: str, url: str, **kwargs):
    def run():
        response = getattr(client, method)(url, **kwargs)
        assert response.status_code == status, (url, response.status_code, response.get_data()[:200])
    return run


def upload(client, data: bytes, name: str, status: int):
    def run():
        response = client.post(
            "/api/ontologies", data={"file": (io.BytesIO(data), name)}, content_type="multipart/form-data"
        )
        assert response.status_code == status, (name, response.status_code, response.get_data()[:200])
    return run


def endless_body(app, declared: bool):
    def run():
        environ = EnvironBuilder(method="POST", path="/api/ontologies", input_stream=Endless(),
                                 content_type="multipart/form-data; boundary=B").get_environ()
        if declared:
            environ["CONTENT_LENGTH"] = "50000000"
        else:
            del environ["CONTENT_LENGTH"]
            environ["wsgi.input_terminated"] = True
        chunks, status, _ = run_wsgi_app(app, environ, buffered=True)
        assert status.startswith("413") and b"too_large" in b"".join(chunks)
    return run


def headers_only(url: str):
    port = int(url.rsplit(":", 1)[1])

    def run():
        with socket.create_connection(("127.0.0.1", port), timeout=60) as conn:
            conn.sendall(b"POST /api/ontologies HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 50000000000\r\n"
                         b"Content-Type: multipart/form-data; boundary=B\r\n\r\n" + Endless.head)
            answer = b""
            while b"too_large" not in answer:
                chunk = conn.recv(4096)
                assert chunk, answer
                answer += chunk
        assert answer.startswith(b"HTTP/1.1 413")
    return run


def imports_read_back(client, fmt: str, data: bytes):
    def run():
        response = client.post("/api/ontologies", data={"file": (io.BytesIO(data), f"imports.{fmt}")},
                               content_type="multipart/form-data")
        assert response.status_code == 201 and response.get_json()["imports"], response.get_json()
        oid = response.get_json()["id"]
        for url in (
            f"/api/ontologies/{oid}/graph?views=classes,individuals,properties",
            f"/api/ontologies/{oid}/search?q=A",
            f"/api/ontologies/{oid}/query/subjects",
        ):
            assert client.get(url).status_code == 200
        answer = client.post(f"/api/ontologies/{oid}/sparql", json={"query": "SELECT * WHERE { ?s ?p ?o }"})
        assert answer.status_code == 200
    return run


def _workers() -> set[int]:
    return {p.pid for p in multiprocessing.active_children() if p.name == "sparql-worker"}


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def runaway_then_ask(client, query: str) -> tuple[float, float]:
    """Seconds until a runaway query is cut off at the 1 s limit, then seconds for the next ASK."""
    start = time.perf_counter()
    response = client.post("/api/ontologies/mixing/sparql", json={"query": query})
    cut = time.perf_counter() - start
    assert response.status_code == 422, response.get_json()
    start = time.perf_counter()
    assert client.post("/api/ontologies/mixing/sparql", json=ASK).get_json()["boolean"] is True
    return cut, time.perf_counter() - start


def ask_beside_a_runaway(folder: Path) -> tuple[float, float]:
    """Seconds for an ASK while a runaway query holds a worker: with a second worker started for it, then running."""
    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(folder / "beside")})
    ask = lambda: app.test_client().post("/api/ontologies/mixing/sparql", json=ASK).get_json()["boolean"]  # noqa: E731
    others = _workers()
    try:
        assert ask() is True  # one worker started
        took = []
        for _ in range(2):
            cpu = {pid: _cpu_seconds(pid) for pid in _workers() - others}
            slow = threading.Thread(target=app.test_client().post, args=("/api/ontologies/mixing/sparql",),
                                    kwargs={"json": {"query": RUNAWAY["cartesian count"]}})
            slow.start()
            while not (busy := [pid for pid in cpu if _cpu_seconds(pid) > cpu[pid] + 0.2]):
                time.sleep(0.01)
            start = time.perf_counter()
            assert ask() is True
            took.append(time.perf_counter() - start)
            os.kill(busy[0], 9)  # its replacement starts at once
            slow.join()
            assert ask() is True and ask() is True  # both workers running again
        return took[0], took[1]
    finally:
        app.extensions["sparql_runner"].close()


def killed_mid_query(path: Path) -> float:
    """Seconds from the start of a runaway query to its error, its worker killed from outside 0.5 s in."""
    runner = SparqlRunner(workers=1)
    try:
        before = _workers()
        runner.run(path, "ASK {}")
        (busy,) = _workers() - before
        threading.Timer(0.5, os.kill, args=(busy, 9)).start()
        start = time.perf_counter()
        try:
            runner.run(path, RUNAWAY["cartesian count"], timeout_s=60.0)
        except QueryAbortedError:
            return time.perf_counter() - start
        raise AssertionError("the killed worker's query was not aborted")
    finally:
        runner.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per case, the worst reported (default 3)")
    args = parser.parse_args(argv)
    repeat = args.repeat
    print(
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start; worst of {repeat} run(s) per case\n"
    )
    rows: list[tuple[str, str, float, float]] = []  # group, case, seconds, goal

    def case(group: str, name: str, seconds: float, goal: float) -> None:
        rows.append((group, name, seconds, goal))
        missed = "" if seconds < goal else "   MISSED"
        print(f"  {name:58}{seconds * 1000:10.1f} ms   goal < {goal * 1000:.0f} ms{missed}", flush=True)

    print("the loader, in-process")
    case("laughs", "billion laughs (RDF/XML)", worst(refusal(BOMBS["billion laughs"], "entity_expansion"), repeat), 0.1)
    for name, data in EXTERNAL.items():
        reason = "external_dtd" if "DTD" in name else "external_entity"
        case("external", name, worst(refusal(data, reason), repeat), 0.05)
    for fmt in ("ofn", "omn", "owlxml", "jsonld", "rdfxml"):
        case("deep", f"5000 levels deep, {fmt}", worst(refusal(deep(fmt), "nesting"), repeat), 0.5)
    chain = worst(refusal(blank_chain(20_000), "nesting"), repeat)
    case("chain", "a chain of 20000 blank nodes, N-Triples", chain, 2.0)

    folder = Path(tempfile.mkdtemp(prefix="hostile-bench-"))
    app = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(folder / "instance"),
                      "MAX_UPLOAD_BYTES": 2 * 1024 * 1024})
    tiny = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(folder / "tiny"),
                       "MAX_UPLOAD_BYTES": 64 * 1024})
    client = app.test_client()
    # its workers started, as a server's are
    assert client.post("/api/ontologies/mixing/sparql", json=ASK).status_code == 200
    print("\nthe HTTP API, through the test client")
    for name, data in BOMBS.items():
        case("http", f"upload: {name}", worst(upload(client, data, "bomb.owl", 422), repeat), 2.0)
    for fmt, ext in (("ntriples", "nt"), ("turtle", "ttl"), ("ofn", "ofn"), ("jsonld", "jsonld")):
        data = blank_chain(5000) if fmt == "ntriples" else deep(fmt)
        case("http", f"upload: 5000 levels deep, {fmt}", worst(upload(client, data, f"deep.{ext}", 422), repeat), 2.0)
    for name, data in garbage().items():
        case("http", f"upload: {name}", worst(upload(client, data, "garbage.owl", 415), repeat), 2.0)
    slowest = max(worst(upload(client, TURTLE, name, 201), repeat) for name in HOSTILE_NAMES)
    case("http", f"upload under a hostile name (slowest of {len(HOSTILE_NAMES)})", slowest, 2.0)
    owl_import = f"<{CLOSED}/o.owl>"
    for fmt, data in (
        ("ttl", f"@prefix owl: <{OWL}> .\n<http://x.org/o> a owl:Ontology ; owl:imports {owl_import} .\n"
                "<http://x.org/o#A> a owl:Class .\n"),
        ("ofn", f"Prefix(:=<http://x.org/o#>)\nOntology(<http://x.org/o>\nImport({owl_import})\n"
                "Declaration(Class(:A))\n)\n"),
    ):
        seconds = worst(imports_read_back(client, fmt, data.encode()), repeat)
        case("http", f"an import listed, never fetched, read back ({fmt})", seconds, 2.0)
    for name, body in JSON_BODIES.items():
        status = 413 if "limit" in name else 400
        slowest = max(worst(answered(client, status, "post", url, data=body, content_type="application/json"), repeat)
                      for url in JSON_ENDPOINTS)
        case("http", f"JSON body: {name} (slowest of {len(JSON_ENDPOINTS)} endpoints)", slowest, 2.0)
    case("http", "a declared 50 MB body: 413 unread", worst(endless_body(tiny, declared=True), repeat), 2.0)
    case("http", "a chunked body without end: 413", worst(endless_body(tiny, declared=False), repeat), 2.0)
    with serve(tiny) as url:
        case("http", "live server: 413 after only the headers", worst(headers_only(url), repeat), 2.0)
    app.extensions["sparql_runner"].close()

    print("\nSPARQL")
    for run in ["ab.cd.", "a-", "'''\\", "<a", "x"]:
        query = ("ASK { " + run * MAX_QUERY_BYTES)[:MAX_QUERY_BYTES]

        def check(query=query):
            try:
                check_query(query)
            except (QueryError, QueryRefusedError):
                pass
        case("check", f"the lexical check of 100 KB of {run!r}", worst(check, repeat), 1.0)
    limited = create_app({"TESTING": True, "ONTOLOGY": str(DEFAULT_ONTOLOGY), "INSTANCE_PATH": str(folder / "sq"),
                          "SPARQL_TIMEOUT_S": 1.0})
    sq = limited.test_client()
    assert sq.post("/api/ontologies/mixing/sparql", json=ASK).status_code == 200
    try:
        for name, query in RUNAWAY.items():
            runs = [runaway_then_ask(sq, query) for _ in range(repeat)]
            case("runaway", f"a runaway query ({name}) cut off at its 1 s limit", max(c for c, _ in runs), 3.0)
            case("next", "the next ASK after it", max(a for _, a in runs), 2.0)
    finally:
        limited.extensions["sparql_runner"].close()
    beside = [ask_beside_a_runaway(folder / str(i)) for i in range(repeat)]
    slowest_cold = max(cold for cold, _ in beside)
    print(f"  {'an ASK beside a runaway, its worker started for it':58}{slowest_cold * 1000:10.1f} ms"
          "   (a worker's start-up)")
    case("beside", "an ASK beside a runaway, on a worker already running", max(warm for _, warm in beside), 2.0)
    store = limited.extensions["ontology_store"]
    path = store.ntriples_path("mixing")
    killed = max(killed_mid_query(path) for _ in range(repeat))
    case("killed", "a query whose worker is killed 0.5 s in: its error", killed, 10.0)

    groups: dict[str, list[tuple[str, float, float]]] = {}
    for group, name, seconds, goal in rows:
        groups.setdefault(group, []).append((name, seconds, goal))
    texts = {
        "laughs": "the billion laughs refused by the loader in under 100 ms",
        "external": "external entities and DTDs refused by the loader in under 50 ms each",
        "deep": "5000 levels of nesting refused by the loader in under 0.5 s in every syntax",
        "chain": "20000 nested blank nodes refused by the loader in under 2 s",
        "http": "every hostile upload, JSON body and endless body answered with its 4xx in under 2 s",
        "check": "the SPARQL lexical check reads 100 KB in under 1 s",
        "runaway": "a runaway query cut off within 2 s of its 1 s limit",
        "next": "the next query after a runaway answered in under 2 s",
        "beside": "a query beside a runaway answered in under 2 s",
        "killed": "a query whose worker dies answered with an error within 10 s",
    }
    goals = []
    for group, cases in groups.items():
        name, seconds, goal = max(cases, key=lambda c: c[1] / c[2])
        goals.append((f"{texts[group]} (worst {seconds * 1000:.0f} ms: {name})", all(s < g for _, s, g in cases)))
    return report(goals)


if __name__ == "__main__":
    sys.exit(main())
