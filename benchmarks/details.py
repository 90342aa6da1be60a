"""The details panel (/entity) on the 100,000-class generated ontology, beside the full pyoxigraph store.

The project: the lines of the stored N-Triples file found by 64-bit keys of their subject and object,
computed with numpy, the file mapped rather than read; an expression node's class taken from the
parts of the graph drawn, or else found by tracing the index's classes a batch at a time until it
turns up. The baseline: the project's earlier way, every triple in a pyoxigraph Store (typed literals rewritten by a
regex to keep their text, parsed in 8 MB chunks and bulk_extend-ed), and an expression node asked
before its class found by tracing every expression of the file (its code copied below).

Each measurement runs in a fresh process on the same uploaded ontology, through the Flask test
client: the first /entity of a class; the first /entity of an expression node, none drawn before;
then the median and p95 of many; and the /graph?focus= requests answered while the first /entity
builds in another thread, beside the same requests with nothing else running.

    python benchmarks/details.py                  # 100,000 classes (the baseline's expression-first: ~100 s)
    python benchmarks/details.py --no-slow        # without that one
    python benchmarks/details.py --weights        # the tracemalloc constants of entity.py and hierarchy.py
"""

from __future__ import annotations

import argparse
import json
import random
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import pyoxigraph as ox  # noqa: E402

from goals import report  # noqa: E402
from mixing_kb.core.ontologies import entity  # noqa: E402
from mixing_kb.core.ontologies.graph import EQUIVALENT, SUBCLASS  # noqa: E402

SYN = "http://example.org/synthetic#"
CLASSES = 100_000

# ---------------------------------------------------------------------------------------- the baseline
# The earlier Details storage, copied: the whole file in a pyoxigraph Store, typed literals kept as their text.
_KEPT = ox.NamedNode("urn:x-mixing-kb:literal")
_SEP = "\x1f"
_TYPED = re.compile(rb'"((?:[^"\\\n]|\\.)*)"\^\^<([^>\n]*)>')
_CHUNK = 8 << 20


def _kept(match: re.Match) -> bytes:
    return b'"' + match[1] + b"\\u001F" + match[2] + b'"^^<' + _KEPT.value.encode() + b">"


def _load(store: ox.Store, path: Path) -> None:
    with open(path, "rb") as f:
        rest = b""
        while True:
            block = f.read(_CHUNK)
            if not block:
                break
            block = rest + block
            cut = block.rfind(b"\n") + 1
            if cut == 0:
                rest = block
                continue
            block, rest = block[:cut], block[cut:]
            store.bulk_extend(ox.parse(_TYPED.sub(_kept, block), format=ox.RdfFormat.N_TRIPLES))
        if rest.strip():
            store.bulk_extend(ox.parse(_TYPED.sub(_kept, rest), format=ox.RdfFormat.N_TRIPLES))


def _literal(text: str) -> ox.Literal:
    value, _, tail = text.rpartition(_SEP)
    if tail.startswith("@"):
        return ox.Literal(value, language=tail[1:])
    return ox.Literal(value, datatype=ox.NamedNode(tail))


def _term(node: Any) -> Any:
    if isinstance(node, ox.NamedNode):
        return node.value
    if isinstance(node, ox.BlankNode):
        return "_:" + node.value
    if isinstance(node, ox.Literal) and node.datatype == _KEPT:
        return _literal(node.value)
    return node


def _quad(q: ox.Quad) -> ox.Triple:
    o = q.object
    if isinstance(o, ox.Literal) and o.datatype == _KEPT:
        o = _literal(o.value)
    return ox.Triple(q.subject, q.predicate, o)


def _node(term: Any) -> Any:
    if isinstance(term, str):
        return ox.BlankNode(term[2:]) if term.startswith("_:") else ox.NamedNode(term)
    return term


