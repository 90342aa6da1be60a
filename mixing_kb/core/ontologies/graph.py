"""The compact graph of an ontology: named classes as nodes, class expressions as AND/OR/NOT nodes
and labelled edges, never a blank node; in vis-network's shape, with a SPARQL pattern per edge."""

from __future__ import annotations

import gc
import hashlib
import re
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Final

import pyoxigraph as ox
from mypy_extensions import mypyc_attr

from ..compiled import check_fresh
from ..models import VIEWS
from ..namespaces import DUL, MIX, OWL, RDF, RDFS, SKOS, SOMA, XSD, local_name

check_fresh(__file__)  # built by setup.py with mypyc: never one older than this file

__all__ = ["OntologyGraph", "build_graph", "Edge", "Node", "VIEWS"]

# The module's names are Final: compiled, each is then a C variable, where any other is looked up in the module's
# dict at every use.
IAO_DEFINITION: Final = "http://purl.obolibrary.org/obo/IAO_0000115"

TYPE: Final[str] = RDF + "type"
FIRST: Final[str] = RDF + "first"
REST: Final[str] = RDF + "rest"
NIL: Final[str] = RDF + "nil"
SUBCLASS: Final[str] = RDFS + "subClassOf"
LABEL: Final[str] = RDFS + "label"
COMMENT: Final[str] = RDFS + "comment"
EQUIVALENT: Final[str] = OWL + "equivalentClass"
THING: Final[str] = OWL + "Thing"
NOTHING: Final[str] = OWL + "Nothing"
PREF_LABEL: Final[str] = SKOS + "prefLabel"
DATATYPE_PREFIXES: Final[tuple[str, ...]] = (XSD, RDFS + "Literal", RDF + "PlainLiteral", RDF + "langString")
SUBPROPERTY: Final[str] = RDFS + "subPropertyOf"
_ONTOLOGY: Final[str] = OWL + "Ontology"
CLASS_TYPES: Final[set[str]] = {OWL + "Class", RDFS + "Class"}
PROPERTY_TYPES: Final[dict[str, str]] = {
    OWL + "ObjectProperty": "object property",
    OWL + "DatatypeProperty": "data property",
    OWL + "AnnotationProperty": "annotation property",
    RDF + "Property": "property",
}
RESTRICTION_KINDS: Final[dict[str, str]] = {
    OWL + "someValuesFrom": "some",
    OWL + "allValuesFrom": "only",
    OWL + "hasValue": "value",
    OWL + "hasSelf": "Self",
    OWL + "minCardinality": "min",
    OWL + "maxCardinality": "max",
    OWL + "cardinality": "exactly",
    OWL + "minQualifiedCardinality": "min",
    OWL + "maxQualifiedCardinality": "max",
    OWL + "qualifiedCardinality": "exactly",
}
OPERATORS: Final[dict[str, str]] = {
    OWL + "intersectionOf": "AND", OWL + "unionOf": "OR", OWL + "complementOf": "NOT", OWL + "oneOf": "ONE OF"}
OPERATOR_SPARQL: Final[dict[str, str]] = {
    "AND": "owl:intersectionOf", "OR": "owl:unionOf", "NOT": "owl:complementOf", "ONE OF": "owl:oneOf"}
# Only these predicates of blank nodes matter for class expressions; the rest is skipped.
EXPRESSION_PREDICATES: Final[set[str]] = {TYPE, FIRST, REST, OWL + "onProperty", OWL + "onClass", OWL + "onDataRange",
                                          *RESTRICTION_KINDS, *OPERATORS}
_RELEVANT: Final[frozenset[str]] = frozenset(
    EXPRESSION_PREDICATES | {SUBCLASS, EQUIVALENT, LABEL, PREF_LABEL, COMMENT, IAO_DEFINITION, SUBPROPERTY}
)

PREFIXES: Final[str] = f"PREFIX rdf: <{RDF}>\nPREFIX rdfs: <{RDFS}>\nPREFIX owl: <{OWL}>\n"

# Colour groups of the bundled mixing ontology, by the root its classes descend from.
MIXING_IRI: Final[str] = MIX.rstrip("#")
MIXING_GROUPS: Final[list[tuple[str, str, str]]] = [
    (MIX + "LiquidIngredient", "liquid", "Liquid ingredients"),
    (MIX + "SemiLiquidIngredient", "semiliquid", "Semi-liquid ingredients"),
    (MIX + "PowderIngredient", "powder", "Powder ingredients"),
    (MIX + "SolidIngredient", "solid", "Solid ingredients"),
    (MIX + "Ingredient", "ingredient", "Ingredient categories"),
    (DUL + "Task", "task", "Tasks"),
    (SOMA + "Crockery", "container", "Containers"),
    (MIX + "KitchenTool", "tool", "Tools"),
    (SOMA + "Cutlery", "tool", "Tools"),
    (SOMA + "DesignedTool", "tool", "Tools"),
    (MIX + "Motion", "motion", "Motions"),
]
SPECIAL_GROUPS: Final[dict[str, str]] = {
    "thing": "owl:Thing, the root",
    "expression": "Class expressions (AND, OR, NOT, ONE OF)",
    "value": "Values and datatypes in restrictions",
    "individual": "Individuals",
    "property": "Properties",
    "other": "Other classes",
}
MAX_GENERIC_GROUPS: Final = 12
# The labels of upper-ontology classes that OBO files refer to as roots without importing their labels.
_OBO: Final = "http://purl.obolibrary.org/obo/"
UPPER_LABELS: Final[dict[str, str]] = {_OBO + k: v for k, v in {
    "BFO_0000001": "entity", "BFO_0000002": "continuant", "BFO_0000003": "occurrent",
    "BFO_0000004": "independent continuant", "BFO_0000006": "spatial region", "BFO_0000008": "temporal region",
    "BFO_0000015": "process", "BFO_0000016": "disposition", "BFO_0000017": "realizable entity",
    "BFO_0000019": "quality", "BFO_0000020": "specifically dependent continuant", "BFO_0000023": "role",
    "BFO_0000024": "fiat object part", "BFO_0000027": "object aggregate", "BFO_0000029": "site",
    "BFO_0000030": "object", "BFO_0000031": "generically dependent continuant", "BFO_0000034": "function",
    "BFO_0000040": "material entity", "BFO_0000141": "immaterial entity", "BFO_0000144": "process profile",
    "BFO_0000145": "relational quality", "BFO_0000182": "history",
    "CHEBI_23367": "molecular entity", "CHEBI_24431": "chemical entity", "CHEBI_36342": "subatomic particle",
    "CHEBI_50906": "role", "PR_000000001": "protein", "NCBITaxon_1": "root", "NCBITaxon_131567": "cellular organisms",
    "UBERON_0001062": "anatomical entity", "PATO_0000001": "quality", "IAO_0000030": "information content entity",
    "ENVO_01000254": "environmental system", "OBI_0000011": "planned process", "UO_0000000": "unit",
}.items()}
MAX_LABEL: Final = 60  # characters of a nested restriction's text shown on its node; the title has all of it


