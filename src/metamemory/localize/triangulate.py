"""Where a boxed thing is without depth: the bearing rays of its boxes, seen from several poses,
intersected on the floor plane.

Each box gives a ray from the camera through the box centre; projected onto the floor (x/y) it
is a 2-D ray the thing lies on, whatever the camera's pitch or full orientation. The rays'
least-squares intersection is trusted only with geometry that pins it down (a baseline between
the camera positions and an angle between the rays), in front of every ray it uses, and after
rays that disagree with the consensus are dropped: a box on the wrong thing is common with
grounding models, so the solve starts from the pairwise intersection most rays agree with
(an exhaustive RANSAC: 12 rays are 66 pairs) rather than from a plain fit that one bad ray drags.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..backends.boxes import Box
from .estimate import Estimate
from .observe import FrameObservation

Ray = tuple[np.ndarray, np.ndarray]

#: a priori 1-sigma error of a box centre's bearing (radians): grounding boxes are a few pixels
#: off and the box centre is not the thing's centre; the floor of the residual-based estimate
BEARING_SIGMA = math.radians(1.0)
#: the point must lie at least this far in front of every ray it uses (metres)
MIN_RANGE = 0.2
#: floor of a triangulated estimate's uncertainty (metres)
MIN_UNCERTAINTY = 0.1
#: rays are weighted by 1 / max(range, RANGE_FLOOR)**2: a bearing error grows with range
RANGE_FLOOR = 1.0


def ray3(obs: FrameObservation, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """The world ray (origin (3,), unit direction (3,)) from ``obs``'s camera through ``box``'s centre."""
    cam = obs.camera
    u, v = box.center
    d_opt = np.array([(u * cam.width - cam.cx) / cam.fx, (v * cam.height - cam.cy) / cam.fy, 1.0])  # cam.rays()
    r_world, t_world = obs.world_from_optical()
    d = r_world @ d_opt
    return t_world, d / float(np.linalg.norm(d))


def bearing_ray(obs: FrameObservation, box: Box) -> Ray | None:
    """The floor-plane ray (origin_xy (2,), unit direction_xy (2,)) of ``box`` in ``obs``: the ray
    through the box centre projected onto x/y. None for a camera looking (almost) straight up or
    down at it, whose ray has no bearing."""
    origin, d = ray3(obs, box)
    horiz = math.hypot(float(d[0]), float(d[1]))
    if horiz < 1e-3:
        return None
    return origin[:2].copy(), d[:2] / horiz


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _solve(o: np.ndarray, d: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Weighted least-squares point nearest to the lines (o, d): sum_i w_i |P_i (p - o_i)|^2 with
    P_i = I - d_i d_i^T; the point and the normal matrix, or None when it is singular."""
    proj = np.eye(2)[None] - d[:, :, None] * d[:, None, :]
    a = np.einsum("i,ijk->jk", w, proj)
    b = np.einsum("i,ijk,ik->j", w, proj, o)
    if np.linalg.det(a) <= 1e-9 * float(np.trace(a)) ** 2:
        return None
    return np.linalg.solve(a, b), a


