"""The spatial index behind exact ``within`` queries: a KD-tree over the planar positions.

:class:`PointIndex` answers "which rows lie within ``radius`` of (x, y)" over the (n, 3) position
array of a :class:`~metamemory.store.cache.RecordCache`. The tree (``scipy.spatial.cKDTree``) only
proposes candidates, from a radius padded a little against rounding; the answer is decided by the
same exact test as a scan (``np.hypot(dx, dy) <= radius``), so it equals a scan's, boundary
included. Rows appended after the tree was built (a robot's writes, which the cache appends in
place) form a tail that is scanned; the tree is rebuilt, at the next query, once the tail passes
:data:`TAIL_FRACTION` of the rows (and :data:`TAIL_MIN` rows). Below :data:`SCAN_ROWS` rows there is
no tree at all (a scan is cheaper than building one, and skips importing scipy.spatial).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: up to this many rows, a query scans them all (no tree)
SCAN_ROWS = 4096
#: rows appended since the tree was built that are scanned before the tree is rebuilt: at least
#: TAIL_MIN, else this fraction of all rows (1M rows: a 62k-row tail scans in well under 1 ms,
#: and the ~0.5 s rebuild comes once per 62k writes)
TAIL_MIN = 4096
TAIL_FRACTION = 1 / 16


class PointIndex:
    """Exact radius queries over the x, y columns of ``xyz`` (which only ever grows by appends
    while this index is in use: :meth:`extend` is told of each)."""

    def __init__(self, xyz: np.ndarray) -> None:
        self._xyz = xyz
        self._tree: Any | None = None
        self._tree_rows = 0  # the tree holds rows [0, _tree_rows); the rest is the tail

    def extend(self, xyz: np.ndarray) -> None:
        """The positions now: the old ones with rows appended (the tree stays; they are its tail)."""
        self._xyz = xyz

    def within(self, x: float, y: float, radius: float) -> np.ndarray:
        """Row indices within ``radius`` of (x, y) (exact planar distance), ascending."""
        xyz = self._xyz
        n = len(xyz)
        if n <= SCAN_ROWS:
            cand = np.arange(n)
        else:
            if self._tree is None or n - self._tree_rows > max(TAIL_MIN, int(TAIL_FRACTION * n)):
                from scipy.spatial import cKDTree

                self._tree = cKDTree(xyz[:, :2])
                self._tree_rows = n
            # padded: the tree's own distance rounds differently from np.hypot near the boundary
            pad = 1e-9 * (abs(x) + abs(y) + radius + 1.0)
            near = self._tree.query_ball_point((x, y), radius + pad, return_sorted=False)
            cand = np.asarray(near, dtype=np.intp)
            if self._tree_rows < n:
                cand = np.concatenate([cand, np.arange(self._tree_rows, n)])
            cand.sort()
        keep = np.hypot(xyz[cand, 0] - x, xyz[cand, 1] - y) <= radius
        return cand[keep]
