"""Where a boxed thing is, from one depth map: the robust depth inside the box, back-projected
through the intrinsics and the frame's pose.

The depth a box stands for is the **nearest substantial depth mode** of its central part, not a
plain median: a box around a thin or partly-filled object (a lamp post, a chair, a plant) holds
more background than object, and a median or a high percentile then returns the wall behind it.
The central ``CENTRAL`` of the box (its margins are the likeliest background) is split into
depth modes at gaps wider than the depth noise allows; the nearest mode holding at least
``MIN_MODE_FRACTION`` of the valid pixels wins, so the object in front beats the wall while a
few flying pixels or a speck of an occluder do not. Within the mode the inverse depth is fitted
as a plane over the pixels (exact for any planar surface, whatever its slant, and free of the
half-pixel shift a discrete crop has, and of holes on one side of a slanted face) and evaluated
at the box centre, which keeps the reading on the same ray as the box's bearing in
:mod:`.triangulate`; the fitted depth may leave the mode's range by at most the mode's extent.
"""

from __future__ import annotations

import math

import numpy as np

from ..backends.boxes import Box
from .estimate import Estimate
from .observe import FrameObservation

#: fraction of the box's width and height (about its centre) whose pixels are read
CENTRAL = 0.6
#: fewest valid pixels in the central part for a reading at all
MIN_PIXELS = 5
#: the nearest depth mode must hold this share of the valid pixels (below: noise, an occluder's edge)
MIN_MODE_FRACTION = 0.1
#: depth noise model sigma(z) = a + b * z**2 (metres): the quadratic growth of stereo and
#: structured-light cameras, set between a Kinect v1 (Khoshelham & Elberink 2012) and a RealSense
#: D435 at range (0.07 m at 5 m, 0.26 m at 10 m), since the recordings' sensor is not known
DEPTH_NOISE = (0.01, 0.0025)
#: a gap between sorted depths wider than max(GAP_M, GAP_REL * z, 3 sigma(z)) separates two modes
GAP_M = 0.15
GAP_REL = 0.08
#: floor of a reading's uncertainty (metres)
MIN_UNCERTAINTY = 0.05


def depth_sigma(z: float | np.ndarray) -> float | np.ndarray:
    """1-sigma depth noise (metres) at depth ``z`` under :data:`DEPTH_NOISE`."""
    a, b = DEPTH_NOISE
    return a + b * np.square(z)


def _span(lo: float, hi: float, size: int) -> tuple[int, int]:
    """Pixels [i0, i1) whose centres lie in [lo, hi]; at least the pixel holding the middle."""
    i0 = max(0, math.ceil(lo - 0.5))
    i1 = min(size, math.floor(hi - 0.5) + 1)
    if i1 <= i0:
        i0 = min(size - 1, max(0, math.floor(0.5 * (lo + hi))))
        i1 = i0 + 1
    return i0, i1


def nearest_mode(values: np.ndarray) -> tuple[float, float]:
    """(low, high) depth bounds of the nearest mode of ``values`` holding at least
    :data:`MIN_MODE_FRACTION` of them (the largest mode when none does)."""
    z = np.sort(values)
    n = z.size
    gaps = np.diff(z)
    limit = np.maximum(np.maximum(GAP_M, GAP_REL * z[:-1]), 3.0 * depth_sigma(z[:-1]))
    cuts = np.flatnonzero(gaps > limit) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts, [n]))
    sizes = ends - starts
    need = max(3, math.ceil(MIN_MODE_FRACTION * n))
    ok = np.flatnonzero(sizes >= need)
    k = int(ok[0]) if ok.size else int(np.argmax(sizes))
    return float(z[starts[k]]), float(z[ends[k] - 1])


