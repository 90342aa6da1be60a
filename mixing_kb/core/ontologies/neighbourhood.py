"""Parts of an ontology's graph built on demand from a compact index of its triples: the top of the
class hierarchy, the neighbourhood of one class, and what search and the query builder need, for
ontologies too big to keep their whole graph."""

from __future__ import annotations

import threading
from array import array
from collections.abc import Iterable

import numpy as np
import pyoxigraph as ox

from ..errors import RequestError
from ..namespaces import OWL
from .graph import (
    _IMPLICIT,
    _ONE_TRIPLE,
    CLASS_TYPES,
    EQUIVALENT,
    FIRST,
    LABEL,
    NOTHING,
    PREF_LABEL,
    REST,
    SPECIAL_GROUPS,
    SUBCLASS,
    THING,
    TYPE,
    Node,
    OntologyGraph,
    _Builder,
)
from .graph import DATATYPE_PREFIXES as _DATATYPES
from .layout import focus_layout, radial_layout
from .loading import _PREDICATE_IDS, Columns, paused_gc, read_columns, read_columns_file
from .query_builder import MAX_SUGGESTIONS, QueryBuilder, matching_classes

__all__ = ["TripleIndex", "Neighbourhood", "PartQueryBuilder", "skeleton", "DEFAULT_LIMIT"]

DEFAULT_LIMIT = 300
# Measured with tracemalloc (benchmarks/memory.py --weights): the index of 20,000 synthetic classes
# (318k triples, 20k IRIs) holds 19.8 MB, general_import's (9k triples) 1.2 MB: some 60 bytes a kept
# triple (its columns, twice), 160 an IRI (the string, its entry in the lookup table, its slot), and
# for a literal, kept as pyoxigraph's object, about 120 bytes and its text (allocated outside Python).
BYTES_PER_TRIPLE = 60
BYTES_PER_IRI = 160
BYTES_PER_LITERAL = 120
_HIERARCHY = (SUBCLASS, EQUIVALENT)
_BATCH = 2000  # classes whose parts are built at once when looking for the owners of expressions
_ON_PROPERTY = OWL + "onProperty"
_CLASS_FILLERS = (OWL + "someValuesFrom", OWL + "allValuesFrom", OWL + "onClass", OWL + "complementOf")
_INTERSECTION, _UNION = OWL + "intersectionOf", OWL + "unionOf"
_ON_DATA_RANGE = OWL + "onDataRange"
_DATA_PROPERTY = OWL + "DatatypeProperty"
_NOT_NODES = {OWL + "onProperty", TYPE, REST}  # objects of these are properties, types, rdf:nil: never nodes


