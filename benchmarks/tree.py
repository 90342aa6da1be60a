"""The class tree on a 100,000-class generated ontology: the hierarchy's build and its requests, beside rdflib.

The project: the Hierarchy built from the explorer's compact index of the triples (counts of children,
distinct descendants and parents for every class, cycles folded), then pages of children and paths to
a class, each timed in process and as HTTP requests to the app. The baseline: rdflib holding the same
subClassOf and label triples, counting each class's descendants with transitive_subjects and sorting
one class's children by label. The index itself is built once per upload for the graph's
neighbourhoods (benchmarks/graph.py measures it), so it is not counted here.

    python benchmarks/tree.py              # 100,000 classes
    python benchmarks/tree.py --classes 20000
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from goals import report  # noqa: E402

SUBCLASS = "http://www.w3.org/2000/01/rdf-schema#subClassOf"
LABEL = "http://www.w3.org/2000/01/rdf-schema#label"


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    value = fn(*args, **kwargs)
    return time.perf_counter() - t0, value


def ms(values: list[float]) -> str:
    ordered = sorted(values)
    p95 = ordered[min(len(ordered) - 1, int(len(ordered) * 0.95))]
    return f"median {statistics.median(ordered) * 1000:.2f} ms, p95 {p95 * 1000:.2f} ms"


def p95(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(len(ordered) * 0.95))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--classes", type=int, default=100_000)
    parser.add_argument("--requests", type=int, default=300)
    args = parser.parse_args()

    import pyoxigraph as ox
    import rdflib

    from app import create_app
    from mixing_kb.core.ontologies.hierarchy import Hierarchy
    from mixing_kb.core.ontologies.neighbourhood import TripleIndex, skeleton
    from mixing_kb.core.ontologies.synthetic import generate

    folder = Path(tempfile.mkdtemp(prefix="tree-bench-"))
    path = folder / f"synthetic-{args.classes}.owl"
    path.write_bytes(generate(args.classes, seed=2, expressions_per_class=0.7))
    print(f"{path.name}: {path.stat().st_size / 2**20:.1f} MB of RDF/XML")
    triples = list(ox.parse(path=str(path), format=ox.RdfFormat.RDF_XML))
    index = TripleIndex(triples)
    labels = {i: n.label for i, n in skeleton(index).nodes.items()}
    print(f"{len(triples):,} triples, {len(index.classes):,} classes")

    builds, cpu = [], []
    for _ in range(3):
        c0 = time.process_time()
        seconds, tree = timed(Hierarchy, index, labels)
        cpu.append(time.process_time() - c0)
        builds.append(seconds)
    build = statistics.median(builds)
    # the CPU time too: on two cores shared with other work the wall clock says more about the neighbours
    print(f"\nproject  hierarchy build: median {build:.3f} s of {', '.join(f'{b:.3f}' for b in builds)} "
          f"(CPU {statistics.median(cpu):.3f} s)")
    rng = random.Random(1)
    sample = [rng.choice(tree.iris) for _ in range(args.requests)]
    widest = tree.iris[int(tree.children_count.argmax())]
    top = [timed(tree.children)[0] for _ in range(args.requests)]
    wide = [timed(tree.children, widest, offset=rng.randrange(0, 50), limit=200)[0] for _ in range(args.requests)]
    kids = [timed(tree.children, iri)[0] for iri in sample if tree.children_count[tree.find(iri)]]
    paths = [timed(tree.paths, iri)[0] for iri in sample]
    print(f"project  top classes (page of 200 of {len(tree.top):,}): {ms(top)}")
    print(f"project  children of the widest class ({int(tree.children_count.max()):,}): {ms(wide)}")
    print(f"project  children of {len(kids)} random classes: {ms(kids)}")
    print(f"project  paths to {len(paths)} random classes: {ms(paths)}")

    # the same requests through the app, once the ontology is uploaded and its tree built
    app = create_app({"INSTANCE_PATH": str(folder / "instance")})
    client = app.test_client()
    with path.open("rb") as f:
        upload_s, answer = timed(client.post, "/api/ontologies", data={"file": (f, path.name)},
                                 content_type="multipart/form-data")
    oid = answer.get_json()["id"]
    first_s, _ = timed(client.get, f"/api/ontologies/{oid}/tree")
    http_kids = [timed(client.get, f"/api/ontologies/{oid}/tree", query_string={"parent": iri})[0] for iri in sample]
    http_paths = [timed(client.get, f"/api/ontologies/{oid}/tree/paths", query_string={"iri": iri})[0]
                  for iri in sample]
    print(f"\napp      upload {upload_s:.1f} s; first /tree (index and hierarchy built) {first_s:.2f} s")
    print(f"app      GET /tree?parent= ({len(http_kids)} random classes): {ms(http_kids)}")
    print(f"app      GET /tree/paths?iri= ({len(http_paths)} random classes): {ms(http_paths)}")

    # the baseline: rdflib with the hierarchy's triples alone
    g = rdflib.Graph()
    sub, lab = rdflib.RDFS.subClassOf, rdflib.RDFS.label
    for t in triples:
        p = t.predicate.value
        if p == SUBCLASS and isinstance(t.object, ox.NamedNode):
            g.add((rdflib.URIRef(t.subject.value), sub, rdflib.URIRef(t.object.value)))
        elif p == LABEL and isinstance(t.subject, ox.NamedNode):
            g.add((rdflib.URIRef(t.subject.value), lab, rdflib.Literal(t.object.value)))
    classes = [rdflib.URIRef(iri) for iri in tree.iris]

    def counts() -> list[int]:
        # transitive_subjects yields the class itself first; cycles end it
        return [sum(1 for _ in g.transitive_subjects(sub, c)) - 1 for c in classes]

    baseline_s, theirs = timed(counts)
    agree = sum(1 for i, n in enumerate(theirs) if n == int(tree.descendants_count[i]))
    print(f"\nrdflib   descendant counts by transitive_subjects: {baseline_s:.2f} s "
          f"({agree:,} of {len(classes):,} counts the same as the project's)")

    def children(c):
        return sorted(g.subjects(sub, c), key=lambda s: str(g.value(s, lab) or s).casefold())[:200]

    baseline_kids = [timed(children, rdflib.URIRef(iri))[0] for iri in sample]
    print(f"rdflib   children of {len(baseline_kids)} random classes, sorted by label: {ms(baseline_kids)}")
    widest_s, _ = timed(children, rdflib.URIRef(widest))
    print(f"rdflib   children of the widest class: {widest_s * 1000:.1f} ms")
    print(f"\nratio    descendant counts: rdflib {baseline_s:.2f} s / project {build:.3f} s = "
          f"{baseline_s / build:.0f}x")

    return report([
        (f"hierarchy of {args.classes:,} classes built in under 1 s (median {build:.3f} s)", build < 1.0),
        (f"children and paths requests in milliseconds (HTTP p95 {p95(http_kids) * 1000:.1f} ms and "
         f"{p95(http_paths) * 1000:.1f} ms, under 20 ms)", max(p95(http_kids), p95(http_paths)) < 0.02),
        ("the descendant counts agree with rdflib's", agree == len(classes)),
    ])


if __name__ == "__main__":
    sys.exit(main())
