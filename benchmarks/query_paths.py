"""The paths before issue 21's SRR index and bounded MI search, for ``query.py`` to time beside
today's in the same run: SRR's x-slab scan (and a scan of every row), MI's Dijkstra over the whole
graph with a widening distance limit, and row-by-row upserts for a fill."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from metamemory.store import cache as cache_module
from metamemory.store.milvus import MilvusStore
from metamemory.store.rows import row_batches, to_row
from metamemory.store.schema import TEXT_FIELDS
from metamemory.topomap import map as map_module
from metamemory.topomap.base import dist


class SlabIndex:
    """SRR before: the rows of the x-slab the circle spans (sorted by x once), then the exact test."""

    def __init__(self, xyz: np.ndarray) -> None:
        self._xyz = xyz
        self._order = np.argsort(xyz[:, 0], kind="stable")
        self._xs = xyz[self._order, 0]

    def extend(self, xyz: np.ndarray) -> None:
        self.__init__(xyz)

    def within(self, x: float, y: float, radius: float) -> np.ndarray:
        pad = 1e-9 * (abs(x) + radius + 1.0)
        lo = np.searchsorted(self._xs, x - radius - pad, side="left")
        hi = np.searchsorted(self._xs, x + radius + pad, side="right")
        cand = np.sort(self._order[lo:hi])
        return cand[np.hypot(self._xyz[cand, 0] - x, self._xyz[cand, 1] - y) <= radius]


class ScanIndex(SlabIndex):
    """Every row, then the exact test."""

    def within(self, x: float, y: float, radius: float) -> np.ndarray:
        return np.flatnonzero(np.hypot(self._xyz[:, 0] - x, self._xyz[:, 1] - y) <= radius)


@contextmanager
def srr_index(store: MilvusStore, kind: type | None) -> Iterator[None]:
    """``within`` through ``kind`` (None: today's KD-tree) in every record cache of ``store``."""
    caches = list(store._shared.positions.values()) + [p.cache for p in store._shared.vectors.values()]
    old = cache_module.PointIndex
    if kind is not None:
        cache_module.PointIndex = kind
    for c in caches:
        c._index = None
    try:
        yield
    finally:
        cache_module.PointIndex = old
        for c in caches:
            c._index = None


def whole_graph_search(graph, labels, xy, grid, link_radius, sources, targets, predecessors=False):
    """MI before: Dijkstra from all sources over the whole graph, its distance limit widening x4
    until every target in a source's component is reached."""
    from scipy.sparse.csgraph import dijkstra

    n = graph.shape[0]
    same = labels[sources][:, None] == labels[targets][None, :]
    if not same.any():
        return np.full((len(sources), n), np.inf), (np.full((len(sources), n), -9999) if predecessors else None)
    straight = dist(xy[sources][:, None, :], xy[targets][None, :, :])
    limit = 1.5 * float(straight[same].max()) + 4.0 * link_radius
    while True:
        res = dijkstra(graph, directed=True, indices=sources, return_predecessors=predecessors, limit=limit)
        distances, pred = res if predecessors else (res, None)
        distances = np.atleast_2d(distances)
        pred = np.atleast_2d(pred) if pred is not None else None
        if math.isinf(limit) or np.isfinite(distances[:, targets][same]).all():
            return distances, pred
        limit *= 4.0
        if limit > 0.25 * float(graph.data.sum()):
            limit = np.inf


@contextmanager
def mi_search(old: bool) -> Iterator[None]:
    """The map's searches through :func:`whole_graph_search` (``old``) or today's bounded one."""
    from metamemory.topomap import search

    today = map_module.widening_search
    if old:
        map_module.widening_search = whole_graph_search
    search._MEMO.clear()
    try:
        yield
    finally:
        map_module.widening_search = today
        search._MEMO.clear()


def upsert_rows(store: MilvusStore, records: list) -> None:
    """A fill before: every record upserted row by row (``MilvusClient.upsert``), text rows first."""
    rows = [to_row(r, store.dimension) for r in records]
    client = store._conn.client
    for batch in row_batches([{f: r[f] for f in TEXT_FIELDS} for r in rows]):
        client.upsert(store._conn.text_collection, batch)
    for batch in row_batches(rows):
        client.upsert(store.collection, batch)