class TripleIndex:
    """The triples that matter for the graph, as integer columns sorted by subject and by object."""

    def __init__(self, triples: Iterable[ox.Triple] | Columns) -> None:
        """The index of triples, or of the Columns load_bytes made while reading them."""
        columns = triples if isinstance(triples, Columns) else read_columns(triples)
        terms, named, preds = columns.terms, columns.named, _PREDICATE_IDS
        s_col, p_col, o_col = columns.s, columns.p, columns.o
        count, literal_bytes = columns.triples, columns.literal_bytes
        self.triples = count
        self._literal_bytes = literal_bytes
        self.terms = terms
        self.named = named
        self.predicates = sorted(preds, key=preds.__getitem__)
        self._pred = preds
        self.ox_predicate = {p: ox.NamedNode(p) for p in preds}
        s = np.frombuffer(s_col, dtype=np.int32)
        p_arr = np.frombuffer(p_col, dtype=np.int16)
        o = np.frombuffer(o_col, dtype=np.int32)
        del s_col, p_col, o_col
        order = np.argsort(s, kind="stable")  # stable: a subject's triples stay in the file's order
        self.s, self.p, self.o = s[order], p_arr[order], o[order]
        self.blank = columns.blank
        self.classes = self._classes()
        self._walks_lock = threading.Lock()

    _WALK_TABLES = frozenset(("_s_rows", "_o_rows", "_s_list", "_o_list", "_p_list", "_by_o_list", "is_blank",
                              "_is_class"))

    def __getattr__(self, name: str):
        """The tables of the walks, made at the first walk rather than with the index: the whole graph needs none."""
        if name not in TripleIndex._WALK_TABLES:
            raise AttributeError(name)
        with self._walks_lock:
            if "_is_class" not in self.__dict__:  # set last: the others are there too
                by_o = np.argsort(self.o, kind="stable").astype(np.int32)
                ends = np.arange(len(self.terms) + 1)
                # the walks look up one node at a time, where array.array is many times quicker than numpy
                self._s_rows = array("i", np.searchsorted(self.s, ends).astype(np.int32).tobytes())
                self._o_rows = array("i", np.searchsorted(self.o[by_o], ends).astype(np.int32).tobytes())
                self._s_list, self._o_list = array("i", self.s.tobytes()), array("i", self.o.tobytes())
                self._p_list, self._by_o_list = array("h", self.p.tobytes()), array("i", by_o.tobytes())
                self.is_blank = self.blank.tolist()  # a list, for the walks' many single lookups
                flags = np.zeros(len(self.terms), dtype=bool)
                flags[self.classes] = True
                self._is_class = flags.tolist()
        return self.__dict__[name]

    @classmethod
    def read(cls, path) -> TripleIndex:
        """The index of an N-Triples file, read as a stream."""
        return cls(read_columns_file(path))

    def __len__(self) -> int:
        return len(self.s)

    @property
    def nbytes(self) -> int:
        """An estimate of the memory the index holds."""
        literals = len(self.terms) - len(self.named) - int(self.blank.sum())
        return (BYTES_PER_TRIPLE * len(self.s) + BYTES_PER_IRI * len(self.named) + 16 * len(self.terms)
                + BYTES_PER_LITERAL * literals + self._literal_bytes)

    def _classes(self) -> np.ndarray:
        """Ids of the named classes, by the one definition the whole app counts with (docs/api.md):
        an IRI declared owl:Class or rdfs:Class, named on either side of rdfs:subClassOf or
        owl:equivalentClass, or named as a class in a class expression (a member of an
        intersection or union, a complement, the filler of an object restriction); never
        owl:Thing or owl:Nothing, datatypes, properties, or the members of owl:oneOf."""
        p, s, o, blank, pred = self.p, self.s, self.o, self.blank, self._pred
        n = len(self.terms)

        def flags(*ids: np.ndarray) -> np.ndarray:
            """A flag per term, set for the ids: sets of terms as masks, which numpy reads faster than np.isin."""
            out = np.zeros(n, dtype=bool)
            for some in ids:
                out[some] = True
            return out

        types = [self.named[t] for t in CLASS_TYPES if t in self.named]
        declared = s[(p == pred[TYPE]) & np.isin(o, types)]
        hier = (p == pred[SUBCLASS]) | (p == pred[EQUIVALENT])
        owners, targets = hier & ~blank[s], hier & ~blank[o]  # a subject with only expressions is a class too
        # the cells of intersection and union lists, followed along rdf:rest
        frontier = o[((p == pred[_INTERSECTION]) | (p == pred[_UNION])) & blank[s] & blank[o]]
        cells = flags(frontier)
        rest = (p == pred[REST]) & blank[o]
        rest_s, rest_o = s[rest], o[rest]
        while len(frontier):
            frontier = rest_o[flags(frontier)[rest_s]]
            frontier = frontier[~cells[frontier]]
            cells[frontier] = True
        members = o[(p == pred[FIRST]) & cells[s] & ~blank[o]]
        # the restrictions on a data property, or on an inverse (which the graph leaves out), have no class
        data_props = s[(p == pred[TYPE]) & (o == self.named.get(_DATA_PROPERTY, -1))]
        on = p == pred[_ON_PROPERTY]
        odd = flags(s[on & (blank[o] | flags(data_props)[o])], s[p == pred[_ON_DATA_RANGE]])
        filled = np.isin(p, [pred[q] for q in _CLASS_FILLERS]) & blank[s] & ~blank[o] & ~odd[s]
        fillers = np.flatnonzero(flags(members, o[filled]))
        fillers = fillers[[not str(self.terms[f]).startswith(_DATATYPES) for f in fillers]]
        chosen = flags(declared, s[owners], o[targets], fillers) & ~blank
        for t in (THING, NOTHING):
            if t in self.named:
                chosen[self.named[t]] = False
        return np.flatnonzero(chosen).astype(s.dtype)

    def id(self, iri: str) -> int | None:
        return self.named.get(iri)

    def out(self, node: int) -> list[tuple[str, int]]:
        """(predicate, object id) of the triples whose subject is node, in the file's order."""
        i, j = self._s_rows[node], self._s_rows[node + 1]
        preds = self.predicates
        return [(preds[p], o) for p, o in zip(self._p_list[i:j], self._o_list[i:j], strict=True)]

    def into(self, node: int) -> list[tuple[int, str]]:
        """(subject id, predicate) of the triples whose object is node."""
        preds, s, p = self.predicates, self._s_list, self._p_list
        return [(s[r], preds[p[r]]) for r in self._by_o_list[self._o_rows[node]:self._o_rows[node + 1]]]

    def is_class(self, node: int) -> bool:
        return self._is_class[node]

    def ox_term(self, node: int):
        value = self.terms[node]
        if value is None:
            return ox.BlankNode(f"b{node}")
        if isinstance(value, str):
            return ox.NamedNode(value)
        return value

    def named_supers(self, node: int) -> list[int]:
        return [o for p, o in self.out(node) if p == SUBCLASS and not self.is_blank[o] and o != node]