class StoreDetails(entity.Details):
    """The earlier Details: the answers of the project's code, the triples from a full pyoxigraph Store."""

    def __init__(self, path, graph, **_: Any) -> None:  # noqa: D107 - the earlier fields, without the lines
        self.graph, self.path = graph, Path(path)
        self.store = ox.Store()
        _load(self.store, self.path)
        self._all: entity._Tracer | None = None
        self.index, self.owners, self._own_owners, self._searched = None, {}, True, 0
        self._labeller = entity._Builder(())
        self._labels: dict[str, str] = {}
        self._traces: entity.OrderedDict[str, entity._Tracer] = entity.OrderedDict()
        self._up = None
        self._lock, self._search_lock = threading.Lock(), threading.Lock()
        self.write = entity.Manchester(self.describe, self.name)

    @property
    def nbytes(self) -> int:
        return 0  # the earlier way did not count it

    def out(self, term, predicate=None):
        pred = ox.NamedNode(predicate) if predicate else None
        for q in self.store.quads_for_pattern(_node(term), pred, None):
            yield q.predicate.value, _term(q.object)

    def into(self, term, predicate=None):
        pred = ox.NamedNode(predicate) if predicate else None
        for q in self.store.quads_for_pattern(None, pred, _node(term)):
            yield _term(q.subject), q.predicate.value

    def _owner_trace(self, owner):
        with self._lock:
            hit = self._traces.get(owner)
            if hit is not None:
                return hit
        quads = [q for q in self.store.quads_for_pattern(ox.NamedNode(owner), None, None)
                 if q.predicate.value in (SUBCLASS, EQUIVALENT)]
        stack = [q.object for q in quads if isinstance(q.object, ox.BlankNode)]
        seen: set[str] = set()
        while stack:
            b = stack.pop()
            if b.value in seen:
                continue
            seen.add(b.value)
            for q in self.store.quads_for_pattern(b, None, None):
                quads.append(q)
                if isinstance(q.object, ox.BlankNode):
                    stack.append(q.object)
        tracer = entity._Tracer(map(_quad, quads)).trace()
        with self._lock:
            self._traces[owner] = tracer
        return tracer

    def _whole_trace(self):
        with self._lock:
            if self._all is None:
                self._all = entity._Tracer(ox.parse(path=str(self.path), format=ox.RdfFormat.N_TRIPLES)).trace()
                for name in ("g", "blank", "types", "labels", "pref", "comments", "sub", "eq", "_canon"):
                    setattr(self._all, name, type(getattr(self._all, name))())
            return self._all

    def _expression(self, node_id):
        if self.graph.edges:
            return super()._expression(node_id)
        with self._lock:
            traced = next((t for t in reversed(self._traces.values()) if node_id in t.owner_of), None)
        tracer = traced or self._whole_trace()
        owner = tracer.owner_of.get(node_id)
        if owner is None:
            return None
        if node_id in tracer.blank_of:
            return owner, tracer.blank_of[node_id], False
        return owner, tracer.value_of[node_id], True


# ---------------------------------------------------------------------------------------- one process

def rss_mb() -> float:
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096 / 2**20


def p95(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(len(ordered) * 0.95))]


def one(way: str, what: str, instance: str, oid: str, extra: str) -> None:
    """One measurement in this fresh process; prints a JSON line."""
    from app import create_app
    from mixing_kb.core.ontologies import explorer as explorer_module

    if way == "baseline":
        explorer_module.Details = StoreDetails  # type: ignore[misc]
    app = create_app({"INSTANCE_PATH": instance})
    client = app.test_client()
    base = f"/api/ontologies/{oid}"
    # the explored ontology, its index read (not timed), and no part drawn
    assert client.get(base + "/search", query_string={"q": "class 1"}).status_code == 200
    asked = json.loads(extra)
    out: dict[str, Any] = {}

    def get(url: str, **query: str) -> float:
        t0 = time.perf_counter()
        response = client.get(url, query_string=query)
        seconds = time.perf_counter() - t0
        assert response.status_code == 200, (url, query, response.status_code)
        return seconds

    if what in ("class", "expression"):
        first = asked["classes"][0] if what == "class" else asked["expressions"][0]
        before, cpu = rss_mb(), time.process_time()
        out["first_s"] = get(base + "/entity", id=first)
        out["first_cpu_s"] = time.process_time() - cpu  # all the process's threads: less shaken by neighbours
        out["rss_mb"] = rss_mb() - before
        classes = [get(base + "/entity", id=c) for c in asked["classes"][1:]]
        exprs = [get(base + "/entity", id=x) for x in asked["expressions"][1:]]
        out["class_median_ms"], out["class_p95_ms"] = statistics.median(classes) * 1e3, p95(classes) * 1e3
        out["expr_median_ms"], out["expr_p95_ms"] = statistics.median(exprs) * 1e3, p95(exprs) * 1e3
    elif what == "contend":
        foci = asked["foci"]
        for c in foci[:3]:
            get(base + "/graph", focus=c)  # warm
        quiet = [get(base + "/graph", focus=c) for c in foci]
        done = threading.Event()

        def build() -> None:
            app.test_client().get(base + "/entity", query_string={"id": asked["classes"][0]})
            done.set()

        t0 = time.perf_counter()
        thread = threading.Thread(target=build)
        thread.start()
        busy = []
        while not done.is_set():
            for c in foci:
                busy.append(get(base + "/graph", focus=c))
                if done.is_set():
                    break
        thread.join()
        out["build_s"] = time.perf_counter() - t0
        out["quiet_median_ms"], out["quiet_max_ms"] = statistics.median(quiet) * 1e3, max(quiet) * 1e3
        out["busy_median_ms"], out["busy_max_ms"] = statistics.median(busy) * 1e3, max(busy) * 1e3
        out["busy_n"] = len(busy)
    print("RESULT " + json.dumps(out))


