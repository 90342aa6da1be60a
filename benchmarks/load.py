"""Load on the production server: `mixing-kb serve` on loopback, driven by wrk (or a Python client), for
/api/infer and for graph requests; throughput, latency percentiles and errors.

    python benchmarks/load.py                   # 20 s per endpoint, 2 workers x 8 threads
    python benchmarks/load.py --duration 5      # quicker

Goal on two cores: at least 500 inference requests per second, p99 under 50 ms, no errors.
The server and the load generator share the machine, so the figures are a floor.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from goals import report  # noqa: E402

INFER = [
    {"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"},
    {"task": "beat", "ingredients": ["eggs", "sugar"], "tool": "fork", "container": "small bowl"},
    {"task": "fold", "ingredients": ["butter"], "tool": "wooden spoon", "container": "salad bowl"},
    {"task": "whisk", "ingredients": ["milk", "eggs", "flour"], "tool": "whisk", "container": "salad bowl"},
]

WRK_SCRIPT = """
local bodies = %s
local i = 0
request = function()
  i = i %% #bodies + 1
  return wrk.format("POST", "/api/infer", {["Content-Type"] = "application/json"}, bodies[i])
end
done = function(summary, latency, requests)
  local errors = summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout
  io.write(string.format("JSON {\\"requests\\": %%d, \\"errors\\": %%d, \\"status\\": %%d, " ..
    "\\"p50\\": %%f, \\"p90\\": %%f, \\"p99\\": %%f, \\"mean\\": %%f, \\"seconds\\": %%f}\\n",
    summary.requests, errors, summary.errors.status,
    latency:percentile(50), latency:percentile(90), latency:percentile(99), latency.mean, summary.duration / 1e6))
end
"""

GET_SCRIPT = """
done = function(summary, latency, requests)
  local errors = summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout
  io.write(string.format("JSON {\\"requests\\": %d, \\"errors\\": %d, \\"status\\": %d, " ..
    "\\"p50\\": %f, \\"p90\\": %f, \\"p99\\": %f, \\"mean\\": %f, \\"seconds\\": %f}\\n",
    summary.requests, errors, summary.errors.status,
    latency:percentile(50), latency:percentile(90), latency:percentile(99), latency.mean, summary.duration / 1e6))
