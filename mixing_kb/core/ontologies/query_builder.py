"""Triple matching over a compact graph (thesis 7.2.6): suggestions, views and SPARQL ASK queries."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass

from ..errors import RequestError
from ..models import MAX_TRIPLES
from .graph import PREFIXES, Edge, Node, OntologyGraph

__all__ = ["QueryBuilder", "HIERARCHY_KINDS"]

HIERARCHY_KINDS = {"subClassOf", "equivalentClass", "implicit"}
OPERAND_NAMES = {"AND": "and", "OR": "or", "NOT": "not", "ONE OF": "one of"}
MAX_SUGGESTIONS = 500


def predicate_of(edge: Edge) -> str:
    """The predicate a person picks for an edge: its label, or the operator for an operand edge."""
    return edge.label or OPERAND_NAMES.get(edge.via or "", "member")


@dataclass(frozen=True)
class _Triple:
    subject: str
    predicate: str
    object: str


def matching_classes(nodes: Iterable[Node], q: str, limit: int) -> list[dict]:
    """The nodes whose label starts with q or has a word starting with it, by label, at most limit."""
    q = q.casefold().strip()
    out: list[dict[str, str | None]] = []
    for node in nodes:
        label = node.label.casefold()
        if q and not (label.startswith(q) or f" {q}" in f" {label}"):
            continue
        out.append({"id": node.id, "label": node.label, "kind": node.kind, "group": node.group, "iri": node.iri})
    out.sort(key=lambda d: (str(d["label"]).casefold(), str(d["id"])))
    return out[:limit]


class QueryBuilder:
    """Suggests subjects, predicates and objects that the graph allows, and turns chosen triples into views."""

    def __init__(self, graph: OntologyGraph) -> None:
        self.graph = graph
        self.incoming: dict[str, list[int]] = defaultdict(list)
        for index, edge in enumerate(graph.edges):
            self.incoming[edge.target].append(index)

    # ------------------------------------------------------------------ suggestions

    def _node(self, node_id: str) -> dict:
        node = self.graph.nodes.get(node_id)
        if node is None:
            raise RequestError(f"The graph has no node {node_id!r}.", field="subject")
        out = {"id": node.id, "label": node.label, "kind": node.kind, "group": node.group}
        if node.iri:
            out["iri"] = node.iri
        return out

    def subjects(self, *, q: str = "", limit: int = MAX_SUGGESTIONS) -> list[dict]:
        """Named classes that have at least one outgoing edge, filtered by a label prefix or word."""
        return matching_classes((n for n in self.graph.classes() if self.graph.out_edges.get(n.id)), q, limit)

    def predicates(self, subject: str) -> list[dict]:
        """The predicates on the subject's outgoing edges, with how many objects each has."""
        self._node(subject)
        counts: dict[str, int] = defaultdict(int)
        kinds: dict[str, str] = {}
        for index in self.graph.out_edges.get(subject, []):
            edge = self.graph.edges[index]
            name = predicate_of(edge)
            counts[name] += 1
            kinds[name] = edge.kind
        return [{"predicate": p, "kind": kinds[p], "objects": counts[p]} for p in sorted(counts, key=str.casefold)]

    def objects(self, subject: str, predicate: str) -> list[dict]:
        """The nodes the subject reaches by the predicate."""
        self._node(subject)
        out = []
        for index in self.graph.out_edges.get(subject, []):
            edge = self.graph.edges[index]
            if predicate_of(edge) == predicate:
                out.append(self._node(edge.target))
        if not out:
            raise RequestError(f"{self.graph.nodes[subject].label!r} has no edge {predicate!r}.", field="predicate")
        return out

    # ------------------------------------------------------------------ views

    def _edge_of(self, triple: _Triple) -> Edge:
        for index in self.graph.out_edges.get(triple.subject, []):
            edge = self.graph.edges[index]
            if edge.target == triple.object and predicate_of(edge) == triple.predicate:
                return edge
        raise RequestError(
            f"The graph has no triple ({triple.subject}, {triple.predicate}, {triple.object}).", field="triples"
        )

    def _is_hierarchy(self, edge: Edge) -> bool:
        """subClassOf or equivalentClass between named classes (not into a class expression)."""
        return edge.kind in HIERARCHY_KINDS and self.graph.nodes[edge.target].kind in ("class", "thing")

    def _root(self, edge: Edge) -> Edge:
        """The edge from a named class that the expression holding this edge hangs from."""
        seen = set()
        while self.graph.nodes[edge.source].kind == "expression" and edge.source not in seen:
            seen.add(edge.source)
            parents = self.incoming.get(edge.source)
            if not parents:
                break
            edge = self.graph.edges[parents[0]]
        return edge

    def _subtree(self, root: Edge) -> list[Edge]:
        edges, stack, seen = [root], [root.target], set()
        while stack:
            node_id = stack.pop()
            if node_id in seen or self.graph.nodes[node_id].kind != "expression":
                continue
            seen.add(node_id)
            for index in self.graph.out_edges.get(node_id, []):
                edge = self.graph.edges[index]
                edges.append(edge)
                stack.append(edge.target)
        return edges

    def _view(self, kind: str, title: str, edges: list[Edge]) -> dict:
        node_ids: list[str] = []
        for edge in edges:
            for n in (edge.source, edge.target):
                if n not in node_ids:
                    node_ids.append(n)
        patterns = list(dict.fromkeys(p for e in edges for p in e.pattern))
        query = PREFIXES + "ASK {\n" + "".join(f"  {p}\n" for p in patterns) + "}"
        return {
            "kind": kind,
            "title": title,
            "nodes": [self.graph.nodes[n].to_vis() for n in node_ids],
            "edges": [e.to_vis() for e in edges],
            "triples": [
                {"subject": e.source, "predicate": predicate_of(e), "object": e.target} for e in edges
            ],
            "sparql": query,
        }

    def views(self, triples: list) -> list[dict]:
        """One view for the chosen hierarchy triples, one per class expression touched, each with an ASK query."""
        if not isinstance(triples, list) or not triples:
            raise RequestError("'triples' must be a non-empty list of {subject, predicate, object}.", field="triples")
        if len(triples) > MAX_TRIPLES:
            raise RequestError(f"At most {MAX_TRIPLES} triples at once.", field="triples")
        chosen = []
        keys = ("subject", "predicate", "object")
        for t in triples:
            if not isinstance(t, dict) or not all(isinstance(t.get(k), str) for k in keys):
                raise RequestError("Each triple must be an object with string subject, predicate and object.",
                                   field="triples")
            chosen.append(self._edge_of(_Triple(t["subject"], t["predicate"], t["object"])))
        hierarchy = [e for e in chosen if self._is_hierarchy(e)]
        views = []
        if hierarchy:
            views.append(self._view("hierarchy", "Class hierarchy", list({e.id: e for e in hierarchy}.values())))
        roots: dict[str, Edge] = {}
        for edge in chosen:
            if self._is_hierarchy(edge):
                continue
            root = self._root(edge)
            roots.setdefault(root.id, root)
        for root in roots.values():
            source = self.graph.nodes[root.source].label
            target = self.graph.nodes[root.target]
            predicate = predicate_of(root)
            # A value restriction's label already ends with the value ("d value 0.12").
            title = f"{source} {predicate}"
            if not predicate.endswith(f" {target.label}"):
                title += f" {target.label}"
            views.append(self._view("expression", title, self._subtree(root)))
        return views