def run(way: str, what: str, instance: Path, oid: str, asked: dict) -> dict:
    done = subprocess.run([sys.executable, __file__, "--one", way, what, str(instance), oid, json.dumps(asked)],
                          capture_output=True, text=True, cwd=ROOT)
    line = next((x for x in done.stdout.splitlines() if x.startswith("RESULT ")), None)
    if line is None:
        raise SystemExit(f"{way} {what} failed:\n{done.stdout}\n{done.stderr}")
    return json.loads(line[len("RESULT "):])


# ---------------------------------------------------------------------------------------- weights

def weights() -> None:
    """The bytes a traced class, a label, a noted owner and a hierarchy class hold, by tracemalloc."""
    import gc
    import tracemalloc

    from mixing_kb.core.ontologies.explorer import Explorer
    from mixing_kb.core.ontologies.hierarchy import BYTES_PER_CLASS, Hierarchy
    from mixing_kb.core.ontologies.store import OntologyStore
    from mixing_kb.core.ontologies.synthetic import generate

    store = OntologyStore(Path(tempfile.mkdtemp(prefix="details-weights-")) / "o")
    record = store.add(generate(20_000, seed=5, expressions_per_class=1.0), filename="w.owl")
    explored = Explorer(store, max_triples=1000).get(record.id)
    details = explored.details(store.ntriples_path(record.id))
    classes = [f"{SYN}C{i}" for i in range(0, 20_000, 7)]

    def measure(fn) -> int:
        gc.collect()
        tracemalloc.start()
        kept = fn()
        gc.collect()
        size = tracemalloc.get_traced_memory()[0]
        tracemalloc.stop()
        del kept
        return size

    traced = [c for c in classes[:256] if details._owner_trace(c) is not None]
    details._traces.clear()
    print(f"a traced class: {measure(lambda: [details._owner_trace(c) for c in traced]) / len(traced):.0f} bytes")
    props = [f"{SYN}C{i}" for i in range(1, 20_000, 3)]
    details.graph = type(details.graph)()  # labels looked up, not the graph's
    print(f"a label: {measure(lambda: [details.label(p) for p in props]) / len(props):.0f} bytes")
    searched = measure(lambda: details._search("x:0000000000000000"))  # not found: every class traced
    print(f"a noted owner: {searched / len(details.owners):.0f} bytes (of {len(details.owners)})")
    assert explored.hood is not None
    index = explored.hood.index
    hierarchy = Hierarchy(index, {i: nd.label for i, nd in explored.index.graph.nodes.items()})
    arrays = hierarchy.nbytes - BYTES_PER_CLASS * len(hierarchy)
    total = measure(lambda: Hierarchy(index, {i: nd.label for i, nd in explored.index.graph.nodes.items()}))
    print(f"a hierarchy class beside its arrays: {(total - arrays) / len(hierarchy):.0f} bytes")


