"""How parsing time grows with the input: every syntax, every shape of file that once grew faster than it.

For each shape (many attributes on one element, one long literal, many prefixes, ...) and syntax,
the file is built at 1x, 2x and 4x its base size and read twice: by the project's loader
(load_bytes, with its pre-checks) and by the bare parser alone (pyoxigraph or py-horned-owl), the
baseline. Linear growth is a ratio of about 4 from 1x to 4x; quadratic, 16. A shape the loader
refuses on purpose (a 4xx) shows the reason instead of a time for the parse.

    python3 benchmarks/parsing.py              # every case, the best of 2 runs
    python3 benchmarks/parsing.py --only rdfxml --scale 0.5
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import pyhornedowl  # noqa: E402
import pyoxigraph as ox  # noqa: E402

from goals import report  # noqa: E402
from mixing_kb.core.errors import MixingError  # noqa: E402
from mixing_kb.core.ontologies.loading import load_bytes  # noqa: E402

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
OWL = "http://www.w3.org/2002/07/owl#"
EX = "http://x.org/"
XML_HEAD = f'<?xml version="1.0"?>\n<rdf:RDF xmlns:rdf="{RDF}" xmlns:owl="{OWL}" xmlns:ex="{EX}"'
OWX_HEAD = f'<?xml version="1.0"?>\n<Ontology xmlns="{OWL}" ontologyIRI="{EX}o"'
TTL_HEAD = f"@prefix ex: <{EX}> .\n@prefix owl: <{OWL}> .\n"
OFN_HEAD = f"Prefix(ex:=<{EX}>)\nOntology(<{EX}o>\n"
OMN_HEAD = f"Prefix: ex: <{EX}>\nOntology: <{EX}o>\n"
OBO_HEAD = "format-version: 1.2\nontology: x\n\n"
_RDF_FORMATS = {"rdfxml": ox.RdfFormat.RDF_XML, "turtle": ox.RdfFormat.TURTLE, "ntriples": ox.RdfFormat.N_TRIPLES,
                "n3": ox.RdfFormat.N3, "trig": ox.RdfFormat.TRIG, "jsonld": ox.RdfFormat.JSON_LD}
_HORNED = {"owlxml": "owx", "ofn": "ofn", "omn": "omn", "obo": "obo"}
EXTENSIONS = {"rdfxml": "rdf", "turtle": "ttl", "ntriples": "nt", "n3": "n3", "trig": "trig", "jsonld": "jsonld",
              "owlxml": "owx", "ofn": "ofn", "omn": "omn", "obo": "obo"}


def xml(attrs: str, body: str) -> bytes:
    return f"{XML_HEAD}{attrs}>\n{body}\n</rdf:RDF>\n".encode()


def owx(attrs: str, body: str) -> bytes:
    return f"{OWX_HEAD}{attrs}>\n{body}\n</Ontology>\n".encode()


def turtle(body: str) -> bytes:
    return (TTL_HEAD + body + "\n").encode()


def jsonld(body: str, context: str = "") -> bytes:
    return ('{"@context": {"ex": "' + EX + '"' + context + '}, "@graph": [' + body + "]}").encode()


def ofn(body: str, prefixes: str = "") -> bytes:
    return (prefixes + OFN_HEAD + body + "\n)\n").encode()


def omn(body: str, prefixes: str = "") -> bytes:
    return (prefixes + OMN_HEAD + body + "\n").encode()


def obo(body: str) -> bytes:
    return (OBO_HEAD + body + "\n").encode()


def nt(body: str) -> bytes:
    return (body + "\n").encode()


V = "v"  # one short literal
OWX_CLASS = '<Declaration><Class IRI="http://x.org/C"/></Declaration>'
OFN_CLASS = "Declaration(Class(ex:C))"

# shape -> syntax -> (base size, the file at size n)
CASES: dict[str, dict[str, tuple[int, Callable[[int], bytes]]]] = {
    "many attributes on one element": {
        "rdfxml": (2500, lambda n: xml("", f'<rdf:Description rdf:about="{EX}s" '
                                       + " ".join(f'ex:a{i}="v"' for i in range(n)) + "/>")),
        "owlxml": (2500, lambda n: owx("", '<Declaration><Class IRI="http://x.org/C" '
                                       + " ".join(f'a{i}="v"' for i in range(n)) + "/></Declaration>")),
    },
    "many namespaces on one element": {
        "rdfxml": (2500, lambda n: xml("".join(f' xmlns:p{i}="{EX}{i}#"' for i in range(n)),
                                       f'<rdf:Description rdf:about="{EX}s"><ex:p>v</ex:p></rdf:Description>')),
        "owlxml": (2500, lambda n: owx("".join(f' xmlns:p{i}="{EX}{i}#"' for i in range(n)), OWX_CLASS)),
    },
    "a namespace on each of many elements": {
        "rdfxml": (20000, lambda n: xml("", "\n".join(
            f'<rdf:Description xmlns:q="{EX}q{i}#" rdf:about="{EX}s{i}"><q:p>v</q:p></rdf:Description>'
            for i in range(n)))),
        "owlxml": (10000, lambda n: owx("", "\n".join(
            f'<Declaration xmlns:q="{EX}q{i}#"><Class IRI="{EX}C{i}"/></Declaration>' for i in range(n)))),
    },
    "namespaces in an XML literal": {
        "rdfxml": (400, lambda n: xml("".join(f' xmlns:p{i}="{EX}{i}#"' for i in range(n)),
                                      f'<rdf:Description rdf:about="{EX}s"><ex:p rdf:parseType="Literal">'
                                      + "<b/>" * n + "</ex:p></rdf:Description>")),
    },
    "many internal entities": {
        "rdfxml": (4000, lambda n: ('<?xml version="1.0"?><!DOCTYPE rdf:RDF ['
                                    + "".join(f'<!ENTITY e{i} "v{i}">' for i in range(n)) + "]>").encode()
                   + xml("", "".join(f'<rdf:Description rdf:about="{EX}s{i}"><ex:p>&e{i};</ex:p></rdf:Description>'
                                     for i in range(n))).split(b"?>", 1)[1]),
    },
    "a head full of unclosed comments": {
        "rdfxml": (1000, lambda n: b'<?xml version="1.0"?>' + b"<!--" * n),
    },
    "one long literal": {
        "rdfxml": (2_000_000, lambda n: xml("", f'<rdf:Description rdf:about="{EX}s"><ex:p>{"a" * n}</ex:p>'
                                            "</rdf:Description>")),
        "owlxml": (2_000_000, lambda n: owx("", OWX_CLASS + '<AnnotationAssertion><AnnotationProperty '
                                            f'IRI="{EX}p"/><IRI>{EX}C</IRI><Literal>{"a" * n}</Literal>'
                                            "</AnnotationAssertion>")),
        "turtle": (2_000_000, lambda n: turtle(f'ex:s ex:p "{"a" * n}" .')),
        "ntriples": (2_000_000, lambda n: nt(f'<{EX}s> <{EX}p> "{"a" * n}" .')),
        "jsonld": (2_000_000, lambda n: jsonld('{"@id": "ex:s", "ex:p": "' + "a" * n + '"}')),
        "ofn": (2_000_000, lambda n: ofn(OFN_CLASS + f'\nAnnotationAssertion(ex:p ex:C "{"a" * n}")')),
        "omn": (2_000_000, lambda n: omn(f'AnnotationProperty: ex:p\nClass: ex:C\n    Annotations: ex:p "{"a" * n}"')),
        "obo": (2_000_000, lambda n: obo(f'[Term]\nid: X:1\nname: x\ndef: "{"a" * n}" []')),
    },
    "one long line of many statements": {
        "rdfxml": (40000, lambda n: xml("", "".join(f'<rdf:Description rdf:about="{EX}s{i}" ex:p="v"/>'
                                                    for i in range(n)))),
        "turtle": (40000, lambda n: turtle(" ".join(f"ex:s{i} ex:p ex:o{i} ." for i in range(n)))),
        "jsonld": (40000, lambda n: jsonld(",".join(f'{{"@id": "ex:s{i}", "ex:p": "v"}}' for i in range(n)))),
        "ofn": (20000, lambda n: ofn(" ".join(f"Declaration(Class(ex:C{i}))" for i in range(n)))),
    },
    "one long IRI": {
        "rdfxml": (2_000_000, lambda n: xml("", f'<rdf:Description rdf:about="{EX}{"a" * n}" ex:p="v"/>')),
        "owlxml": (2_000_000, lambda n: owx("", f'<Declaration><Class IRI="{EX}{"a" * n}"/></Declaration>')),
        "turtle": (2_000_000, lambda n: turtle(f"<{EX}{'a' * n}> ex:p ex:o .")),
        "ntriples": (2_000_000, lambda n: nt(f"<{EX}{'a' * n}> <{EX}p> <{EX}o> .")),
        "jsonld": (2_000_000, lambda n: jsonld('{"@id": "' + EX + "a" * n + '", "ex:p": "v"}')),
        "ofn": (2_000_000, lambda n: ofn(f"Declaration(Class(<{EX}{'a' * n}>))")),
        "omn": (2_000_000, lambda n: omn(f"Class: <{EX}{'a' * n}>")),
    },
    "one long prefixed name": {
        "turtle": (2_000_000, lambda n: turtle(f"ex:{'a' * n} ex:p ex:o .")),
        "n3": (2_000_000, lambda n: turtle(f"ex:{'a' * n} ex:p ex:o . {{ ex:a ex:b ex:c }} => {{ ex:a ex:b ex:d }} .")),
        "ofn": (2_000_000, lambda n: ofn(f"Declaration(Class(ex:{'a' * n}))")),
        "omn": (2_000_000, lambda n: omn(f"Class: ex:{'a' * n}")),
    },
    "one long prefix": {
        "turtle": (2_000_000, lambda n: turtle(f"@prefix {'p' * n}: <{EX}> .\n{'p' * n}:s ex:p ex:o .")),
        "ofn": (2_000_000, lambda n: ofn(f"Declaration(Class({'p' * n}:C))", f"Prefix({'p' * n}:=<{EX}>)\n")),
    },
    "one long blank-node label": {
        "turtle": (2_000_000, lambda n: turtle(f"_:{'b' * n} ex:p ex:o .")),
        "ntriples": (2_000_000, lambda n: nt(f"_:{'b' * n} <{EX}p> <{EX}o> .")),
        "trig": (2_000_000, lambda n: turtle(f"ex:g {{ _:{'b' * n} ex:p ex:o . }}")),
    },
    "many prefixes": {
        "rdfxml": (5000, lambda n: xml("".join(f' xmlns:p{i}="{EX}{i}#"' for i in range(n)),
                                       "".join(f'<rdf:Description rdf:about="{EX}s{i}"><p{i}:p>v</p{i}:p>'
                                               "</rdf:Description>" for i in range(n)))),
        "turtle": (20000, lambda n: turtle("".join(f"@prefix p{i}: <{EX}{i}#> .\n" for i in range(n))
                                           + "\n".join(f"p{i}:s p{i}:p p{i}:o ." for i in range(n)))),
        "trig": (20000, lambda n: turtle("".join(f"@prefix p{i}: <{EX}{i}#> .\n" for i in range(n))
                                         + "ex:g {\n" + "\n".join(f"p{i}:s p{i}:p p{i}:o ." for i in range(n))
                                         + "\n}")),
        "jsonld": (5000, lambda n: jsonld(",".join(f'{{"@id": "p{i}:s", "p{i}:p": "v"}}' for i in range(n)),
                                          "".join(f', "p{i}": "{EX}{i}#"' for i in range(n)))),
        "ofn": (5000, lambda n: ofn("\n".join(f"Declaration(Class(p{i}:C))" for i in range(n)),
                                    "".join(f"Prefix(p{i}:=<{EX}{i}#>)\n" for i in range(n)))),
        "omn": (2000, lambda n: omn("\n".join(f"Class: p{i}:C" for i in range(n)),
                                    "".join(f"Prefix: p{i}: <{EX}{i}#>\n" for i in range(n)))),
    },
    "many statements about one subject": {
        "rdfxml": (20000, lambda n: xml("", f'<rdf:Description rdf:about="{EX}s">'
                                        + "".join(f"<ex:p{i}>v</ex:p{i}>" for i in range(n)) + "</rdf:Description>")),
        "turtle": (40000, lambda n: turtle("ex:s " + " ;\n  ".join(f"ex:p{i} ex:o{i}" for i in range(n)) + " .")),
        "n3": (40000, lambda n: turtle("ex:s " + " ;\n  ".join(f"ex:p{i} ex:o{i}" for i in range(n))
                                       + " .\n{ ex:a ex:b ex:c } => { ex:a ex:b ex:d } .")),
        "jsonld": (20000, lambda n: jsonld('{"@id": "ex:s", ' + ", ".join(f'"ex:p{i}": "v"' for i in range(n)) + "}")),
        "omn": (5000, lambda n: omn("ObjectProperty: ex:p\nClass: ex:C\n    SubClassOf: "
                                    + ", ".join(f"ex:p some ex:D{i}" for i in range(n)))),
        "obo": (10000, lambda n: obo("[Term]\nid: X:1\nname: x\n" + "".join(f"synonym: \"s{i}\" EXACT []\n"
                                                                            for i in range(n)))),
    },
    "one long comment": {
        "rdfxml": (2_000_000, lambda n: xml("", f"<!-- {'c' * n} -->\n<rdf:Description rdf:about='{EX}s' ex:p='v'/>")),
        "owlxml": (2_000_000, lambda n: owx("", f"<!-- {'c' * n} -->\n{OWX_CLASS}")),
        "turtle": (2_000_000, lambda n: turtle(f"# {'c' * n}\nex:s ex:p ex:o .")),
        "ntriples": (2_000_000, lambda n: nt(f"<{EX}s> <{EX}p> <{EX}o> . # {'c' * n}")),
        "ofn": (2_000_000, lambda n: ofn(f"# {'c' * n}\n{OFN_CLASS}")),
        "omn": (2_000_000, lambda n: omn(f"Class: ex:C\n# {'c' * n}\n")),
        "obo": (2_000_000, lambda n: obo(f"[Term]\nid: X:1\nname: x ! {'c' * n}")),
    },
    "many language tags": {
        "rdfxml": (20000, lambda n: xml("", f'<rdf:Description rdf:about="{EX}s">'
                                        + "".join(f'<ex:p xml:lang="x-l{i}">v</ex:p>' for i in range(n))
                                        + "</rdf:Description>")),
        "turtle": (40000, lambda n: turtle("\n".join(f'ex:s ex:p "v"@x-l{i} .' for i in range(n)))),
        "jsonld": (20000, lambda n: jsonld('{"@id": "ex:s", "ex:p": ['
                                           + ", ".join(f'{{"@value": "v", "@language": "x-l{i}"}}' for i in range(n))
                                           + "]}")),
        "ofn": (10000, lambda n: ofn(OFN_CLASS + "\n" + "\n".join(f'AnnotationAssertion(ex:p ex:C "v"@x-l{i})'
                                                                   for i in range(n)))),
    },
}


def bare(fmt: str, data: bytes) -> None:
    """The parser alone, without the loader's checks."""
    if fmt in _HORNED:
        pyhornedowl.open_ontology_from_string(data.decode("utf-8"), _HORNED[fmt])
    else:
        list(ox.parse(input=data, format=_RDF_FORMATS[fmt], base_iri="http://upload.invalid/"))