class _Part(_Builder):
    """The graph builder of graph.py on a handful of triples, drawing only what it is told to."""

    def build_part(self, members: Iterable[str], draw: dict[str, set[str] | None], allowed: set[str],
                   implicit: Iterable[str]) -> OntologyGraph:
        g = self.g
        for iri in members:
            self.class_node(iri)
        for pairs, relation, sparql in ((self.sub, "subClassOf", "rdfs:subClassOf"),
                                        (self.eq, "equivalentClass", "owl:equivalentClass")):
            for s, o in pairs:
                if relation == "subClassOf" and s in (THING, NOTHING):
                    continue
                if isinstance(o, str) and o.startswith("_:"):
                    which = draw.get(s, set())
                    if which is None or o in which:
                        self.attach(self.class_node(s), relation, o)
                elif isinstance(o, str) and o != s and s in allowed and o in allowed:
                    owner, target = self.class_node(s), self.class_node(o)
                    self.edge(owner, target, relation, relation, None, (_ONE_TRIPLE, owner.var, sparql, target.var))
                    if relation == "subClassOf":
                        g.parents[s].append(o)
                        g.children[o].append(s)
        for iri in implicit:
            node, thing = self.class_node(iri), self.class_node(THING)
            self.edge(node, thing, "subClassOf", "implicit", None, (_IMPLICIT, node.var))
            g.parents[iri].append(THING)
            g.children[THING].append(iri)
        g.stats.setdefault("expressions", 0)
        g.stats.setdefault("restrictions", 0)
        return g


