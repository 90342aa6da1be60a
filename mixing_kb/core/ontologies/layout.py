"""Node positions computed on the server: a radial tidy tree of the class hierarchy, with class
expressions and values placed beside the class they belong to. O(nodes + edges), so a browser
can draw tens of thousands of nodes without running physics."""

from __future__ import annotations

import math
from collections import defaultdict
from itertools import chain
from typing import Final

import numpy as np

from .graph import THING, OntologyGraph

__all__ = ["radial_layout", "focus_layout"]

RING: Final = 220.0  # distance between depth rings, in vis-network's pixels at zoom 1
LEAF_GAP: Final = 46.0  # arc length given to each leaf on the outer ring
SATELLITE: Final = 90.0  # distance of an expression or value from its owner


def radial_layout(graph: OntologyGraph) -> dict[str, tuple[float, float]]:
    """(x, y) for every node of the graph."""
    nodes = graph.nodes
    parents_of = graph.parents
    classes = [node_id for node_id, node in nodes.items() if node.kind == "class"]
    kids: dict[str, list[str]] = defaultdict(list)
    primary: dict[str, str] = {}
    for node_id in classes:
        ups = parents_of.get(node_id, ())
        if len(ups) == 1:  # most classes: no list to make
            if ups[0] in nodes and ups[0] != node_id:
                primary[node_id] = ups[0]
            continue
        parents = [p for p in ups if p in nodes and p != node_id]
        if parents:
            primary[node_id] = min(parents)
    for child, parent in primary.items():
        kids[parent].append(child)
    folded = {child: nodes[child].label.casefold() for child in primary}  # each child has one primary parent
    for children in kids.values():
        children.sort(key=folded.__getitem__)

    # Depth-first from Thing, iteratively; a class only in a cycle joins the root ring.
    depth: dict[str, int] = {THING: 0}
    order: list[str] = []
    stack = [THING]
    while stack:
        cur = stack.pop()
        order.append(cur)
        for child in reversed(kids.get(cur, [])):
            if child not in depth:
                depth[child] = depth[cur] + 1
                stack.append(child)
    for node_id in classes:
        if node_id not in depth:
            depth[node_id] = 1
            kids[THING].append(node_id)
            sub = [node_id]
            while sub:
                cur = sub.pop()
                order.append(cur)
                for child in kids.get(cur, []):
                    if child not in depth:
                        depth[child] = depth[cur] + 1
                        sub.append(child)

    # the children drawn under each node (those one ring further out), found once for both passes below
    below: dict[str, list[str]] = {}
    leaves: dict[str, int] = {}
    for node_id in reversed(order):
        its = kids.get(node_id)
        if not its:  # a leaf: most of the classes
            below[node_id] = its or []
            leaves[node_id] = 1
            continue
        under = depth[node_id] + 1
        children = below[node_id] = [c for c in its if depth.get(c) == under]
        leaves[node_id] = sum([leaves[c] for c in children]) or 1
    total = leaves.get(THING, 1)
    max_depth = max(depth.values()) if depth else 1
    ring = max(RING, total * LEAF_GAP / (2 * math.pi * max(max_depth, 1)))

    pos: dict[str, tuple[float, float]] = {THING: (0.0, 0.0)}
    start: dict[str, float] = {THING: 0.0}
    for node_id in order:
        begin = start.get(node_id, 0.0)
        for child in below[node_id]:
            start[child] = begin
            span = leaves[child] / total * 2 * math.pi
            angle = begin + span / 2
            r = depth[child] * ring
            # math's functions called as such: compiled, each is then a C call on an unboxed float
            pos[child] = (r * math.cos(angle), r * math.sin(angle))
            begin += span

    # Satellites (expressions, values, datatypes, individuals) next to their first owner: six to a ring, Thing's own in
    # a fan like every owner's, the ownerless above the first ring, so that the overview keeps the positions it had.
    _satellites(graph, pos, per_ring=6, around_centre=False, leftovers=(-ring, -ring), leftover_row=-30.0)
    return _rounded(pos)