end
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(workers: int, threads: int, instance: Path) -> tuple[subprocess.Popen, int]:
    port = free_port()
    env = {**os.environ, "MIXING_INSTANCE_PATH": str(instance)}
    cmd = [sys.executable, "-m", "mixing_kb.web.console", "serve", "--port", str(port), "--workers", str(workers),
           "--threads", str(threads)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
            conn.request("GET", "/api/ontologies/mixing/graph")
            if conn.getresponse().status == 200:
                return proc, port
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("mixing-kb serve did not start within 60 s")


def warm(port: int, paths: list[str], *, connections: int) -> None:
    """Ask for every path from many connections at once until all answer 200: every worker has built its graph.

    A cold worker builds an ontology's graph once, admitting a few waiters and answering the rest
    503 busy; that start-up is not what the benchmark measures.
    """
    def ask(path: str, out: list) -> None:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
            conn.request("GET", path)
            out.append(conn.getresponse().status)
        except OSError:
            out.append(None)

    for _ in range(100):
        statuses: list = []
        threads = [threading.Thread(target=ask, args=(p, statuses)) for p in paths for _ in range(connections)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if all(s == 200 for s in statuses):
            return
        time.sleep(0.2)
    raise SystemExit("the graph and search did not answer 200 from every worker")


def wrk(port: int, path: str, script: str, *, duration: int, connections: int, threads: int) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".lua", delete=False) as f:
        f.write(script)
    try:
        done = subprocess.run(["wrk", "-t", str(threads), "-c", str(connections), "-d", f"{duration}s", "--latency",
                               "-s", f.name, f"http://127.0.0.1:{port}{path}"],
                              capture_output=True, text=True, timeout=duration + 60)
    finally:
        os.unlink(f.name)
    match = re.search(r"^JSON (\{.*\})$", done.stdout, re.M)
    if not match:
        raise SystemExit(f"wrk gave no figures:\n{done.stdout}\n{done.stderr}")
    out = json.loads(match.group(1))
    for key in ("p50", "p90", "p99", "mean"):
        out[key] /= 1000.0  # microseconds to milliseconds
    out["rps"] = out["requests"] / out["seconds"]
    return out


def python_client(port: int, path: str, bodies: list[bytes] | None, *, duration: int, connections: int) -> dict:
    """A bounded keep-alive client in threads, for machines without wrk."""
    latencies: list[float] = []
    errors = 0
    lock = threading.Lock()
    stop = time.time() + duration

    def run(k: int) -> None:
        nonlocal errors
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        mine, bad, i = [], 0, k
        while time.time() < stop:
            i += 1
            t0 = time.perf_counter()
            try:
                if bodies:
                    conn.request("POST", path, bodies[i % len(bodies)], {"Content-Type": "application/json"})
                else:
                    conn.request("GET", path)
                response = conn.getresponse()
                response.read()
                if response.status != 200:
                    bad += 1
            except OSError:
                bad += 1
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            mine.append((time.perf_counter() - t0) * 1000)
        with lock:
            latencies.extend(mine)
            errors += bad

    workers = [threading.Thread(target=run, args=(k,)) for k in range(connections)]
    t0 = time.time()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    seconds = time.time() - t0
    ordered = sorted(latencies)
    pick = lambda q: ordered[min(len(ordered) - 1, int(q / 100 * len(ordered)))]  # noqa: E731
    return {"requests": len(ordered), "errors": errors, "status": 0, "p50": pick(50), "p90": pick(90), "p99": pick(99),
            "mean": statistics.fmean(ordered), "seconds": seconds, "rps": len(ordered) / seconds}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=int, default=20)
    parser.add_argument("--connections", type=int, default=16)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--threads", type=int, default=8)
    args = parser.parse_args(argv)

    instance = Path(tempfile.mkdtemp(prefix="load-instance-"))
    proc, port = start_server(args.workers, args.threads, instance)
    use_wrk = shutil.which("wrk") is not None
    print(f"mixing-kb serve: {args.workers} workers x {args.threads} threads on 127.0.0.1:{port}; "
          f"load: {'wrk' if use_wrk else 'Python client'}, {args.connections} connections, {args.duration} s each")
    try:
        warm(port, ["/api/ontologies/mixing/graph", "/api/ontologies/mixing/search?q=whi"],
             connections=args.connections)
        bodies = [json.dumps(b) for b in INFER]
        rows = []
        for name, path, post in (("POST /api/infer", "/api/infer", True),
                                 ("GET /api/ontologies/mixing/graph", "/api/ontologies/mixing/graph", False),
                                 ("GET /api/ontologies/mixing/search?q=whi", "/api/ontologies/mixing/search?q=whi",
                                  False)):
            if use_wrk:
                script = WRK_SCRIPT % ("{" + ", ".join(json.dumps(b) for b in bodies) + "}") if post else GET_SCRIPT
                result = wrk(port, path, script, duration=args.duration, connections=args.connections, threads=2)
            else:
                result = python_client(port, path, [b.encode() for b in bodies] if post else None,
                                       duration=args.duration, connections=args.connections)
            rows.append((name, result))
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)

    print(f"\n{'endpoint':40}{'req/s':>9}{'p50 ms':>9}{'p90 ms':>9}{'p99 ms':>9}{'errors':>8}{'non-2xx':>9}")
    for name, r in rows:
        print(f"{name:40}{r['rps']:9.0f}{r['p50']:9.2f}{r['p90']:9.2f}{r['p99']:9.2f}{r['errors']:8d}{r['status']:9d}")
    infer = rows[0][1]
    goals = [
        (f"at least 500 inference requests per second ({infer['rps']:.0f})", infer["rps"] >= 500),
        (f"p99 under 50 ms ({infer['p99']:.1f} ms)", infer["p99"] < 50),
        ("no errors", all(r["errors"] == 0 and r["status"] == 0 for _, r in rows)),
    ]
    return report(goals)


if __name__ == "__main__":
    sys.exit(main())