class Neighbourhood:
    """The top of the hierarchy and the neighbourhood of a class, from a TripleIndex, as vis-network data."""

    def __init__(self, index: TripleIndex, *, whole: OntologyGraph | None = None) -> None:
        self.index = index
        self.whole = whole  # when the whole graph exists, its groups colour the parts the same way

    # ------------------------------------------------------------------ walks

    def _closure(self, root: int, into: set[int], mentions: set[int], props: set[int] | None = None) -> None:
        """The blank nodes under root (into), the named terms they show as nodes (mentions) and their properties."""
        index = self.index
        props = set() if props is None else props
        stack = [root]
        while stack:
            b = stack.pop()
            if b in into:
                continue
            into.add(b)
            for p, o in index.out(b):
                if index.is_blank[o]:
                    stack.append(o)
                elif p == _ON_PROPERTY:
                    props.add(o)
                elif p not in _NOT_NODES and isinstance(index.terms[o], str):
                    mentions.add(o)

    def _owners_mentioning(self, node: int) -> list[tuple[int, int]]:
        """(named class, top blank node) of every class expression that mentions node."""
        index = self.index
        found, seen = [], set()
        stack = [b for b, p in index.into(node) if index.is_blank[b] and p not in _NOT_NODES]
        while stack:
            b = stack.pop()
            if b in seen:
                continue
            seen.add(b)
            for s, p in index.into(b):
                if index.is_blank[s]:
                    stack.append(s)
                elif p in _HIERARCHY:
                    found.append((s, b))
        return found

    def _in_expressions(self, node: int) -> bool:
        """Whether node is named in a class expression, where the graph shows it as a node."""
        return any(self.index.is_blank[b] and p not in _NOT_NODES for b, p in self.index.into(node))

    def _own_expressions(self, node: int) -> list[int]:
        return [o for p, o in self.index.out(node) if p in _HIERARCHY and self.index.is_blank[o]]

    # ------------------------------------------------------------------ building

    def _build(self, members: dict[int, int], draw: dict[int, set[int] | None], explored: set[int]) -> OntologyGraph:
        """The graph of the member classes, the expressions in draw, and the hierarchy edges between them."""
        index = self.index
        blanks: set[int] = set()
        mentions: set[int] = set()
        props: set[int] = set()
        for owner, which in draw.items():
            for top in self._own_expressions(owner) if which is None else which:
                self._closure(top, blanks, mentions, props)
        named = set(members) | mentions
        implicit = []
        for m in explored:
            if not index.named_supers(m):
                implicit.append(index.terms[m])
        thing = index.id(THING)
        if thing is not None and any(thing in index.named_supers(m) for m in explored):
            named.add(thing)
        rows: list[tuple[int, str, int]] = []
        for n in named | props:  # the labels and types of properties name and type the restrictions
            rows.extend((n, p, o) for p, o in index.out(n) if not index.is_blank[o])
        for b in blanks:
            rows.extend((b, p, o) for p, o in index.out(b))
        for owner in draw:
            rows.extend((owner, p, o) for p, o in index.out(owner) if index.is_blank[o])
        term, pred = index.ox_term, index.ox_predicate
        triples = [ox.Triple(term(s), pred[p], term(o)) for s, p, o in rows]
        part = _Part(triples)
        allowed = {index.terms[n] for n in named}
        drawn = {index.terms[o]: (None if w is None else {f"_:b{b}" for b in w}) for o, w in draw.items()}
        order = sorted(members, key=lambda m: (members[m], index.terms[m]))
        graph = part.build_part([index.terms[m] for m in order], drawn, allowed, implicit)
        self._colour(part, graph)
        return graph

    def _colour(self, part: _Part, graph: OntologyGraph) -> None:
        if self.whole is not None:
            for node in graph.nodes.values():
                known = self.whole.nodes.get(node.id)
                if known is not None:
                    node.group = known.group
            used = {n.group for n in graph.nodes.values()}
            graph.groups = {k: v for k, v in self.whole.groups.items() if k in used}
            graph.groups.update({k: {"label": v} for k, v in SPECIAL_GROUPS.items()
                                 if k in used and k not in graph.groups})
        else:
            part._assign_groups(None)

    def _answer(self, graph: OntologyGraph, *, over: int, **extra) -> dict:
        data = graph.to_vis()
        focus = extra.get("focus")
        positions = focus_layout(graph, focus) if focus else radial_layout(graph)
        for node in data["nodes"]:
            xy = positions.get(node["id"])
            if xy is not None:
                node["x"], node["y"] = xy
        classes = sum(1 for n in graph.nodes.values() if n.kind == "class")
        data["stats"] = {
            "triples": self.index.triples, "classes": len(self.index.classes),
            "nodes": len(graph.nodes), "edges": len(graph.edges),
            "expressions": graph.stats.get("expressions", 0), "restrictions": graph.stats.get("restrictions", 0),
        }
        data["partial"] = True
        data.update(extra)
        data["left_out"] = {"classes": max(0, len(self.index.classes) - classes), "over_limit": over}
        return data

    def top(self, *, limit: int = DEFAULT_LIMIT) -> dict:
        """Thing, the root classes and their direct subclasses, at most limit nodes."""
        index = self.index
        sub = index._pred[SUBCLASS]
        p, s, o, blank = index.p, index.s, index.o, index.blank
        thing = index.id(THING)
        rows = (p == sub) & ~blank[o] & (o != s)
        if thing is not None:
            rows &= o != thing
        has_super = np.unique(s[rows])
        roots = index.classes[~np.isin(index.classes, has_super)]
        children = {int(r): sorted({c for c, q in index.into(int(r)) if q == SUBCLASS and index.is_class(c)},
                                   key=index.terms.__getitem__) for r in roots}
        ranked = sorted(children, key=lambda r: (-len(children[r]), index.terms[r]))
        members: dict[int, int] = {}
        room = max(1, limit - 1)  # Thing is one of the nodes
        for r in ranked[:room]:
            members[r] = 0
        for r in ranked:
            for c in children[r]:
                if len(members) >= room:
                    break
                members.setdefault(c, 1)
        wanted = set(ranked) | {c for cs in children.values() for c in cs}
        graph = self._build(members, {}, {m for m, d in members.items() if d == 0})
        return self._answer(graph, over=len(wanted - set(members)), focus=None, depth=0)

    def around(self, iri: str, *, depth: int = 1, limit: int = DEFAULT_LIMIT) -> dict:
        """The classes within depth steps of iri (super/subclasses, classes its expressions mention,
        classes whose expressions mention it), with those expressions, at most limit classes."""
        index = self.index
        focus = index.id(iri)
        if iri == THING:
            return self.top(limit=limit)
        if focus is None or not (index.is_class(focus) or self._in_expressions(focus)):
            raise RequestError(f"The ontology has no class {iri!r}.", field="focus")
        members: dict[int, int] = {focus: 0}
        draw: dict[int, set[int] | None] = {}
        frontier, missed = [focus], set()
        for level in range(1, depth + 1):
            nxt = []
            for c in frontier:
                draw[c] = None
                mentioned: set[int] = set()
                for top in self._own_expressions(c):
                    self._closure(top, set(), mentioned)
                steps = [o for p, o in index.out(c) if p in _HIERARCHY and not index.is_blank[o]]
                steps += [s for s, p in index.into(c) if p in _HIERARCHY and not index.is_blank[s]]
                steps += sorted(mentioned, key=index.terms.__getitem__)
                users = self._owners_mentioning(c)
                for owner, top in users:
                    if members.get(owner, level) == level and draw.get(owner, set()) is not None:
                        draw.setdefault(owner, set()).add(top)  # type: ignore[union-attr]
                steps += [owner for owner, _ in users]
                for n in steps:
                    if n in members or not (index.is_class(n) or n in mentioned):
                        continue
                    if len(members) >= limit:
                        missed.add(n)
                        continue
                    members[n] = level
                    nxt.append(n)
            frontier = nxt
        # the paths up to the root, however far: the superclasses of the superclasses, above the focus
        up, seen = [focus], {focus}
        while up:
            nxt = []
            for c in up:
                for sup in index.named_supers(c):
                    if sup in seen or not index.is_class(sup):
                        continue
                    seen.add(sup)
                    if sup not in members:
                        if len(members) >= limit:
                            missed.add(sup)  # counted, and the path above it too
                        else:
                            members[sup] = depth + 1  # not walked into: only the path
                    nxt.append(sup)
            up = nxt
        draw = {o: w for o, w in draw.items() if o in members}
        for m, d in members.items():  # the classes at the edge bring their expressions too: a leaf's parent its own
            if d <= depth and index.is_class(m):
                draw.setdefault(m, None)
        explored = {m for m, d in members.items() if d < depth}
        graph = self._build(members, draw, explored)
        return self._answer(graph, over=len(missed - set(members)), focus=iri, depth=depth)

    def own(self, iris: Iterable[str]) -> OntologyGraph:
        """The graph of these classes with every edge out of them and their expressions, as in the whole graph."""
        index = self.index
        ids = [i for i in (index.id(iri) for iri in iris) if i is not None and (index.is_class(i)
                                                                                  or index.terms[i] == THING)]
        members = dict.fromkeys(ids, 0)
        explored = {i for i in ids if index.terms[i] != THING}
        return self._build_own(members, explored)

    def _build_own(self, members: dict[int, int], explored: set[int]) -> OntologyGraph:
        index = self.index
        draw: dict[int, set[int] | None] = dict.fromkeys(explored)
        # every named superclass takes part, so that each edge out of a member is drawn
        for m in explored:
            for s in index.named_supers(m):
                members.setdefault(s, 1)
            for p, o in index.out(m):
                if p == EQUIVALENT and not index.is_blank[o]:
                    members.setdefault(o, 1)
        return self._build(members, draw, explored)


