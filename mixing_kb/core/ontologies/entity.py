"""The details of one node of an ontology's graph, as Protégé shows a class: annotations, hierarchy, axioms in
Manchester syntax, the axioms of other entities that use it; for an expression node its owner and its text."""

from __future__ import annotations

import mmap
import threading
from collections import OrderedDict
from collections.abc import Iterable, Iterator, Mapping, MutableMapping
from pathlib import Path
from typing import Any

import numpy as np
import pyoxigraph as ox

from ..errors import OntologyNotFoundError
from ..namespaces import OWL, RDF, RDFS, SKOS, XSD, local_name
from .graph import (
    _OPAQUE,
    CLASS_TYPES,
    EQUIVALENT,
    EXPRESSION_PREDICATES,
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
from .neighbourhood import TripleIndex

__all__ = ["Details", "MAX_CHILDREN", "MAX_USED"]

MAX_CHILDREN = 200
MAX_USED = 200
_TRACES = 256  # owners whose expression node ids are kept
_RECENT = 8  # classes asked about lately whose neighbours are looked at first for an expression's owner
_SEARCH_BATCH = 5000  # classes whose expressions are traced at once when looking for an expression's owner
# Measured with tracemalloc (benchmarks/details.py --weights): the traced expressions of one class, a label
# looked up, an expression node's owner noted; the lines' own arrays are counted by their size.
BYTES_PER_TRACE = 10_000
BYTES_PER_LABEL = 100
BYTES_PER_OWNER = 160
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


# The lines of the N-Triples file are found by 64-bit keys of their subject's and object's text, computed with
# numpy a few MB at a time, and parsed only when asked for: no object per triple, no copy of the text (the file
# is mapped), literals exactly as written (a store would write numbers in canonical form, "0.30" as 0.3, which
# would change what is shown and the graph's ids, which hash the literal).
_CHUNK = 8 << 20
_MIX = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F), np.uint64(0x165667B19E3779F9))
_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
_MASK = (1 << 64) - 1


def _words(buf: Any, size: int, at: np.ndarray) -> np.ndarray:
    """The 8 bytes of buf at each offset, as little-endian integers (zero past its end)."""
    out = np.zeros(len(at), dtype=np.uint64)
    residue = at & 7
    for k in range(8):
        count = (size - k) // 8
        sel = np.flatnonzero(residue == k)
        if not len(sel):
            continue
        q = at[sel] >> 3
        fits = q < count
        if count > 0:
            out[sel[fits]] = np.frombuffer(buf, dtype="<u8", count=count, offset=k)[q[fits]]
        for i in sel[~fits].tolist():  # the last few bytes of buf
            out[i] = int.from_bytes(bytes(buf[int(at[i]):int(at[i]) + 8]).ljust(8, b"\0"), "little")
    return out


