"""The :class:`TopoMap`: the node arrays and graph, building and growing them, and queries over them.

The graph arithmetic lives in :mod:`.graph`, the searches in :mod:`.search`, route features in
:mod:`.features` and the file format and cache in :mod:`.persist`; this class holds the state and
is the one public entry point.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import features, persist
from .base import LINK_RADIUS, MAX_NEIGHBORS, XY, Route, TopoMapError, as_points, validate
from .graph import check_params, grown_knn, knn_of, make_graph, merged_recordings
from .region import NodeGrid
from .search import traced_route, widening_search

#: query points x nodes up to which :meth:`TopoMap._join` scans instead of using a KD-tree (16 MB)
_SCAN_PAIRS = 1_000_000


class TopoMap:
    """A navigable graph over stored memory positions. Build with :meth:`build`,
    :meth:`load_or_build` or :meth:`load`; grow with :meth:`add`."""

    def __init__(
        self,
        ids: list[str],
        xy: np.ndarray,
        times: np.ndarray,
        rec_codes: np.ndarray,
        rec_names: list[str],
        knn: np.ndarray,
        link_radius: float,
        max_neighbors: int,
        max_step: float,
        graph: Any | None = None,
        posted: frozenset[str] = frozenset(),
    ) -> None:
        # Use build()/load(); this constructor trusts its arguments.
        #: recordings posted to a served memory (sightings nobody walked to: see graph.bridge_pairs)
        self.posted = frozenset(posted)
        self._ids = ids
        self._xy = xy
        self._times = times
        self._rec = rec_codes
        self._rec_names = rec_names
        self._knn = knn
        self.link_radius = float(link_radius)
        self.max_neighbors = int(max_neighbors)
        self.max_step = float(max_step)
        self._graph = graph if graph is not None else self._make_graph()
        self._tree: Any | None = None
        self._grid: NodeGrid | None = None
        self._labels: np.ndarray | None = None
        self._fp: str | None = None

    # ------------------------------------------------------------------ building
    @classmethod
    def build(
        cls,
        ids: Sequence[str],
        positions: Any,
        times: Any,
        recording_ids: Sequence[str] | None = None,
        link_radius: float = LINK_RADIUS,
        max_neighbors: int = MAX_NEIGHBORS,
        max_step: float | None = None,
        posted: Sequence[str] = (),
    ) -> TopoMap:
        """Build the map from memory positions ((n, 2) or (n, 3); x, y used) and times (n,).

        ``recording_ids`` (one per id, default: all one recording) decide which segments are
        consecutive. ``max_step`` (default ``5 * link_radius``) is the longest consecutive step
        that still counts as an edge. ``posted`` names recordings posted to a served memory: a
        part of the map made only of them joins the rest (:func:`.graph.bridge_pairs`).
        """
        link_radius, max_neighbors, max_step = check_params(link_radius, max_neighbors, max_step)
        ids, xy, t, rec = validate(ids, positions, times, recording_ids)
        if not ids:
            raise TopoMapError("topomap: no positions to build a map from; build the memory first")
        names, codes = np.unique(np.asarray(rec, dtype=str), return_inverse=True)
        from scipy.spatial import cKDTree

        tree = cKDTree(xy)
        knn = knn_of(tree, xy, 0, link_radius, max_neighbors)
        tm = cls(
            ids,
            xy,
            t,
            codes.astype(np.int32),
            [str(x) for x in names],
            knn,
            link_radius,
            max_neighbors,
            max_step,
            posted=frozenset(posted),
        )
        tm._tree = tree
        return tm

    def _make_graph(self) -> Any:
        mask = None
        if self.posted:
            codes = [c for c, name in enumerate(self._rec_names) if name in self.posted]
            mask = np.isin(self._rec, codes)
        return make_graph(self._xy, self._times, self._rec, self._knn, self.max_step, mask)

    def with_posted(self, posted: Sequence[str]) -> TopoMap:
        """This map, or a new one whose graph treats ``posted`` as the posted recordings."""
        if frozenset(posted) == self.posted:
            return self
        other = copy.copy(self)
        other.posted = frozenset(posted)
        other._graph = other._make_graph()
        other._labels, other._fp = None, None
        return other

    def add(
        self,
        ids: Sequence[str],
        positions: Any,
        times: Any,
        recording_ids: Sequence[str] | None = None,
    ) -> None:
        """Insert new memories. Only the new points and the old nodes within ``link_radius`` of
        them are searched (KD-tree queries); the result equals a full rebuild on the union
        (up to the order of exactly tied neighbour distances)."""
        ids, xy_new, t_new, rec_new = validate(ids, positions, times, recording_ids)
        if not ids:
            return
        if not set(self._ids).isdisjoint(ids):
            dup = sorted(set(self._ids).intersection(ids))[:5]
            raise TopoMapError(f"topomap add: ids already in the map: {dup}; add only new memories")
        self._knn = grown_knn(self._get_tree(), self._xy, self._knn, xy_new, self.link_radius)
        self._rec, self._rec_names = merged_recordings(self._rec, self._rec_names, rec_new)
        self._ids = self._ids + ids
        self._xy = np.concatenate([self._xy, xy_new])
        self._times = np.concatenate([self._times, t_new])
        self._graph = self._make_graph()
        self._tree, self._grid, self._labels, self._fp = None, None, None, None

    def extended(
        self,
        ids: Sequence[str],
        positions: Any,
        times: Any,
        recording_ids: Sequence[str] | None = None,
        posted: Sequence[str] | None = None,
    ) -> TopoMap:
        """A new map: this one with the new memories inserted as :meth:`add` inserts them; this
        map is left as it was (a reader holding it is never affected). The node arrays are shared
        until :meth:`add` replaces them (it never writes into them). ``posted``: the posted
        recordings now (default: this map's)."""
        grown = copy.copy(self)
        if posted is not None:
            grown.posted = frozenset(posted)
        grown._tree = self._get_tree()  # built once, kept by this map for its own queries
        grown.add(ids, positions, times, recording_ids)
        return grown

    # ------------------------------------------------------------------ inspection
    @property
    def n(self) -> int:
        return len(self._ids)

    def __len__(self) -> int:
        return self.n

    @property
    def ids(self) -> list[str]:
        return list(self._ids)

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) node positions (read-only view)."""
        v = self._xy.view()
        v.flags.writeable = False
        return v

    @property
    def graph(self) -> Any:
        """The symmetric adjacency matrix (scipy.sparse CSR, weights in metres)."""
        return self._graph

    @property
    def fingerprint(self) -> str:
        if self._fp is None:
            names = np.asarray(self._rec_names, dtype=object)
            self._fp = persist.fingerprint(self._ids, self._xy, self._times, list(names[self._rec]))
        return self._fp

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every undirected edge once: arrays (i, j, weight) with i < j."""
        coo = self._graph.tocoo()
        keep = coo.row < coo.col
        return coo.row[keep].astype(np.int64), coo.col[keep].astype(np.int64), coo.data[keep]

    def components(self) -> np.ndarray:
        """Connected-component label of every node."""
        if self._labels is None:
            from scipy.sparse.csgraph import connected_components

            _, self._labels = connected_components(self._graph, directed=False)
        return self._labels

    def _get_grid(self) -> NodeGrid:
        if self._grid is None:
            self._grid = NodeGrid(self._xy)
        return self._grid

    def _get_tree(self) -> Any:
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self._xy)
        return self._tree

    # ------------------------------------------------------------------ queries
    def _join(self, points: Any, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xy, nearest node, leg length) of off-graph points."""
        xy = as_points(points, what)
        if self._tree is None and 0 < len(xy) * self.n <= _SCAN_PAIRS:
            # a few points (a route's ends): a scan beats building a KD-tree, and skips importing
            # scipy.spatial (~0.4 s) on a CLI start
            d2 = ((self._xy[None, :, :] - xy[:, None, :]) ** 2).sum(axis=-1)
            node = d2.argmin(axis=1)
            return xy, node.astype(np.int64), np.sqrt(d2[np.arange(len(xy)), node])
        leg, node = self._get_tree().query(xy, k=1)
        return xy, np.asarray(node, dtype=np.int64).reshape(-1), np.asarray(leg, dtype=np.float64).reshape(-1)

    def nearest_node(self, x: float, y: float) -> int:
        """Index of the node nearest to (x, y)."""
        return int(self._join([x, y], "nearest_node")[1][0])

    def _search(
        self, sources: np.ndarray, targets: np.ndarray, predecessors: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Shortest paths from ``sources`` (node indices) to every target in the same component,
        each over the region they span (:func:`.search.widening_search`)."""
        return widening_search(
            self._graph,
            self.components(),
            self._xy,
            self._get_grid(),
            self.link_radius,
            sources,
            targets,
            predecessors,
        )

    def shortest_path(self, start_xy: XY, end_xy: XY) -> Route | None:
        """The shortest route from start to end (both joined to their nearest node), or None
        when they lie in disconnected parts of the map."""
        return self.paths([start_xy], [end_xy])[0]

    def paths(self, starts: Sequence[XY], ends: Sequence[XY]) -> list[Route | None]:
        """Shortest routes for every (start, end) pair, start-major order; None where unreachable."""
        if not len(starts) or not len(ends):
            return []
        s_xy, s_node, s_leg = self._join(starts, "path starts")
        e_xy, e_node, e_leg = self._join(ends, "path ends")
        src, inv = np.unique(s_node, return_inverse=True)
        dist, pred = self._search(src, e_node, predecessors=True)
        out: list[Route | None] = []
        for a in range(len(s_node)):
            row = inv[a]
            for b in range(len(e_node)):
                out.append(
                    traced_route(
                        self._xy,
                        s_xy[a],
                        s_leg[a],
                        e_xy[b],
                        e_leg[b],
                        int(src[row]),
                        int(e_node[b]),
                        dist[row],
                        pred[row],
                    )
                )
        return out

    def distances_from(self, xy: XY) -> np.ndarray:
        """Graph distance (leg included) from a point to every node; inf where unreachable."""
        from scipy.sparse.csgraph import dijkstra

        _, node, leg = self._join(xy, "distances_from")
        return dijkstra(self._graph, directed=True, indices=int(node[0])) + leg[0]

    def route_features(
        self, starts: Sequence[XY], ends: Sequence[XY], candidates: Sequence[XY]
    ) -> list[dict[str, Any]]:
        """Per candidate, how it relates to the starts and the best (shortest) start->end route.

        Keys: ``candidate`` (index), ``x``, ``y``; ``distance_from_start`` (graph, from the
        nearest start, None if unreachable), ``straight_line_from_start``, ``nearest_start``
        (index); ``bearing_from_start`` (compass degrees from that start, 0 = north = +y,
        90 = east) and ``direction`` ("west", "north-east", ..., "here" when on the start);
        ``distance_to_path`` (planar distance to the best route's polyline) and ``detour``
        (d(S,C) + d(C,E) - d(S,E) along the graph for that route's S and E), both None when there
        are no ends or no route. Unreachable values are None, so the dicts are JSON-ready.
        """
        return features.route_features(self, starts, ends, candidates)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the map to an .npz file (atomically: a temporary file, then a rename)."""
        persist.save(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TopoMap:
        """Read a map written by :meth:`save`."""
        return persist.load(cls, path)

    @classmethod
    def load_or_build(
        cls,
        cache_path: str | os.PathLike[str],
        ids: Sequence[str],
        positions: Any,
        times: Any,
        recording_ids: Sequence[str] | None = None,
        link_radius: float = LINK_RADIUS,
        max_neighbors: int = MAX_NEIGHBORS,
        max_step: float | None = None,
        posted: Sequence[str] = (),
    ) -> TopoMap:
        """Reuse the cached map when it was built from exactly these memories with the same
        parameters; extend it with :meth:`add` when the memories only grew (the cache holds a
        prefix of ``ids``); otherwise rebuild. The cache is (re)written whenever it changes."""
        return persist.load_or_build(
            cls, cache_path, ids, positions, times, recording_ids, link_radius, max_neighbors, max_step, posted
        )