def triangulate(
    rays: Sequence[Ray],
    *,
    min_baseline: float = 0.5,
    min_angle_deg: float = 5.0,
    max_residual: float = 1.0,
) -> Estimate | None:
    """The floor position where ``rays`` (origin_xy, direction_xy) meet, or None when they do not
    pin it down.

    A ray is an inlier when the point lies within ``max_residual`` metres of it (perpendicular)
    and at least :data:`MIN_RANGE` in front. The inliers of the best-supported pairwise
    intersection are fitted (weighted by inverse squared range), the inliers recomputed against
    the fit, and so on until they settle: rays beyond ``max_residual`` drop out, rays the better
    fit now explains come back. The result is refused with fewer than two inliers, when their
    origins span less than ``min_baseline`` metres, or when no two of them cross at
    ``min_angle_deg`` or more (as lines: opposite rays are parallel too).

    ``uncertainty_m`` is sqrt(trace(s^2 A^-1)), A the weighted normal matrix (the geometry) and
    s the RMS angular residual, at least :data:`BEARING_SIGMA` (two rays have no residual to
    measure), floored at :data:`MIN_UNCERTAINTY`. ``frames`` has one dict per inlier ray:
    ``ray`` (its index in ``rays``), ``range_m`` (along the floor) and ``residual_m``.
    """
    if len(rays) < 2:
        return None
    o = np.array([np.asarray(r[0], dtype=np.float64)[:2] for r in rays])
    d = np.array([np.asarray(r[1], dtype=np.float64)[:2] for r in rays])
    norms = np.linalg.norm(d, axis=1)
    if not np.all(norms > 1e-12) or not np.all(np.isfinite(o)):
        raise ValueError("triangulate: every ray needs a finite origin and a non-zero direction")
    d = d / norms[:, None]
    sin_min = math.sin(math.radians(min_angle_deg))

    # every pair crossing at min_angle or more, in front of both rays, is a candidate point
    i, j = np.triu_indices(len(rays), k=1)
    det = _cross(d[i], d[j])
    ok = np.abs(det) >= sin_min
    if not ok.any():
        return None
    i, j, det = i[ok], j[ok], det[ok]
    dij = o[j] - o[i]
    s = _cross(dij, d[j]) / det
    t = _cross(dij, d[i]) / det
    front = (s > MIN_RANGE) & (t > MIN_RANGE)
    if not front.any():
        return None
    cand = o[i[front]] + s[front, None] * d[i[front]]

    def residuals(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rel = p[..., None, :] - o
        return _cross(d, rel), np.einsum("...k,...k->...", rel, d)

    err, rng = residuals(cand)
    inl = (np.abs(err) <= max_residual) & (rng > MIN_RANGE)
    cost = np.where(inl, err**2, max_residual**2).sum(axis=1)  # MSAC: ties broken by fit
    best = np.lexsort((cost, -inl.sum(axis=1)))[0]
    inliers, rng_w = inl[best], rng[best]
    for _ in range(10):
        if int(inliers.sum()) < 2:
            return None
        fit = _solve(o[inliers], d[inliers], (1.0 / np.maximum(rng_w, RANGE_FLOOR) ** 2)[inliers])
        if fit is None:
            return None
        point = fit[0]
        err_now, rng_w = residuals(point)
        again = (np.abs(err_now) <= max_residual) & (rng_w > MIN_RANGE)
        if np.array_equal(again, inliers):
            break
        inliers = again
    else:  # did not settle (rays on the threshold): keep the last fit and the rays it explains
        inliers = inliers & again
        if int(inliers.sum()) < 2:
            return None
    rng_now = rng_w

    oi, di = o[inliers], d[inliers]
    baseline = float(np.max(np.linalg.norm(oi[:, None, :] - oi[None, :, :], axis=2)))
    spread = float(np.max(np.abs(_cross(di[:, None, :], di[None, :, :]))))
    if baseline < min_baseline or spread < sin_min:
        return None

    n = int(inliers.sum())
    r_in, e_in = rng_now[inliers], err_now[inliers]
    w_in = 1.0 / np.maximum(r_in, RANGE_FLOOR) ** 2
    a = np.einsum("i,ijk->jk", w_in, np.eye(2)[None] - di[:, :, None] * di[:, None, :])
    s2 = float(np.sum(w_in * e_in**2)) / (n - 2) if n > 2 else 0.0
    s2 = max(s2, BEARING_SIGMA**2)
    uncertainty = max(MIN_UNCERTAINTY, math.sqrt(s2 * float(np.trace(np.linalg.inv(a)))))
    frames = [
        {"ray": int(k), "range_m": round(float(rng_now[k]), 3), "residual_m": round(float(err_now[k]), 3)}
        for k in np.flatnonzero(inliers)
    ]
    return Estimate(x=float(point[0]), y=float(point[1]), method="triangulation",
                    uncertainty_m=uncertainty, frames=frames)