_OPAQUE: Final = re.compile(r"^[A-Za-z]+[_:]?\d{4,}$")


ON_PROPERTY: Final[str] = OWL + "onProperty"
ON_CLASS: Final[str] = OWL + "onClass"
ON_DATA_RANGE: Final[str] = OWL + "onDataRange"
DATATYPE_PROPERTY: Final[str] = OWL + "DatatypeProperty"
RDFS_LITERAL: Final[str] = RDFS + "Literal"
# The tables' items as tuples and the restriction predicates' qnames, built once rather than per expression.
_OPERATOR_ITEMS: Final[tuple[tuple[str, str], ...]] = tuple(OPERATORS.items())
_RESTRICTION_ITEMS: Final[tuple[tuple[str, str], ...]] = tuple(RESTRICTION_KINDS.items())
_QNAMES: Final[dict[str, str]] = {pred: "owl:" + pred[len(OWL):] for pred in RESTRICTION_KINDS}
_CARDINALITIES: Final[frozenset[str]] = frozenset(("min", "max", "exactly"))
_NO_PROPS: Final[dict[str, list]] = {}  # the properties of a blank node that has none; never written to
_NONE: Final[tuple[None]] = (None,)
# Each operator and restriction predicate's rank (its table's order, operators first) and the shape it gives.
_SHAPES: Final[dict[str, tuple[int, tuple]]] = {pred: (rank, shape) for rank, (pred, shape) in enumerate(
    [(pred, (pred, op, None, None)) for pred, op in _OPERATOR_ITEMS]
    + [(pred, (None, None, pred, word)) for pred, word in _RESTRICTION_ITEMS])}
# the walk of all the lists at once stops after 64 cells, or with 16 lists left
_LIST_STEPS: Final = 64
_FEW_LISTS: Final = 16
_NO_RANK: Final[int] = len(_SHAPES)
_NO_SHAPE: Final[tuple[None, None, None, None]] = (None, None, None, None)
_SHAPE_BY_RANK: Final[list[tuple]] = [shape for _, shape in sorted(_SHAPES.values())]
# the kinds of edge drawn with an arrow
_ARROWS: Final[frozenset[str]] = frozenset(("subClassOf", "implicit", "equivalentClass"))
# How an expression is reached (via), as the SPARQL path from its owner to it.
_VIA_SPARQL: Final[dict[str, str]] = {
    "subClassOf": "rdfs:subClassOf", "equivalentClass": "owl:equivalentClass", "NOT": "owl:complementOf",
    **{op: f"{sparql}/rdf:rest*/rdf:first" for op, sparql in OPERATOR_SPARQL.items() if op != "NOT"}}


# pyoxigraph's term types and the memoised local name, as C variables too (through the module, each use is two
# lookups)
_LITERAL: Final = ox.Literal
_NAMED_NODE: Final = ox.NamedNode
_BLANK_NODE: Final = ox.BlankNode
_local: Final = local_name

# Copying a ready hasher is faster than making one: blake2b's constructor parses its parameters each time.
_new_hasher: Final = hashlib.blake2b(digest_size=8).copy


def _digest(text: str) -> str:
    """The 8-byte blake2b of text, in hex."""
    hasher = _new_hasher()
    hasher.update(text.encode())
    return hasher.hexdigest()


def _hash(*parts: str) -> str:
    return _digest("\x1f".join(parts))


def _first_objects(s, o, mask, terms: int):
    """Per term, the object of the first of the rows in mask it is the subject of (rows sorted by subject), else -1."""
    import numpy as np

    subjects, objects = s[mask], o[mask]
    first = np.concatenate(([True], subjects[1:] != subjects[:-1]))[:len(subjects)]
    table: np.ndarray = np.full(terms, -1, dtype=np.int64)
    table[subjects[first]] = objects[first]
    return table


def _iri(term: str) -> str:
    return f"<{term}>"


# An edge's SPARQL pattern is made when it is asked for (only the query builder asks, and for a few edges), from its
# recipe: a code, then what the pattern is made from.
_ONE_TRIPLE: Final = 1  # (code, the source's var, the predicate's qname, the target's var): one triple
_IMPLICIT: Final = 2  # (code, the class's var): a class with no named superclass
_OPERATOR: Final = 3  # (code, the owner's var, how the owner reaches it, the operator node's var, its qname)
_MEMBER: Final = 4  # (code, the operator node's var, its qname, the member's var): a member of its RDF list
_COMPLEMENT: Final = 5  # (code, the NOT node's var, the member's var)
# (code, the owner's var, via, the onProperty triple's tail, word, qname, value, the filler's joint, the filler's var)
_RESTRICTION: Final = 6


def _membership(owner_var: str | None, via: str, var: str) -> str:
    """The SPARQL linking the owner to the blank node var, by how it is reached."""
    if via == "filler":
        return ""  # the restriction edge that reached it already names it
    return f"{owner_var} {_VIA_SPARQL[via]} {var} ."


def _pattern(edge_id: str, recipe: tuple) -> tuple[str, ...]:
    """The SPARQL pattern of the edge edge_id made from its recipe (see _ONE_TRIPLE)."""
    if not recipe:
        return ()
    code = recipe[0]
    if code == _ONE_TRIPLE:
        return (f"{recipe[1]} {recipe[2]} {recipe[3]} .",)
    if code == _MEMBER:
        return (f"{recipe[1]} {recipe[2]}/rdf:rest*/rdf:first {recipe[3]} .",)
    if code == _COMPLEMENT:
        return (f"{recipe[1]} owl:complementOf {recipe[2]} .",)
    if code == _IMPLICIT:
        var = recipe[1]
        return (f"FILTER NOT EXISTS {{ {var} rdfs:subClassOf ?super . "
                f"FILTER(isIRI(?super) && ?super != owl:Thing && ?super != {var}) }}",)
    if code == _OPERATOR:
        _, owner_var, via, var, sparql = recipe
        link = _membership(owner_var, via, var)
        return (link, f"{var} {sparql} [] .") if link else (f"{var} {sparql} [] .",)
    _, owner_var, via, on_property, word, qname, value, on_what, target_var = recipe
    # Reached as the filler of another restriction, the restriction is the owner's own node; else its variable is
    # named from the edge's id.
    if via == "filler":
        rvar = owner_var
        pattern: tuple[str, ...] = (rvar + on_property,)
    else:
        rvar = "?r_" + edge_id[2:10]
        pattern = (_membership(owner_var, via, rvar), rvar + on_property)
    if word in _CARDINALITIES:
        if isinstance(value, _LITERAL):
            pattern += (f"{rvar} {qname} {value} .",)
        if on_what:
            pattern += (f"{rvar} {on_what} {target_var} .",)
    elif word == "Self":
        if isinstance(value, _LITERAL):
            pattern += (f"{rvar} owl:hasSelf {value} .",)
    else:
        pattern += (f"{rvar} {qname} {target_var} .",)
    return pattern