def _rounded(pos: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """The positions to a tenth of a pixel, rounded at once rather than one call per coordinate."""
    if not pos:
        return {}
    flat = np.fromiter(chain.from_iterable(pos.values()), dtype=np.float64, count=2 * len(pos))
    xy: list = np.round(flat, 1).reshape(-1, 2).tolist()
    return dict(zip(pos, map(tuple, xy), strict=True))


ROW: Final = 160.0  # vertical distance between the rows of a neighbourhood
GAP: Final = 150.0  # horizontal distance between the classes of one row
PER_ROW: Final = 8  # classes in one row before the next row starts, so that a hub's children stay on screen


def focus_layout(graph: OntologyGraph, focus: str) -> dict[str, tuple[float, float]]:
    """(x, y) for every node of a neighbourhood: the focus at the centre, its superclasses in rows
    above, its subclasses in rows below, the other classes on both sides, expressions and values
    beside their owners."""
    nodes = graph.nodes
    pos: dict[str, tuple[float, float]] = {}
    if focus not in nodes:
        return radial_layout(graph)
    pos[focus] = (0.0, 0.0)
    placed = {focus}

    def rows(levels: list[list[str]], sign: float) -> None:
        y = 0.0
        for level in levels:
            level = sorted((n for n in level if n not in placed), key=lambda n: nodes[n].label.casefold())
            for start in range(0, len(level), PER_ROW):
                chunk = level[start:start + PER_ROW]
                y += sign * ROW
                width = (len(chunk) - 1) * GAP
                for i, node_id in enumerate(chunk):
                    pos[node_id] = (i * GAP - width / 2, y)
                    placed.add(node_id)

    rows(_levels(focus, graph.parents, nodes), -1.0)
    rows(_levels(focus, graph.children, nodes), 1.0)
    # the rest of the classes: those the focus's expressions name, those whose expressions name it, and
    # the kin of its kin, in columns on the left and the right
    rest = sorted((n for n, node in nodes.items() if n not in placed and node.kind in ("class", "thing")),
                  key=lambda n: nodes[n].label.casefold())
    side = 2.5 * GAP + GAP * max(0, min(PER_ROW, len(graph.children.get(focus, ()))) - 4) / 2
    for i, node_id in enumerate(rest):
        column, row = divmod(i // 2, PER_ROW)
        x = (side + column * GAP) * (1 if i % 2 == 0 else -1)
        pos[node_id] = (x, (row - (min(PER_ROW, (len(rest) + 1) // 2) - 1) / 2) * ROW * 0.6)
        placed.add(node_id)
    _satellites(graph, pos)
    return _rounded(pos)


def _levels(start: str, links: dict[str, list[str]], nodes: dict) -> list[list[str]]:
    """The nodes one, two, … steps from start along links (parents or children), each once."""
    seen, level, out = {start}, [start], []
    while level:
        nxt = []
        for cur in level:
            for other in links.get(cur, ()):
                if other not in seen and other in nodes:
                    seen.add(other)
                    nxt.append(other)
        if nxt:
            out.append(nxt)
        level = nxt
    return out


def _satellites(graph: OntologyGraph, pos: dict[str, tuple[float, float]], *, per_ring: int = 7,
                around_centre: bool = True, leftovers: tuple[float, float] = (-GAP * 2, ROW * 3),
                leftover_row: float = 30.0) -> None:
    """Non-class nodes beside their first owner, per_ring to a ring, fanned away from the centre (the centre's own all
    around it if around_centre); the ownerless in rows of 40 from leftovers, leftover_row apart."""
    nodes = graph.nodes
    pending = [n for n in nodes if n not in pos]
    # the targets of most edges are classes: tested against the few others first, the edges go by quickly
    satellites = {n for n in pending if nodes[n].kind not in ("class", "thing")}
    owner_of: dict[str, str] = {}
    for edge in reversed(graph.edges):  # backwards, so that each satellite's first owner is written last
        target = edge.target
        if target in satellites:
            owner_of[target] = edge.source
    around: dict[str, int] = defaultdict(int)
    for _ in range(8):  # satellites of satellites, a few levels deep
        rest = []
        for node_id in pending:
            owner = owner_of.get(node_id)
            at = pos.get(owner) if owner is not None else None
            if owner is None or at is None:
                rest.append(node_id)
                continue
            ox, oy = at
            k = around[owner]
            around[owner] = k + 1
            if around_centre and not (ox or oy):  # the focus's own: all around it
                angle = k * 2 * math.pi / per_ring + math.pi / (2 * per_ring)
            else:  # away from the centre, fanned
                angle = (math.atan2(oy, ox) if (ox or oy) else 0.0) + (k - 1.5) * 0.5
            dist = SATELLITE * (1 + k // per_ring)
            pos[node_id] = (ox + dist * math.cos(angle), oy + dist * math.sin(angle))
        pending = rest
        if not pending:
            break
    x0, y0 = leftovers
    for i, node_id in enumerate(pending):
        pos[node_id] = (x0 + 30.0 * (i % 40), y0 + leftover_row * (i // 40))
