"""One answer's position from all its frames: depth where there is depth, triangulated bearings
where there are several views, the segment's position otherwise, each refined estimate checked
against what it came from.

A grounding model may box several things in one frame. For depth, the seed is the reading that
agrees with readings in the most other frames (ties: the nearer those readings, so a neighbour
boxed with a higher score loses to the thing the other frames see; then the higher score, the
larger box, the smaller uncertainty), and each frame keeps its reading nearest the seed among
those agreeing with it; for bearings, the box whose ray passes nearest to a first triangulation
of all boxes (or, when that fails, the highest-scored, then largest, box of each frame). A frame then speaks once, so a frame with three boxes cannot
outvote two frames with one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..backends.boxes import Box
from .backproject import backproject_box
from .estimate import Estimate
from .observe import FrameObservation
from .triangulate import ray3, triangulate

#: two depth readings agree within max(AGREE_M, AGREE_SIGMAS * hypot(their uncertainties))
AGREE_M = 1.0
AGREE_SIGMAS = 3.0
#: floor of a fused depth estimate's uncertainty (metres)
MIN_UNCERTAINTY = 0.05

_Reading = tuple[FrameObservation, Box, Estimate]


def localize(
    observations: list[FrameObservation],
    fallback_xy: tuple[float, float],
    *,
    fallback_uncertainty: float = 5.0,
    max_offset_m: float = 3.0,
) -> Estimate:
    """The best-founded position of the boxed thing: method "depth" (the readings of the boxes
    in frames with depth, fused), else "triangulation" (the bearing rays of every box, across
    frames and segments), else "segment" (``fallback_xy``, ``fallback_uncertainty``, no frames).

    Depth fuses the chosen readings (one per frame, see the module docstring) by their
    inverse-variance mean; its uncertainty is the larger of sqrt(1 / sum of weights) and the
    readings' RMS scatter / sqrt(n) (views that disagree say more than the noise model), at
    least :data:`MIN_UNCERTAINTY`. Triangulation uses :func:`.triangulate.triangulate`'s defaults
    (0.5 m baseline, 5 degrees, 1 m residual); its ``z`` is the median height of the inlier rays
    at the point.

    A refined estimate farther than ``max_offset_m`` from every depth reading or ray it was made
    from is a fusion artefact (two things averaged, a ray pair meeting in empty space) and is
    rejected for the next method rather than reported. (Inlier rays lie within 1 m of their
    triangulation, so for rays the check bites when ``max_offset_m`` is under that.)
    """
    estimate = _from_depth(observations, max_offset_m)
    if estimate is None:
        estimate = _from_bearings(observations, max_offset_m)
    if estimate is None:
        estimate = Estimate(x=float(fallback_xy[0]), y=float(fallback_xy[1]), method="segment",
                            uncertainty_m=float(fallback_uncertainty))
    return estimate


def _rank(box: Box) -> tuple[float, float]:
    return (-math.inf if box.score is None else float(box.score), box.area)


def _from_depth(observations: Sequence[FrameObservation], max_offset_m: float) -> Estimate | None:
    readings: list[_Reading] = []
    for obs in observations:
        if obs.depth is None:
            continue
        for box in obs.boxes:
            est = backproject_box(obs, box)
            if est is not None:
                readings.append((obs, box, est))
    if not readings:
        return None
    xy = np.array([[e.x, e.y] for _, _, e in readings])
    sig = np.array([e.uncertainty_m for _, _, e in readings])
    keys = [(obs.record_id, obs.frame) for obs, _, _ in readings]
    dist = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    agree = dist <= np.maximum(AGREE_M, AGREE_SIGMAS * np.hypot(sig[:, None], sig[None]))

    def consistency(i: int) -> tuple[float, ...]:
        nearest: dict[tuple[str, int], float] = {}
        for j in np.flatnonzero(agree[i]):
            if keys[j] != keys[i]:
                nearest[keys[j]] = min(nearest.get(keys[j], math.inf), float(dist[i, j]))
        return (len(nearest), -sum(nearest.values()), *_rank(readings[i][1]), -float(sig[i]))

    # Several things of the kind in view (two desks): of the clusters seen in at least half as
    # many frames as the best-supported one, take the one nearest its camera. A memory is most
    # likely about what it saw up close; a far one is as likely another instance.
    scores = [consistency(i) for i in range(len(readings))]
    top = max(sc[0] for sc in scores)
    candidates = [i for i in range(len(readings)) if 2 * scores[i][0] >= top]
    best = min(candidates, key=lambda i: (_range(readings[i][2]), tuple(-v for v in scores[i])))

    chosen: dict[tuple[str, int], int] = {}
    for j in np.flatnonzero(agree[best]):
        k = keys[j]
        if k not in chosen or dist[best, j] < dist[best, chosen[k]]:
            chosen[k] = int(j)
    idx = sorted(chosen.values())
    w = 1.0 / sig[idx] ** 2
    pts = np.array([[readings[i][2].x, readings[i][2].y, readings[i][2].z] for i in idx], dtype=np.float64)
    mean = (w[:, None] * pts).sum(axis=0) / w.sum()
    scatter = math.sqrt(float(np.mean(np.sum((pts[:, :2] - mean[:2]) ** 2, axis=1))) / len(idx))
    uncertainty = max(MIN_UNCERTAINTY, math.sqrt(1.0 / float(w.sum())), scatter)
    if float(np.min(np.linalg.norm(pts[:, :2] - mean[:2], axis=1))) > max_offset_m:
        return None
    return Estimate(x=float(mean[0]), y=float(mean[1]), z=float(mean[2]), method="depth",
                    uncertainty_m=uncertainty, frames=[readings[i][2].frames[0] for i in idx])


def _range(est: Estimate) -> float:
    frames = est.frames
    return float(frames[0].get("range_m", math.inf)) if frames else math.inf


def _offset_from_ray(p: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    """Distance from ``p`` to the ray: perpendicular in front of it, to its origin behind it."""
    rel = p - origin
    along = float(rel @ direction)
    if along <= 0.0:
        return float(np.linalg.norm(rel))
    return abs(float(rel[0] * direction[1] - rel[1] * direction[0]))


def _from_bearings(observations: Sequence[FrameObservation], max_offset_m: float) -> Estimate | None:
    entries: list[tuple[FrameObservation, Box, np.ndarray, np.ndarray]] = []
    for obs in observations:
        for box in obs.boxes:
            origin, d = ray3(obs, box)
            horiz = math.hypot(float(d[0]), float(d[1]))
            if horiz >= 1e-3:
                entries.append((obs, box, origin, d))
    if len(entries) < 2:
        return None
    rays = [(o[:2], d[:2] / np.linalg.norm(d[:2])) for _, _, o, d in entries]
    keys = [(obs.record_id, obs.frame) for obs, _, _, _ in entries]
    use = list(range(len(entries)))
    if len(set(keys)) < len(keys):  # several boxes in a frame: keep one per frame
        first = triangulate(rays)
        p0 = None if first is None else np.array([first.x, first.y])

        def preference(k: int) -> tuple[float, ...]:
            if p0 is not None:
                return (-_offset_from_ray(p0, *rays[k]),)
            return _rank(entries[k][1])

        per_frame: dict[tuple[str, int], int] = {}
        for k, key in enumerate(keys):
            if key not in per_frame or preference(k) > preference(per_frame[key]):
                per_frame[key] = k
        use = sorted(per_frame.values())
    est = triangulate([rays[k] for k in use])
    if est is None:
        return None
    p = np.array([est.x, est.y])
    frames: list[dict[str, Any]] = []
    heights = []
    offsets = []
    for item in est.frames:
        k = use[item["ray"]]
        obs, box, origin, d = entries[k]
        offsets.append(_offset_from_ray(p, *rays[k]))
        along = float((p - rays[k][0]) @ rays[k][1])  # floor range; the ray climbs d_z per unit of it
        heights.append(float(origin[2]) + along * float(d[2]) / math.hypot(float(d[0]), float(d[1])))
        frames.append({"record": obs.record_id, "frame": obs.frame, "box": box.to_json(),
                       "range_m": item["range_m"], "residual_m": item["residual_m"]})
    if min(offsets) > max_offset_m:
        return None
    return Estimate(x=est.x, y=est.y, z=float(np.median(heights)), method="triangulation",
                    uncertainty_m=est.uncertainty_m, frames=frames)
