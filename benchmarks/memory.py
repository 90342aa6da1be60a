"""Memory of the production setup under a big upload: each worker's RSS before, after the graph, after delete.

Starts `mixing-kb serve` (gunicorn, 2 gthread workers; the console script's main, from this checkout)
on a free loopback port with its instance folder in a temporary directory, uploads a synthetic N-Triples
ontology of about a million triples (made here, under the 100 MB upload limit), asks for its graph and a
neighbourhood, deletes it, and prints the time and size of the graph answer and every worker's RSS (VmRSS
in /proc/<pid>/status of gunicorn's children) at each step. The baseline is the same ontology's whole
graph built the old way in this process: parse, build_graph, to_vis, orjson, timed and sized the same way.

    python benchmarks/memory.py                   # about 1M triples
    python benchmarks/memory.py --classes 20000   # smaller
    python benchmarks/memory.py --weights         # the per-item byte estimates, measured with tracemalloc
"""

from __future__ import annotations

import argparse
import gc
import http.client
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import tracemalloc
import uuid
from pathlib import Path
from urllib.parse import quote

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
REAL = ROOT / "tests" / "data" / "ontologies"


def ntriples(classes: int) -> bytes:
    """A synthetic ontology (mixing_kb.core.ontologies.synthetic) as N-Triples, about 16 triples a class,
    its blank nodes named _:b1, _:b2… so that a million triples fit the upload limit of 100 MB."""
    import pyoxigraph as ox

    from mixing_kb.core.ontologies.synthetic import generate

    blanks: dict[str, str] = {}
    lines = []
    for quad in ox.parse(generate(classes), format=ox.RdfFormat.RDF_XML):
        parts = []
        for term in (quad.subject, quad.predicate, quad.object):
            if isinstance(term, ox.BlankNode):
                parts.append(blanks.setdefault(term.value, f"_:b{len(blanks)}"))
            else:
                parts.append(str(term))
        lines.append(" ".join(parts) + " .\n")
    return "".join(lines).encode()


# ---------------------------------------------------------------- the server


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except FileNotFoundError:
        return []
    return [int(x) for x in text.split()]


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def _request(port: int, method: str, path: str, body: bytes | None = None, headers: dict | None = None,
             timeout: float = 600) -> tuple[int, bytes, float]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    t0 = time.perf_counter()
    conn.request(method, path, body=body, headers=headers or {})
    response = conn.getresponse()
    data = response.read()
    seconds = time.perf_counter() - t0
    conn.close()
    return response.status, data, seconds


def _multipart(name: str, data: bytes) -> tuple[bytes, dict]:
    boundary = uuid.uuid4().hex
    head = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{name}\"\r\n"
            "Content-Type: application/n-triples\r\n\r\n").encode()
    body = head + data + f"\r\n--{boundary}--\r\n".encode()
    return body, {"Content-Type": f"multipart/form-data; boundary={boundary}"}


def _workers(server: subprocess.Popen) -> list[int]:
    pids = _children(server.pid)
    # the console script may run gunicorn's arbiter as the process itself or as its only child
    if len(pids) == 1 and _children(pids[0]):
        pids = _children(pids[0])
    return sorted(pids)


