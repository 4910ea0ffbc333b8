"""Searching the map's graph: Dijkstra from the sources only, over the region a source and its
targets span (ellipses that widen until the targets are reached within them), and the route a
search's predecessors trace.

A search's result depends only on the graph, its arrays and the node indices, and a map never
changes them in place (a grown map has new ones), so :func:`widening_search` remembers its results
for the graph it searched last (an LRU of at most :data:`SEARCH_CACHE_BYTES` of result arrays,
which are returned read-only): a server answering about one map repeats its searches (the route
from where the robot stands to the same places). A search on another graph forgets them.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from typing import Any

import numpy as np

from .base import Route, dist
from .region import NodeGrid


def import_dependencies() -> None:
    """Import the scipy parts that loading a map and routing on it use (~0.3 s on a cold start),
    so that a caller can do it while it waits for something else (the CLI: Milvus Lite starting)."""
    import scipy.sparse  # noqa: F401
    import scipy.sparse.csgraph  # noqa: F401


#: bytes of remembered search results (distances and predecessors, 12 bytes per node and source)
SEARCH_CACHE_BYTES = 96 << 20


class _SearchMemo:
    """Results of :func:`widening_search` on one graph (the last one searched), bounded in bytes."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._lock = threading.Lock()
        self._of: tuple[Any, ...] = ()  # (graph, labels, xy): held, so their ids stay theirs
        self._data: OrderedDict[tuple[Any, ...], tuple[np.ndarray, np.ndarray | None]] = OrderedDict()
        self._bytes = 0

    def _same(self, of: tuple[Any, ...]) -> bool:
        return len(self._of) == len(of) and all(a is b for a, b in zip(self._of, of, strict=True))

    def get(self, of: tuple[Any, ...], key: tuple[Any, ...]) -> tuple[np.ndarray, np.ndarray | None] | None:
        with self._lock:
            if not self._same(of):
                return None
            found = self._data.get(key)
            if found is not None:
                self._data.move_to_end(key)
            return found

    def put(self, of: tuple[Any, ...], key: tuple[Any, ...], value: tuple[np.ndarray, np.ndarray | None]) -> None:
        size = sum(a.nbytes for a in value if a is not None)
        if size > self.max_bytes:
            return
        with self._lock:
            if not self._same(of):
                self.clear_locked()
                self._of = of
            if key in self._data:
                return
            self._data[key] = value
            self._bytes += size
            while self._bytes > self.max_bytes:
                _, old = self._data.popitem(last=False)
                self._bytes -= sum(a.nbytes for a in old if a is not None)

    def clear_locked(self) -> None:
        self._of, self._data, self._bytes = (), OrderedDict(), 0

    def clear(self) -> None:
        with self._lock:
            self.clear_locked()

    def __len__(self) -> int:
        return len(self._data)


_MEMO = _SearchMemo(SEARCH_CACHE_BYTES)


