"""Node positions computed on the server: a radial tidy tree of the class hierarchy, with class
expressions and values placed beside the class they belong to. O(nodes + edges), so a browser
can draw tens of thousands of nodes without running physics."""

from __future__ import annotations

import math
from collections import defaultdict

from .graph import THING, OntologyGraph

__all__ = ["radial_layout"]

RING = 220.0  # distance between depth rings, in vis-network's pixels at zoom 1
LEAF_GAP = 46.0  # arc length given to each leaf on the outer ring
SATELLITE = 90.0  # distance of an expression or value from its owner


def radial_layout(graph: OntologyGraph) -> dict[str, tuple[float, float]]:
    """(x, y) for every node of the graph."""
    nodes = graph.nodes
    kids: dict[str, list[str]] = defaultdict(list)
    primary: dict[str, str] = {}
    for node_id, node in nodes.items():
        if node.kind != "class":
            continue
        parents = [p for p in graph.parents.get(node_id, []) if p in nodes and p != node_id]
        if parents:
            primary[node_id] = min(parents)
    for child, parent in primary.items():
        kids[parent].append(child)
    for children in kids.values():
        children.sort(key=lambda c: nodes[c].label.casefold())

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
    for node_id, node in nodes.items():
        if node.kind == "class" and node_id not in depth:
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

    leaves: dict[str, int] = {}
    for node_id in reversed(order):
        children = [c for c in kids.get(node_id, []) if depth.get(c) == depth[node_id] + 1]
        leaves[node_id] = sum(leaves[c] for c in children) or 1
    total = leaves.get(THING, 1)
    max_depth = max(depth.values()) if depth else 1
    ring = max(RING, total * LEAF_GAP / (2 * math.pi * max(max_depth, 1)))

    pos: dict[str, tuple[float, float]] = {THING: (0.0, 0.0)}
    start: dict[str, float] = {THING: 0.0}
    for node_id in order:
        begin = start.get(node_id, 0.0)
        children = [c for c in kids.get(node_id, []) if depth.get(c) == depth[node_id] + 1]
        for child in children:
            start[child] = begin
            span = leaves[child] / total * 2 * math.pi
            angle = begin + span / 2
            r = depth[child] * ring
            pos[child] = (r * math.cos(angle), r * math.sin(angle))
            begin += span

    # Satellites (expressions, values, datatypes, individuals) next to their first owner.
    owner_of: dict[str, str] = {}
    for edge in graph.edges:
        if edge.target not in owner_of and nodes[edge.target].kind not in ("class", "thing"):
            owner_of[edge.target] = edge.source
    placed_around: dict[str, int] = defaultdict(int)
    pending = [n for n in nodes if n not in pos]
    for _ in range(8):  # satellites of satellites, a few levels deep
        rest = []
        for node_id in pending:
            owner = owner_of.get(node_id)
            if owner is None or owner not in pos:
                rest.append(node_id)
                continue
            ox, oy = pos[owner]
            k = placed_around[owner]
            placed_around[owner] += 1
            base = math.atan2(oy, ox) if (ox or oy) else 0.0
            angle = base + (k - 1.5) * 0.5
            dist = SATELLITE * (1 + k // 6)
            pos[node_id] = (ox + dist * math.cos(angle), oy + dist * math.sin(angle))
        pending = rest
        if not pending:
            break
    for i, node_id in enumerate(pending):
        pos[node_id] = (-ring + 30.0 * (i % 40), -ring - 30.0 * (i // 40))
    return {k: (round(x, 1), round(y, 1)) for k, (x, y) in pos.items()}
