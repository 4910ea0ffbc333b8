"""The region a shortest-path search is bounded to: the nodes inside ellipses around a source and
its targets, found through a grid of the map's nodes.

An edge of the map is never shorter than the straight line between its ends, so a path from s to
t of length at most L keeps to the ellipse |s - v| + |v - t| <= L (foci s and t). :class:`NodeGrid`
sorts the nodes by grid cell once per map, so the nodes of a box are a few contiguous slices (one
per column of cells), and :meth:`NodeGrid.ellipses` keeps those that lie in an ellipse.
"""

from __future__ import annotations

import math

import numpy as np

from .base import dist

#: nodes per grid cell on average (the cell's side follows from the map's extent)
PER_CELL = 16


class NodeGrid:
    """The map's nodes sorted by grid cell (column-major), for box and ellipse queries."""

    def __init__(self, xy: np.ndarray) -> None:
        self.xy = xy
        n = len(xy)
        self.low = xy.min(axis=0) if n else np.zeros(2)
        span = (xy.max(axis=0) - self.low) if n else np.zeros(2)
        self.area = float(max(span[0], 1e-9) * max(span[1], 1e-9))
        self.cell = max(math.sqrt(self.area * PER_CELL / max(n, 1)), 1e-9)
        ij = np.floor((xy - self.low) / self.cell).astype(np.int64) if n else np.zeros((0, 2), np.int64)
        self.shape = (int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1) if n else (1, 1)
        key = ij[:, 0] * self.shape[1] + ij[:, 1]
        self.order = np.argsort(key, kind="stable")
        self.keys = key[self.order]

    def density(self) -> float:
        """Nodes per square metre of the map's bounding box."""
        return len(self.xy) / self.area

    def box(self, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
        """Indices of the nodes in the cells the box [x0, x1] x [y0, y1] touches (a superset of
        the nodes inside it), in no particular order."""
        cols, rows = self.shape
        i0, j0 = np.floor((np.array([x0, y0]) - self.low) / self.cell).astype(np.int64)
        i1, j1 = np.floor((np.array([x1, y1]) - self.low) / self.cell).astype(np.int64)
        i0, i1 = max(i0, 0), min(i1, cols - 1)
        j0, j1 = max(j0, 0), min(j1, rows - 1)
        if i0 > i1 or j0 > j1:
            return np.zeros(0, dtype=np.intp)
        column = np.arange(i0, i1 + 1) * rows
        starts = np.searchsorted(self.keys, column + j0, side="left")
        ends = np.searchsorted(self.keys, column + j1, side="right")
        lengths = ends - starts
        total = int(lengths.sum())
        # the slices [starts[k], ends[k]) laid end to end
        offsets = np.repeat(starts - np.concatenate([[0], np.cumsum(lengths)[:-1]]), lengths)
        return self.order[offsets + np.arange(total)]

    def ellipses(self, s: np.ndarray, t: np.ndarray, bound: np.ndarray, most: float) -> np.ndarray | None:
        """Sorted indices of the nodes v with |s - v| + |v - t_i| <= bound_i for some i; None
        when the ellipses' areas add up to more than ``most`` nodes' worth (at the map's mean
        density: then the caller searches the whole graph instead)."""
        straight = dist(t, s[None, :])
        semi_minor = np.sqrt(np.maximum(bound**2 - straight**2, 0.0)) / 2.0
        if float((math.pi * bound / 2.0 * semi_minor).sum()) * self.density() > most:
            return None
        inside = np.zeros(len(self.xy), dtype=bool)
        centres = (t + s[None, :]) / 2.0
        radii = bound / 2.0  # the ellipse lies in the disc about its centre with half its major axis
        for i in range(len(t)):
            (cx, cy), r = centres[i], radii[i]
            v = self.box(cx - r, cx + r, cy - r, cy + r)
            v = v[dist(self.xy[v], s[None, :]) + dist(self.xy[v], t[i][None, :]) <= bound[i]]
            inside[v] = True
        return np.flatnonzero(inside)
