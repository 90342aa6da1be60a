"""OWL class expressions and data ranges, given as RDF triples with blank nodes, written in Manchester syntax.

Terms are plain data: an IRI is a str, a blank node a str starting with "_:", a literal anything with
``value``, ``datatype`` and ``language`` (a pyoxigraph Literal, or the Literal tuple here). A blank node
is described by a mapping (or a callable) from its key to ``{predicate IRI: [objects]}``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

from ..namespaces import OWL, RDF, RDFS, XSD, local_name

__all__ = ["Literal", "Manchester", "manchester", "literal"]

FIRST, REST, NIL = RDF + "first", RDF + "rest", RDF + "nil"
ON_PROPERTY, INVERSE = OWL + "onProperty", OWL + "inverseOf"
_QUANTIFIERS = {OWL + "someValuesFrom": "some", OWL + "allValuesFrom": "only"}
_CARDINALITIES = {
    OWL + "minQualifiedCardinality": "min", OWL + "maxQualifiedCardinality": "max",
    OWL + "qualifiedCardinality": "exactly",
    OWL + "minCardinality": "min", OWL + "maxCardinality": "max", OWL + "cardinality": "exactly",
}
_FACETS = {
    XSD + "minInclusive": ">=", XSD + "minExclusive": ">", XSD + "maxInclusive": "<=", XSD + "maxExclusive": "<",
    XSD + "length": "length", XSD + "minLength": "minLength", XSD + "maxLength": "maxLength",
    XSD + "pattern": "pattern", RDF + "langRange": "langRange",
}
_BUILTIN = {OWL + "Thing": "owl:Thing", OWL + "Nothing": "owl:Nothing", RDFS + "Literal": "rdfs:Literal",
            RDF + "PlainLiteral": "rdf:PlainLiteral", RDF + "langString": "rdf:langString",
            RDF + "XMLLiteral": "rdf:XMLLiteral", OWL + "real": "owl:real", OWL + "rational": "owl:rational"}
# Literals Manchester syntax writes bare, when their text has the form it reads back as that datatype.
_BARE = {XSD + "integer": re.compile(r"[+-]?\d+"), XSD + "decimal": re.compile(r"[+-]?\d*\.\d+")}
_SIMPLE_NAME = re.compile(r"[^\s()\[\]{},'\"^@<>=]+")
_KEYWORDS = frozenset({"some", "only", "value", "min", "max", "exactly", "Self", "and", "or", "not", "inverse",
                       "that", "integer", "decimal", "float", "string"})
MAX_DEPTH = 64
MAX_ITEMS = 10_000


class Literal(NamedTuple):
    """A literal as plain data."""

    value: str
    datatype: str | None = None
    language: str | None = None


Namer = Callable[[str, str], str]  # (IRI, role: class, property, individual, datatype) -> the name shown


def _short(iri: str, role: str) -> str:
    if iri in _BUILTIN:
        return _BUILTIN[iri]
    if iri.startswith(XSD):
        return "xsd:" + iri[len(XSD):]
    return local_name(iri) or iri


def _datatype(lit: Any) -> str | None:
    dt = getattr(lit, "datatype", None)
    return getattr(dt, "value", dt)


def literal(lit: Any) -> str:
    """A literal in Manchester syntax: 0.14, 3, "x", "x"@en, "1"^^xsd:int."""
    text = str(lit.value)
    lang = getattr(lit, "language", None)
    quoted = '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if lang:
        return f"{quoted}@{lang}"
    dt = _datatype(lit)
    if dt is None or dt == XSD + "string":
        return quoted
    bare = _BARE.get(dt)
    if bare is not None and bare.fullmatch(text):
        return text
    return f"{quoted}^^{_short(dt, 'datatype')}"


class _Text(NamedTuple):
    text: str
    atomic: bool  # needs no parentheses as an operand or filler


def _is_blank(term: Any) -> bool:
    return isinstance(term, str) and term.startswith("_:")


class Manchester:
    """Writes terms in Manchester syntax, describing blank nodes with describe and naming IRIs with name."""

    def __init__(self, describe: Mapping[str, Mapping[str, Sequence]] | Callable[[str], Mapping | None],
                 name: Namer | None = None) -> None:
        self._describe = describe.get if isinstance(describe, Mapping) else describe
        self._name = name or _short

    def __call__(self, term: Any) -> str:
        return self._write(term, frozenset(), 0, "class").text

    def data_range(self, term: Any) -> str:
        """A term standing for a data range (a datatype, or a blank datatype restriction or combination)."""
        return self._write(term, frozenset(), 0, "datatype").text

    # ------------------------------------------------------------------ helpers

    def describe(self, key: str) -> Mapping[str, Sequence]:
        return self._describe(key) or {}

    def name(self, iri: str, role: str) -> str:
        if iri in _BUILTIN or iri.startswith(XSD):
            return _short(iri, role)
        shown = self._name(iri, role) or _short(iri, role)
        if _SIMPLE_NAME.fullmatch(shown) and shown not in _KEYWORDS:
            return shown
        return "'" + shown.replace("'", "\\'") + "'"

    def items(self, head: Any) -> list:
        """The members of an RDF list; stops at a cycle, a missing cell or a non-list tail."""
        out: list = []
        seen: set = set()
        while _is_blank(head) and head not in seen and len(out) < MAX_ITEMS:
            seen.add(head)
            cell = self.describe(head)
            first = cell.get(FIRST)
            if first:
                out.append(first[0])
            rest = cell.get(REST)
            head = rest[0] if rest else NIL
        return out

    @staticmethod
    def _one(b: Mapping[str, Sequence], pred: str) -> Any:
        values = b.get(pred)
        return values[0] if values else None

    # ------------------------------------------------------------------ writing

    def _write(self, term: Any, seen: frozenset, depth: int, role: str) -> _Text:
        if term is None:
            return _Text("?", True)
        if not isinstance(term, str):
            return _Text(literal(term), True)
        if not term.startswith("_:"):
            return _Text(self.name(term, role), True)
        if term in seen or depth > MAX_DEPTH:
            return _Text("…", True)
        seen = seen | {term}
        b = self.describe(term)
        one = self._one
        for pred, word in ((OWL + "intersectionOf", "and"), (OWL + "unionOf", "or")):
            if pred in b:
                members = [self._write(m, seen, depth + 1, role) for m in self.items(one(b, pred))]
                if not members:
                    return _Text("owl:Thing" if word == "and" else "owl:Nothing", True)
                if len(members) == 1:
                    return members[0]
                return _Text(f" {word} ".join(m.text if m.atomic else f"({m.text})" for m in members), False)
        for pred in (OWL + "complementOf", OWL + "datatypeComplementOf"):
            if pred in b:
                inner = self._write(one(b, pred), seen, depth + 1, "datatype" if "datatype" in pred else role)
                return _Text("not " + (inner.text if inner.atomic else f"({inner.text})"), True)
        if OWL + "oneOf" in b:
            members = self.items(one(b, OWL + "oneOf"))
            return _Text("{" + ", ".join(self._write(m, seen, depth + 1, "individual").text for m in members) + "}",
                         True)
        if OWL + "onDatatype" in b:
            base = self._write(one(b, OWL + "onDatatype"), seen, depth + 1, "datatype").text
            facets = []
            for cell in self.items(one(b, OWL + "withRestrictions")):
                fb = self.describe(cell) if _is_blank(cell) else {}
                for facet, sign in _FACETS.items():
                    value = one(fb, facet)
                    if value is not None:
                        facets.append(f"{sign} {self._write(value, seen, depth + 1, 'datatype').text}")
            return _Text(f"{base}[{', '.join(facets)}]", True)
        if ON_PROPERTY in b:
            return self._restriction(b, seen, depth)
        if INVERSE in b:
            return _Text(self._property(term, seen, depth), True)
        return _Text("?", True)  # a blank node that is no expression this writer knows

    def _property(self, prop: Any, seen: frozenset, depth: int) -> str:
        if _is_blank(prop) and depth <= MAX_DEPTH and prop not in seen:
            inner = self._one(self.describe(prop), INVERSE)
            if inner is not None:
                return "inverse " + self._property(inner, seen | {prop}, depth + 1)
        return self._write(prop, seen, depth + 1, "property").text

    def _restriction(self, b: Mapping[str, Sequence], seen: frozenset, depth: int) -> _Text:
        one = self._one
        prop = self._property(one(b, ON_PROPERTY), seen, depth)
        filler_role = "datatype" if OWL + "onDataRange" in b else "class"

        def filler(term: Any) -> str:
            text = self._write(term, seen, depth + 1, filler_role if filler_role == "datatype" else self._guess(term))
            return text.text if text.atomic else f"({text.text})"

        for pred, word in _QUANTIFIERS.items():
            if pred in b:
                return _Text(f"{prop} {word} {filler(one(b, pred))}", False)
        if OWL + "hasValue" in b:
            value = one(b, OWL + "hasValue")
            shown = self._write(value, seen, depth + 1, "individual").text
            return _Text(f"{prop} value {shown}", False)
        if OWL + "hasSelf" in b:
            return _Text(f"{prop} Self", False)
        for pred, word in _CARDINALITIES.items():
            if pred in b:
                count = one(b, pred)
                number = str(count.value) if hasattr(count, "value") else str(count)
                on = one(b, OWL + "onClass") if OWL + "onClass" in b else one(b, OWL + "onDataRange")
                tail = f" {filler(on)}" if on is not None else ""
                return _Text(f"{prop} {word} {number}{tail}", False)
        return _Text(f"{prop} ?", False)

    @staticmethod
    def _guess(term: Any) -> str:
        if isinstance(term, str) and (term.startswith(XSD) or term in (RDFS + "Literal", RDF + "PlainLiteral")):
            return "datatype"
        return "class"


def manchester(term: Any, describe: Mapping[str, Mapping[str, Sequence]] | Callable[[str], Mapping | None],
               name: Namer | None = None) -> str:
    """The term written in Manchester syntax."""
    return Manchester(describe, name)(term)