# init=False and an __init__ of their own: compiled, it sets the slots directly, where the one dataclasses
# generates runs as Python (these are made once per node and edge of every graph)
@dataclass(slots=True, init=False)
class Node:
    id: str
    label: str
    kind: str  # class, thing, expression, value, datatype, individual, property
    group: str
    iri: str | None
    title: str | None
    var: str | None  # the SPARQL term or variable standing for it
    undeclared: bool

    def __init__(self, id: str, label: str, kind: str, group: str = "other", iri: str | None = None,
                 title: str | None = None, var: str | None = None, undeclared: bool = False) -> None:
        self.id, self.label, self.kind, self.group = id, label, kind, group
        self.iri, self.title, self.var, self.undeclared = iri, title, var, undeclared

    def to_vis(self, xy: tuple[float, float] | None = None) -> dict:
        """The node as vis-network's, at xy if given."""
        kind = self.kind
        out: dict = {"id": self.id, "label": self.label, "group": self.group, "kind": kind}
        if self.iri:
            out["iri"] = self.iri
        if self.title:
            out["title"] = self.title
        if kind == "expression":
            out["shape"] = "box" if self.label != "NOT" else "ellipse"
        elif kind == "value" or kind == "datatype":
            out["shape"] = "box"
        if xy is not None:
            out["x"], out["y"] = xy
        return out


@dataclass(slots=True, init=False)
class Edge:
    id: str
    source: str
    target: str
    label: str
    kind: str  # subClassOf, equivalentClass, restriction, operand, implicit, type, subPropertyOf
    via: str | None
    recipe: tuple  # what its SPARQL pattern is made from (see _pattern)

    def __init__(self, id: str, source: str, target: str, label: str, kind: str, via: str | None = None,
                 recipe: tuple = ()) -> None:
        self.id, self.source, self.target, self.label, self.kind = id, source, target, label, kind
        self.via, self.recipe = via, recipe

    @property
    def pattern(self) -> tuple[str, ...]:
        """The SPARQL triple patterns that match the statement this edge draws."""
        return _pattern(self.id, self.recipe)

    def to_vis(self) -> dict:
        kind = self.kind
        out: dict[str, str | bool] = {
            "id": self.id, "from": self.source, "to": self.target, "label": self.label, "kind": kind,
        }
        if kind == "equivalentClass" or self.via == "equivalentClass":
            out["dashes"] = True
        if kind in _ARROWS:
            out["arrows"] = "to"
        return out


@dataclass
class OntologyGraph:
    """A compact graph and the indexes search and the query builder need."""

    nodes: dict[str, Node] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)
    parents: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))
    children: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))
    groups: dict[str, dict] = field(default_factory=dict)
    stats: dict[str, int] = field(default_factory=dict)
    comments: dict[str, str] = field(default_factory=dict)
    extra: dict[str, tuple[list[Node], list[Edge]]] = field(default_factory=dict)
    _out_edges: tuple[int, dict[str, list[int]]] = field(default=(-1, {}), repr=False, compare=False)

    @property
    def out_edges(self) -> dict[str, list[int]]:
        """The positions in edges of each node's outgoing edges, made at the first use (the query builder's)."""
        counted, out = self._out_edges
        if counted != len(self.edges):
            out = defaultdict(list)
            for i, e in enumerate(self.edges):
                out[e.source].append(i)
            self._out_edges = (len(self.edges), out)
        return out

    def classes(self) -> list[Node]:
        return [n for n in self.nodes.values() if n.kind == "class"]

    def to_vis(self, *, views: Iterable[str] = ("classes",),
               positions: Mapping[str, tuple[float, float]] | None = None) -> dict:
        """The graph as vis-network data: nodes (at their positions, if given), edges, groups (for a legend) and
        stats."""
        at = (positions or {}).get
        nodes = [n.to_vis(at(n.id)) for n in self.nodes.values()]
        edges = [e.to_vis() for e in self.edges]
        for view in views:
            if view in self.extra:
                extra_nodes, extra_edges = self.extra[view]
                nodes.extend(n.to_vis(at(n.id)) for n in extra_nodes)
                edges.extend(e.to_vis() for e in extra_edges)
        return {"nodes": nodes, "edges": edges, "groups": self.groups, "stats": self.stats}