def loader(fmt: str, data: bytes) -> None:
    load_bytes(data, filename="upload." + EXTENSIONS[fmt])


def timed(run: Callable[[str, bytes], None], fmt: str, data: bytes, repeat: int) -> tuple[float, str]:
    """The best time of repeat runs, and what ended them when not a parse: a refusal's reason or an error."""
    best, outcome = float("inf"), ""
    for _ in range(repeat):
        start = time.perf_counter()
        try:
            run(fmt, data)
            outcome = ""
        except MixingError as exc:
            outcome = f"{exc.status} {exc.fields.get('reason', exc.code)}"
        except BaseException as exc:  # py-horned-owl's panics, pyoxigraph's MemoryError: the baseline's lot
            if isinstance(exc, KeyboardInterrupt):
                raise
            outcome = type(exc).__name__
        best = min(best, time.perf_counter() - start)
    return best, outcome


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2, help="runs per size, the best kept (default 2)")
    parser.add_argument("--scale", type=float, default=1.0, help="multiplies every base size (default 1)")
    parser.add_argument("--only", default="", help="only the shapes or syntaxes whose name holds this")
    parser.add_argument("--no-baseline", action="store_true", help="time the loader only")
    args = parser.parse_args(argv)
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start; best of {args.repeat}\n")
    print(f"{'shape':38}{'syntax':10}{'base':>10}  {'who':8}{'1x s':>8}{'2x s':>8}{'4x s':>8}{'4x/1x':>7}  outcome")
    worst: list[tuple[float, str]] = []
    for shape, syntaxes in CASES.items():
        for fmt, (base, make) in syntaxes.items():
            if args.only and args.only not in shape and args.only != fmt:
                continue
            base = max(1, int(base * args.scale))
            files = [make(base * k) for k in (1, 2, 4)]
            for who, run in (("loader", loader), ("bare", bare)):
                if who == "bare" and args.no_baseline:
                    continue
                results = [timed(run, fmt, data, args.repeat) for data in files]
                seconds = [s for s, _ in results]
                ratio = seconds[2] / max(seconds[0], 1e-4)
                outcome = results[-1][1] or "parsed"
                print(f"{shape:38}{fmt:10}{base:>10}  {who:8}" + "".join(f"{s:8.3f}" for s in seconds)
                      + f"{ratio:7.1f}  {outcome}", flush=True)
                if who == "loader":
                    # below 0.2 s the ratio is mostly noise; above, linear growth gives about 4
                    worst.append((ratio if seconds[2] > 0.2 else 1.0, f"{shape}, {fmt}"))
    ratio, name = max(worst)
    return report([(f"the loader grows at most 6 times from 1x to 4x the input (worst {ratio:.1f}: {name})",
                    ratio <= 6.0)])


if __name__ == "__main__":
    sys.exit(main())