# ---------------------------------------------------------------------------------------- main

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--classes", type=int, default=CLASSES)
    parser.add_argument("--requests", type=int, default=100, help="timed /entity requests of each kind")
    parser.add_argument("--no-slow", action="store_true", help="leave out the baseline's expression-first")
    parser.add_argument("--weights", action="store_true", help="measure the tracemalloc constants and stop")
    parser.add_argument("--one", nargs=5, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        one(*args.one)
        return 0
    if args.weights:
        weights()
        return 0

    import graph as graph_bench
    from app import create_app

    folder = Path(tempfile.mkdtemp(prefix="details-bench-"))
    graph_bench.HUGE_CLASSES = args.classes
    path = graph_bench.huge_turtle(folder)
    app = create_app({"INSTANCE_PATH": str(folder / "instance")})
    client = app.test_client()
    with open(path, "rb") as f:
        answer = client.post("/api/ontologies", data={"file": (f, path.name)}, content_type="multipart/form-data")
    oid = answer.get_json()["id"]
    print(f"{path.name}: {answer.get_json()['stats']}")
    rng = random.Random(7)
    classes = [f"{SYN}C{rng.randrange(args.classes)}" for _ in range(args.requests + 1)]
    foci = [f"{SYN}C{rng.randrange(args.classes)}" for _ in range(20)]
    expressions: list[str] = []
    for c in foci + classes:  # expression and value nodes as the graph draws them
        part = client.get(f"/api/ontologies/{oid}/graph", query_string={"focus": c}).get_json()
        expressions += [n["id"] for n in part["nodes"] if n["kind"] in ("expression", "value")
                        and n["id"] not in expressions]
        if len(expressions) > args.requests:
            break
    rng.shuffle(expressions)
    asked = {"classes": classes, "expressions": expressions[:args.requests + 1], "foci": foci}
    del app, client

    results: dict[str, dict[str, dict]] = {"project": {}, "baseline": {}}
    for way in ("project", "baseline"):
        for what in ("class", "expression", "contend"):
            if way == "baseline" and what == "expression" and args.no_slow:
                continue
            results[way][what] = run(way, what, folder / "instance", oid, asked)
            print(f"{way:8} {what:10} {results[way][what]}", flush=True)

    project, baseline = results["project"], results["baseline"]
    print()

    def line(name: str, new: float, old: float | None, unit: str = "s") -> None:
        ratio = f"{old / new:6.1f}x" if old else "   n/a"
        print(f"{name:52} project {new:9.3f} {unit}   baseline {old if old is not None else float('nan'):9.3f} {unit}"
              f"   ratio {ratio}")

    line("first /entity of a class (s)", project["class"]["first_s"], baseline["class"]["first_s"])
    line("  its CPU time (s)", project["class"]["first_cpu_s"], baseline["class"]["first_cpu_s"])
    line("  memory it kept (RSS MB)", project["class"]["rss_mb"], baseline["class"]["rss_mb"], "MB")
    old_expr = baseline.get("expression", {}).get("first_s")
    line("first /entity of an expression node, none drawn (s)", project["expression"]["first_s"], old_expr)
    line("  its CPU time (s)", project["expression"]["first_cpu_s"],
         baseline.get("expression", {}).get("first_cpu_s"))
    line("  memory it kept (RSS MB)", project["expression"]["rss_mb"], baseline.get("expression", {}).get("rss_mb"),
         "MB")
    for key, name in (("class_median_ms", "/entity of a class, median (ms)"), ("class_p95_ms", "  p95 (ms)"),
                      ("expr_median_ms", "/entity of an expression node, median (ms)"), ("expr_p95_ms", "  p95 (ms)")):
        line(name, project["class"][key], baseline["class"][key], "ms")
    line("/graph?focus= alone, median (ms)", project["contend"]["quiet_median_ms"],
         baseline["contend"]["quiet_median_ms"], "ms")
    line("/graph?focus= during the first /entity, median (ms)", project["contend"]["busy_median_ms"],
         baseline["contend"]["busy_median_ms"], "ms")
    line("/graph?focus= during the first /entity, slowest (ms)", project["contend"]["busy_max_ms"],
         baseline["contend"]["busy_max_ms"], "ms")
    return report([
        ("the first /entity of a class within 2 s", project["class"]["first_s"] < 2),
        ("the first /entity of an expression node within 2 s", project["expression"]["first_s"] < 2),
        ("/graph?focus= within 300 ms while the first /entity builds", project["contend"]["busy_max_ms"] < 300),
    ])


if __name__ == "__main__":
    sys.exit(main())
