"""Per-ontology compact graphs, search indexes and query builders, built once and kept in an LRU."""

from __future__ import annotations

import orjson
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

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

    def __init__(self, store, *, size: int = 8) -> None:
        self.store = store
        self.size = size
        self._cache: OrderedDict[tuple, Explored] = OrderedDict()
        self._lock = threading.Lock()
        self._building: dict[tuple, threading.Lock] = {}

    def get(self, ontology_id: str) -> Explored:
        """The explored ontology; raises the store's OntologyNotFoundError for unknown ids."""
        record = self.store.get(ontology_id)
        key = (ontology_id, getattr(record, "created", None))
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                return hit
            building = self._building.setdefault(key, threading.Lock())
        with building:  # one build per ontology at a time; others wait for it
            with self._lock:
                hit = self._cache.get(key)
                if hit is not None:
                    return hit
            graph = build_graph(self.store.triples(ontology_id), groups="mixing" if ontology_id == "mixing" else None)
            explored = Explored(graph, ClassIndex(graph), QueryBuilder(graph))
            with self._lock:
                self._cache[key] = explored
                self._building.pop(key, None)
                while len(self._cache) > self.size:
                    self._cache.popitem(last=False)
            return explored

    def forget(self, ontology_id: str) -> None:
        with self._lock:
            for key in [k for k in self._cache if k[0] == ontology_id]:
                del self._cache[key]