@mypyc_attr(allow_interpreted_subclasses=True)  # entity.py and neighbourhood.py build on it
class _Builder:
    """One pass over the triples into indexes, then the compact graph."""

    def __init__(self, triples: Iterable[ox.Triple]) -> None:
        self.types: dict[str, set[str]] = {}
        self.sub: list[tuple[str, object]] = []
        self.eq: list[tuple[str, object]] = []
        self.blank: dict[str, dict[str, list]] = {}
        self._canon: dict[str, str] = {}
        self._lists: dict[str, list] = {}
        self._props: dict[str, tuple[str, str, bool]] = {}
        self._shapes: dict[str, tuple] = {}
        self.labels: dict[str, list[ox.Literal]] = defaultdict(list)
        self.pref: dict[str, list[ox.Literal]] = defaultdict(list)
        self.comments: dict[str, str] = {}
        self.subprops: list[tuple[str, str]] = []
        self.ontology_iris: list[str] = []
        self.count = 0
        if hasattr(triples, "terms"):  # a TripleIndex (neighbourhood.py): its integer rows, not the triples
            self._index_rows(triples)
        else:
            self._index(triples)
        self.g = OntologyGraph()
        self.edge_ids: set[str] = set()

    @staticmethod
    def _key(term) -> object:
        kind = type(term)
        if kind is _NAMED_NODE:
            return term.value
        if kind is _BLANK_NODE:
            return "_:" + term.value
        return term  # a Literal (or a quoted triple), kept as is

    def _index(self, triples) -> None:
        # The hot loop: locals and plain dicts, because it runs once per triple.
        named, blank, literal = _NAMED_NODE, _BLANK_NODE, _LITERAL
        types, blanks, labels, prefs, comments = self.types, self.blank, self.labels, self.pref, self.comments
        sub_append, eq_append, subprop_append = self.sub.append, self.eq.append, self.subprops.append
        expression_predicates = EXPRESSION_PREDICATES
        relevant = _RELEVANT
        count = 0
        for t in triples:
            count += 1
            p = t.predicate.value
            if p not in relevant:
                continue  # synonyms, cross-references and other annotations: most triples of big ontologies
            s_term = t.subject
            o_term = t.object
            s_kind = type(s_term)
            o_kind = type(o_term)
            if o_kind is named:
                o = o_term.value
            elif o_kind is blank:
                o = "_:" + o_term.value
            else:
                o = o_term
            if s_kind is blank:
                if p in expression_predicates:
                    key = "_:" + s_term.value
                    props = blanks.get(key)
                    if props is None:
                        props = blanks[key] = {}
                    values = props.get(p)
                    if values is None:
                        props[p] = [o]
                    else:
                        values.append(o)
                continue
            if s_kind is not named:
                continue
            s = s_term.value
            if p == TYPE:
                if o_kind is named:
                    known = types.get(s)
                    if known is None:
                        types[s] = {o}
                    else:
                        known.add(o)
                    if o == _ONTOLOGY:
                        self.ontology_iris.append(s)
            elif p == SUBCLASS:
                sub_append((s, o))
            elif p == EQUIVALENT:
                eq_append((s, o))
            elif o_kind is literal:
                if p == LABEL:
                    labels[s].append(o)
                elif p == PREF_LABEL:
                    prefs[s].append(o)
                elif p == COMMENT or (p == IAO_DEFINITION and s not in comments):
                    comments[s] = o.value
            elif p == SUBPROPERTY and o_kind is named:
                subprop_append((s, o))
        self.count = count

    def _index_rows(self, index) -> None:
        """The same indexes from a TripleIndex's rows, which hold only the triples the graph uses,
        split by predicate with numpy so that each kind of row is read by a loop of its own."""
        import numpy as np  # only here: graph.py is imported where numpy's start-up is not wanted

        terms, names, ids = index.terms, index.predicates, index._pred
        keys = ["_:b%d" % i if v is None else v for i, v in enumerate(terms)]  # noqa: UP031 - a hot loop
        s_col, p_col, o_col, blank = index.s, index.p, index.o, index.blank
        named_s = ~blank[s_col]

        # The rows as typed lists read by index: compiled, that is a C loop over each list, where a zip (with strict=,
        # or over untyped values) steps through Python's iterators and makes a tuple a row.
        def rows(mask) -> tuple[list[int], list[int]]:
            return s_col[mask].tolist(), o_col[mask].tolist()

        # The keys and names as object arrays, so that numpy, not the loops, picks each row's strings.
        key_array = np.fromiter(keys, dtype=object, count=len(keys))
        name_array = np.fromiter(names, dtype=object, count=len(names))

        def key_rows(mask) -> tuple[list[str], list]:
            return key_array[s_col[mask]].tolist(), key_array[o_col[mask]].tolist()

        # a blank node's rdf:type (owl:Restriction, owl:Class) is never read: a quarter of these rows, left out
        expression = np.isin(p_col, [ids[p] for p in EXPRESSION_PREDICATES if p != TYPE]) & ~named_s
        blanks = self.blank
        last: str | None = None
        props: dict[str, list] = {}
        # the rows are sorted by subject, so that each blank node's come together: its dict is made once, at its first
        subjects: list[str] = key_array[s_col[expression]].tolist()
        predicates: list[str] = name_array[p_col[expression]].tolist()
        objects: list = key_array[o_col[expression]].tolist()
        for i in range(len(subjects)):
            s, p, o = subjects[i], predicates[i], objects[i]
            if s != last:
                last = s
                blanks[s] = props = {p: [o]}
                continue
            values = props.get(p)
            if values is None:
                props[p] = [o]
            else:
                values.append(o)
        named: np.ndarray = np.zeros(len(terms), dtype=bool)
        named[np.fromiter(index.named.values(), dtype=np.int64, count=len(index.named))] = True
        rows_s, rows_p, rows_o = s_col[expression], p_col[expression], o_col[expression]
        self._index_shapes(key_array, rows_s, rows_p, rows_o, ids, blank, named)
        self._index_lists(key_array, rows_s, rows_p, rows_o, ids, blank)
        types = self.types
        ss, obs = key_rows((p_col == ids[TYPE]) & named_s & ~blank[o_col])
        for i in range(len(ss)):
            s, o = ss[i], obs[i]
            if type(o) is str:
                known = types.get(s)
                if known is None:
                    types[s] = {o}
                else:
                    known.add(o)
                if o == _ONTOLOGY:
                    self.ontology_iris.append(s)
        ss, obs = key_rows((p_col == ids[SUBCLASS]) & named_s)
        self.sub = [(ss[i], obs[i]) for i in range(len(ss))]
        ss, obs = key_rows((p_col == ids[EQUIVALENT]) & named_s)
        self.eq = [(ss[i], obs[i]) for i in range(len(ss))]
        literal = ~named & ~blank  # every other term is a literal
        literal_o = literal[o_col] & named_s
        for pred, pool in ((LABEL, self.labels), (PREF_LABEL, self.pref)):
            ss, obs = key_rows((p_col == ids[pred]) & literal_o)
            for i in range(len(ss)):
                pool[ss[i]].append(obs[i])
        # as the one loop over the triples had it: the last rdfs:comment, else the first definition
        comments = self.comments
        si, oi = rows((p_col == ids[IAO_DEFINITION]) & literal_o)
        for i in range(len(si)):
            comments.setdefault(terms[si[i]], terms[oi[i]].value)
        si, oi = rows((p_col == ids[COMMENT]) & literal_o)
        for i in range(len(si)):
            comments[terms[si[i]]] = terms[oi[i]].value
        si, oi = rows((p_col == ids[SUBPROPERTY]) & named_s & ~blank[o_col] & ~literal[o_col])
        self.subprops = [(terms[si[i]], terms[oi[i]]) for i in range(len(si))]
        self.count = index.triples

    def _index_shapes(self, key_array, s, p, o, ids, blank, named) -> None:
        """Every blank node's shape (see _shape), and the text (see render) of each restriction on a named property
        with a named or literal filler and no cardinality, at once with numpy from the blank nodes' rows."""
        import numpy as np

        if not len(s):
            return
        rank_of: np.ndarray = np.full(len(ids), _NO_RANK, dtype=np.int16)
        for pred, (rank, _) in _SHAPES.items():
            rank_of[ids[pred]] = rank
        starts = np.flatnonzero(np.concatenate(([True], s[1:] != s[:-1])))  # the rows are sorted by subject
        lowest = np.minimum.reduceat(rank_of[p], starts)  # the shape's rank: the lowest among the node's predicates
        shaped = lowest < _NO_RANK
        self._shapes.update(zip(key_array[s[starts[shaped]]].tolist(),
                                map(_SHAPE_BY_RANK.__getitem__, lowest[shaped].tolist()), strict=True))
        ranks: np.ndarray = np.full(len(blank), _NO_RANK, dtype=np.int16)
        ranks[s[starts]] = lowest
        shape_pred = np.array([ids[shape[0] or shape[2]] for shape in _SHAPE_BY_RANK] + [-1])[ranks]
        value = _first_objects(s, o, p == shape_pred[s], len(blank))
        prop = _first_objects(s, o, p == ids[ON_PROPERTY], len(blank))
        plain = np.isin(ranks, [r for r, shape in enumerate(_SHAPE_BY_RANK)
                               if shape[3] is not None and shape[3] not in _CARDINALITIES and shape[3] != "Self"])
        which = np.flatnonzero(plain & (prop >= 0) & (value >= 0))
        which = which[named[prop[which]] & ~blank[value[which]]]
        # each term's text once (as render has it: a name's local name, a literal as itself), then the texts by format
        named_terms, at = np.unique(np.concatenate((prop[which], value[which])), return_inverse=True)
        texts = np.fromiter((_local(t) if type(t) is str else str(t) for t in key_array[named_terms].tolist()),
                            dtype=object, count=len(named_terms))[at]
        words = np.array([shape[3] for shape in _SHAPE_BY_RANK] + [None], dtype=object)
        # an f-string a restriction, read by index from typed lists: compiled, a C loop, where map and str.format
        # parse the format and go through Python's iterators each time
        owners: list[str] = key_array[which].tolist()
        props: list[str] = texts[:len(which)].tolist()
        kinds: list[str] = words[ranks[which]].tolist()
        fillers: list[str] = texts[len(which):].tolist()
        canon = self._canon
        for i in range(len(owners)):
            canon[owners[i]] = f"({props[i]} {kinds[i]} {fillers[i]})"

    def _index_lists(self, key_array, s, p, o, ids, blank) -> None:
        """The members of the RDF lists of intersections, unions and enumerations, as list_items finds them, walked
        all at once with numpy: step by step, every list's next cell at each step."""
        import numpy as np

        firsts = _first_objects(s, o, p == ids[FIRST], len(blank))
        rests = _first_objects(s, o, p == ids[REST], len(blank))
        cell: np.ndarray = np.zeros(len(blank), dtype=bool)
        cell[s] = True  # a blank node with rows here: a key of self.blank, as list_items asks
        listed = (p == ids[OWL + "intersectionOf"]) | (p == ids[OWL + "unionOf"]) | (p == ids[OWL + "oneOf"])
        head: np.ndarray = np.zeros(len(blank), dtype=bool)
        head[o[listed]] = True
        heads = np.flatnonzero(head & blank)
        cur, alive = heads.copy(), np.arange(len(heads))
        walked, members = [], []
        for _ in range(_LIST_STEPS):
            if len(alive) < _FEW_LISTS:
                break  # the few long lists left are quicker walked one by one, by list_items
            at = cur[alive]
            inside = cell[at]
            alive, at = alive[inside], at[inside]
            item = firsts[at]
            some = item >= 0
            walked.append(alive[some])
            members.append(item[some])
            nxt = rests[at]
            on = nxt >= 0
            alive = alive[on]
            cur[alive] = nxt[on]
        done: np.ndarray = np.ones(len(heads), dtype=bool)
        done[alive] = False  # not at their end yet: left to list_items, which looks for a cycle too
        if not walked:
            return
        which, items = np.concatenate(walked), np.concatenate(members)
        order = np.argsort(which, kind="stable")  # by list, each one's members in the order walked
        flat = key_array[items[order]].tolist()
        bounds = np.concatenate(([0], np.cumsum(np.bincount(which, minlength=len(heads))))).tolist()
        keys = key_array[heads].tolist()
        lists = dict(zip(keys, map(flat.__getitem__, map(slice, bounds, bounds[1:])), strict=True))
        for i in np.flatnonzero(~done).tolist():
            del lists[keys[i]]
        self._lists.update(lists)

    # ------------------------------------------------------------------ labels

    def label(self, iri: str) -> str:
        for pool in (self.labels.get(iri), self.pref.get(iri)):
            if pool and len(pool) == 1:  # the usual case; any one non-blank label wins whatever its language
                value = pool[0].value
                if value.strip():
                    return value
                continue
            pool = [lit for lit in pool if lit.value.strip()] if pool else None
            if pool:
                for lit in pool:
                    if lit.language == "en" or (lit.language or "").startswith("en-"):
                        return lit.value
                for lit in pool:
                    if not lit.language:
                        return lit.value
                return pool[0].value
        return _local(iri)

    def group_label(self, iri: str, members: Iterable[str] = ()) -> str:
        """A readable name for the group under a top class, even when the file does not label that class."""
        if iri in self.labels or iri in self.pref:
            return self.label(iri)
        known = UPPER_LABELS.get(iri)
        if known:
            return known
        local = _local(iri)
        # an imported root the file only refers to: named by the nearest labelled classes under it
        level, seen = [iri], {iri}
        for _ in range(6):
            below = []
            for p in level:
                for c in self.g.children.get(p, ()):
                    if c not in seen:
                        seen.add(c)
                        below.append(c)
            level = below
            named = sorted({self.label(c) for c in level if c in self.labels or c in self.pref}, key=str.casefold)
            if named:
                return f"{local} ({named[0]}{', …' if len(named) > 1 else ''})"
            if not level or len(seen) > 10_000:
                break
        named = sorted({self.label(c) for c in members if c in self.labels or c in self.pref}, key=str.casefold)
        return f"{local} ({named[0]}{', …' if len(named) > 1 else ''})" if named else local

    def property_label(self, iri: str) -> str:
        """A property's local name (hasMotion), or its label where the name is an opaque id (RO_0002162)."""
        local = _local(iri)
        return self.label(iri) if _OPAQUE.match(local) else local

    def title(self, iri: str, label: str) -> str:
        comment = self.comments.get(iri)
        text = f"{label}\n{iri}"
        if comment:
            text += "\n" + (comment if len(comment) <= 400 else comment[:397] + "...")
        return text

    # ------------------------------------------------------------------ nodes

    def class_node(self, iri: str, *, undeclared: bool = False) -> Node:
        node = self.g.nodes.get(iri)
        if node is None:
            if iri == THING:
                node = Node(THING, "Thing", "thing", "thing", THING, f"owl:Thing\n{THING}", _iri(THING))
            else:
                label = self.label(iri)
                node = Node(iri, label, "class", "other", iri, self.title(iri, label), _iri(iri), undeclared)
            self.g.nodes[iri] = node
        return node

    def value_node(self, owner: str, prop: str, value) -> Node:
        if isinstance(value, _LITERAL):
            nid = "v:" + _hash(owner, prop, str(value))
            dt = value.datatype.value if value.datatype else None
            title = f"{value.value}" + (f"\n{dt}" if dt else "") + (f"\n@{value.language}" if value.language else "")
            shown = value.value if value.value.strip() else f'"{value.value}"'
            node = Node(nid, shown, "value", "value", None, title, str(value))
        else:
            nid = "v:" + _hash(owner, prop, str(value))
            node = Node(nid, str(value), "value", "value", None, str(value), None)
        self.g.nodes.setdefault(nid, node)
        return self.g.nodes[nid]

    def named_target(self, iri: str, *, data: bool) -> Node:
        """A named filler: a class, a datatype (data restrictions) or an individual (hasValue)."""
        if iri in self.g.nodes:
            return self.g.nodes[iri]
        if data or iri.startswith(DATATYPE_PREFIXES):
            if iri in self.labels:
                label = self.label(iri)
            else:
                label = "xsd:" + iri[len(XSD):] if iri.startswith(XSD) else _local(iri)
            node = Node(iri, label, "datatype", "value", iri, iri, _iri(iri))
            self.g.nodes[iri] = node
            return node
        return self.class_node(iri, undeclared=not (self.types.get(iri, set()) & CLASS_TYPES))

    # ------------------------------------------------------------------ expressions

    def render(self, term, seen: set[str] | None = None) -> str:
        """A canonical Manchester-like text of an expression, for ids and titles."""
        if type(term) is not str:
            return str(term)
        canon = self._canon
        cached = canon.get(term)
        if cached is not None:
            return cached
        if not term.startswith("_:"):
            text = canon[term] = _local(term)  # a name: the same few properties and classes again and again
            return text
        # seen holds the blank nodes on the path down to term, added on the way in and taken off on the way out
        if seen is None:
            seen = set()
        elif term in seen:
            return "(cycle)"
        seen.add(term)
        text = self._render(term, seen)
        seen.discard(term)
        if "(cycle)" not in text:
            canon[term] = text
        return text

    def _render(self, term: str, seen: set[str]) -> str:
        b = self.blank.get(term, _NO_PROPS)
        # the cached texts read first: most parts are names or expressions rendered before (through the bound
        # get: a part may be a Literal, which the dict's str keys would refuse to a compiled call)
        known = self._canon.get
        pred, op, kind, word = self._shapes.get(term) or self._shape(term, b)
        if op is not None:
            if op == "NOT":
                m = b[pred][0]
                return f"(not {known(m) or self.render(m, seen)})"
            members = [known(m) or self.render(m, seen) for m in self.list_items(b[pred][0])]
            return "(" + f" {op.lower()} ".join(members) + ")" if op != "ONE OF" else "{" + ", ".join(members) + "}"
        prop = b.get(ON_PROPERTY)
        if not prop or kind is None:
            return "(anonymous)"
        value = b[kind][0]
        value = known(value) or self.render(value, seen)
        prop_text = known(prop[0]) or self.render(prop[0], seen)
        if word in _CARDINALITIES:
            filler = b.get(ON_CLASS) or b.get(ON_DATA_RANGE)
            tail = f" {known(filler[0]) or self.render(filler[0], seen)})" if filler else ")"
            return f"({prop_text} {word} {value}" + tail
        if word == "Self":
            return f"({prop_text} Self)"
        return f"({prop_text} {word} {value})"

    def list_items(self, head) -> list:
        """The members of an RDF list; the same list (never changed by callers) for the same head."""
        known = self._lists.get(head) if type(head) is str else None
        if known is not None:
            return known
        start = head
        items: list = []
        seen = set()
        get = self.blank.get  # only blank nodes are its keys: a name (rdf:nil) or a literal ends the list
        while head not in seen:
            cell = get(head)
            if cell is None:
                break
            seen.add(head)
            first = cell.get(FIRST)
            if first:
                items.append(first[0])
            rest = cell.get(REST)
            if not rest:
                break
            head = rest[0]
        if type(start) is str:
            self._lists[start] = items
        return items

    def attach(self, owner: Node, via: str, expr: str, depth: int = 0) -> None:
        """Hang the expression expr under owner, reached by via (subClassOf, equivalentClass, operand)."""
        if depth > 64:
            return  # absurdly deep nesting: stop rather than recurse without end
        b = self.blank.get(expr)
        if not b:
            return
        pred, op, _, _ = self._shapes.get(expr) or self._shape(expr, b)
        if op is not None:
            self.operator(owner, via, expr, op, b[pred][0], depth)
        elif ON_PROPERTY in b:
            self.restriction(owner, via, expr, depth)

    def _shape(self, expr: str, b: dict[str, list]) -> tuple:
        """The operator of the blank node expr and its predicate, else its restriction's word and predicate
        (each None when it has none), found once: its text, its nodes and its edges all ask."""
        # the first operator in the table's order, else the first kind of restriction: the lowest rank among
        # the node's few predicates, rather than a test of each of the tables' fourteen
        best: int = _NO_RANK
        shape: tuple = _NO_SHAPE
        for pred in b:
            ranked = _SHAPES.get(pred)
            if ranked is not None and ranked[0] < best:
                best, shape = ranked
        self._shapes[expr] = shape
        return shape

    def operator(self, owner: Node, via: str, expr: str, op: str, members, depth: int) -> None:
        canon = self.render(expr)
        nid = "x:" + _digest(f"{owner.id}\x1f{via}\x1f{canon}")
        nodes = self.g.nodes
        if nid in nodes:
            return  # the same expression under the same owner twice: one node is enough
        var = "?x_" + nid[2:10]
        label = op if op != "ONE OF" else canon
        node = nodes[nid] = Node(nid, label, "expression", "expression", None, f"{op}\n{canon}", var)
        stats = self.g.stats
        stats["expressions"] = stats.get("expressions", 0) + 1
        sparql = OPERATOR_SPARQL[op]
        recipe = (_OPERATOR, owner.var, via, var, sparql)
        if via == "subClassOf" or via == "equivalentClass":
            self.edge(owner, node, via, via, via, recipe)
        else:
            self.edge(owner, node, "", "operand", via, recipe)
        items = [members] if op == "NOT" else self.list_items(members)
        for item in items:
            if type(item) is str:
                if item.startswith("_:"):
                    self.attach(node, op, item, depth + 1)
                elif op == "ONE OF":
                    self.individual_node(item)
                else:
                    target = nodes.get(item) or self.class_node(item)
                    if op == "NOT":
                        self.edge(node, target, "", "operand", op, (_COMPLEMENT, var, target.var))
                    else:
                        self.edge(node, target, "", "operand", op, (_MEMBER, var, sparql, target.var))
            else:
                target = self.value_node(nid, op, item)
                self.edge(node, target, "", "operand", op, (_MEMBER, var, sparql, target.var))

    def individual_node(self, iri: str) -> Node:
        node = self.g.nodes.get(iri)
        if node is None:
            label = self.label(iri)
            node = Node(iri, label, "individual", "individual", iri, self.title(iri, label), _iri(iri))
            self.g.nodes[iri] = node
        return node

    def _property(self, prop: str) -> tuple[str, str, bool]:
        """A property's label, its onProperty triple's tail and whether it is declared a data property."""
        known = self._props[prop] = (
            self.property_label(prop), f" owl:onProperty <{prop}> .", DATATYPE_PROPERTY in self.types.get(prop, ())
        )
        return known

    def restriction(self, owner: Node, via: str, expr: str, depth: int) -> None:
        b = self.blank.get(expr, _NO_PROPS)
        props = b.get(ON_PROPERTY)
        if not props:
            return  # a filler that is a bare anonymous class ([ a owl:Class ]): its node, and nothing under it
        prop = props[0]
        if type(prop) is not str or prop.startswith("_:"):
            return  # an inverse-of property expression: rare; left out rather than half-shown
        _, _, pred, word = self._shapes.get(expr) or self._shape(expr, b)
        if pred is None:
            return
        prop_label, on_property, data = self._props.get(prop) or self._property(prop)
        text = self._canon.get(expr) or self.render(expr)
        value = b[pred][0]
        qname = _QNAMES[pred]
        on_what = ""  # how a cardinality's filler is joined: owl:onClass or owl:onDataRange
        if word in _CARDINALITIES:
            data = data or ON_DATA_RANGE in b
            literal = isinstance(value, _LITERAL)
            label = f"{prop_label} {word} {value.value if literal else value}"
            on = (b.get(ON_CLASS) or b.get(ON_DATA_RANGE) or _NONE)[0]
            if on is None:
                target = self.named_target(RDFS_LITERAL if data else THING, data=data)
            elif isinstance(on, str) and on.startswith("_:"):
                target = self.wrapped(owner, via, expr, on, depth)
                on_what = "owl:onDataRange" if data else "owl:onClass"
            else:
                if isinstance(on, str):
                    target = self.named_target(on, data=data)
                else:
                    target = self.value_node(owner.id, prop, on)
                on_what = "owl:onDataRange" if ON_DATA_RANGE in b else "owl:onClass"
        elif word == "Self":
            label = f"{prop_label} Self"
            target = owner
        elif type(value) is str:
            label = f"{prop_label} {word}"
            if value.startswith("_:"):
                target = self.wrapped(owner, via, expr, value, depth)
            else:
                target = self.g.nodes.get(value) or (
                    self.individual_node(value) if word == "value" else
                    self.named_target(value, data=data or ON_DATA_RANGE in b))
        else:
            label = f"{prop_label} {word} {value.value}" if word == "value" else f"{prop_label} {word}"
            target = self.value_node(f"{owner.id}\x1f{via}\x1f{text}", prop, value)
        # the id from what the statement is (its text names its filler and numbers; the property, the predicate and
        # the filler's joint tell apart what the text does not), and the restriction's variable from the id
        eid = self._edge_id((owner.id, label, target.id, "restriction", via, text, prop, pred, on_what))
        recipe = (_RESTRICTION, owner.var, via, on_property, word, qname, value, on_what, target.var)
        stats = self.g.stats
        stats["restrictions"] = stats.get("restrictions", 0) + 1
        self.edge(owner, target, label, "restriction", via, recipe, eid)

    def wrapped(self, owner: Node, via: str, expr: str, filler: str, depth: int) -> Node:
        """The node standing for a complex filler: its operator node, or an AND of one restriction."""
        fb = self.blank.get(filler, _NO_PROPS)
        canon = self.render(filler)
        nid = "x:" + _digest(f"{owner.id}\x1f{via}\x1f{self.render(expr)}\x1ffiller\x1f{canon}")
        nodes = self.g.nodes
        node = nodes.get(nid)
        if node is not None:
            return node
        var = "?x_" + nid[2:10]
        stats = self.g.stats
        for pred, op in _OPERATOR_ITEMS:
            if pred in fb:
                label = op if op != "ONE OF" else canon
                node = nodes[nid] = Node(nid, label, "expression", "expression", None, f"{op}\n{canon}", var)
                stats["expressions"] = stats.get("expressions", 0) + 1
                items = [fb[pred][0]] if op == "NOT" else self.list_items(fb[pred][0])
                self.edges_for_members(node, op, items, depth)
                return node
        # A restriction whose filler is itself a restriction: a node named as that restriction.
        text = canon[1:-1] if canon.startswith("(") and canon.endswith(")") else canon
        label = text if len(text) <= MAX_LABEL else text[:MAX_LABEL - 1] + "…"
        node = nodes[nid] = Node(nid, label, "expression", "expression", None, text, var)
        stats["expressions"] = stats.get("expressions", 0) + 1
        self.restriction(node, "filler", filler, depth + 1)
        return node

    def edges_for_members(self, node: Node, op: str, items, depth: int) -> None:
        var = node.var
        nodes = self.g.nodes
        for item in items:
            if type(item) is str:
                if item.startswith("_:"):
                    self.attach(node, op, item, depth + 1)
                elif op != "ONE OF":
                    target = nodes.get(item) or self.class_node(item)
                    if op == "NOT":
                        self.edge(node, target, "", "operand", op, (_COMPLEMENT, var, target.var))
                    else:
                        self.edge(node, target, "", "operand", op, (_MEMBER, var, OPERATOR_SPARQL[op], target.var))

    def edge(
        self, source: Node, target: Node, label: str, kind: str, via: str | None, recipe: tuple,
        eid: str | None = None,
    ) -> None:
        """Draw an edge, once: recipe is what its SPARQL pattern is made from (see _pattern)."""
        sid, tid = source.id, target.id
        if eid is None:
            eid = self._edge_id((sid, label, tid, kind, via or ""))
        edge_ids = self.edge_ids
        if eid in edge_ids:
            return  # the same statement twice (two equal restrictions on one class): drawn once
        edge_ids.add(eid)
        self.g.edges.append(Edge(eid, sid, tid, label, kind, via, recipe))

    @staticmethod
    def _edge_id(parts: tuple[str, ...]) -> str:
        """An edge's id: the 8-byte blake2b of what tells it from others (its ends, label, kind, how it is reached, and
        for a restriction more), joined; its SPARQL pattern follows from that."""
        hasher = _new_hasher()  # _digest, inlined: this runs once per edge
        hasher.update("\x1f".join(parts).encode())
        return "e:" + hasher.hexdigest()

    # ------------------------------------------------------------------ the whole graph

    def build(self, *, groups: str | None = None) -> OntologyGraph:
        g = self.g
        declared = [s for s, ts in self.types.items() if ts & CLASS_TYPES and s not in (THING, NOTHING)]
        g.nodes[THING] = Node(THING, "Thing", "thing", "thing", THING, f"owl:Thing\n{THING}", _iri(THING))
        nodes = g.nodes
        # the methods called as self.method, not through local names: compiled, that is a direct call
        for iri in sorted(declared):
            self.class_node(iri)
        for s, o in (*self.sub, *self.eq):
            if isinstance(o, str) and not o.startswith("_:"):
                nodes.get(s) or self.class_node(s)
                nodes.get(o) or self.class_node(o)
        parents, children = g.parents, g.children
        for pairs, relation, sparql in ((self.sub, "subClassOf", "rdfs:subClassOf"),
                                        (self.eq, "equivalentClass", "owl:equivalentClass")):
            subclass = relation == "subClassOf"
            for s, o in pairs:
                if subclass and (s == THING or s == NOTHING):
                    continue
                owner = nodes.get(s) or self.class_node(s)
                if type(o) is not str:
                    continue
                if o.startswith("_:"):
                    self.attach(owner, relation, o)
                elif o != s:
                    target = nodes.get(o) or self.class_node(o)
                    self.edge(owner, target, relation, relation, None, (_ONE_TRIPLE, owner.var, sparql, target.var))
                    if subclass:
                        parents[s].append(o)
                        children[o].append(s)
        classes = [node for node in nodes.values() if node.kind == "class"]  # no node is added from here on
        thing, comments = nodes[THING], self.comments
        for node in classes:
            if node.id not in parents:
                self.edge(node, thing, "subClassOf", "implicit", None, (_IMPLICIT, node.var))
                parents[node.id].append(THING)
                children[THING].append(node.id)
        for node in classes:
            if node.iri in comments:
                g.comments[node.id] = comments[node.iri]
        self._assign_groups(groups)
        self._extra_views()
        g.stats.update({
            "triples": self.count,
            "classes": len(classes),
            "nodes": len(g.nodes),
            "edges": len(g.edges),
        })
        g.stats.setdefault("expressions", 0)
        g.stats.setdefault("restrictions", 0)
        return g

    def _top(self, iri: str, memo: dict[str, str]) -> str:
        """The top-level ancestor (a direct child of Thing) reached through first parents."""
        path = []
        cur = iri
        while cur not in memo:
            parents = [p for p in self.g.parents.get(cur, []) if p != THING and p not in path and p != cur]
            if not parents:
                memo[cur] = cur
                break
            path.append(cur)
            cur = min(parents)
        top = memo[cur]
        for p in path:
            memo[p] = top
        return top

    def _tops(self, classes: list[Node]) -> dict[str, str]:
        """_top of the classes whose chain of first parents has no cycle, each chain followed once; the
        others are left to _top, which steps around a cycle."""
        parents = self.g.parents
        first: dict[str, str | None] = {}
        for node in classes:
            iri = node.id
            its = parents.get(iri, ())
            if len(its) == 1:  # most classes: no list to make
                first[iri] = None if its[0] == THING or its[0] == iri else its[0]
                continue
            candidates = [p for p in its if p != THING and p != iri]
            first[iri] = min(candidates) if candidates else None
        memo: dict[str, str] = {}
        for start in first:
            if start in memo:
                continue  # on the chain of a class before it: done
            path: list[str] = []
            on_path: set[str] = set()
            cur = start
            while cur not in memo:
                if cur not in first or cur in on_path:
                    path = []  # a cycle, or a parent that is no class node
                    break
                nxt = first[cur]
                if nxt is None:
                    memo[cur] = cur
                    break
                path.append(cur)
                on_path.add(cur)
                cur = nxt
            if path:
                top = memo[cur]
                for p in path:
                    memo[p] = top
        return memo

    def _assign_groups(self, scheme: str | None) -> None:
        g = self.g
        classes = [n for n in g.nodes.values() if n.kind == "class"]
        if scheme == "mixing" or MIXING_IRI in self.ontology_iris:
            order = {root: (name, text) for root, name, text in MIXING_GROUPS}
            for node in classes:
                node.group = "other"
                seen, frontier = set(), [node.id]
                found = None
                while frontier and not found:
                    nxt = []
                    for cur in frontier:
                        if cur in order:
                            found = order[cur]
                            break
                        for p in g.parents.get(cur, []):
                            if p not in seen:
                                seen.add(p)
                                nxt.append(p)
                    frontier = nxt
                if found:
                    node.group = found[0]
            used = {n.group for n in g.nodes.values()}
            g.groups = {name: {"label": text} for _, name, text in MIXING_GROUPS if name in used}
            if "value" in used:
                g.groups["value"] = {"label": "Motion parameters and other values"}
        else:
            memo = self._tops(classes)
            tops: dict[str, int] = defaultdict(int)
            top_of = {}
            for node in classes:
                top = memo[node.id] if node.id in memo else self._top(node.id, memo)
                top_of[node.id] = top
                tops[top] += 1
            biggest = sorted(tops, key=lambda t: (-tops[t], t))[:MAX_GENERIC_GROUPS]
            names = {t: f"top:{_hash(t)}" for t in biggest}
            for node in classes:
                node.group = names.get(top_of[node.id], "other")
            members = defaultdict(list)
            for node_id, top in top_of.items():
                if top in names:
                    members[top].append(node_id)
            g.groups = {names[t]: {"label": self.group_label(t, members[t]), "iri": t, "classes": tops[t]}
                        for t in biggest}
        used = {n.group for n in g.nodes.values()}
        for name, text in SPECIAL_GROUPS.items():
            if name in used and name not in g.groups:
                g.groups[name] = {"label": text}

    def _extra_views(self) -> None:
        """Individuals (with their classes) and properties (with their hierarchy), off by default."""
        g = self.g
        inds, ind_edges = [], []
        not_individual = CLASS_TYPES | set(PROPERTY_TYPES) | {OWL + "Ontology", OWL + "Restriction"}
        for s, types in self.types.items():
            if s in g.nodes or types & not_individual:
                continue
            classes = sorted(t for t in types if t in g.nodes and g.nodes[t].kind in ("class", "thing"))
            if not classes and OWL + "NamedIndividual" not in types:
                continue
            label = self.label(s)
            inds.append(Node(s, label, "individual", "individual", s, self.title(s, label), _iri(s)))
            for c in classes:
                recipe = (_ONE_TRIPLE, _iri(s), "rdf:type", _iri(c))
                ind_edges.append(Edge("e:" + _hash(s, "type", c), s, c, "type", "type", None, recipe))
        props, prop_edges = [], []
        seen = set()
        for s, types in self.types.items():
            kinds = [PROPERTY_TYPES[t] for t in types if t in PROPERTY_TYPES]
            if kinds and s not in g.nodes:
                label = self.label(s)
                title = self.title(s, label) + f"\n({kinds[0]})"
                props.append(Node("p:" + s, label, "property", "property", s, title, _iri(s)))
                seen.add(s)
        for s, o in self.subprops:
            if s in seen and o in seen:
                recipe = (_ONE_TRIPLE, _iri(s), "rdfs:subPropertyOf", _iri(o))
                eid = "e:" + _hash(s, "subPropertyOf", o)
                prop_edges.append(Edge(eid, "p:" + s, "p:" + o, "subPropertyOf", "subPropertyOf", None, recipe))
        g.extra = {"individuals": (inds, ind_edges), "properties": (props, prop_edges)}
        g.stats["individuals"] = len(inds)
        g.stats["properties"] = len(props)


def build_graph(triples: Iterable[ox.Triple], *, groups: str | None = None) -> OntologyGraph:
    """The compact graph of an ontology's triples."""
    # Building allocates millions of small objects and no cycles; the cyclic collector would
    # rescan them again and again (a third of the time on large graphs).
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _Builder(triples).build(groups=groups)
    finally:
        if enabled:
            gc.enable()