def _keys(buf: Any, size: int, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """A 64-bit key of each text buf[start:end]: its length and three 8-byte windows (first, middle, last)."""
    length = end - start
    short = np.minimum(length, 7).astype(np.uint64) * np.uint64(8)
    mask = np.where(length < 8, (np.uint64(1) << short) - np.uint64(1), _ALL)
    first = _words(buf, size, start) & mask
    last = _words(buf, size, np.maximum(start, end - 8)) & mask
    middle = _words(buf, size, start + np.maximum(0, length - 8) // 2) & mask
    with np.errstate(over="ignore"):
        return (first * _MIX[0]) ^ (last * _MIX[1]) ^ (middle * _MIX[2]) ^ length.astype(np.uint64)


def _key(text: bytes) -> int:
    """_keys of one text, in plain Python (numpy's overhead would be most of the time of a lookup)."""
    n = len(text)
    if n < 8:
        first = last = middle = int.from_bytes(text, "little")
    else:
        first, last = int.from_bytes(text[:8], "little"), int.from_bytes(text[n - 8:], "little")
        at = (n - 8) // 2
        middle = int.from_bytes(text[at:at + 8], "little")
    m0, m1, m2 = (int(m) for m in _MIX)
    return ((first * m0) & _MASK) ^ ((last * m1) & _MASK) ^ ((middle * m2) & _MASK) ^ n


class _Lines:
    """The lines of an N-Triples file (one triple each, as this app writes them), by subject and by object."""

    def __init__(self, path: Path) -> None:
        size = path.stat().st_size
        with open(path, "rb") as f:
            self.map: Any = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) if size else b""
        starts, s_keys, o_keys = [], [], []
        buf, pos = self.map, 0
        while pos < size:
            end = buf.rfind(b"\n", pos, min(size, pos + _CHUNK)) + 1
            if end <= pos:  # a line longer than a block
                end = buf.find(b"\n", pos + _CHUNK) + 1 or size
            block = np.frombuffer(buf, dtype=np.uint8, count=end - pos, offset=pos)
            ends = np.flatnonzero(block == 10) + pos
            if not len(ends) or ends[-1] != end - 1:
                ends = np.append(ends, end)  # the last line, without its newline
            first = np.concatenate(([pos], ends[:-1] + 1))
            spaces = np.flatnonzero(block == 32) + pos
            sp1 = spaces[np.searchsorted(spaces, first)]
            sp2 = spaces[np.searchsorted(spaces, sp1 + 1)]
            starts.append(first)
            s_keys.append(_keys(buf, size, first, sp1))
            o_keys.append(_keys(buf, size, sp2 + 1, ends - 2))  # each line ends with " ."
            pos = end
        self.starts = np.concatenate([*starts, [size]]).astype(np.int64)
        self._by_s, self._s_keys = self._sorted(s_keys)
        self._by_o, self._o_keys = self._sorted(o_keys)
        if isinstance(buf, mmap.mmap) and hasattr(mmap, "MADV_DONTNEED"):
            buf.madvise(mmap.MADV_DONTNEED)  # the pages read for the keys: read again as lines are asked for

    @staticmethod
    def _sorted(keys: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        values = np.concatenate(keys) if keys else np.zeros(0, dtype=np.uint64)
        order = np.argsort(values, kind="stable").astype(np.int32)  # stable: the lines stay in the file's order
        return order, values[order]

    def __len__(self) -> int:
        return len(self.starts) - 1

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.starts, self._by_s, self._s_keys, self._by_o, self._o_keys))

    def find(self, text: bytes, *, subject: bool) -> list[ox.Quad]:
        """The triples whose subject (or object) is written text, in the file's order."""
        keys, rows = (self._s_keys, self._by_s) if subject else (self._o_keys, self._by_o)
        key = np.uint64(_key(text))
        i, j = np.searchsorted(keys, key, "left"), np.searchsorted(keys, key, "right")
        if i == j:
            return []
        buf, starts, found = self.map, self.starts, []
        for row in np.sort(rows[i:j]).tolist():
            line = buf[starts[row]:starts[row + 1]]
            if subject:
                if line.startswith(text) and line[len(text):len(text) + 1] == b" ":
                    found.append(line)
            else:
                body = line.rstrip(b"\r\n")
                cut = body.find(b" ", body.find(b" ") + 1)
                if body[cut + 1:len(body) - 2] == text:
                    found.append(body + b"\n")
        if not found:
            return []
        if not found[-1].endswith(b"\n"):
            found[-1] += b"\n"
        return list(ox.parse(input=b"".join(found), format=ox.RdfFormat.N_TRIPLES))


def _text(term: Any) -> bytes:
    """How N-Triples writes a term: <IRI>, or _:label for a blank node."""
    if isinstance(term, str):
        node = ox.BlankNode(term[2:]) if term.startswith("_:") else ox.NamedNode(term)
        return str(node).encode()
    return str(term).encode()


def _term(node: Any) -> Any:
    """A read term as plain data: IRI str, "_:label" for a blank node, the literal as it was written."""
    if isinstance(node, ox.NamedNode):
        return node.value
    if isinstance(node, ox.BlankNode):
        return "_:" + node.value
    return node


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


def climb(up: Mapping[str, str], node_id: str) -> str | None:
    """The top of the chain of up-links from node_id (its class), or None when it has no up-link."""
    cur, seen = node_id, set()
    while cur in up and cur not in seen:
        seen.add(cur)
        cur = up[cur]
    return None if cur == node_id else cur


