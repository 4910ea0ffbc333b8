"""The spatial index behind ``within``: the same rows as an exact scan, boundary distances
included, with rows appended after the tree was built and after it is rebuilt."""

from __future__ import annotations

import numpy as np

from metamemory.store import spatial
from metamemory.store.cache import RecordCache
from metamemory.store.spatial import PointIndex


def _scan(xyz: np.ndarray, x: float, y: float, r: float) -> np.ndarray:
    return np.flatnonzero(np.hypot(xyz[:, 0] - x, xyz[:, 1] - y) <= r)


def _points(rng: np.random.Generator, n: int, centres: list[tuple[float, float, float]]) -> np.ndarray:
    """Random positions, a third of them exactly or nearly on the circles of ``centres``."""
    xy = rng.uniform(-300.0, 300.0, size=(n, 2))
    on = rng.choice(n, size=n // 3, replace=False)
    which = rng.integers(0, len(centres), size=len(on))
    angle = rng.uniform(0, 2 * np.pi, size=len(on))
    for k, (cx, cy, r) in enumerate(centres):
        sel = on[which == k]
        a = angle[which == k]
        xy[sel, 0] = cx + r * np.cos(a)
        xy[sel, 1] = cy + r * np.sin(a)
        # nudged by one ulp either way: one side of the boundary or the other
        xy[sel[::3]] = np.nextafter(xy[sel[::3]], np.inf)
        xy[sel[1::3]] = np.nextafter(xy[sel[1::3]], -np.inf)
    # integer points at exactly the radius (3-4-5 triangles scaled)
    cx, cy, r = centres[0]
    for i, (dx, dy) in enumerate([(3, 4), (-4, 3), (0, 5), (5, 0), (-3, -4)]):
        xy[i] = (cx + dx * r / 5, cy + dy * r / 5)
    return np.column_stack([xy, np.zeros(n)])


def test_within_equals_a_scan_at_random_and_boundary_distances():
    rng = np.random.default_rng(7)
    centres = [(10.0, -20.0, 25.0), (-123.456, 77.7, 3.3), (0.0, 0.0, 150.0), (200.0, 250.0, 0.0)]
    xyz = _points(rng, spatial.SCAN_ROWS * 2, centres)
    index = PointIndex(xyz)
    queries = centres + [
        (float(a), float(b), float(r))
        for a, b, r in rng.uniform(-300, 300, (40, 3)) * (1, 1, 0.15)
    ]
    on_boundary = 0
    for x, y, r in queries:
        got = index.within(x, y, r)
        want = _scan(xyz, x, y, r)
        assert np.array_equal(got, want), (x, y, r)
        on_boundary += int((np.hypot(xyz[want, 0] - x, xyz[want, 1] - y) == r).sum())
    assert index._tree is not None  # the tree answered, not a scan
    assert on_boundary >= 5  # the exact-radius points were found


def test_rows_appended_after_the_tree_are_found_and_a_rebuild_equals_a_scan():
    rng = np.random.default_rng(8)
    cache = RecordCache()
    n = spatial.SCAN_ROWS + 500
    xy = rng.uniform(0, 100, size=(3 * n, 2))

    def rows(lo: int, hi: int) -> list[dict[str, float | str]]:
        return [
            {"id": f"r{i:06d}", "x": xy[i, 0], "y": xy[i, 1], "z": 0.0, "time": float(i)} for i in range(lo, hi)
        ]

    def check() -> None:
        ids, xyz, _ = cache.arrays()
        for x, y, r in rng.uniform(0, 100, (10, 3)) * (1, 1, 0.3):
            assert cache.within(float(x), float(y), float(r), None, None) == [
                ids[i] for i in _scan(xyz, float(x), float(y), float(r))
            ]

    cache.put(rows(0, n))
    check()
    tree = cache._index._tree
    cache.put(rows(n, n + 300))  # appended in time order: the tree stays, the rows are its tail
    check()
    assert cache._index._tree is tree
    cache.put(rows(n + 300, 3 * n))  # a tail past the limit: rebuilt at the next query
    check()
    assert cache._index._tree is not tree and cache._index._tree_rows == 3 * n
    cache.put(rows(5, 6))  # a replaced row: the index is dropped and built again
    check()
    cache.remove(["r000007"])
    check()