def widening_search(
    graph: Any,
    labels: np.ndarray,
    xy: np.ndarray,
    grid: NodeGrid,
    link_radius: float,
    sources: np.ndarray,
    targets: np.ndarray,
    predecessors: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Shortest paths from ``sources`` (node indices) to every target in the same component
    (``labels``), each searched only over the region the source and its targets span
    (:func:`bounded_search`; ``grid``: the map's nodes by grid cell), or on a small map
    (:data:`WHOLE_GRAPH_NODES`) over the whole graph (:func:`whole_graph_search`). Returns (distances,
    predecessors or None), one row per source over all nodes, read-only (remembered: see the
    module docs): exact at the targets and along the routes to them; any other entry is the
    length of some path there (or inf), not necessarily the shortest."""
    sources = np.asarray(sources)
    targets = np.asarray(targets)
    of = (graph, labels, xy)
    key = (
        float(link_radius),
        sources.dtype.str,
        sources.tobytes(),
        targets.dtype.str,
        targets.tobytes(),
        bool(predecessors),
    )
    found = _MEMO.get(of, key)
    if found is not None:
        return found
    n = graph.shape[0]
    if n <= WHOLE_GRAPH_NODES:
        distances, pred = whole_graph_search(graph, labels, xy, link_radius, sources, targets, predecessors)
    else:  # from each source over its own region, as rows over all nodes
        distances = np.full((len(sources), n), np.inf)
        pred = np.full((len(sources), n), -9999, dtype=np.int32) if predecessors else None
        for row, source in enumerate(sources.tolist()):
            wanted = np.unique(targets[labels[targets] == labels[source]])
            if wanted.size:
                nodes, d, p = bounded_search(graph, xy, grid, link_radius, source, wanted, predecessors)
                distances[row, nodes] = d
                if pred is not None and p is not None:
                    pred[row, nodes] = np.where(p >= 0, nodes[np.maximum(p, 0)], -9999)
    distances.flags.writeable = False
    if pred is not None:
        pred.flags.writeable = False
    _MEMO.put(of, key, (distances, pred))
    return distances, pred


def whole_graph_search(
    graph: Any,
    labels: np.ndarray,
    xy: np.ndarray,
    link_radius: float,
    sources: np.ndarray,
    targets: np.ndarray,
    predecessors: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Dijkstra from all ``sources`` at once over the whole graph, its distance limit (first 1.5 x
    the farthest straight line + 4 link radii) widening x4 until every target in a source's
    component is reached: exact up to the limit. For small maps (and, before the bounded search,
    for every map)."""
    from scipy.sparse.csgraph import dijkstra

    n = graph.shape[0]
    same = labels[sources][:, None] == labels[targets][None, :]
    if not same.any():
        distances = np.full((len(sources), n), np.inf)
        return distances, (np.full((len(sources), n), -9999) if predecessors else None)
    straight = dist(xy[sources][:, None, :], xy[targets][None, :, :])
    limit = 1.5 * float(straight[same].max()) + 4.0 * link_radius
    while True:
        res = dijkstra(graph, directed=True, indices=sources, return_predecessors=predecessors, limit=limit)
        distances, pred = res if predecessors else (res, None)
        distances = np.atleast_2d(distances)
        if pred is not None:
            pred = np.atleast_2d(pred)
        if math.isinf(limit) or np.isfinite(distances[:, targets][same]).all():
            return distances, pred
        # A limit beyond a quarter of the graph's total weight saves nothing: search it all.
        limit *= 4.0
        if limit > 0.25 * float(graph.data.sum()):
            limit = np.inf


#: a region whose ellipses would hold more than this share of the nodes (at the map's mean
#: density) is searched on the whole graph instead, with a distance limit: cutting it out would
#: cost more than it saves
WHOLE_GRAPH_SHARE = 0.5
#: a map of at most this many nodes is searched whole (:func:`whole_graph_search`): cutting regions
#: out of it costs more than the search (10k nodes: 4 ms whole, 6 ms bounded, measured here)
WHOLE_GRAPH_NODES = 20_000


def bounded_search(
    graph: Any,
    xy: np.ndarray,
    grid: NodeGrid,
    link_radius: float,
    source: int,
    targets: np.ndarray,
    predecessors: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Dijkstra from ``source`` over the nodes that can lie on a short enough path to one of
    ``targets`` (all reachable from it): (nodes, their distances, their predecessors as indices
    into nodes, negative for none, or None). Exact at every target and along the routes to them.

    An edge is never shorter than the straight line between its ends, so a path from s to t of
    length at most L keeps to the ellipse |s - v| + |v - t| <= L. Each target t gets a bound L_t
    (first 1.2 x its straight-line distance + 4 link radii); the search runs over the union of
    the ellipses, on the subgraph they cut out, and a distance found within its target's bound is
    the shortest: a shorter path would lie in that ellipse too. A target found farther (or not
    at all) gets twice its bound, and the search runs again. Where the ellipses would cover more than
    :data:`WHOLE_GRAPH_SHARE` of the map, it runs on the whole graph with the largest bound as
    its limit (a plain bounded Dijkstra: exact too up to that limit). The ellipses' nodes are
    found through ``grid`` (:mod:`.region`).
    """
    from scipy.sparse.csgraph import dijkstra

    n = graph.shape[0]
    s = xy[source]
    straight = dist(xy[targets], s[None, :])
    bound = 1.2 * straight + 4.0 * link_radius
    while True:
        # padded, so that rounding never leaves out a node the ellipse holds
        pad = 1e-9 * (float(np.abs(s).sum()) + float(bound.max()) + 1.0)
        nodes = grid.ellipses(s, xy[targets], bound + pad, WHOLE_GRAPH_SHARE * n)
        limit = float(bound.max()) + pad
        if nodes is None:  # the whole graph, as far as the largest bound
            nodes = np.arange(n)
            res = dijkstra(graph, directed=True, indices=source, return_predecessors=predecessors, limit=limit)
        else:
            sub = graph[nodes][:, nodes]
            at = int(np.searchsorted(nodes, source))
            res = dijkstra(sub, directed=True, indices=at, return_predecessors=predecessors, limit=limit)
        d, p = res if predecessors else (res, None)
        local = np.searchsorted(nodes, targets)
        found = d[local]
        if (found <= bound).all():
            return nodes, d, p
        if limit >= float(graph.data.sum()):  # no path is longer than every edge together
            return nodes, d, p
        bound = np.where(found <= bound, bound, 2.0 * bound)


def traced_route(
    xy: np.ndarray,
    start: np.ndarray,
    s_leg: float,
    end: np.ndarray,
    e_leg: float,
    src: int,
    dst: int,
    distances: Any,
    pred: Any,
) -> Route | None:
    """The route from node ``src`` to node ``dst`` along one search row (``distances``, ``pred``),
    with the legs joining ``start`` and ``end`` to them; None when ``dst`` was not reached."""
    d = float(distances[dst])
    if not math.isfinite(d):
        return None
    nodes = [dst]
    while nodes[-1] != src:
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    pts = [(float(x), float(y)) for x, y in xy[nodes]]
    if s_leg > 1e-9:
        pts.insert(0, (float(start[0]), float(start[1])))
    if e_leg > 1e-9:
        pts.append((float(end[0]), float(end[1])))
    return Route(waypoints=pts, length=s_leg + d + e_leg, nodes=nodes)