def _near(index: TripleIndex, node: int) -> set[int]:
    """The class and the named classes a part drawn around it shows: its named super- and subclasses, the
    classes its expressions name, and the owners of the expressions that name it (up from blank subjects)."""
    is_blank = index.is_blank
    found = {node}
    up = []
    for s, _ in index.into(node):
        if is_blank[s]:
            up.append(s)
        else:
            found.add(s)
    down = []
    for p, o in index.out(node):
        if is_blank[o]:
            down.append(o)
        elif p in (SUBCLASS, EQUIVALENT):
            found.add(o)
    seen: set[int] = set()
    _reach(up, lambda b: (s for s, _ in index.into(b)), lambda s: True, is_blank, found, seen)
    _reach(down, lambda b: (o for _, o in index.out(b)), lambda o: isinstance(index.terms[o], str), is_blank,
           found, seen)
    return {c for c in found if index.is_class(c)}


def _reach(todo: list[int], step, named, is_blank, found: set[int], seen: set[int]) -> None:
    """Walk from the blank nodes todo through step's blank nodes, adding the others that named admits to found."""
    while todo:
        b = todo.pop()
        if b not in seen:
            seen.add(b)
            for n in step(b):
                if is_blank[n]:
                    todo.append(n)
                elif named(n):
                    found.add(n)


class _Finder(_Tracer):
    """The tracer, drawing no edges and titling no nodes: only the node ids and their owners are wanted."""

    def edge(self, source, target, label, kind, via, pattern, eid=None) -> None:
        return None

    def title(self, iri: str, label: str) -> str:
        return ""


def _finder(index: TripleIndex, classes: Iterable[int]) -> _Finder:
    """The tracer of the expressions that these classes of the index are subclasses of or equivalent to, its
    tables filled from the index's rows as the graph builder's one pass over the triples fills them."""
    finder = _Finder(())
    terms, is_blank = index.terms, index.is_blank
    blanks, seen = finder.blank, set()
    expression = EXPRESSION_PREDICATES

    def key(o: int) -> Any:
        return f"_:b{o}" if is_blank[o] else terms[o]

    for c in classes:
        tops = [(p, o) for p, o in index.out(c) if (p == SUBCLASS or p == EQUIVALENT) and is_blank[o]]
        if not tops:
            continue
        owner = terms[c]
        for p, o in tops:
            (finder.sub if p == SUBCLASS else finder.eq).append((owner, f"_:b{o}"))
        stack = [o for _, o in tops]
        while stack:
            b = stack.pop()
            if b in seen:
                continue
            seen.add(b)
            props: dict[str, list] = {}
            for p, o in index.out(b):
                if is_blank[o]:
                    stack.append(o)
                if p in expression:
                    props.setdefault(p, []).append(key(o))
            if props:
                blanks[f"_:b{b}"] = props
    return finder


