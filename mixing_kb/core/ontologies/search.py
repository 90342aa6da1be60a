"""Class search over a compact graph: named classes only, prefix matches first, then fuzzy ones."""

from __future__ import annotations

from rapidfuzz import fuzz, process

from ..namespaces import local_name
from .graph import OntologyGraph

__all__ = ["ClassIndex"]


class ClassIndex:
    """Labels of the named classes of one graph, ready for search as you type."""

    def __init__(self, graph: OntologyGraph) -> None:
        self.graph = graph
        self.ids = [n.id for n in graph.classes()]
        self.labels = [graph.nodes[i].label for i in self.ids]
        self.folded = [label.casefold() for label in self.labels]
        self.local = [local_name(graph.nodes[i].iri or "").casefold() for i in self.ids]

    def _brief(self, node_id: str) -> dict:
        node = self.graph.nodes[node_id]
        return {"id": node.id, "label": node.label}

    def hit(self, index: int, score: float, match: str) -> dict:
        node_id = self.ids[index]
        node = self.graph.nodes[node_id]
        return {
            "id": node_id, "label": node.label, "iri": node.iri, "group": node.group,
            "score": round(score, 1), "match": match,
            "parents": [self._brief(p) for p in self.graph.parents.get(node_id, []) if p in self.graph.nodes],
            "children": [self._brief(c) for c in self.graph.children.get(node_id, [])[:50]],
        }

    def search(self, query: str, *, limit: int = 20) -> list[dict]:
        """Classes for a query, best first: whole-label matches, prefixes, then fuzzy matches."""
        q = " ".join(query.split()).casefold()
        if not q:
            return []
        seen: set[int] = set()
        ranked: list[tuple[tuple, int, float, str]] = []
        for i, (label, local) in enumerate(zip(self.folded, self.local, strict=True)):
            if label == q or local == q:
                ranked.append(((0, len(label), label), i, 100.0, "exact"))
            elif label.startswith(q) or local.startswith(q):
                ranked.append(((1, len(label), label), i, 100.0, "prefix"))
            elif f" {q}" in f" {label}":
                ranked.append(((2, len(label), label), i, 95.0, "word"))
        ranked.sort()
        hits = []
        for _, i, score, how in ranked[:limit]:
            seen.add(i)
            hits.append(self.hit(i, score, how))
        if len(hits) < limit and len(q) >= 2:
            for _, score, i in process.extract(q, self.folded, scorer=fuzz.WRatio, limit=limit * 2, score_cutoff=60):
                if i in seen:
                    continue
                seen.add(i)
                hits.append(self.hit(i, float(score), "fuzzy"))
                if len(hits) >= limit:
                    break
        return hits
