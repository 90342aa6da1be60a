"""The details of one node of an ontology's graph, as Protégé shows a class: annotations, hierarchy, axioms in
Manchester syntax, the axioms of other entities that use it; for an expression node its owner and its text."""

from __future__ import annotations

import re
import threading
from collections import OrderedDict
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import pyoxigraph as ox

from ..errors import OntologyNotFoundError
from ..namespaces import OWL, RDF, RDFS, SKOS, XSD, local_name
from .graph import (
    _OPAQUE,
    CLASS_TYPES,
    EQUIVALENT,
    IAO_DEFINITION,
    LABEL,
    NOTHING,
    PREF_LABEL,
    PROPERTY_TYPES,
    SUBCLASS,
    SUBPROPERTY,
    THING,
    TYPE,
    OntologyGraph,
    _Builder,
)
from .manchester import Manchester, literal

__all__ = ["Details", "MAX_CHILDREN", "MAX_USED"]

MAX_CHILDREN = 200
MAX_USED = 200
_TRACES = 256  # owners whose expression node ids are kept
OBO = "http://www.geneontology.org/formats/oboInOwl#"
DOMAIN, RANGE = RDFS + "domain", RDFS + "range"
DISJOINT, INVERSE = OWL + "disjointWith", OWL + "inverseOf"
NAMED_INDIVIDUAL, DATATYPE = OWL + "NamedIndividual", RDFS + "Datatype"
_CHARACTERISTICS = {OWL + f"{c}Property": c for c in (
    "Functional", "InverseFunctional", "Transitive", "Symmetric", "Asymmetric", "Reflexive", "Irreflexive")}
# Axioms written as "<subject> <keyword> <object>"; any other predicate on a named subject is an annotation
# (or, for an individual, a property assertion).
KEYWORDS = {
    SUBCLASS: "SubClassOf", EQUIVALENT: "EquivalentTo", DISJOINT: "DisjointWith", DOMAIN: "Domain",
    RANGE: "Range", TYPE: "Type", SUBPROPERTY: "SubPropertyOf", INVERSE: "InverseOf",
    OWL + "equivalentProperty": "EquivalentTo", OWL + "propertyDisjointWith": "DisjointWith",
    OWL + "sameAs": "SameAs", OWL + "differentFrom": "DifferentFrom", OWL + "disjointUnionOf": "DisjointUnionOf",
    OWL + "propertyChainAxiom": "SubPropertyChain", OWL + "hasKey": "HasKey",
}
ANNOTATION_NAMES = {
    LABEL: "label", RDFS + "comment": "comment", IAO_DEFINITION: "definition", SKOS + "definition": "definition",
    PREF_LABEL: "preferred label", SKOS + "altLabel": "alternative label", RDFS + "seeAlso": "see also",
    RDFS + "isDefinedBy": "is defined by", OWL + "deprecated": "deprecated", OWL + "versionInfo": "version info",
    OBO + "hasExactSynonym": "exact synonym", OBO + "hasRelatedSynonym": "related synonym",
    OBO + "hasBroadSynonym": "broad synonym", OBO + "hasNarrowSynonym": "narrow synonym",
    OBO + "hasDbXref": "database cross-reference", OBO + "id": "id", OBO + "inSubset": "in subset",
}
_ANNOTATION_ORDER = {p: i for i, p in enumerate((LABEL, PREF_LABEL, IAO_DEFINITION, SKOS + "definition",
                                                  RDFS + "comment", OBO + "hasExactSynonym"))}


# The store writes numbers in canonical form ("0.30" as 0.3, nonNegativeInteger as integer), which would change
# what is shown and the graph's ids (they hash the literal): literals are kept in it as their text instead.
_KEPT = ox.NamedNode("urn:x-mixing-kb:literal")
_SEP = "\x1f"


# A typed literal of N-Triples; quotes appear nowhere else in that syntax.
_TYPED = re.compile(rb'"((?:[^"\\\n]|\\.)*)"\^\^<([^>\n]*)>')
_CHUNK = 8 << 20


def _kept(match: re.Match) -> bytes:
    return b'"' + match[1] + b"\\u001F" + match[2] + b'"^^<' + _KEPT.value.encode() + b">"