class PartQueryBuilder:
    """The query builder's answers for one class at a time, each from that class's own part of the graph."""

    def __init__(self, hood: Neighbourhood, skeleton: OntologyGraph) -> None:
        self.hood = hood
        self.skeleton = skeleton
        self._owners: dict[str, str] | None = None
        self._lock = threading.Lock()

    def subjects(self, *, q: str = "", limit: int = MAX_SUGGESTIONS) -> list[dict]:
        # every class has an edge: to its superclasses, or to Thing
        return matching_classes(self.skeleton.classes(), q, limit)

    def _owner(self, subject: str) -> str | None:
        if subject in self.skeleton.nodes:
            return subject
        if subject.startswith(("x:", "v:")):
            return self.expression_owners().get(subject)
        return None

    def expression_owners(self) -> dict[str, str]:
        """Which class each expression or value node hangs from, found once by a pass over every class."""
        with self._lock:
            if self._owners is None:
                owners: dict[str, str] = {}
                index = self.hood.index
                todo = [int(c) for c in index.classes if self.hood._own_expressions(int(c))]
                for start in range(0, len(todo), _BATCH):
                    batch = todo[start:start + _BATCH]
                    graph = self.hood._build_own(dict.fromkeys(batch, 0), set(batch))
                    up: dict[str, str] = {}
                    for edge in graph.edges:  # each expression hangs from the first node that reaches it
                        if graph.nodes[edge.target].kind in ("expression", "value"):
                            up.setdefault(edge.target, edge.source)
                    for node_id in up:
                        owner, seen = up[node_id], {node_id}
                        while owner in up and owner not in seen:
                            seen.add(owner)
                            owner = up[owner]
                        owners.setdefault(node_id, owner)
                self._owners = owners
            return self._owners

    def _builder(self, subjects: Iterable[str]) -> QueryBuilder:
        owners = {o for o in (self._owner(s) for s in subjects if isinstance(s, str)) if o is not None}
        return QueryBuilder(self.hood.own(owners) if owners else OntologyGraph())

    def predicates(self, subject: str) -> list[dict]:
        return self._builder([subject]).predicates(subject)

    def objects(self, subject: str, predicate: str) -> list[dict]:
        return self._builder([subject]).objects(subject, predicate)

    def views(self, triples: list) -> list[dict]:
        rows = triples if isinstance(triples, list) else []
        subjects = [s for s in (t.get("subject") for t in rows if isinstance(t, dict)) if isinstance(s, str)]
        return self._builder(subjects[:200]).views(triples)


