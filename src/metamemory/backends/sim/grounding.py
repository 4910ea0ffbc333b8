"""SIMULATED grounding: where the target is in each frame, projected from the world's ground truth.

An object of the wanted kind (and colour) that the semantic sensor saw in a frame (in view, not
behind a wall: the same visibility the verifier reads) is projected into the frame through the
frame's pose and the camera model: the box is the image extent of the object's bounding cylinder
(its footprint radius, floor to top), clipped to the image. Then the simulated model errs:

- it **misses** a visible target with probability ``miss_rate`` (default 0.13): open grounding
  VLMs find a described object in about 87 % of cases (Qwen2.5-VL-7B, about 87 % Acc@0.5 on
  RefCOCOg val; Bai et al., *Qwen2.5-VL Technical Report*, 2025, arXiv:2502.13923), and a
  robot's view is harder than those curated photos;
- every edge of a found box moves by a seeded Gaussian with standard deviation ``box_noise``
  (default 0.1) of the box's width (horizontal edges) or height (vertical edges): at that
  noise the boxes keep IoU >= 0.5 with the truth most of the time, as in the same benchmarks.

These defaults are taken from published accuracy and were not tuned to any target. All draws
are seeded by (seed, frame time, object id, target) so a rerun gives the same boxes.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from typing import Any

import numpy as np

from ...camera import CameraModel, world_from_optical
from ...types import Pose
from ..boxes import Box
from .seeded import stable_random
from .target import Target

MISS_RATE = 0.13
BOX_NOISE = 0.1
_SIDES = 12


def project_object(obj: dict[str, Any], pose: Pose, camera: CameraModel) -> Box | None:
    """The exact normalised box of ``obj`` (a world.json object) seen from ``pose``; None when no
    part of it lies in front of the camera inside the image."""
    radius = float(obj.get("radius") or 0.5 * float(obj.get("size") or 0.5))
    height = float(obj.get("height") or 0.5)
    ang = np.linspace(0.0, 2 * math.pi, _SIDES, endpoint=False)
    ring = np.stack([obj["x"] + radius * np.cos(ang), obj["y"] + radius * np.sin(ang)], axis=1)
    pts = np.concatenate(
        [np.column_stack([ring, np.zeros(_SIDES)]), np.column_stack([ring, np.full(_SIDES, height)])]
    )
    rot, trans = world_from_optical(camera, pose)
    cam = (pts - trans) @ rot  # world -> optical: R^T (p - t)
    front = cam[:, 2] > 0.05
    if not front.any():
        return None
    cam = cam[front]
    u = camera.fx * cam[:, 0] / cam[:, 2] + camera.cx
    v = camera.fy * cam[:, 1] / cam[:, 2] + camera.cy
    x0, x1 = max(float(u.min()), 0.0), min(float(u.max()), float(camera.width))
    y0, y1 = max(float(v.min()), 0.0), min(float(v.max()), float(camera.height))
    if x1 - x0 < 1.0 or y1 - y0 < 1.0:
        return None
    w, h = float(camera.width), float(camera.height)
    return Box(x0 / w, y0 / h, x1 / w, y1 / h, label=str(obj.get("kind", "")))


def jitter(box: Box, rng: random.Random, noise: float) -> Box | None:
    """``box`` with each edge moved by N(0, noise * size); None if it collapses."""
    bw, bh = box.x1 - box.x0, box.y1 - box.y0
    x0 = box.x0 + rng.gauss(0.0, noise * bw)
    x1 = box.x1 + rng.gauss(0.0, noise * bw)
    y0 = box.y0 + rng.gauss(0.0, noise * bh)
    y1 = box.y1 + rng.gauss(0.0, noise * bh)
    x0, x1 = sorted((min(max(x0, 0.0), 1.0), min(max(x1, 0.0), 1.0)))
    y0, y1 = sorted((min(max(y0, 0.0), 1.0), min(max(y1, 0.0), 1.0)))
    if x1 - x0 <= 1e-4 or y1 - y0 <= 1e-4:
        return None
    return Box(x0, y0, x1, y1, label=box.label)


def ground_frames(
    target: str,
    frames: Sequence[tuple[float, Pose]],
    visible: Sequence[Sequence[str]],
    objects: dict[str, dict[str, Any]],
    camera: CameraModel,
    *,
    seed: int = 0,
    miss_rate: float = MISS_RATE,
    box_noise: float = BOX_NOISE,
) -> list[list[Box]]:
    """Boxes of ``target`` per frame: ``frames`` are (time, pose), ``visible`` the ids the sensor
    saw in each frame, ``objects`` world.json's objects by id."""
    wanted = Target.parse(target)
    out: list[list[Box]] = []
    for (t, pose), ids in zip(frames, visible, strict=True):
        boxes: list[Box] = []
        for oid in ids:
            obj = objects.get(oid)
            if obj is None or not wanted.matches(str(obj["kind"]), obj.get("color") or None):
                continue
            box = project_object(obj, pose, camera)
            if box is None:
                continue
            key = (seed, "ground", f"{t:.6f}", oid, target)
            if stable_random(*key, "miss") < miss_rate:
                continue
            rng = random.Random(int(stable_random(*key, "noise") * 2**53))
            noisy = jitter(box, rng, box_noise)
            if noisy is not None:
                boxes.append(noisy)
        out.append(boxes)
    return out