def _load(store: ox.Store, path: Path) -> None:
    """The N-Triples file into the store, its typed literals kept as their text, a few MB at a time; parsed
    apart from the store, whose own loading would rename the blank nodes at every call."""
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
    """A stored term as plain data: IRI str, "_:label" for a blank node, the literal as it was read."""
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


def _is_blank(term: Any) -> bool:
    return isinstance(term, str) and term.startswith("_:")


class _Recorder(dict):
    """The tracer's node table: notes which blank node each expression node is made for."""

    def __init__(self, tracer: _Tracer) -> None:
        super().__init__()
        self.tracer = tracer

    def __setitem__(self, key, value) -> None:
        tracer = self.tracer
        if key.startswith("x:") and key not in self and tracer.context:
            tracer.blank_of.setdefault(key, tracer.context[-1])
            tracer.owner_of.setdefault(key, tracer.current)
        super().__setitem__(key, value)


class _Tracer(_Builder):
    """The graph builder itself, run over some owners' axioms, recording the blank node or value behind each
    expression and value node: the ids are the graph's, because the graph's own code makes them."""

    def __init__(self, triples: Iterable) -> None:
        super().__init__(triples)
        self.context: list[str] = []
        self.blank_of: dict[str, str] = {}
        self.value_of: dict[str, Any] = {}
        self.owner_of: dict[str, str] = {}
        self.current = ""  # the class whose axioms are being traced
        self.g.nodes = _Recorder(self)

    def attach(self, owner, via, expr, depth=0):
        self.context.append(expr)
        try:
            return super().attach(owner, via, expr, depth)
        finally:
            self.context.pop()

    def wrapped(self, owner, via, expr, filler, depth):
        self.context.append(filler)
        try:
            node = super().wrapped(owner, via, expr, filler, depth)
        finally:
            self.context.pop()
        self.blank_of.setdefault(node.id, filler)
        self.owner_of.setdefault(node.id, self.current)
        return node

    def value_node(self, owner, prop, value):
        node = super().value_node(owner, prop, value)
        self.value_of.setdefault(node.id, value)
        self.owner_of.setdefault(node.id, self.current)
        return node

    def trace(self) -> _Tracer:
        """Every expression of every class, hung under it as build() does."""
        for pairs, relation in ((self.sub, "subClassOf"), (self.eq, "equivalentClass")):
            for s, o in pairs:
                if (relation == "subClassOf" and s in (THING, NOTHING)) or not _is_blank(o):
                    continue
                self.current = s
                self.attach(self.class_node(s), relation, o)
        return self


