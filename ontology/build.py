"""Build mixing_kb/ontology/mixing.owl (RDF/XML) from src/mixing.ttl and the SWRL rules in src/rules.swrl.

    python ontology/build.py           write mixing.owl
    python ontology/build.py --check   exit 1 if mixing.owl is not what the sources give
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
import warnings
from pathlib import Path

from rdflib import BNode, Graph, Literal, Namespace, URIRef
from rdflib.collection import Collection
from rdflib.namespace import DCTERMS, RDF, RDFS

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "src" / "mixing.ttl"
RULES = HERE / "src" / "rules.swrl"
# shipped in the package; ontology/mixing.owl links to it
TARGET = HERE.parent / "mixing_kb" / "ontology" / "mixing.owl"

MIX = Namespace("http://www.ease-crc.org/ont/mixing#")
SWRL = Namespace("http://www.w3.org/2003/11/swrl#")
VAR = Namespace("urn:swrl#")

_RULE = re.compile(r"^(?P<name>[A-Za-z_][\w]*)\s*:\s*(?P<body>.+?)\s*->\s*(?P<head>.+)$")
_ATOM = re.compile(r"^(?P<pred>[A-Za-z_][\w]*)\(\s*(?P<args>[^)]*)\)$")


class RuleSyntaxError(ValueError):
    """A line of rules.swrl that is not a rule the builder understands."""


def _resolve(graph: Graph, name: str) -> URIRef:
    """The one class or property of the source whose IRI ends in ``#name``."""
    hits = {
        s
        for s in graph.subjects(RDF.type, None)
        if isinstance(s, URIRef) and str(s).rsplit("#", 1)[-1] == name
    }
    if len(hits) != 1:
        raise RuleSyntaxError(f"{name!r} names {len(hits)} terms of the source, not one")
    return hits.pop()


def _atoms(graph: Graph, text: str) -> list[tuple[URIRef, list[str]]]:
    atoms = []
    for part in text.split("^"):
        match = _ATOM.match(part.strip())
        if not match:
            raise RuleSyntaxError(f"cannot read atom {part.strip()!r}")
        args = [a.strip() for a in match["args"].split(",")]
        if not all(re.fullmatch(r"\?\w+", a) for a in args) or len(args) not in (1, 2):
            raise RuleSyntaxError(f"atom {part.strip()!r} needs one or two ?variables")
        atoms.append((_resolve(graph, match["pred"]), [a[1:] for a in args]))
    return atoms


def _atom_list(graph: Graph, atoms: list[tuple[URIRef, list[str]]]) -> BNode:
    nodes = []
    for pred, args in atoms:
        atom = BNode()
        variables = [VAR[a] for a in args]
        for v in variables:
            graph.add((v, RDF.type, SWRL.Variable))
        if len(args) == 1:
            graph.add((atom, RDF.type, SWRL.ClassAtom))
            graph.add((atom, SWRL.classPredicate, pred))
            graph.add((atom, SWRL.argument1, variables[0]))
        else:
            graph.add((atom, RDF.type, SWRL.IndividualPropertyAtom))
            graph.add((atom, SWRL.propertyPredicate, pred))
            graph.add((atom, SWRL.argument1, variables[0]))
            graph.add((atom, SWRL.argument2, variables[1]))
        nodes.append(atom)
    head = BNode()
    Collection(graph, head, nodes)
    return head


