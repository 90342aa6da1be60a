"""Search over an ontology's named classes, properties and individuals: exact matches first (label, local name
or IRI), then prefixes, words, then fuzzy matches."""

from __future__ import annotations

import threading
from collections.abc import Iterable
from typing import Any

import pyoxigraph as ox
from rapidfuzz import fuzz, process

from ..namespaces import OWL, local_name
from .graph import CLASS_TYPES, LABEL, PREF_LABEL, PROPERTY_TYPES, TYPE, OntologyGraph, _Builder

__all__ = ["ClassIndex", "KINDS"]

KINDS = ("class", "property", "individual")
_NOT_INDIVIDUAL = CLASS_TYPES | set(PROPERTY_TYPES) | {OWL + "Ontology", OWL + "Restriction", OWL + "Class"}


class ClassIndex:
    """Labels of the named classes, properties and individuals of one ontology, ready for search as you type.

    The classes come from the graph (the whole one, or the skeleton of a big ontology); properties and
    individuals from the whole graph's extra views, or from the ontology's triple index when there is none."""

    ids: list[str]
    labels: list[str]
    iris: list[str]
    kinds: list[str]
    folded: list[str]
    local: list[str]

    def __init__(self, graph: OntologyGraph, triples=None) -> None:
        self.graph = graph
        self._triples = triples
        self._lock = threading.Lock()
        self._built = False

    def __len__(self) -> int:
        """The entries searched: the classes, and the properties and individuals once they are read."""
        return len(self.ids) if self._built else len(self.graph.classes())

    def _build(self) -> None:
        """The labels folded for matching, made at the first search: a big ontology's first view need not wait."""
        with self._lock:
            if self._built:
                return
            graph = self.graph
            entries = [(n.id, n.label, n.iri or "", "class") for n in graph.classes()]
            extra = graph.extra
            if extra:
                for node in extra.get("properties", ((), ()))[0]:
                    entries.append((node.iri or node.id, node.label, node.iri or "", "property"))
                for node in extra.get("individuals", ((), ()))[0]:
                    entries.append((node.id, node.label, node.iri or "", "individual"))
            elif self._triples is not None:
                entries.extend(_others(self._triples, graph))
            self.ids = [e[0] for e in entries]
            self.labels = [e[1] for e in entries]
            self.iris = [e[2] for e in entries]
            self.kinds = [e[3] for e in entries]
            self.folded = [label.casefold() for label in self.labels]
            self.local = [local_name(iri).casefold() if iri else "" for iri in self.iris]
            self._triples = None
            self._built = True

    def _brief(self, node_id: str) -> dict:
        node = self.graph.nodes[node_id]
        return {"id": node.id, "label": node.label}

    def hit(self, index: int, score: float, match: str) -> dict:
        node_id, kind = self.ids[index], self.kinds[index]
        hit: dict[str, Any] = {"id": node_id, "label": self.labels[index], "iri": self.iris[index] or None,
                               "kind": kind, "score": round(score, 1), "match": match}
        if kind == "class":
            node = self.graph.nodes[node_id]
            hit["group"] = node.group
            hit["parents"] = [self._brief(p) for p in self.graph.parents.get(node_id, []) if p in self.graph.nodes]
            hit["children"] = [self._brief(c) for c in self.graph.children.get(node_id, [])[:50]]
        else:
            hit.update(group=kind, parents=[], children=[])
        return hit

    def search(self, query: str, *, limit: int = 20, kinds: Iterable[str] = KINDS) -> list[dict]:
        """Entities of those kinds for a query, best first: exact matches, prefixes, words, then fuzzy matches."""
        q = " ".join(query.split()).casefold()
        if not q:
            return []
        self._build()
        wanted = set(kinds)
        every = wanted >= set(KINDS)
        raw = query.strip()
        ranked: list[tuple[tuple, int, float, str]] = []
        for i, (label, local) in enumerate(zip(self.folded, self.local, strict=True)):
            if not every and self.kinds[i] not in wanted:
                continue
            if label == q or local == q or self.iris[i] == raw:
                ranked.append(((0, len(label), label), i, 100.0, "exact"))
            elif label.startswith(q) or local.startswith(q):
                ranked.append(((1, len(label), label), i, 100.0, "prefix"))
            elif f" {q}" in f" {label}":
                ranked.append(((2, len(label), label), i, 95.0, "word"))
        ranked.sort()
        seen: set[int] = set()
        hits = []
        for _, i, score, how in ranked[:limit]:
            seen.add(i)
            hits.append(self.hit(i, score, how))
        if len(hits) < limit and len(q) >= 2:
            choices = self.folded if every else {i: f for i, f in enumerate(self.folded) if self.kinds[i] in wanted}
            for _, score, i in process.extract(q, choices, scorer=fuzz.WRatio, limit=limit * 2, score_cutoff=60):
                if i in seen:
                    continue
                seen.add(i)
                hits.append(self.hit(i, float(score), "fuzzy"))
                if len(hits) >= limit:
                    break
        return hits


def _others(index, graph: OntologyGraph) -> list[tuple[str, str, str, str]]:
    """The properties and individuals named in a TripleIndex (a big ontology's), with their labels."""
    terms = index.terms
    pred = index._pred
    rows = index.p == pred[TYPE]
    typed: dict[str, set[str]] = {}
    for s, o in zip(index.s[rows], index.o[rows], strict=True):
        subject, kind = terms[s], terms[o]
        if isinstance(subject, str) and isinstance(kind, str):
            typed.setdefault(subject, set()).add(kind)
    found = {}
    for iri, types in typed.items():
        if iri in graph.nodes:
            continue
        if types & set(PROPERTY_TYPES):
            found[iri] = "property"
        elif not types & _NOT_INDIVIDUAL and (OWL + "NamedIndividual" in types or types & graph.nodes.keys()):
            found[iri] = "individual"
    labeller = _Builder(())
    rows = (index.p == pred[LABEL]) | (index.p == pred[PREF_LABEL])
    for s, p, o in zip(index.s[rows], index.p[rows], index.o[rows], strict=True):
        subject, value = terms[s], terms[o]
        if subject in found and isinstance(value, ox.Literal):
            (labeller.labels if p == pred[LABEL] else labeller.pref)[subject].append(value)
    return [(iri, labeller.label(iri), iri, kind) for iri, kind in sorted(found.items())]
