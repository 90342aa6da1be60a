"""Per-ontology graphs, search indexes and query builders, built once and kept in LRUs bounded by bytes.

An ontology whose graph would use more than max_triples triples is never built whole: its graph
answers are parts built on demand from a compact index of its triples (see neighbourhood.py).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import orjson

from ..admission import Admission
from ..cache import Cache, release_memory
from ..errors import OntologyNotFoundError
from ..namespaces import local_name
from .entity import BYTES_PER_OWNER, Details, climb
from .graph import OntologyGraph, build_graph
from .hierarchy import Hierarchy
from .layout import radial_layout
from .loading import paused_gc
from .neighbourhood import DEFAULT_LIMIT, Neighbourhood, PartQueryBuilder, skeleton
from .query_builder import QueryBuilder
from .search import ClassIndex

__all__ = ["Explorer", "Explored", "GRAPH_MAX_TRIPLES"]

# Above this many triples that the graph uses (classes, hierarchy, class expressions, labels: not the
# other annotations), the whole graph is not built: built the old way, a million of them took 913 MB
# of RSS and 67 MB of JSON (benchmarks/memory.py), so 250,000 take some 250 MB.
GRAPH_MAX_TRIPLES = 250_000
# Measured with tracemalloc (benchmarks/memory.py --weights): a whole graph with its search index and
# query builder holds 900-1,100 bytes a node or edge (SOMA-HOME 1,000, general_import 940, 20,000
# synthetic classes 1,060); the classes kept for search of a graph too big to build, 400 bytes a class.
BYTES_PER_ELEMENT = 1100
# below this the garbage of a build is small, and a full collection would cost more than it gives back
_RELEASE_AFTER_TRIPLES = 100_000
# and below this weight (Explored.weigh) what is dropped is best left to the next upload, which reuses it: handing
# it back to the OS (malloc_trim) has that upload fault it in again, a tenth of a cdno-sized upload's time
_RELEASE_AFTER_BYTES = 64 << 20
_SWEEP_S = 5.0  # how often a worker looks for ontologies that another worker deleted
BYTES_PER_CLASS = 400
_MAX_OWNERS = 200_000  # expression node owners noted from the parts drawn
_REWEIGH_BYTES = 1 << 20  # growth that has the cache weigh an entry again


@dataclass
class Explored:
    """Everything the graph, search and query builder endpoints need for one ontology."""

    graph: OntologyGraph | None  # None when the ontology is too big to build whole
    index: ClassIndex
    _builder: QueryBuilder | PartQueryBuilder | None  # None: the whole graph's, made on first use
    hood: Neighbourhood | None = None
    key: tuple = ()
    json: Cache | None = None  # the serialised whole graphs, shared by the explorer's ontologies
    _positions: dict[str, tuple[float, float]] | None = field(default=None, repr=False)
    _hierarchy: Hierarchy | None = field(default=None, repr=False)
    _hierarchy_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    _details: Details | None = field(default=None, repr=False)
    _details_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    # expression and value node ids of the parts drawn -> the class each hangs from, for their details
    _owners: dict[str, str] = field(default_factory=dict, repr=False)
    # called with this when it holds more than before: given it, not bound to it, so that nothing this refers to
    # refers back, and dropping this frees it at once, without waiting for a collection of cycles
    grown: Callable[[Explored], None] | None = field(default=None, repr=False)
    _weighed: int = field(default=0, repr=False)  # what nbytes was when the cache last weighed it
    _index_bytes: int | None = field(default=None, repr=False)  # the index's, counted once: it never changes

    @property
    def partial(self) -> bool:
        return self.graph is None

    @property
    def builder(self) -> QueryBuilder | PartQueryBuilder:
        """The query builder, made on first use: an upload's first graph does not need it."""
        if self._builder is None:
            assert self.graph is not None
            self._builder = QueryBuilder(self.graph)  # two threads may both make one: the same, and cheap
        return self._builder

    def graph_json(self, views: tuple[str, ...] = ("classes",), *, focus: str | None = None, depth: int = 1,
                   limit: int = DEFAULT_LIMIT) -> bytes:
        """The vis-network JSON: the whole graph, or for a focus (or a graph too big) the part asked for."""
        if focus is not None or self.graph is None:
            if self.hood is None:
                raise ValueError("This ontology was explored without its index.")
            part = self.hood.around(focus, depth=depth, limit=limit) if focus else self.hood.top(limit=limit)
            if self.graph is None and self._note_owners(part):
                self._grew()
            return orjson.dumps(part)
        key = (self.key, tuple(sorted(set(views))))
        if self.json is None:
            return self._whole_json(key[1])
        return self.json.get_or_build(key, lambda: self._whole_json(key[1]))

    def _note_owners(self, part: dict) -> int:
        """Note the class each expression and value node of a part hangs from, by its edges; how many were new."""
        up: dict[str, str] = {}
        for edge in part["edges"]:
            if edge["to"].startswith(("x:", "v:")):
                up.setdefault(edge["to"], edge["from"])
        owners = self._owners
        if len(owners) > _MAX_OWNERS:
            owners.clear()
        before = len(owners)
        for node_id in up:
            owner = climb(up, node_id)
            if owner is not None:
                owners.setdefault(node_id, owner)
        return len(owners) - before

    def _whole_json(self, views: tuple[str, ...]) -> bytes:
        assert self.graph is not None
        # a dict per node and edge, all freed before it returns: the collector would only scan them (and the
        # graph, again) in vain
        with paused_gc():
            data = self.graph.to_vis(views=views, positions=self.positions())
            data["partial"] = False
            return orjson.dumps(data)

    @property
    def hierarchy(self) -> Hierarchy:
        """The class hierarchy for the tree, built on first use from the index, labelled as the graph is."""
        fresh = False
        with self._hierarchy_lock:
            if self._hierarchy is None:
                if self.hood is None:
                    raise ValueError("This ontology was explored without its index.")
                graph = self.hood.whole
                labels = {i: n.label for i, n in graph.nodes.items()} if graph is not None else None
                self._hierarchy = Hierarchy(self.hood.index, labels)
                fresh = True
            built = self._hierarchy
        self._grew(fresh)
        return built

    def positions(self) -> dict[str, tuple[float, float]]:
        if self._positions is None:
            assert self.graph is not None
            self._positions = radial_layout(self.graph)
        return self._positions

    def details(self, ntriples: Path) -> Details:
        """The entity details, built on first use from the ontology's N-Triples file."""
        fresh = False
        with self._details_lock:
            if self._details is None:
                index = self.hood.index if self.hood is not None else None
                self._details = Details(ntriples, self.index.graph, index=index, owners=self._owners)
                fresh = True
            built = self._details
        self._grew(fresh)
        return built

    def _grew(self, built: bool = False) -> None:
        """Tell the cache that holds this when a part was built, or it has grown much since it was weighed."""
        if self.grown is not None and (built or self.nbytes > self._weighed + max(_REWEIGH_BYTES, self._weighed // 8)):
            self.grown(self)

    def weigh(self) -> int:
        """nbytes, noted as what the cache holds it at."""
        self._weighed = self.nbytes
        return self._weighed

    @property
    def nbytes(self) -> int:
        """An estimate of the memory this holds, from the measured constants above."""
        if self._index_bytes is None:
            self._index_bytes = self.hood.index.nbytes if self.hood is not None else 0
        size = self._index_bytes
        if self._hierarchy is not None:
            size += self._hierarchy.nbytes
        if self._details is not None:
            size += self._details.nbytes
        size += BYTES_PER_OWNER * len(self._owners)
        if self.graph is not None:
            return size + BYTES_PER_ELEMENT * (len(self.graph.nodes) + len(self.graph.edges))
        return size + BYTES_PER_CLASS * len(self.index)


class Explorer:
    """Builds and caches the Explored of each ontology in a store, keyed by id and version, within max_bytes."""

    def __init__(self, store, *, size: int = 8, max_bytes: int = 384 << 20,
                 max_triples: int = GRAPH_MAX_TRIPLES, admission: Admission | None = None) -> None:
        self.store = store
        self.admission = admission  # bounds the builds, and the waits for a build, of what is not cached
        self.size = size
        self.max_triples = max_triples
        # three quarters for graphs and indexes, one for their JSON; a graph alone over the budget is
        # still kept (rebuilding it at every request would cost more), which the threshold bounds
        self._cache: Cache[tuple, Explored] = Cache(size, maxweight=max_bytes * 3 // 4, weigh=Explored.weigh)
        self._json: Cache[tuple, bytes] = Cache(4 * size, maxweight=max_bytes // 4, weigh=len, keep_oversized=False)
        self._swept = time.monotonic()

    def get(self, ontology_id: str) -> Explored:
        """The explored ontology; raises the store's OntologyNotFoundError for unknown ids."""
        if time.monotonic() - self._swept > _SWEEP_S:
            self.sweep()
        record = self.store.get(ontology_id)
        key = (ontology_id, getattr(record, "created", None))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        with self.admission.admit() if self.admission is not None else nullcontext():
            # one build per key at a time
            return self._cache.get_or_build(key, lambda: self._explore(ontology_id, key, record))

    def _reweigh(self, key: tuple, explored: Explored) -> None:
        """Weigh an entry again, now that it holds more (details, hierarchy), dropping others past the budget."""
        if self._cache.get(key) is explored:
            self._cache.put(key, explored)

    def sweep(self) -> None:
        """Drop what is kept of ontologies deleted or replaced since, by this worker or another."""
        self._swept = time.monotonic()
        stale = [key for key in self._cache.keys() if not self._current(key)]
        if stale:
            dropped = self._cache.discard(lambda key: key in stale)
            _release(dropped + self._json.discard(lambda key: key[0] in stale))

    def _current(self, key: tuple) -> bool:
        try:
            return getattr(self.store.get(key[0]), "created", None) == key[1]
        except OntologyNotFoundError:
            return False

    def forget(self, ontology_id: str) -> None:
        """Drop everything kept of an ontology; the memory of a big one goes back to the OS."""
        dropped = self._cache.discard(lambda key: key[0] == ontology_id)
        _release(dropped + self._json.discard(lambda key: key[0][0] == ontology_id))

    def holds(self, ontology_id: str) -> bool:
        """Whether anything of the ontology is kept."""
        return any(k[0] == ontology_id for k in self._cache.keys()) or any(
            k[0][0] == ontology_id for k in self._json.keys())

    def _explore(self, ontology_id: str, key: tuple, record) -> Explored:
        groups = "mixing" if ontology_id == "mixing" else None
        # made at upload when this worker took it, else read from its stored copy in chunks
        index = self.store.index(ontology_id)
        try:
            with paused_gc():  # what is built here is kept: no collection would find garbage in it
                if len(index) <= self.max_triples:
                    graph = build_graph(index, groups=groups)  # from the index's rows: no second pass over triples
                    explored = Explored(graph, ClassIndex(graph), None, Neighbourhood(index, whole=graph), key,
                                        self._json)
                else:
                    classes = skeleton(index)
                    hood = Neighbourhood(index, whole=classes)
                    explored = Explored(None, ClassIndex(classes, index), PartQueryBuilder(hood, classes), hood, key,
                                        self._json)
                explored.grown = partial(self._reweigh, key)
            return explored
        finally:
            if len(index) > _RELEASE_AFTER_TRIPLES:
                release_memory()  # the parse and the build of a big ontology leave much garbage behind


def _release(dropped: int) -> None:
    """After dropping what weighed dropped bytes, if that is big: the local names its build memoised too, then
    the memory back to the OS (not for nothing: a collection costs time, and anyone may ask to delete)."""
    if dropped < _RELEASE_AFTER_BYTES:
        return
    local_name.cache_clear()
    release_memory()
