"""Inference speed: the compiled fast path in-process and over HTTP, beside the thesis tool's way.

The thesis tool ran HermiT over all SWRL rules for every request and took the first motion class it
found. This script runs that baseline on the same cases (a fresh owlready2 world per request, every
rule, HermiT) and prints p50/p99 latencies, the ratio, and how many answers were not exactly one
motion sequence.

    python benchmarks/inference.py [--rounds 200] [--baseline-cases 35]
"""

from __future__ import annotations

import argparse
import http.client
import json
import statistics
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from goals import report  # noqa: E402

sys.path.insert(0, str(ROOT))

from werkzeug.serving import WSGIRequestHandler, make_server  # noqa: E402

import mixing_kb  # noqa: E402
from app import create_app  # noqa: E402
from mixing_kb.core.knowledge import InferenceRequest  # noqa: E402

CASES = ROOT / "tests" / "data" / "acceptance" / "inference_cases.json"


def load_cases() -> list[dict]:
    cases = json.loads(CASES.read_text(encoding="utf-8"))["cases"]
    return [
        {**{k: c[k] for k in ("task", "ingredients", "tool", "container")},
         "_expected": [m["motion"] for m in c["expected_motions"]]}
        for c in cases
    ]


def request_of(case: dict) -> dict:
    return {k: v for k, v in case.items() if not k.startswith("_")}


def percentile(samples: list[float], q: float) -> float:
    ordered = sorted(samples)
    return ordered[min(len(ordered) - 1, int(round(q / 100 * (len(ordered) - 1))))]


def fmt(seconds: float) -> str:
    return f"{seconds * 1e3:10.3f} ms" if seconds < 10 else f"{seconds:10.2f} s "


def bench_in_process(engine, cases, rounds) -> tuple[list[float], int]:
    """Latencies, and how many answers are the one motion sequence the acceptance cases expect."""
    samples, right = [], 0
    requests = [request_of(c) for c in cases]
    for body in requests:  # warm-up
        engine.infer(InferenceRequest.from_json(body))
    for _ in range(rounds):
        for body in requests:
            t0 = time.perf_counter()
            engine.infer(InferenceRequest.from_json(body))
            samples.append(time.perf_counter() - t0)
    for case, body in zip(cases, requests, strict=True):
        motions = [m.name for m in engine.infer(InferenceRequest.from_json(body)).motions]
        right += motions == case["_expected"]
    return samples, right


class QuietHandler(WSGIRequestHandler):
    def log_request(self, *args, **kwargs):  # one line per request would swamp the figures
        pass


def bench_http(cases, rounds) -> list[float]:
    app = create_app()
    server = make_server("127.0.0.1", 0, app, threaded=True, request_handler=QuietHandler)
    port = server.server_port
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    bodies = [json.dumps(request_of(c)).encode() for c in cases]
    headers = {"Content-Type": "application/json"}
    samples = []
    try:
        for body in bodies:  # warm-up
            conn.request("POST", "/api/infer", body, headers)
            conn.getresponse().read()
        for _ in range(rounds):
            for body in bodies:
                t0 = time.perf_counter()
                conn.request("POST", "/api/infer", body, headers)
                response = conn.getresponse()
                response.read()
                samples.append(time.perf_counter() - t0)
                if response.status != 200:
                    raise SystemExit(f"HTTP {response.status} for {body!r}")
    finally:
        conn.close()
        server.shutdown()
    return samples


def bench_baseline(engine, cases) -> tuple[list[float], int, list[str]]:
    """HermiT over all rules for every request, as the thesis tool's inference builder did."""
    reasoner = engine.reasoner
    names = engine.kb.names
    samples, conflicts, notes = [], 0, []
    for case in cases:
        task = names["task"].resolve(case["task"]).term.iri
        ingredients = [names["ingredient"].resolve(i).term.iri for i in case["ingredients"]]
        t0 = time.perf_counter()
        reasoned = reasoner.classify(task, ingredients, rule=None)
        samples.append(time.perf_counter() - t0)
        found = sorted({r.inferred.rsplit("#", 1)[-1] for r in reasoned})
        if len(found) > 1:
            conflicts += 1
            notes.append(f"{case['task']} {'+'.join(case['ingredients'])}: {', '.join(found)}")
    return samples, conflicts, notes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=200, help="passes over the cases for the fast path")
    parser.add_argument("--baseline-cases", type=int, default=None,
                        help="how many cases the baseline runs (default all)")
    args = parser.parse_args(argv)

    cases = load_cases()
    engine = mixing_kb.engine()
    print(f"{len(cases)} cases; fast path {args.rounds} rounds each")

    fast, single = bench_in_process(engine, cases, args.rounds)
    api = bench_http(cases, max(1, args.rounds // 4))
    base_cases = cases[: args.baseline_cases] if args.baseline_cases else cases
    base, conflicts, notes = bench_baseline(engine, base_cases)

    rows = [
        ("fast path, in-process", fast),
        ("fast path, HTTP /api/infer", api),
        ("thesis way: HermiT, all rules", base),
    ]
    print(f"\n{'':32}{'n':>7}{'p50':>14}{'p99':>14}{'mean':>14}")
    for name, samples in rows:
        print(f"{name:32}{len(samples):>7}{fmt(percentile(samples, 50))}{fmt(percentile(samples, 99))}"
              f"{fmt(statistics.fmean(samples))}")
    ratio = percentile(base, 50) / percentile(fast, 50)
    ratio_api = percentile(base, 50) / percentile(api, 50)
    print(f"\nspeed-up p50, in-process: {ratio:,.0f}x   over HTTP: {ratio_api:,.0f}x")
    print(f"exactly one motion sequence, the expected one: fast path {single}/{len(cases)}; "
          f"thesis way gave one motion class for {len(base_cases) - conflicts}/{len(base_cases)} "
          f"({conflicts} with conflicting motion classes)")
    for note in notes:
        print(f"  conflict  {note}")
    goals = [
        ("at least 1000x faster (p50, in-process)", ratio >= 1000),
        ("p50 under 1 ms in-process", percentile(fast, 50) < 1e-3),
        ("exactly one answer every time", single == len(cases)),
    ]
    return report(goals)


if __name__ == "__main__":
    sys.exit(main())