def _all_workers(server: subprocess.Popen, port: int, workers: int) -> list[int]:
    """Wait for the server to answer and for its workers to be up, and have each of them read the bundled graph."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if _request(port, "GET", "/api/ontologies", timeout=30)[0] == 200 and len(_workers(server)) == workers:
                break
        except OSError:
            pass
        time.sleep(0.2)
    else:
        raise SystemExit("the server did not start")
    for _ in range(4 * workers):  # a warm server: each worker has imported everything and drawn one graph
        _request(port, "GET", "/api/ontologies/mixing/graph")
    return _workers(server)


def _rss(pids: list[int]) -> list[float]:
    return [round(_rss_mb(p), 1) for p in pids]


_SCRIPT = "import sys; from mixing_kb.web.console import main; sys.argv[0] = 'mixing-kb'; main()"  # the script


def serve_and_measure(data: bytes, workers: int = 2) -> dict:
    port = _free_port()
    with tempfile.TemporaryDirectory() as instance:
        env = dict(os.environ, MIXING_INSTANCE_PATH=instance, PYTHONPATH=str(ROOT))
        server = subprocess.Popen(
            [sys.executable, "-c", _SCRIPT, "serve", "--port", str(port), "--workers", str(workers)],
            env=env, cwd=instance, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        )
        try:
            pids = _all_workers(server, port, workers)
            steps = {"before": _rss(pids)}
            body, headers = _multipart("big.nt", data)
            status, answer, upload_s = _request(port, "POST", "/api/ontologies", body, headers)
            if status != 201:
                raise SystemExit(f"upload: {status} {answer[:300]!r}")
            oid = json.loads(answer)["id"]
            steps["after upload"] = _rss(pids)
            graphs = []
            for _ in range(workers):  # round robin is not promised: ask until each worker has likely answered
                status, graph, seconds = _request(port, "GET", f"/api/ontologies/{oid}/graph")
                if status != 200:
                    raise SystemExit(f"graph: {status} {graph[:300]!r}")
                graphs.append((seconds, len(graph)))
            steps["after graph"] = _rss(pids)
            focus = json.loads(graph)["nodes"][1]["id"]
            path = f"/api/ontologies/{oid}/graph?focus={quote(focus, safe='')}&depth=2"
            status, near, near_s = _request(port, "GET", path)
            if status != 200:
                raise SystemExit(f"focus: {status} {near[:300]!r}")
            steps["after focus"] = _rss(pids)
            status = _request(port, "DELETE", f"/api/ontologies/{oid}")[0]
            if status != 204:
                raise SystemExit(f"delete: {status}")
            steps["after delete"] = _rss(pids)
            # the worker that did not delete it drops it at its next request after its sweep interval
            time.sleep(6)
            for _ in range(4 * workers):
                _request(port, "GET", "/api/ontologies/mixing/graph")
            steps["+ requests"] = _rss(pids)
            partial = json.loads(graph)
            return {"upload_s": upload_s, "graphs": graphs, "rss": steps, "pids": pids,
                    "partial": partial.get("partial"), "left_out": partial.get("left_out"),
                    "nodes": len(partial["nodes"]), "focus_s": near_s, "focus_bytes": len(near)}
        finally:
            server.terminate()
            try:
                server.wait(30)
            except subprocess.TimeoutExpired:
                server.kill()


def baseline(data: bytes) -> dict:
    """The whole graph built the old way in this process: parse, build_graph, to_vis, orjson."""
    import orjson
    import pyoxigraph as ox

    from mixing_kb.core.ontologies.graph import build_graph

    before = _rss_mb(os.getpid())
    t0 = time.perf_counter()
    triples = [q.triple for q in ox.parse(data, format=ox.RdfFormat.N_TRIPLES)]
    t1 = time.perf_counter()
    graph = build_graph(triples)
    body = orjson.dumps(graph.to_vis())
    t2 = time.perf_counter()
    return {"parse_s": t1 - t0, "graph_s": t2 - t1, "bytes": len(body), "nodes": len(graph.nodes),
            "edges": len(graph.edges), "rss_gain_mb": _rss_mb(os.getpid()) - before, "triples": len(triples)}


# ---------------------------------------------------------------- the byte estimates


def _traced(build):
    gc.collect()
    tracemalloc.start()
    start = tracemalloc.get_traced_memory()[0]
    value = build()
    gc.collect()
    used = tracemalloc.get_traced_memory()[0] - start
    tracemalloc.stop()
    return value, used


def weights(classes: int) -> None:
    """Bytes a triple, a graph element, an index row: the measurements behind the constants of the code."""
    import pyoxigraph as ox

    from mixing_kb.core.ontologies.explorer import Explored
    from mixing_kb.core.ontologies.graph import build_graph
    from mixing_kb.core.ontologies.loading import load_bytes
    from mixing_kb.core.ontologies.neighbourhood import TripleIndex, skeleton
    from mixing_kb.core.ontologies.query_builder import QueryBuilder
    from mixing_kb.core.ontologies.search import ClassIndex

    cases = [(name, (REAL / name).read_bytes()) for name in ("SOMA-HOME.owl", "general_import.owl", "DUL.owl")]
    cases.append((f"synthetic {classes} classes", ntriples(classes)))
    print(f"{'ontology':28} {'triples':>8} {'B/triple':>9} {'elements':>9} {'B/element':>10} "
          f"{'rows':>8} {'terms':>7} {'index MB':>9} {'estimate':>9} {'B/class':>8}")
    for name, data in cases:
        triples = load_bytes(data, filename=name if name.endswith(".owl") else "x.nt").triples
        kept, tuple_bytes = _traced(lambda ts=triples: tuple(ox.Triple(t.subject, t.predicate, t.object) for t in ts))
        del kept
        explored, graph_bytes = _traced(lambda ts=triples: _whole(ts, build_graph, Explored, ClassIndex, QueryBuilder))
        elements = len(explored.graph.nodes) + len(explored.graph.edges)
        del explored
        index, index_bytes = _traced(lambda ts=triples: TripleIndex(ts))
        sk, sk_bytes = _traced(lambda i=index: ClassIndex(skeleton(i)))
        print(f"{name:28} {len(triples):8} {tuple_bytes / len(triples):9.0f} {elements:9} "
              f"{graph_bytes / elements:10.0f} {len(index):8} {len(index.named):7} {index_bytes / 1e6:9.1f} "
              f"{index.nbytes / 1e6:9.1f} {sk_bytes / max(1, len(sk.ids)):8.0f}")


def _whole(triples, build_graph, explored, class_index, query_builder):
    graph = build_graph(triples)
    return explored(graph=graph, index=class_index(graph), builder=query_builder(graph), hood=None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--classes", type=int, default=63_000, help="synthetic classes (63,000: about 1M triples)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--weights", action="store_true", help="measure the byte estimates instead")
    args = parser.parse_args()
    if args.weights:
        weights(min(args.classes, 20_000))
        return
    data = ntriples(args.classes)
    print(f"upload: {len(data) / 1e6:.1f} MB of N-Triples, {args.classes} classes")
    served = serve_and_measure(data, args.workers)
    old = baseline(data)
    print(f"triples: {old['triples']}; upload accepted in {served['upload_s']:.1f} s")
    print(f"whole graph the old way: {old['nodes']} nodes, {old['edges']} edges")
    print(f"{'':34}{'this server':>16}{'old way':>16}{'ratio':>8}")
    seconds = [s for s, _ in served["graphs"]]
    size = served["graphs"][0][1]
    print(f"{'graph answer, seconds':34}{max(seconds):16.2f}{old['parse_s'] + old['graph_s']:16.2f}"
          f"{(old['parse_s'] + old['graph_s']) / max(seconds):7.1f}x")
    print(f"{'graph answer, MB':34}{size / 1e6:16.2f}{old['bytes'] / 1e6:16.2f}{old['bytes'] / size:7.0f}x")
    print(f"{'graph memory, MB (RSS gained)':34}"
          f"{max(a - b for a, b in zip(served['rss']['after graph'], served['rss']['before'], strict=True)):16.0f}"
          f"{old['rss_gain_mb']:16.0f}")
    print(f"partial: {served['partial']}, {served['nodes']} nodes, left out: {served['left_out']}")
    print(f"neighbourhood (depth 2): {served['focus_s']:.2f} s, {served['focus_bytes'] / 1e3:.0f} kB")
    print(f"RSS of each worker (MB), pids {served['pids']}:")
    for step, values in served["rss"].items():
        print(f"  {step:14} " + "  ".join(f"{v:8.1f}" for v in values))


if __name__ == "__main__":
    main()
