"""The paths before issue 21's SRR index and bounded MI search, for ``query.py`` to time beside
today's in the same run: SRR's x-slab scan (and a scan of every row), MI's Dijkstra over the whole
graph with a widening distance limit, and row-by-row upserts for a fill."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from metamemory.store.milvus import MilvusStore
from metamemory.store.rows import row_batches, to_row
from metamemory.store.schema import TEXT_FIELDS
from metamemory.topomap import map as map_module
from metamemory.topomap import search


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


def whole_graph_search(graph, labels, xy, grid, link_radius, sources, targets, predecessors=False):
    """MI before: Dijkstra from all sources over the whole graph, its distance limit widening x4
    until every target in a source's component is reached (today's path for small maps only)."""
    return search.whole_graph_search(graph, labels, xy, link_radius, sources, targets, predecessors)


@contextmanager
def mi_search(old: bool) -> Iterator[None]:
    """The map's searches through :func:`whole_graph_search` (``old``) or today's bounded one."""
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
