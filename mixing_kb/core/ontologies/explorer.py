"""Per-ontology compact graphs, search indexes and query builders, built once and kept in an LRU."""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field

import orjson

from ..admission import Admission
from ..cache import Cache
from .graph import OntologyGraph, build_graph
from .layout import radial_layout
from .query_builder import QueryBuilder
from .search import ClassIndex

__all__ = ["Explorer", "Explored"]


@dataclass
class Explored:
    """Everything the graph, search and query builder endpoints need for one ontology."""

    graph: OntologyGraph
    index: ClassIndex
    builder: QueryBuilder
    _json: dict[tuple[str, ...], bytes] = field(default_factory=dict)
    _positions: dict[str, tuple[float, float]] | None = None

    def graph_json(self, views: tuple[str, ...] = ("classes",)) -> bytes:
        """The vis-network JSON of the graph with server-computed positions, serialised once per set of views."""
        key = tuple(sorted(set(views)))
        if key not in self._json:
            data = self.graph.to_vis(views=key)
            positions = self.positions()
            for node in data["nodes"]:
                xy = positions.get(node["id"])
                if xy is not None:
                    node["x"], node["y"] = xy
            self._json[key] = orjson.dumps(data)
        return self._json[key]

    def positions(self) -> dict[str, tuple[float, float]]:
        if self._positions is None:
            self._positions = radial_layout(self.graph)
        return self._positions


class Explorer:
    """Builds and caches the Explored of each ontology in a store, keyed by id and version."""

    def __init__(
        self, store, *, size: int = 8, max_elements: int = 400_000, admission: Admission | None = None
    ) -> None:
        self.store = store
        self.admission = admission  # bounds the builds, and the waits for a build, of what is not cached
        self.size = size
        # weighed by nodes and edges, some 1.5 kB each with their index and JSON: 400,000 fill about 600 MB
        self._cache: Cache[tuple, Explored] = Cache(
            size, maxweight=max_elements, weigh=lambda e: len(e.graph.nodes) + len(e.graph.edges)
        )

    def get(self, ontology_id: str) -> Explored:
        """The explored ontology; raises the store's OntologyNotFoundError for unknown ids."""
        record = self.store.get(ontology_id)
        key = (ontology_id, getattr(record, "created", None))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        with self.admission.admit() if self.admission is not None else nullcontext():
            return self._cache.get_or_build(key, lambda: self._explore(ontology_id))  # one build per key at a time

    def forget(self, ontology_id: str) -> None:
        self._cache.discard(lambda key: key[0] == ontology_id)

    def _explore(self, ontology_id: str) -> Explored:
        graph = build_graph(self.store.triples(ontology_id), groups="mixing" if ontology_id == "mixing" else None)
        return Explored(graph, ClassIndex(graph), QueryBuilder(graph))