def skeleton(index: TripleIndex) -> OntologyGraph:
    """Thing and the named classes with their labels, groups and hierarchy, for search: no expressions, no edges."""
    with paused_gc():
        return _skeleton(index)


def _skeleton(index: TripleIndex) -> OntologyGraph:
    labeller = _Builder(())
    lab, pref = index._pred[LABEL], index._pred[PREF_LABEL]
    rows = (index.p == lab) | (index.p == pref)
    for s, p, o in zip(index.s[rows].tolist(), index.p[rows].tolist(), index.o[rows].tolist(), strict=True):
        value = index.terms[o]
        if isinstance(value, ox.Literal):
            (labeller.labels if p == lab else labeller.pref)[index.terms[s]].append(value)
    g = OntologyGraph()
    g.nodes[THING] = Node(THING, "Thing", "thing", "thing", THING, None, None)
    terms = index.terms
    for c in index.classes.tolist():
        iri = terms[c]
        g.nodes[iri] = Node(iri, labeller.label(iri), "class", "other", iri, None, None)
    sub = index._pred[SUBCLASS]
    rows = (index.p == sub) & ~index.blank[index.o] & (index.o != index.s)
    for s, o in zip(index.s[rows].tolist(), index.o[rows].tolist(), strict=True):
        child, parent = terms[s], terms[o]
        if child in g.nodes and parent in g.nodes and child != THING:
            g.parents[child].append(parent)
            g.children[parent].append(child)
    for iri, node in g.nodes.items():
        if node.kind == "class" and iri not in g.parents:
            g.parents[iri].append(THING)
            g.children[THING].append(iri)
    labeller.g = g
    labeller._assign_groups(None)  # the colours of the whole graph: they depend on the hierarchy alone
    g.stats = {"triples": index.triples, "classes": len(index.classes), "nodes": len(g.nodes), "edges": 0}
    return g