class Details:
    """The /entity answers of one ontology, from its triples in an indexed in-memory store built once."""

    def __init__(self, path: str | Path, graph: OntologyGraph) -> None:
        self.graph = graph  # the whole graph, or the skeleton of a big ontology: labels and hierarchy
        self.path = Path(path)
        self.store = ox.Store()
        _load(self.store, self.path)
        self._labeller = _Builder(())
        self._labels: dict[str, str] = {}
        self._traces: OrderedDict[str, _Tracer] = OrderedDict()
        self._all: _Tracer | None = None
        self._up: dict[str, str] | None = None
        self._lock = threading.Lock()
        self.write = Manchester(self.describe, self.name)

    # ------------------------------------------------------------------ triples

    def out(self, term: Any, predicate: str | None = None) -> Iterator[tuple[str, Any]]:
        pred = ox.NamedNode(predicate) if predicate else None
        for q in self.store.quads_for_pattern(_node(term), pred, None):
            yield q.predicate.value, _term(q.object)

    def into(self, term: Any, predicate: str | None = None) -> Iterator[tuple[Any, str]]:
        pred = ox.NamedNode(predicate) if predicate else None
        for q in self.store.quads_for_pattern(None, pred, _node(term)):
            yield _term(q.subject), q.predicate.value

    def objects(self, term: Any, predicate: str) -> list:
        return [o for _, o in self.out(term, predicate)]

    def describe(self, key: str) -> dict[str, list]:
        props: dict[str, list] = {}
        for p, o in self.out(key):
            props.setdefault(p, []).append(o)
        return props

    def types(self, iri: str) -> set[str]:
        return {o for o in self.objects(iri, TYPE) if isinstance(o, str)}

    # ------------------------------------------------------------------ names

    def label(self, iri: str) -> str:
        node = self.graph.nodes.get(iri)
        if node is not None and node.kind in ("class", "thing"):
            return node.label
        known = self._labels.get(iri)
        if known is None:
            labeller = self._labeller
            labeller.labels = {iri: [o for o in self.objects(iri, LABEL) if isinstance(o, ox.Literal)]}
            labeller.pref = {iri: [o for o in self.objects(iri, PREF_LABEL) if isinstance(o, ox.Literal)]}
            known = labeller.label(iri)
            if iri.startswith(XSD) and known == local_name(iri):
                known = "xsd:" + known
            if len(self._labels) > 100_000:
                self._labels.clear()
            self._labels[iri] = known
        return known

    def name(self, iri: str, role: str) -> str:
        """How Manchester text names an entity: properties by their short name (as the graph's edges), the rest
        by label."""
        if role == "property":
            local = local_name(iri)
            return self.label(iri) if _OPAQUE.match(local) else local
        return self.label(iri)

    def brief(self, iri: str) -> dict:
        return {"id": iri, "label": self.label(iri)}

    # ------------------------------------------------------------------ expression nodes

    def _owner_trace(self, owner: str) -> _Tracer:
        """The expression node ids of one class's axioms."""
        with self._lock:
            hit = self._traces.get(owner)
            if hit is not None:
                self._traces.move_to_end(owner)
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
        tracer = _Tracer(map(_quad, quads)).trace()
        with self._lock:
            self._traces[owner] = tracer
            while len(self._traces) > _TRACES:
                self._traces.popitem(last=False)
        return tracer

    def _whole_trace(self) -> _Tracer:
        """The expression node ids of every class, traced once, for looking up a node by its id."""
        with self._lock:
            if self._all is None:
                # the file, read in its order, as the graph was built from it
                self._all = _Tracer(ox.parse(path=str(self.path), format=ox.RdfFormat.N_TRIPLES)).trace()
                # only the lookups are kept: the graph the tracer built is not needed
                for name in ("g", "blank", "types", "labels", "pref", "comments", "sub", "eq", "_canon"):
                    setattr(self._all, name, type(getattr(self._all, name))())
            return self._all

    def _graph_owner(self, node_id: str) -> str | None:
        """The class an expression or value node hangs from in a whole graph, by its edges."""
        with self._lock:
            if self._up is None:
                up: dict[str, str] = {}
                for edge in self.graph.edges:
                    if edge.target.startswith(("x:", "v:")):
                        up.setdefault(edge.target, edge.source)
                self._up = up
        cur, seen = node_id, set()
        while cur in self._up and cur not in seen:
            seen.add(cur)
            cur = self._up[cur]
        return None if cur == node_id else cur

    def _expression(self, node_id: str) -> tuple[str, Any, bool] | None:
        """(owner class, blank node or value, is a value) of an expression or value node id."""
        if self.graph.edges:  # a whole graph: its edges lead to the owner, whose axioms alone are traced
            owner = self._graph_owner(node_id)
            if owner is None:
                return None
            tracer = self._owner_trace(owner)
        else:
            # most often the class of the node was just asked about, and its axioms are traced already
            with self._lock:
                traced = next((t for t in reversed(self._traces.values()) if node_id in t.owner_of), None)
            tracer = traced or self._whole_trace()
            owner = tracer.owner_of.get(node_id)
        if owner is None or node_id not in tracer.owner_of:
            return None
        if node_id in tracer.blank_of:
            return owner, tracer.blank_of[node_id], False
        return owner, tracer.value_of[node_id], True

    def _ids_of(self, owner: str) -> dict[Any, str]:
        """The expression node id of each blank node of owner's axioms that the graph draws as a node."""
        tracer = self._owner_trace(owner)
        return {blank: nid for nid, blank in tracer.blank_of.items()}

    # ------------------------------------------------------------------ axioms

    def _tops(self, blank: str) -> list[tuple[Any, str, str]]:
        """(subject, predicate, top blank node) of each axiom whose expression holds blank."""
        found: list[tuple[Any, str, str]] = []
        seen: set[str] = set()
        stack = [blank]
        while stack and len(found) < MAX_USED:
            b = stack.pop()
            if b in seen or len(seen) > 10_000:
                continue
            seen.add(b)
            refs = list(self.into(b))
            if not refs and b != blank:
                found.append((None, "", b))
            for s, p in refs:
                if _is_blank(s):
                    stack.append(s)
                else:
                    found.append((s, p, b))
            if not refs and b == blank:
                found.append((None, "", b))
        return found

    def _axiom(self, subject: Any, predicate: str, obj: Any) -> str | None:
        keyword = KEYWORDS.get(predicate)
        role = "property" if predicate in (SUBPROPERTY, INVERSE, OWL + "equivalentProperty",
                                           OWL + "propertyDisjointWith") else "class"
        subject_text = self.write(subject) if _is_blank(subject) else self.write.name(subject, role)
        if keyword is None:
            if OWL + "ObjectProperty" in self.types(predicate) or OWL + "DatatypeProperty" in self.types(predicate):
                return f"{subject_text} Facts: {self.write.name(predicate, 'property')} {self._value(obj)}"
            return None
        if predicate in (OWL + "propertyChainAxiom", OWL + "hasKey", OWL + "disjointUnionOf"):
            members = ", ".join(self.write(m) for m in self.write.items(obj))
            return f"{subject_text} {keyword} {members}"
        if role == "property":
            return f"{subject_text} {keyword} {self.write._property(obj, frozenset(), 0)}"
        if predicate in (DOMAIN, RANGE) and self.types(subject) & {OWL + "DatatypeProperty"} and predicate == RANGE:
            return f"{subject_text} {keyword} {self.write.data_range(obj)}"
        return f"{subject_text} {keyword} {self.write(obj)}"

    def _value(self, obj: Any) -> str:
        return self.write(obj) if isinstance(obj, str) else literal(obj)

    def used_in(self, iri: str, *, exclude: Iterable[tuple] = ()) -> tuple[list[dict], int]:
        """The axioms of other entities that mention iri, in Manchester syntax, and how many there are."""
        skip = set(exclude)
        items: list[dict[str, Any]] = []
        keys: set[tuple] = set()
        total = 0
        for s, p in self.into(iri):
            if s == iri and not _is_blank(s):
                continue
            if len(items) >= MAX_USED:  # the list is full: the rest are counted, not written
                total += 0 if (s, p) in skip else 1
                continue
            if not _is_blank(s):
                if (s, p) in skip:
                    continue
                tops = [(s, p, iri)]
            else:
                tops = self._tops(s)
            for subject, pred, top in tops:
                if subject is None:
                    axiom = self._anonymous_axiom(top)
                    owner = None
                elif subject == iri:
                    continue
                else:
                    axiom = self._axiom(subject, pred, top)
                    owner = subject
                if axiom is None or (owner, axiom) in keys:
                    continue
                keys.add((owner, axiom))
                total += 1
                if len(items) < MAX_USED:
                    if owner is None:
                        items.append({"id": None, "label": axiom, "iri": None, "axiom": axiom})
                    else:
                        items.append({"id": owner, "label": self.label(owner), "iri": owner, "axiom": axiom})
        items.sort(key=lambda u: (u["label"].casefold(), u["axiom"]))
        return items, total

    def _anonymous_axiom(self, top: str) -> str | None:
        """An axiom whose subject is itself anonymous: a general class axiom, or DisjointClasses and the like."""
        props = self.describe(top)
        if OWL + "Axiom" in props.get(TYPE, []):
            return None  # an annotated axiom's reification: its axiom is stated plainly too
        for members, word in ((OWL + "members", "Disjoint"), (OWL + "distinctMembers", "DifferentIndividuals")):
            if members in props:
                kind = {OWL + "AllDisjointClasses": "DisjointClasses", OWL + "AllDisjointProperties":
                        "DisjointProperties"}.get(next(iter(props.get(TYPE, [])), ""), word)
                return f"{kind}: " + ", ".join(self.write(m) for m in self.write.items(props[members][0]))
        for pred in (SUBCLASS, EQUIVALENT):
            for o in props.get(pred, []):
                return f"{self.write(top)} {KEYWORDS[pred]} {self.write(o)}"
        return None

    # ------------------------------------------------------------------ the answer

    def kind(self, iri: str, types: set[str]) -> str | None:
        if iri == THING:
            return "thing"
        node = self.graph.nodes.get(iri)
        if node is not None and node.kind in ("class", "thing"):
            return node.kind
        if types & CLASS_TYPES:
            return "class"
        if types & set(PROPERTY_TYPES):
            return "property"
        if DATATYPE in types or iri.startswith(XSD) or iri in (RDFS + "Literal", RDF + "PlainLiteral"):
            return "datatype"
        if types:
            return "individual"
        uses = list(self.into(iri))
        if any(p in (OWL + "onProperty",) for _, p in uses):
            return "property"
        if any(p in (SUBCLASS, EQUIVALENT, OWL + "someValuesFrom", OWL + "allValuesFrom", OWL + "onClass",
                     RDF + "first", OWL + "complementOf", DOMAIN, RANGE) for _, p in uses):
            return "class"
        if uses or next(self.out(iri), None) is not None:
            return "individual"
        return None

    def annotations(self, iri: str, kind: str) -> list[dict]:
        rows: list[dict[str, Any]] = []
        for p, o in self.out(iri):
            if p in KEYWORDS or _is_blank(o):
                continue
            if kind == "individual" and isinstance(o, str) and self.types(p) & {OWL + "ObjectProperty"}:
                continue  # a property assertion, shown with the facts
            if kind == "individual" and self.types(p) & {OWL + "DatatypeProperty"}:
                continue
            name = ANNOTATION_NAMES.get(p)
            if name is None:
                name = self.label(p)
            if isinstance(o, str):
                rows.append({"property": p, "name": name, "value": o, "lang": None, "iri": True})
            else:
                rows.append({"property": p, "name": name, "value": o.value, "lang": o.language or None, "iri": False})
        rows.sort(key=lambda r: (_ANNOTATION_ORDER.get(r["property"], len(_ANNOTATION_ORDER)), r["name"].casefold(),
                                 r["lang"] != "en", r["lang"] or "", r["value"]))
        for r in rows:
            del r["iri"]
        return rows

    def _hierarchy(self, iri: str) -> tuple[list[dict], dict]:
        graph = self.graph
        if iri in graph.nodes:
            parents = [p for p in dict.fromkeys(graph.parents.get(iri, [])) if p != iri]
            children = list(dict.fromkeys(graph.children.get(iri, [])))
        else:
            parents = [o for o in dict.fromkeys(self.objects(iri, SUBCLASS)) if isinstance(o, str)
                       and not _is_blank(o) and o != iri]
            children = [s for s, _ in self.into(iri, SUBCLASS) if not _is_blank(s) and s != iri]
        children = [c for c in children if c != iri]
        if len(children) <= 20 * MAX_CHILDREN:
            children.sort(key=lambda c: self.label(c).casefold())
        return ([self.brief(p) for p in parents],
                {"total": len(children), "items": [self.brief(c) for c in children[:MAX_CHILDREN]]})

    def _axioms_of(self, iri: str, predicate: str, ids: dict[Any, str] | None, *, both_ways: bool = False) -> list:
        out, seen = [], set()
        targets = list(self.objects(iri, predicate))
        if both_ways:
            targets += [s for s, _ in self.into(iri, predicate)]
        for o in targets:
            if o == iri or o in seen or not isinstance(o, str):
                continue
            seen.add(o)
            if _is_blank(o):
                nid = ids.get(o) if ids else None
                if nid is None and ids:  # a restriction has no node of its own: its filler's node, if any
                    props = self.describe(o)
                    for values in props.values():
                        nid = next((ids[v] for v in values if v in ids), None)
                        if nid:
                            break
                out.append({"manchester": self.write(o), "id": nid})
            else:
                out.append({"manchester": self.write.name(o, "class"), "id": o})
        out.sort(key=lambda e: (e["id"] is None or e["id"].startswith("x:"), not str(e["id"]).startswith("x:")))
        return out

    def entity(self, node_id: str) -> dict:
        """The details of the node with this graph id or IRI; OntologyNotFoundError if there is none."""
        if node_id.startswith(("x:", "v:")):
            return self._expression_entity(node_id)
        iri = node_id[2:] if node_id.startswith("p:") else node_id
        try:
            ox.NamedNode(iri)
        except ValueError:  # not an IRI at all: no entity has it
            raise OntologyNotFoundError(f"The ontology has no entity {node_id!r}.", id=node_id) from None
        types = self.types(iri)
        kind = self.kind(iri, types)
        if kind is None:
            raise OntologyNotFoundError(f"The ontology has no entity {node_id!r}.", id=node_id)
        answer = self._empty(node_id, iri, kind)
        answer["annotations"] = self.annotations(iri, kind)
        exclude: list[tuple] = []
        if kind in ("class", "thing"):
            answer["parents"], answer["children"] = self._hierarchy(iri)
            if kind == "thing":
                answer["parents"] = []
            ids = self._ids_of(iri) if kind == "class" else None
            answer["equivalent"] = self._axioms_of(iri, EQUIVALENT, ids, both_ways=True)
            answer["superclasses"] = self._axioms_of(iri, SUBCLASS, ids)
            exclude = [(c, SUBCLASS) for c, _ in self.into(iri, SUBCLASS) if not _is_blank(c)]
            exclude += [(c, EQUIVALENT) for c, _ in self.into(iri, EQUIVALENT) if not _is_blank(c)]
        elif kind == "property":
            answer["property"] = self._property(iri, types)
            answer["parents"] = [self.brief(o) for o in self.objects(iri, SUBPROPERTY) if not _is_blank(o)]
            subs = [s for s, _ in self.into(iri, SUBPROPERTY) if not _is_blank(s)]
            answer["children"] = {"total": len(subs), "items": [self.brief(s) for s in subs[:MAX_CHILDREN]]}
            exclude = [(s, SUBPROPERTY) for s in subs]
        elif kind == "individual":
            answer["types"] = [self.brief(t) for t in sorted(types) if t != NAMED_INDIVIDUAL and not _is_blank(t)
                               and t != OWL + "Thing"]
            answer["superclasses"] = [{"manchester": self.write(t), "id": None} for t in self.objects(iri, TYPE)
                                      if _is_blank(t)]
            answer["facts"] = self._facts(iri)
        if iri == THING:
            answer["used_in"], answer["used_in_total"] = [], 0
        else:
            answer["used_in"], answer["used_in_total"] = self.used_in(iri, exclude=exclude)
        return answer

    def _empty(self, node_id: str, iri: str | None, kind: str) -> dict:
        return {"id": node_id, "iri": iri, "label": self.label(iri) if iri else node_id, "kind": kind,
                "manchester": None, "owner": None, "annotations": [], "parents": [],
                "children": {"total": 0, "items": []}, "equivalent": [], "superclasses": [], "used_in": [],
                "used_in_total": 0, "types": [], "facts": [], "property": None}

    def _property(self, iri: str, types: set[str]) -> dict:
        kinds = [PROPERTY_TYPES[t] for t in types if t in PROPERTY_TYPES]
        data = OWL + "DatatypeProperty" in types
        inverse = {o for o in self.objects(iri, INVERSE) if isinstance(o, str) and not _is_blank(o)}
        inverse |= {s for s, _ in self.into(iri, INVERSE) if not _is_blank(s)}
        return {
            "kinds": sorted(kinds),
            "domain": [self.write(o) for o in self.objects(iri, DOMAIN)],
            "range": [self.write.data_range(o) if data else self.write(o) for o in self.objects(iri, RANGE)],
            "inverse": [self.brief(o) for o in sorted(inverse) if o != iri],
            "characteristics": sorted(_CHARACTERISTICS[t] for t in types if t in _CHARACTERISTICS),
        }

    def _facts(self, iri: str) -> list[dict]:
        facts = []
        for p, o in self.out(iri):
            if p in KEYWORDS:
                continue
            ptypes = self.types(p)
            if not ptypes & {OWL + "ObjectProperty", OWL + "DatatypeProperty"}:
                continue
            named = isinstance(o, str) and not _is_blank(o)
            facts.append({"property": self.brief(p), "value": self._value(o), "id": o if named else None})
        return facts

    def _expression_entity(self, node_id: str) -> dict:
        found = self._expression(node_id)
        if found is None:
            raise OntologyNotFoundError(f"The ontology has no node {node_id!r}.", id=node_id)
        owner, what, is_value = found
        if is_value:
            text = literal(what) if isinstance(what, ox.Literal) else self._value(what)
            answer = self._empty(node_id, None, "value")
        else:
            text = self.write(what)
            answer = self._empty(node_id, None, "expression")
        answer["label"] = answer["manchester"] = text
        answer["owner"] = self.brief(owner)
        if not is_value:
            items = []
            for subject, pred, top in self._tops(what):
                if subject is None:
                    continue
                axiom = self._axiom(subject, pred, top)
                if axiom:
                    items.append({"id": subject, "label": self.label(subject), "iri": subject, "axiom": axiom})
            answer["used_in"], answer["used_in_total"] = items[:MAX_USED], len(items)
        return answer
