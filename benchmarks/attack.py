"""Hostile load on the production server: seven attacks on `mixing-kb serve` (2 workers) on loopback.

    python3 benchmarks/attack.py            # every case at full size (about 5 min)
    python3 benchmarks/attack.py --quick    # shorter runs, smaller files

Each case runs while a probe sends POST /api/infer (a small body) in a loop, and prints the status
codes it saw, its time, the probe's p50/p99 latency and failures, and a verdict: "holds", or
"FAILS: why". A case holds when nothing answered 5xx, every 503 or 429 carried Retry-After, every
accepted upload reads back, nothing cross-site was written or got a cookie, and the probe's p99
stayed within 100 ms with no failure. Each case has a server of its own; at the end their logs
are searched for tracebacks.
The server, the attackers and the probe share the machine, so the latencies are an upper bound.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import select
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SERVE = [sys.executable, "-c", "from mixing_kb.web.console import main; main()", "serve"]
PROBE_BODY = json.dumps({"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"})
P99_GOAL_MS = 100.0
CROSS_SITE = {"Origin": "http://evil.example", "Sec-Fetch-Site": "cross-site"}
COUNT_ALL = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f }"


@dataclass
class Answer:
    status: int | None  # None: no answer (connection error or client timeout)
    headers: dict[str, str]
    body: bytes
    seconds: float
    error: str = ""

    def json(self):
        try:
            return json.loads(self.body)
        except ValueError:
            return None

    @property
    def label(self) -> str:
        return str(self.status) if self.status is not None else f"no answer ({self.error})"


class Client:
    """HTTP calls to the server, each on its own connection with a timeout, never raising."""

    def __init__(self, port: int) -> None:
        self.port = port

    def call(self, method: str, path: str, body: bytes | Iterable[bytes] | None = None, *,
             headers: dict[str, str] | None = None, timeout: float = 60.0, length: int | None = None) -> Answer:
        start = time.perf_counter()
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        try:
            sent = dict(headers or {})
            if length is not None:
                sent["Content-Length"] = str(length)
            connection.request(method, path, body=body, headers=sent)
            response = connection.getresponse()
            data = response.read()
            return Answer(response.status, {k.lower(): v for k, v in response.getheaders()}, data,
                          time.perf_counter() - start)
        except (OSError, http.client.HTTPException) as exc:
            return Answer(None, {}, b"", time.perf_counter() - start, type(exc).__name__)
        finally:
            connection.close()

    def json(self, method: str, path: str, payload, **kw) -> Answer:
        data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
        headers = {"Content-Type": "application/json", **kw.pop("headers", {})}
        return self.call(method, path, data, headers=headers, **kw)

    def upload(self, name: str, data: bytes | Path, *, headers: dict[str, str] | None = None,
               timeout: float = 300.0) -> Answer:
        """POST /api/ontologies with the file as the multipart field 'file', streamed from disk for a Path."""
        boundary = "attack-boundary-7c1f"
        head = (f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{name}"\r\n'
                "Content-Type: application/octet-stream\r\n\r\n").encode()
        tail = f"\r\n--{boundary}--\r\n".encode()
        size = len(data) if isinstance(data, bytes) else data.stat().st_size

        def parts() -> Iterable[bytes]:
            yield head
            if isinstance(data, bytes):
                yield data
            else:
                with data.open("rb") as f:
                    while chunk := f.read(1 << 20):
                        yield chunk
            yield tail

        return self.call("POST", "/api/ontologies", parts(), length=len(head) + size + len(tail), timeout=timeout,
                         headers={"Content-Type": f"multipart/form-data; boundary={boundary}", **(headers or {})})


class Server:
    """`mixing-kb serve` with 2 workers on a free loopback port, its instance folder and log in a temp dir."""

    def __init__(self, folder: Path, workers: int = 2) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        self.log = folder / "server.log"
        env = {**os.environ, "MIXING_INSTANCE_PATH": str(folder / "instance"), "PYTHONPATH": str(ROOT)}
        with self.log.open("wb") as out:
            self.process = subprocess.Popen([*SERVE, "--host", "127.0.0.1", "--port", str(self.port),
                                             "--workers", str(workers)], cwd=ROOT, env=env, stdout=out,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        self.client = Client(self.port)
        deadline = time.monotonic() + 120
        try:
            while self.client.call("GET", "/api/ontologies", timeout=5).status != 200:
                if self.process.poll() is not None or time.monotonic() > deadline:
                    raise SystemExit(f"mixing-kb serve did not start:\n{self.log.read_text()}")
                time.sleep(0.2)
        except BaseException:
            self.stop()
            raise

    def workers(self) -> list[int]:
        pids = []
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    stat = (entry / "stat").read_text()
                except OSError:
                    continue
                if int(stat.rsplit(")", 1)[1].split()[1]) == self.process.pid:
                    pids.append(int(entry.name))
        return sorted(pids)

    def memory(self) -> str:
        """The resident and peak resident memory of each gunicorn worker process."""
        out = []
        for pid in self.workers():
            try:
                status = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines())
            except OSError:
                continue
            mb = {key: int(status[key].split()[0]) / 1024 for key in ("VmRSS", "VmHWM") if key in status}
            out.append(f"pid {pid}: RSS {mb.get('VmRSS', 0):.0f} MB (peak {mb.get('VmHWM', 0):.0f} MB)")
        return "; ".join(out) or "no worker processes"

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.process.pid, signal.SIGKILL)  # the workers and their own worker processes
        except ProcessLookupError:
            pass
        self.process.wait(timeout=30)


class Probe:
    """POST /api/infer in a loop on a thread; latencies of the 200s, everything else a failure."""

    def __init__(self, client: Client) -> None:
        self.client = client
        self.latencies: list[float] = []
        self.failures: Counter[str] = Counter()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            answer = self.client.call("POST", "/api/infer", PROBE_BODY.encode(),
                                      headers={"Content-Type": "application/json"}, timeout=30)
            if answer.status == 200:
                self.latencies.append(answer.seconds * 1000)
            else:
                self.failures[answer.label] += 1
            self._stop.wait(0.02)

    def __enter__(self) -> Probe:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=60)

    def p(self, q: int, since: int = 0) -> float:
        """The q-th percentile latency in ms, of the answers from the since-th on."""
        latencies = self.latencies[since:]
        if len(latencies) < 2:
            return latencies[0] if latencies else float("inf")
        return statistics.quantiles(latencies, n=100, method="inclusive")[q - 1]

    def summary(self) -> str:
        failed = sum(self.failures.values())
        detail = f" ({', '.join(f'{k}: {v}' for k, v in self.failures.items())})" if failed else ""
        return (f"probe: {len(self.latencies)} answered, p50 {self.p(50):.1f} ms, p99 {self.p(99):.1f} ms, "
                f"{failed} failed{detail}")


@dataclass
class Outcome:
    """What one case saw: status codes per kind of request, problems found on the way, notes to print."""

    probe: Probe
    statuses: dict[str, Counter[str]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def saw(self, kind: str, answer: Answer) -> Answer:
        with self._lock:
            self.statuses.setdefault(kind, Counter())[f"{answer.label} {_code(answer)}".strip()] += 1
            if answer.status is None:
                self.problems.append(f"{kind}: no answer ({answer.error} after {answer.seconds:.1f} s)")
            elif answer.status >= 500 and answer.status != 503:
                self.problems.append(f"{kind}: {answer.status} {_code(answer)}")
            elif answer.status in (429, 503) and "retry-after" not in answer.headers:
                self.problems.append(f"{kind}: {answer.status} without Retry-After")
        return answer

    def readable(self, client: Client, kind: str, answer: Answer, *, more: bool = False) -> None:
        """An accepted upload must read back: its graph (and with more, search and SPARQL) answer 200."""
        record = answer.json() if answer.status == 201 else None
        if not isinstance(record, dict) or "id" not in record:
            return
        oid = record["id"]
        paths = [("GET", f"/api/ontologies/{oid}/graph", None)]
        if more:
            paths += [("GET", f"/api/ontologies/{oid}/search?q=a", None),
                      ("POST", f"/api/ontologies/{oid}/sparql", {"query": "SELECT * WHERE { ?s ?p ?o } LIMIT 5"})]
        for method, path, payload in paths:
            read = (client.json(method, path, payload, timeout=300) if payload
                    else client.call(method, path, timeout=300))
            self.saw(f"{kind} read back", read)
            if read.status != 200:
                self.problems.append(f"{kind}: accepted as {oid} but {method} {path.split(oid)[1]} "
                                     f"answered {read.label} {_code(read)}")


def _code(answer: Answer) -> str:
    body = answer.json()
    if isinstance(body, dict) and isinstance(body.get("error"), dict):
        return str(body["error"].get("code", ""))
    return ""


def in_threads(n: int, target: Callable[[int], None]) -> None:
    threads = [threading.Thread(target=target, args=(i,), daemon=True) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=900)


def until(seconds: float) -> Callable[[], bool]:
    end = time.monotonic() + seconds
    return lambda: time.monotonic() < end


# ---- the cases

def case_sparql_flood(server: Server, out: Outcome, args) -> None:
    c = server.client
    triples = 100_000
    data = "".join(f"<http://x.org/s{i}> <http://x.org/p{i % 50}> <http://x.org/o{i % 997}> .\n"
                   for i in range(triples)).encode()
    record = out.saw("upload", c.upload("big.nt", data)).json() or {}
    oid = record.get("id")
    if not oid:
        out.problems.append("the 100k-triple ontology was not accepted")
        return
    out.notes.append(f"ontology {oid}: {record.get('stats', {}).get('triples')} triples")
    running = until(args.seconds)

    def loop(_: int) -> None:
        while running():
            out.saw("sparql", c.json("POST", f"/api/ontologies/{oid}/sparql", {"query": COUNT_ALL},
                                     timeout=args.timeout))

    in_threads(16, loop)


def case_wide_element(server: Server, out: Outcome, args) -> None:
    c = server.client
    attrs = " ".join(f'ex:a{i}="v"' for i in range(60_000))
    data = (f'<?xml version="1.0"?>\n<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
            f'xmlns:ex="http://x.org/ex#">\n<rdf:Description rdf:about="http://x.org/a" {attrs}/>\n</rdf:RDF>\n')
    out.notes.append(f"file: {len(data) / 1e6:.2f} MB")
    running = until(args.seconds)
    accepted: list[Answer] = []

    def loop(_: int) -> None:
        while running():
            answer = out.saw("upload", c.upload("wide.rdf", data.encode(), timeout=args.timeout))
            if answer.status == 201:
                accepted.append(answer)

    in_threads(8, loop)
    for answer in accepted[:4]:
        out.readable(c, "upload", answer)


def case_huge_literals(server: Server, out: Outcome, args) -> None:
    c = server.client
    turtle = b'<http://x.org/s> <http://x.org/p> "' + b"\x01" * 3_500_000 + b'" .\n'
    rdfxml = (b'<?xml version="1.0"?>\n<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
              b'xmlns:ex="http://x.org/ex#"><rdf:Description rdf:about="http://x.org/s"><ex:p>'
              + b"a" * 17_000_000 + b"</ex:p></rdf:Description></rdf:RDF>\n")
    for kind, name, data in (("3.5 MB \\x01 Turtle literal", "ctl.ttl", turtle),
                             ("17 MB RDF/XML literal", "long.rdf", rdfxml)):
        answer = out.saw(kind, c.upload(name, data))
        out.readable(c, kind, answer, more=True)


def case_hostile_json(server: Server, out: Outcome, args) -> None:
    c = server.client
    surrogate = '"\\ud800"'
    bodies = {
        "/api/infer": f'{{"task": {surrogate}, "ingredients": ["milk"]}}',
        "/api/simulations": f'{{"task": "stir", "ingredients": [{surrogate}]}}',
        "/api/ontologies/mixing/sparql": f'{{"query": {surrogate}}}',
        "/api/ontologies/mixing/query": f'{{"triples": [{{"subject": {surrogate}, "predicate": "subClassOf", '
                                        '"object": "Cutlery"}]}',
    }
    for path, text in bodies.items():
        out.saw(f"\\ud800 to {path}", c.json("POST", path, text.encode()))
    digits = "9" * 5000
    for path in ("/api/infer", "/api/simulations"):
        text = f'{{"task": "stir", "ingredients": ["milk"], "tool_dimensions": [{digits}, 1, 1]}}'
        out.saw(f"a 5000-digit number to {path}", c.json("POST", path, text.encode()))
    token = b"<http://x.org/" + b"a" * 17_000_000 + b'> <http://x.org/p> "v" .\n'
    answer = out.saw("17 MB Turtle token", c.upload("token.ttl", token))
    out.readable(c, "17 MB Turtle token", answer)


def case_cross_site(server: Server, out: Outcome, args) -> None:
    c = server.client
    data = b'<http://x.org/s> <http://x.org/p> "v" .\n'
    attempts = {
        "cross-site multipart upload": c.upload("evil.nt", data, headers=CROSS_SITE),
        "cross-site text/plain simulation": c.call("POST", "/api/simulations", PROBE_BODY.encode(),
                                                   headers={"Content-Type": "text/plain", **CROSS_SITE}),
    }
    for kind, answer in attempts.items():
        out.saw(kind, answer)
        cookie = "set-cookie" in answer.headers
        out.notes.append(f"{kind}: Set-Cookie {'sent' if cookie else 'not sent'}")
        if answer.status is not None and answer.status < 300:
            out.problems.append(f"{kind} was accepted ({answer.status})")
        if cookie:
            out.problems.append(f"{kind} got a Set-Cookie")


def case_big_upload(server: Server, out: Outcome, args) -> None:
    c = server.client
    triples = args.big_triples
    path = args.folder / "big.nt"
    with path.open("wb") as f:
        for i in range(triples):
            # 100 bytes a line: 1M triples is 100 MB, within the 100 MB upload limit
            line = f'<http://example.org/big/s{i:07d}> <http://example.org/big/p{i % 20:02d}> "value {i:07d}" .'
            f.write(line.ljust(99).encode() + b"\n")
    out.notes.append(f"file: {path.stat().st_size / 1e6:.0f} MB, {triples} triples; before: {server.memory()}")
    answer = out.saw("upload", c.upload("big.nt", path, timeout=900))
    record = answer.json() if answer.status == 201 else None
    out.notes.append(f"upload: {answer.label} {_code(answer)} in {answer.seconds:.1f} s; after: {server.memory()}")
    if not isinstance(record, dict):
        return
    cookie = answer.headers.get("set-cookie", "").split(";")[0]
    graph = out.saw("graph", c.call("GET", f"/api/ontologies/{record['id']}/graph", timeout=900))
    out.notes.append(f"graph: {graph.label} {_code(graph)} in {graph.seconds:.1f} s, {len(graph.body) / 1e6:.1f} MB; "
                     f"after: {server.memory()}")
    if graph.status != 200:
        out.problems.append(f"the accepted upload's graph answered {graph.label} {_code(graph)}")
    deleted = out.saw("delete", c.call("DELETE", f"/api/ontologies/{record['id']}",
                                       headers={"Cookie": cookie} if cookie else {}, timeout=120))
    out.notes.append(f"delete: {deleted.label} {_code(deleted)}")


class SlowSocket:
    """A raw connection that sends the start of a request and then a byte when told."""

    def __init__(self, port: int, first: bytes, rest: bytes) -> None:
        self.rest = rest
        self.outcome = ""
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.sock.sendall(first)

    def poke(self) -> None:
        """Send the next byte, unless the server has answered or closed; then note what it did."""
        if self.outcome:
            return
        try:
            self.sock.setblocking(False)
            try:
                data = self.sock.recv(200)
            except BlockingIOError:
                self.sock.settimeout(5)
                if self.rest:
                    self.sock.sendall(self.rest[:1])
                    self.rest = self.rest[1:]
                return
            parts = data.split(b" ", 2)
            self.outcome = parts[1].decode() if len(parts) > 1 and data.startswith(b"HTTP/") else "closed"
        except OSError as exc:
            self.outcome = f"closed ({type(exc).__name__})"

    def close(self, wait_s: float) -> str:
        """What the server did, waiting up to wait_s for it to answer or close."""
        if not self.outcome:
            select.select([self.sock], [], [], max(0.0, wait_s))
            self.rest = b""
            self.poke()
        self.sock.close()
        return self.outcome or "still waiting"


def case_slow_clients(server: Server, out: Outcome, args) -> None:
    c = server.client
    head = b"GET /api/ontologies HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + b"a" * 400 + b"\r\n\r\n"
    body = PROBE_BODY.encode()
    post_head = (b"POST /api/infer HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                 b"Content-Length: %d\r\n\r\n" % (len(body) + 100))
    slow = [SlowSocket(server.port, head[:20], head[20:]) for _ in range(32)]
    slow.append(SlowSocket(server.port, post_head + body, b""))  # 100 bytes short of its Content-Length, for ever
    running = until(args.slow_seconds)
    done = threading.Event()

    def drip() -> None:
        while running() and not done.is_set():
            for s in slow:
                s.poke()
            time.sleep(1.0)  # a byte a second from each: the attack's own pace

    dripper = threading.Thread(target=drip, daemon=True)
    dripper.start()
    mark = len(out.probe.latencies)
    time.sleep(args.slow_seconds / 3)  # the slow clients alone for a while, then HermiT beside them
    alone = len(out.probe.latencies) - mark
    out.notes.append(f"probe while only the slow clients ran: {alone} answered, p50 {out.probe.p(50, mark):.1f} ms, "
                     f"p99 {out.probe.p(99, mark):.1f} ms")
    hermit = {"task": "beat", "ingredients": ["eggs"], "tool": "fork", "container": "small bowl", "reasoner": "hermit"}

    def reason(_: int) -> None:
        out.saw("hermit infer", c.json("POST", "/api/infer", hermit, timeout=300))

    in_threads(8, reason)
    dripper.join(timeout=args.slow_seconds + 60)
    done.set()
    settle = time.monotonic() + 15  # past the header and body timeouts of what is still open
    seen = Counter(s.close(settle - time.monotonic()) for s in slow)
    out.notes.append(f"slow clients after {args.slow_seconds:g} s: " + ", ".join(f"{k}: {v}" for k, v in seen.items()))


CASES = [
    ("1 16 clients looping a cross-product COUNT over 100k triples", case_sparql_flood),
    ("2 8 clients uploading a 60,000-attribute RDF/XML element", case_wide_element),
    ("3 a 3.5 MB \\x01 Turtle literal and a 17 MB RDF/XML literal, read back", case_huge_literals),
    ("4 \\ud800 in JSON, a 5000-digit number, a 17 MB Turtle token", case_hostile_json),
    ("5 cross-site multipart upload and text/plain simulation", case_cross_site),
    ("6 a 100 MB upload of 1M triples, its graph, delete", case_big_upload),
    ("7 32 slow clients, a short body, and 8 HermiT requests at once", case_slow_clients),
]


def run(server: Server, title: str, case, args) -> bool:
    print(f"== case {title}", flush=True)
    start = time.perf_counter()
    with Probe(server.client) as probe:
        out = Outcome(probe)
        case(server, out, args)
    seconds = time.perf_counter() - start
    for kind, counts in out.statuses.items():
        print(f"  {kind}: " + ", ".join(f"{status} x{n}" for status, n in sorted(counts.items())))
    for note in out.notes:
        print(f"  {note}")
    print(f"  time: {seconds:.1f} s; {probe.summary()}")
    problems = list(dict.fromkeys(out.problems))
    if probe.failures:
        problems.append(f"the probe failed {sum(probe.failures.values())} times")
    if probe.p(99) > P99_GOAL_MS:
        problems.append(f"probe p99 {probe.p(99):.0f} ms > {P99_GOAL_MS:.0f} ms")
    if server.process.poll() is not None:
        problems.append(f"the server exited ({server.process.returncode})")
    shown = "; ".join(problems[:4]) + (f"; and {len(problems) - 4} more" if len(problems) > 4 else "")
    print(f"  verdict: {'holds' if not problems else 'FAILS: ' + shown}", flush=True)
    return not problems


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM ends the run as Ctrl-C does, through the finally that stops the server


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs and a 10 MB file for case 6")
    parser.add_argument("--cases", default="1234567", help="which cases to run, e.g. 17")
    args = parser.parse_args()
    args.seconds = 6.0 if args.quick else 20.0
    args.slow_seconds = 12.0 if args.quick else 20.0  # past the 10 s header timeout either way
    args.big_triples = 100_000 if args.quick else 1_000_000
    args.timeout = 60.0 if args.quick else 120.0  # for each call of a looping attacker

    signal.signal(signal.SIGTERM, _interrupt)
    results: dict[str, bool] = {}
    logs: list[str] = []
    with tempfile.TemporaryDirectory(prefix="mixing-attack-") as tmp:
        try:
            for title, case in CASES:
                if title[0] not in args.cases:
                    continue
                # a server of its own per case, so that work a case leaves running does not weigh on the next
                args.folder = Path(tmp) / f"case{title[0]}"
                args.folder.mkdir()
                server = Server(args.folder)
                try:
                    print(f"\nmixing-kb serve: 2 workers on 127.0.0.1:{server.port}; {server.memory()}")
                    results[title] = run(server, title, case, args)
                finally:
                    server.stop()
                    logs.append(server.log.read_text(errors="replace"))
        except KeyboardInterrupt:
            print("\ninterrupted")
    log = "\n".join(logs)
    tracebacks = log.count("Traceback")
    print(f"\ntracebacks in the server's log: {tracebacks}")
    if tracebacks:
        first = log.index("Traceback")
        print("  the first:\n    " + "\n    ".join(log[first:].splitlines()[:12]))
    print("\n".join(f"{'holds' if ok else 'FAILS'}  case {title}" for title, ok in results.items()))
    return 0 if results and all(results.values()) and not tracebacks else 1

if __name__ == "__main__":
    sys.exit(main())