class Details:
    """The /entity answers of one ontology, from its N-Triples file, whose lines are found by their terms."""

    def __init__(self, path: str | Path, graph: OntologyGraph, *, index: TripleIndex | None = None,
                 owners: MutableMapping[str, str] | None = None) -> None:
        self.graph = graph  # the whole graph, or the skeleton of a big ontology: labels and hierarchy
        self.path = Path(path)
        self.lines = _Lines(self.path)
        self.index = index  # the graph's own index, for finding the class of an expression node by its id
        # expression and value node ids -> the class they hang from, noted from the parts drawn so far
        self.owners: MutableMapping[str, str] = {} if owners is None else owners
        self._own_owners = owners is None  # else counted by whoever holds them
        self._searched = 0  # classes of the index whose expressions have been traced for owners
        self._near_done: set[int] = set()  # classes whose neighbours' expressions have been traced
        self._labeller = _Builder(())
        self._labels: dict[str, str] = {}
        self._traces: OrderedDict[str, _Tracer] = OrderedDict()
        self._up: dict[str, str] | None = None
        self._lock = threading.Lock()
        self._search_lock = threading.Lock()
        self.write = Manchester(self.describe, self.name)

    @property
    def nbytes(self) -> int:
        """An estimate of the memory this holds, from the measured constants above."""
        return (self.lines.nbytes + BYTES_PER_TRACE * len(self._traces) + BYTES_PER_LABEL * len(self._labels)
                + BYTES_PER_OWNER * ((len(self.owners) if self._own_owners else 0) + len(self._up or ())))

    # ------------------------------------------------------------------ triples

    def out(self, term: Any, predicate: str | None = None) -> Iterator[tuple[str, Any]]:
        for q in self.lines.find(_text(term), subject=True):
            p = q.predicate.value
            if predicate is None or p == predicate:
                yield p, _term(q.object)

    def into(self, term: Any, predicate: str | None = None) -> Iterator[tuple[Any, str]]:
        for q in self.lines.find(_text(term), subject=False):
            p = q.predicate.value
            if predicate is None or p == predicate:
                yield _term(q.subject), p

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
        quads = [q for q in self.lines.find(_text(owner), subject=True)
                 if q.predicate.value in (SUBCLASS, EQUIVALENT)]
        stack = [q.object for q in quads if isinstance(q.object, ox.BlankNode)]
        seen: set[str] = set()
        while stack:
            b = stack.pop()
            if b.value in seen:
                continue
            seen.add(b.value)
            for q in self.lines.find(str(b).encode(), subject=True):
                quads.append(q)
                if isinstance(q.object, ox.BlankNode):
                    stack.append(q.object)
        tracer = _Tracer([q.triple for q in quads]).trace()
        with self._lock:
            self._traces[owner] = tracer
            while len(self._traces) > _TRACES:
                self._traces.popitem(last=False)
        return tracer

    def _search(self, node_id: str) -> str | None:
        """The class an expression or value node hangs from, by tracing the expressions of the index's classes,
        a batch at a time, until it turns up; what is found on the way is noted for the next ones."""
        with self._search_lock:
            owner = self.owners.get(node_id)
            if owner is not None:
                return owner
            if self.index is None:
                self.index = TripleIndex.read(self.path)
            index = self.index
            # first the classes a part drawn around a class asked about lately would show: most often the
            # node was drawn there
            with self._lock:
                recent = list(self._traces)[-_RECENT:]
            near: set[int] = set()
            for iri in recent:
                node = index.id(iri)
                if node is not None and node not in self._near_done:
                    self._near_done.add(node)
                    near |= _near(index, node)
            if near:
                self._note(_finder(index, sorted(near)).trace())
                owner = self.owners.get(node_id)
                if owner is not None:
                    return owner
            classes = index.classes
            while self._searched < len(classes):
                batch = classes[self._searched:self._searched + _SEARCH_BATCH].tolist()
                self._searched += len(batch)
                self._note(_finder(index, batch).trace())
                owner = self.owners.get(node_id)
                if owner is not None:
                    return owner
            return None

    def _note(self, tracer: _Tracer) -> None:
        for nid, found in tracer.owner_of.items():
            self.owners.setdefault(nid, found)

    def _graph_owner(self, node_id: str) -> str | None:
        """The class an expression or value node hangs from in a whole graph, by its edges."""
        with self._lock:
            if self._up is None:
                up: dict[str, str] = {}
                for edge in self.graph.edges:
                    if edge.target.startswith(("x:", "v:")):
                        up.setdefault(edge.target, edge.source)
                self._up = up
        return climb(self._up, node_id)

    def _expression(self, node_id: str) -> tuple[str, Any, bool] | None:
        """(owner class, blank node or value, is a value) of an expression or value node id."""
        if self.graph.edges:  # a whole graph: its edges lead to the owner, whose axioms alone are traced
            owner = self._graph_owner(node_id)
        else:
            # most often the class of the node was just asked about, and its axioms are traced already
            with self._lock:
                traced = next((t for t in reversed(self._traces.values()) if node_id in t.owner_of), None)
            if traced is not None:
                owner = traced.owner_of[node_id]
            else:  # drawn in a part of the graph, or else found among the classes' expressions
                owner = self.owners.get(node_id) or self._search(node_id)
        if owner is None:
            return None
        tracer = self._owner_trace(owner)
        if node_id not in tracer.owner_of:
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
