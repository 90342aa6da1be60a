"""Starvation under a SPARQL attack: `mixing-kb serve` (2 workers x 8 threads) on loopback, a big
uploaded ontology, 16 clients looping a runaway query while a probe loops /api/infer; once with
admission control and once without it (MIXING_EXPENSIVE_MAX=0), side by side.

    python benchmarks/starvation.py                 # 20 s per run
    python benchmarks/starvation.py --duration 10

Goals on two cores: the probe's p99 under 100 ms during the attack, and every heavy query answered
within its time limit plus 1 s. The attackers ignore Retry-After and ask again at once (unless
--polite). The probe is also timed for 3 s before the attack, for scale on a shared machine.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from goals import report  # noqa: E402

HEAVY = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f }"
LIMIT_S = 10.0  # the server's default SPARQL_TIMEOUT_S, which the heavy queries run under
INFER = json.dumps({"task": "stir", "ingredients": ["milk", "flour"], "tool": "whisk", "container": "pot"})
PROBE_TIMEOUT_S = 30.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request(port: int, method: str, path: str, body: bytes | None = None, *, headers: dict | None = None,
            timeout: float = 120.0) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request(method, path, body, headers or {"Content-Type": "application/json"})
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def start_server(instance: Path, *, workers: int, threads: int, admission: bool) -> tuple[subprocess.Popen, int]:
    port = free_port()
    env = {**os.environ, "MIXING_INSTANCE_PATH": str(instance), "PYTHONPATH": str(ROOT)}
    if not admission:
        env["MIXING_EXPENSIVE_MAX"] = "0"
    cmd = [sys.executable, "-c", "from mixing_kb.web.console import main; main()", "serve",
           "--port", str(port), "--workers", str(workers), "--threads", str(threads)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if request(port, "GET", "/api/vocabulary", timeout=2)[0] == 200:
                return proc, port
        except OSError:
            time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    raise SystemExit("mixing-kb serve did not start within 60 s")


def upload(port: int, data: bytes) -> str:
    boundary = "----starvation-benchmark"
    form = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"big.owl\"\r\n"
            "Content-Type: application/rdf+xml\r\n\r\n").encode() + data + f"\r\n--{boundary}--\r\n".encode()
    status, body = request(port, "POST", "/api/ontologies", form,
                           headers={"Content-Type": f"multipart/form-data; boundary={boundary}"})
    if status != 201:
        raise SystemExit(f"the upload failed: {status} {body[:300]!r}")
    return json.loads(body)["id"]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q / 100 * len(ordered)))] if ordered else float("nan")


def attackers(port: int, ontology_id: str, clients: int, duration: float, polite: bool, out) -> None:
    """In a process of its own, so that the probe shares no interpreter lock with them: clients loop HEAVY."""
    stop = time.monotonic() + duration
    heavy: list[tuple[int, float]] = []
    lock = threading.Lock()
    body = json.dumps({"query": HEAVY}).encode()
    path = f"/api/ontologies/{ontology_id}/sparql"

    def attacker() -> None:
        mine = []
        while time.monotonic() < stop:
            t0 = time.monotonic()
            try:
                status, _ = request(port, "POST", path, body)
            except OSError:
                status = 0
            mine.append((status, time.monotonic() - t0))
            if polite and status == 503:
                time.sleep(1.0)  # the Retry-After the server gives
        with lock:
            heavy.extend(mine)

    threads = [threading.Thread(target=attacker) for _ in range(clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    out.put(heavy)


def attack(port: int, ontology_id: str, *, clients: int, duration: float, polite: bool) -> dict:
    """clients loop HEAVY for duration seconds while one probe loops /api/infer; what each saw."""
    import multiprocessing

    quiet = probe_for(port, 3.0)[0]  # the same probe without the attack, for scale on a shared machine
    context = multiprocessing.get_context("spawn")
    out = context.Queue()
    attacking = context.Process(target=attackers, args=(port, ontology_id, clients, duration + 1.0, polite, out))
    attacking.start()
    time.sleep(1.0)  # the attack under way before the probe starts
    probe, probe_failures = probe_for(port, duration)
    heavy = out.get(timeout=300)
    attacking.join(30)
    return {"heavy": heavy, "probe": probe, "probe_failures": probe_failures, "quiet": quiet}


def probe_for(port: int, duration: float) -> tuple[list[float], Counter]:
    """POST /api/infer in a loop, one at a time, for duration seconds: latencies in ms and failures."""
    stop = time.monotonic() + duration
    probe: list[float] = []
    probe_failures: Counter = Counter()

    def prober() -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=PROBE_TIMEOUT_S)
        while time.monotonic() < stop:
            t0 = time.monotonic()
            try:
                conn.request("POST", "/api/infer", INFER, {"Content-Type": "application/json"})
                response = conn.getresponse()
                response.read()
                if response.status != 200:
                    probe_failures[response.status] += 1
            except OSError:
                probe_failures["timeout or error"] += 1
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=PROBE_TIMEOUT_S)
            probe.append((time.monotonic() - t0) * 1000)
            time.sleep(0.02)
        conn.close()

    prober()
    return probe, probe_failures


def run(label: str, *, admission: bool, args) -> dict:
    from mixing_kb.core.ontologies.synthetic import generate

    instance = Path(tempfile.mkdtemp(prefix=f"starvation-{label}-"))
    proc, port = start_server(instance, workers=args.workers, threads=args.threads, admission=admission)
    try:
        ontology_id = upload(port, generate(args.classes, seed=1, expressions_per_class=0.6, annotations=True))
        record = json.loads(request(port, "GET", f"/api/ontologies/{ontology_id}")[1])
        triples = record.get("stats", {}).get("triples") or record.get("triples")
        for _ in range(4):  # both server processes' SPARQL workers booted and the store loaded
            request(port, "POST", f"/api/ontologies/{ontology_id}/sparql", b'{"query": "ASK {}"}')
        print(f"{label}: 127.0.0.1:{port}, {args.workers} workers x {args.threads} threads, {triples} triples; "
              f"{args.clients} clients for {args.duration:g} s ...", flush=True)
        out = attack(port, ontology_id, clients=args.clients, duration=args.duration, polite=args.polite)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
    heavy = out["heavy"]
    return {
        "quiet probe p50 ms": percentile(out["quiet"], 50),
        "quiet probe p99 ms": percentile(out["quiet"], 99),
        "probe requests": len(out["probe"]),
        "probe p50 ms": percentile(out["probe"], 50),
        "probe p99 ms": percentile(out["probe"], 99),
        "probe max ms": max(out["probe"], default=float("nan")),
        "probe failures": sum(out["probe_failures"].values()),
        "heavy requests": len(heavy),
        "heavy statuses": dict(sorted(Counter(s for s, _ in heavy).items())),
        "heavy max s": max((t for _, t in heavy), default=float("nan")),
        "heavy 200/422 max s": max((t for s, t in heavy if s in (200, 422)), default=float("nan")),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--clients", type=int, default=16)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--threads", type=int, default=8)
    parser.add_argument("--classes", type=int, default=10_000, help="classes of the synthetic ontology")
    parser.add_argument("--project-only", action="store_true", help="skip the run without admission")
    parser.add_argument("--polite", action="store_true", help="attackers wait the Retry-After of a 503")
    args = parser.parse_args(argv)

    project = run("admission", admission=True, args=args)
    baseline = None if args.project_only else run("baseline", admission=False, args=args)
    print(f"\n{'':24}{'admission':>16}{'no admission':>16}{'ratio':>9}")
    for key, value in project.items():
        base = baseline[key] if baseline else ""
        if isinstance(value, float):
            ratio = f"{base / value:8.1f}x" if baseline and value else ""
            print(f"{key:24}{value:16.2f}{base:16.2f}{ratio:>9}" if baseline else f"{key:24}{value:16.2f}")
        else:
            print(f"{key:24}{value!s:>16}{base!s:>16}")
    print(f"(heavy queries run under the server's limit of {LIMIT_S:g} s; 503 busy and 422 query_timeout are "
          "the answers the limits give)")
    goals = [
        (f"probe p99 under 100 ms during the attack ({project['probe p99 ms']:.1f} ms)",
         project["probe p99 ms"] < 100 and project["probe failures"] == 0),
        (f"every heavy query answered within its limit + 1 s ({project['heavy max s']:.2f} s)",
         project["heavy max s"] <= LIMIT_S + 1),
        ("no 5xx but 503 busy, no dropped connection",
         all(s < 500 or s == 503 for s in project["heavy statuses"]) and 0 not in project["heavy statuses"]),
    ]
    return report(goals)


if __name__ == "__main__":
    sys.exit(main())