def backproject_box(obs: FrameObservation, box: Box) -> Estimate | None:
    """The world position of ``box``'s thing from ``obs.depth`` (see the module docstring), or
    None without depth or with fewer than :data:`MIN_PIXELS` valid pixels in the box's centre.

    ``uncertainty_m`` combines the depth noise model at the reading's depth, the spread of the
    mode about its fitted surface (roughness, a mode that mixes surfaces) and one pixel of
    lateral error at that range, floored at :data:`MIN_UNCERTAINTY`. ``frames`` holds the one
    frame with ``range_m`` (camera to point, 3-D) and ``pixels`` (the mode's pixel count).
    """
    if obs.depth is None:
        return None
    cam = obs.depth_camera()
    h, w = obs.depth.shape
    cu, cv = box.center[0] * w, box.center[1] * h
    hu = 0.5 * CENTRAL * max(0.0, box.x1 - box.x0) * w
    hv = 0.5 * CENTRAL * max(0.0, box.y1 - box.y0) * h
    if not (0.0 <= cu <= w and 0.0 <= cv <= h):
        return None
    i0, i1 = _span(cu - hu, cu + hu, w)
    j0, j1 = _span(cv - hv, cv + hv, h)
    patch = np.asarray(obs.depth[j0:j1, i0:i1], dtype=np.float64)
    valid = np.isfinite(patch) & (patch > 0.0)
    if int(valid.sum()) < MIN_PIXELS:
        return None
    lo, hi = nearest_mode(patch[valid])
    mask = valid & (patch >= lo) & (patch <= hi)
    jj, ii = np.nonzero(mask)
    z = patch[jj, ii]
    u = ii + (i0 + 0.5)
    v = jj + (j0 + 0.5)
    depth, spread = _surface_depth(u, v, z, cu, cv)
    # a fit may reach past the mode's depths (holes on one side of a slanted face) but not by more
    # than the mode's own extent: a wild slope from a sliver of pixels is not a surface
    depth = min(max(depth, 2.0 * lo - hi), 2.0 * hi - lo)

    ray = np.array([(cu - cam.cx) / cam.fx, (cv - cam.cy) / cam.fy, 1.0])  # cam.rays() for one pixel
    r_world, t_world = obs.world_from_optical()
    point = r_world @ (ray * depth) + t_world
    rng = depth * float(np.linalg.norm(ray))
    sigma_along = math.hypot(float(depth_sigma(depth)), spread) * rng / depth
    lateral = rng / min(cam.fx, cam.fy)
    uncertainty = max(MIN_UNCERTAINTY, math.hypot(sigma_along, lateral))
    return Estimate(
        x=float(point[0]), y=float(point[1]), z=float(point[2]), method="depth", uncertainty_m=uncertainty,
        frames=[{"record": obs.record_id, "frame": obs.frame, "box": box.to_json(),
                 "range_m": round(rng, 3), "pixels": int(z.size)}],
    )


def _surface_depth(u: np.ndarray, v: np.ndarray, z: np.ndarray, cu: float, cv: float) -> tuple[float, float]:
    """Depth at pixel (cu, cv) of the plane fitted to the inverse depths 1/z over (u, v) (a plane
    in space has an inverse depth linear in the pixel), with one refit without the pixels beyond
    3 robust sigmas; and the robust spread (metres) of the depths about the fit."""
    inv = 1.0 / z
    mu, mv = float(u.mean()), float(v.mean())  # centred, so a one-column mode gets no u slope
    design = np.stack([np.ones_like(u), u - mu, v - mv], axis=1)
    at = np.array([1.0, cu - mu, cv - mv])
    keep = np.ones(z.size, dtype=bool)
    coef = np.array([float(np.median(inv)), 0.0, 0.0])
    for _ in range(2):
        if int(keep.sum()) < 3:
            break
        coef = np.linalg.lstsq(design[keep], inv[keep], rcond=1e-9)[0]
        resid = z - 1.0 / np.maximum(design @ coef, 1e-9)
        mad = 1.4826 * float(np.median(np.abs(resid[keep])))
        keep = np.abs(resid) <= max(3.0 * mad, 1e-3)
    inv_at = float(at @ coef)
    if not (inv_at > 0.0 and math.isfinite(inv_at)):
        return float(np.median(z)), 1.4826 * float(np.median(np.abs(z - np.median(z))))
    resid = z - 1.0 / np.maximum(design @ coef, 1e-9)
    return 1.0 / inv_at, 1.4826 * float(np.median(np.abs(resid)))
