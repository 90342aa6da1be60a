"""The named class hierarchy of an ontology, from the compact index of its triples: top classes,
children by page, counts of children, descendants and parents, and the paths from the top to a class."""

from __future__ import annotations

import heapq
from collections.abc import Mapping

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from ..errors import RequestError
from ..namespaces import local_name
from .graph import SUBCLASS, THING
from .neighbourhood import TripleIndex

__all__ = ["Hierarchy", "MAX_PATHS"]

MAX_PATHS = 10
# Measured with tracemalloc (benchmarks/details.py --weights): besides its arrays, the lists and lookup table
# of the classes' IRIs, labels and depths, a class's label (shared with the graph's when it has one) and its
# local name otherwise.
BYTES_PER_CLASS = 100
_MAX_STEPS = 20_000  # partial paths looked at for one class: many-parent lattices have exponentially many paths


class Hierarchy:
    """The rdfs:subClassOf hierarchy of the named classes of a TripleIndex, counted once, read by page.

    labels maps IRIs to the labels the graph shows; a class without one shows its local name.
    """

    def __init__(self, index: TripleIndex, labels: Mapping[str, str] | None = None) -> None:
        classes = index.classes
        n = len(classes)
        terms = index.terms
        self.iris: list[str] = [terms[c] for c in classes.tolist()]
        labels = labels or {}
        self.labels: list[str] = [labels.get(iri) or local_name(iri) or iri for iri in self.iris]
        self._pos = dict(zip(self.iris, range(n), strict=True))
        folded = [label.casefold() for label in self.labels]
        order = sorted(range(n), key=folded.__getitem__)  # ties stay in the index's order
        rank = np.empty(n, dtype=np.int64)
        rank[order] = np.arange(n)
        # the subClassOf edges between two distinct named classes, each once
        where = np.full(len(index.terms), -1, dtype=np.int64)
        where[classes] = np.arange(n)
        rows = (index.p == index._pred[SUBCLASS]) & ~index.blank[index.o] & (index.o != index.s)
        child, parent = where[index.s[rows]], where[index.o[rows]]
        keep = (child >= 0) & (parent >= 0)
        pairs = _unique(child[keep] * n + parent[keep])
        child, parent = pairs // max(n, 1), pairs % max(n, 1)
        by_parent = np.lexsort((rank[child], parent))
        self._kids = child[by_parent]
        self._kid_rows = np.searchsorted(parent[by_parent], np.arange(n + 1))
        by_child = np.lexsort((rank[parent], child))
        self._ups = parent[by_child]
        self._up_rows = np.searchsorted(child[by_child], np.arange(n + 1))
        self.children_count = np.diff(self._kid_rows)
        self.parents_count = np.diff(self._up_rows)
        # cycles: each strongly connected set of classes counts as one node of a DAG
        edges = csr_matrix((np.ones(len(child), dtype=np.int8), (parent, child)), shape=(n, n))
        _, comp = connected_components(edges, directed=True, connection="strong") if n else (0, np.zeros(0, int))
        self.descendants_count = _descendants(comp, parent, child)
        # top classes: no named superclass, or in a cycle that no class outside it is above
        sizes = np.bincount(comp, minlength=n) if n else np.zeros(0, int)
        cp, cc = comp[parent], comp[child]
        entered = np.zeros(len(sizes), dtype=bool)
        entered[cc[cp != cc]] = True
        top = (self.parents_count == 0) | ((sizes[comp] > 1) & ~entered[comp])
        self.top = np.flatnonzero(top)[np.argsort(rank[np.flatnonzero(top)], kind="stable")]
        # the distance of each class from the nearest top class, to walk the shortest paths first
        source = np.full(len(self.top), n)
        down = csr_matrix((np.ones(len(child) + len(self.top)), (np.concatenate([parent, source]),
                                                                 np.concatenate([child, self.top]))),
                          shape=(n + 1, n + 1))
        self._depth = (dijkstra(down, indices=n, unweighted=True)[:n] - 1).tolist()
        self._top_set = set(self.top.tolist())

    def __len__(self) -> int:
        return len(self.iris)

    @property
    def nbytes(self) -> int:
        """An estimate of the memory this holds: its arrays, and the measured constant a class."""
        arrays = (self._kids, self._kid_rows, self._ups, self._up_rows, self.children_count, self.parents_count,
                  self.descendants_count, self.top)
        return sum(a.nbytes for a in arrays) + BYTES_PER_CLASS * len(self.iris)

    def find(self, iri: str, *, field: str = "parent") -> int:
        """The position of a named class; RequestError (on field) when the ontology has no such class."""
        i = self._pos.get(iri)
        if i is None:
            raise RequestError(f"The ontology has no class {iri!r}.", field=field)
        return i

    def item(self, i: int) -> dict:
        return {"id": self.iris[i], "iri": self.iris[i], "label": self.labels[i],
                "children": int(self.children_count[i]), "descendants": int(self.descendants_count[i]),
                "parents": int(self.parents_count[i])}

    def children(self, parent: str | None = None, *, offset: int = 0, limit: int = 200) -> dict:
        """One page of the top classes (no parent, or owl:Thing) or of a class's direct subclasses, by label."""
        if parent is None or parent == THING:
            ids = self.top
        else:
            i = self.find(parent)
            ids = self._kids[self._kid_rows[i]:self._kid_rows[i + 1]]
        page = ids[offset:offset + limit].tolist()
        return {"parent": parent, "offset": offset, "total": len(ids), "items": [self.item(c) for c in page]}

    def parents(self, iri: str) -> list[dict]:
        i = self.find(iri, field="iri")
        return [{"id": self.iris[p], "label": self.labels[p]} for p in self._parents(i)]

    def _parents(self, i: int) -> list[int]:
        return self._ups[self._up_rows[i]:self._up_rows[i + 1]].tolist()

    def paths(self, iri: str, *, most: int = MAX_PATHS) -> dict:
        """Up to most paths from a top class down to the class, shortest first."""
        start = self.find(iri, field="iri")
        depth, tops = self._depth, self._top_set
        found: list[tuple[int, ...]] = []
        # best first, by length so far plus the distance left to a top: complete paths come out shortest first
        heap: list[tuple[float, int, tuple[int, ...]]] = [(depth[start], 0, (start,))]
        steps = tick = 0
        truncated = False
        while heap:
            _, _, path = heapq.heappop(heap)
            head = path[-1]
            if head in tops:
                if len(found) == most:
                    truncated = True
                    break
                found.append(path)
                continue
            steps += 1
            if steps > _MAX_STEPS:
                truncated = True
                break
            for p in self._parents(head):
                if p not in path and depth[p] != np.inf:
                    tick += 1
                    heapq.heappush(heap, (len(path) + depth[p], tick, (*path, p)))
        briefs = [[{"id": self.iris[c], "label": self.labels[c]} for c in reversed(path)] for path in found]
        return {"iri": iri, "paths": briefs, "truncated": truncated}