def add_rules(graph: Graph, text: str) -> int:
    """Add every rule of a rules.swrl text to the graph as SWRL RDF; return how many."""
    pending: dict[str, list[str]] = {"source": [], "comment": []}
    count = 0
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("@"):
            key, _, value = line[1:].partition(" ")
            if key not in pending or not value.strip():
                raise RuleSyntaxError(f"line {number}: unknown or empty annotation {line!r}")
            pending[key].append(value.strip())
            continue
        match = _RULE.match(line)
        if not match:
            raise RuleSyntaxError(f"line {number}: not a rule: {line!r}")
        rule = MIX[match["name"]]
        if (rule, RDF.type, SWRL.Imp) in graph:
            raise RuleSyntaxError(f"line {number}: rule {match['name']} defined twice")
        graph.add((rule, RDF.type, SWRL.Imp))
        graph.add((rule, RDFS.label, Literal(match["name"])))
        graph.add((rule, SWRL.body, _atom_list(graph, _atoms(graph, match["body"]))))
        graph.add((rule, SWRL.head, _atom_list(graph, _atoms(graph, match["head"]))))
        for value in pending["source"]:
            graph.add((rule, DCTERMS.source, Literal(value)))
        for value in pending["comment"]:
            graph.add((rule, RDFS.comment, Literal(value, lang="en")))
        pending = {"source": [], "comment": []}
        count += 1
    return count


def build() -> Graph:
    """The whole ontology as one rdflib graph."""
    graph = Graph()
    graph.parse(SOURCE, format="turtle")
    add_rules(graph, RULES.read_text(encoding="utf-8"))
    graph.bind("", MIX)
    graph.bind("swrl", SWRL)
    return graph


def _stable(graph: Graph) -> Graph:
    """The same graph with blank nodes named by where they hang and what they hold, triples added
    in sorted order, so that the same sources always give the same file."""
    out = Graph()
    for prefix, ns in graph.namespaces():
        out.bind(prefix, ns, override=True)
    names: dict[BNode, BNode] = {}

    def content(node, seen=()) -> str:
        parts = []
        for p, o in graph.predicate_objects(node):
            inner = content(o, seen + (node,)) if isinstance(o, BNode) and o not in seen else o.n3()
            parts.append(f"{p.n3()} [{inner}]")
        return "\n".join(sorted(parts))

    def name(node):
        if not isinstance(node, BNode):
            return node
        if node not in names:
            names[node] = None  # guards a cycle of blank nodes; this ontology's are trees
            refs = sorted(f"{(name(s) or s).n3()} {p.n3()}" for s, p in graph.subject_predicates(node))
            key = content(node) + "\n<-" + "\n".join(refs)
            names[node] = BNode("b" + hashlib.sha1(key.encode()).hexdigest()[:16])
        return names[node]

    triples = [(name(s) or s, p, name(o) or o) for s, p, o in graph]
    for s, p, o in sorted(triples, key=lambda t: tuple(x.n3() for x in t)):
        out.add((s, p, o))
    return out


def serialize(graph: Graph) -> str:
    graph = _stable(graph)
    # rdflib's pretty-xml walks subjects and properties in hash order; give it sorted ones.
    key = lambda node: node.n3()  # noqa: E731
    graph.subjects = lambda *a, **k: iter(sorted(set(Graph.subjects(graph, *a, **k)), key=key))
    graph.predicate_objects = lambda *a, **k: iter(
        sorted(Graph.predicate_objects(graph, *a, **k), key=lambda po: (key(po[0]), key(po[1])))
    )
    with warnings.catch_warnings():
        # rdflib warns about every rdf:List head it nests, though nothing is lost (is_current checks).
        warnings.simplefilter("ignore", UserWarning)
        text = graph.serialize(format="pretty-xml")
    head, sep, body = text.partition("\n>\n")
    first, *declarations = head.split("\n")
    return "\n".join([first, *sorted(declarations, key=lambda d: (not d.strip().startswith("<"), d))]) + sep + body


def is_current() -> bool:
    """Whether the committed mixing.owl holds exactly what the sources give."""
    if not TARGET.exists():
        return False
    return TARGET.read_text(encoding="utf-8") == serialize(build())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that mixing.owl is current")
    args = parser.parse_args(argv)
    if args.check:
        if is_current():
            print(f"{TARGET.name} is current")
            return 0
        print(f"{TARGET.name} differs from its sources: run python ontology/build.py", file=sys.stderr)
        return 1
    TARGET.write_text(serialize(build()), encoding="utf-8")
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
