"""Walls as 2-D segments, and the tests the tour and the sensor need: rays, clearances, rooms.

Every wall is the piece of a room edge between its openings; a wall shared by two rooms appears
twice (once per room), which changes nothing for these tests.
"""

from __future__ import annotations

import numpy as np

from .layout import Layout, Portal, Room


def room_walls(room: Room, portals: list[Portal]) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The solid wall segments of ``room``: its four edges minus the openings that lie on them."""
    x0, y0, x1, y1 = room.rect
    edges = [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]
    out = []
    for a, b in edges:
        horizontal = abs(a[1] - b[1]) < 1e-9
        axis = 0 if horizontal else 1
        fixed = a[1] if horizontal else a[0]
        lo, hi = sorted((a[axis], b[axis]))
        cuts = []
        for p in portals:
            if room.name not in (p.a, p.b) or p.horizontal != horizontal:
                continue
            pf = p.p0[1] if horizontal else p.p0[0]
            if abs(pf - fixed) > 1e-6:
                continue
            c0, c1 = sorted((p.p0[axis], p.p1[axis]))
            if c1 > lo + 1e-9 and c0 < hi - 1e-9:
                cuts.append((max(c0, lo), min(c1, hi)))
        pos = lo
        for c0, c1 in sorted(cuts):
            if c0 > pos + 1e-9:
                out.append(_seg(horizontal, fixed, pos, c0))
            pos = max(pos, c1)
        if hi > pos + 1e-9:
            out.append(_seg(horizontal, fixed, pos, hi))
    return out


def _seg(horizontal: bool, fixed: float, a: float, b: float):
    return ((a, fixed), (b, fixed)) if horizontal else ((fixed, a), (fixed, b))


def wall_array(layout: Layout) -> np.ndarray:
    """All walls of the campus as an (n, 2, 2) array of segment endpoints."""
    segs = [s for r in layout.rooms for s in room_walls(r, layout.portals)]
    return np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)


def segments_cross(p: np.ndarray, q: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """For rays ``p[i] -> q[i]`` (both (m, 2)), whether each crosses any wall. Returns (m,) bools.

    Touching a wall end counts as crossing, so a ray cannot slip through a corner.
    """
    p = np.asarray(p, dtype=np.float64).reshape(-1, 1, 2)
    q = np.asarray(q, dtype=np.float64).reshape(-1, 1, 2)
    a, b = walls[None, :, 0, :], walls[None, :, 1, :]
    r, s = q - p, b - a
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    ap = a - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ap[..., 0] * s[..., 1] - ap[..., 1] * s[..., 0]) / denom
        u = (ap[..., 0] * r[..., 1] - ap[..., 1] * r[..., 0]) / denom
    eps = 1e-9
    hit = (np.abs(denom) > eps) & (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    return hit.any(axis=1)


def point_segment_distance(points: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Distance of each point (m, 2) to the nearest segment of ``segs`` (n, 2, 2). Returns (m,)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 1, 2)
    if len(segs) == 0:
        return np.full(len(pts), np.inf)
    a, b = segs[None, :, 0, :], segs[None, :, 1, :]
    ab = b - a
    L2 = np.maximum((ab**2).sum(-1), 1e-12)
    t = np.clip(((pts - a) * ab).sum(-1) / L2, 0.0, 1.0)
    d = np.linalg.norm(pts - (a + t[..., None] * ab), axis=-1)
    return d.min(axis=1)


def polyline_segments(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    return np.stack([pts[:-1], pts[1:]], axis=1)


def room_of(layout: Layout, x: float, y: float) -> Room | None:
    """The room containing (x, y) (the first one on a shared edge), or None outside the campus."""
    for r in layout.rooms:
        if r.contains(x, y):
            return r
    return None