def _descendants(comp: np.ndarray, parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """The number of distinct classes below each class.

    Each node of the DAG of components either has one parent (it hangs in the tree of the nearest node
    above it with several parents, or with none) or is shared. What lies below a node is its own part of
    its tree plus, whole, the tree of every shared node below it; only those shared nodes are kept in sets.
    """
    n = len(comp)
    if not n:
        return np.zeros(0, dtype=np.int64)
    comp = comp.astype(np.int64)
    m = int(comp.max()) + 1
    weight = np.bincount(comp, minlength=m)
    cp, cc = comp[parent], comp[child]
    keep = cp != cc
    pairs = _unique(cp[keep] * m + cc[keep])
    up, down = pairs // m, pairs % m
    indegree = np.bincount(down, minlength=m)
    # scipy numbers the components children first; should it ever not, Kahn's order does it
    order = np.arange(m) if bool((down < up).all()) else _kahn(m, up, down, indegree)
    shared = (indegree >= 2).tolist()
    rows = np.searchsorted(up, np.arange(m + 1)).tolist()
    kids = down.tolist()
    tree = [0] * m  # the classes below a node in its own tree
    whole = weight.tolist()  # a node's own classes and those below it in its tree
    below: list[frozenset[int] | None] = [None] * m  # the shared nodes below it
    shared_sum = [0] * m  # the classes in those shared nodes' trees
    size = whole.__getitem__
    for c in order[np.diff(np.asarray(rows))[order] > 0].tolist():  # leaves have nothing below
        own = 0
        parts = []
        extra = []
        for k in kids[rows[c]:rows[c + 1]]:
            if shared[k]:
                extra.append(k)
            else:
                own += whole[k]
            if below[k] is not None:
                parts.append(k)
        tree[c] = own
        whole[c] += own
        if not extra:
            if not parts:
                continue
            if len(parts) == 1:  # one way down to shared nodes: the same set
                below[c], shared_sum[c] = below[parts[0]], shared_sum[parts[0]]
                continue
        union = frozenset(extra).union(*(below[k] for k in parts))
        below[c] = union
        shared_sum[c] = sum(map(size, union))
    total = np.asarray(tree) + np.asarray(shared_sum) + weight - 1
    return total[comp]


def _kahn(m: int, up: np.ndarray, down: np.ndarray, indegree: np.ndarray) -> np.ndarray:
    """The nodes of a DAG given by sorted edges, children before parents."""
    rows = np.searchsorted(up, np.arange(m + 1)).tolist()
    kids, left = down.tolist(), indegree.tolist()
    order = [c for c in range(m) if not left[c]]
    for c in order:
        for k in kids[rows[c]:rows[c + 1]]:
            left[k] -= 1
            if not left[k]:
                order.append(k)
    return np.asarray(order[::-1], dtype=np.int64)


def _unique(values: np.ndarray) -> np.ndarray:
    """The sorted distinct values (numpy's hashing unique is slower on these)."""
    values = np.sort(values)
    return values[np.concatenate(([True], values[1:] != values[:-1]))] if len(values) else values
