"""The semantic sensor: which objects and signs a camera pose truly sees.

An object is seen when part of it (its centre at mid-height, its top, its foot, or its left and
right edges) falls inside the camera's view (horizontal and vertical field of view, with the
camera's pitch), its centre lies within ``VIEW_RANGE`` metres, and the straight line from the
camera to that part crosses no wall. Objects do not hide one another. A sign is read when its
centre is in view within ``SIGN_RANGE`` metres, its face turned towards the camera (within 70
degrees), and no wall is in between.

``visibility.jsonl`` holds one line per frame::

    {"timestamp": 1700000007.5, "place": "Central Plaza",
     "visible": [{"id": "bench-003", "distance": 4.21, "bearing": -12.5}],
     "signs": ["Library"]}

``distance`` is the planar distance (m) from the camera to the object's centre; ``bearing`` the
direction to it in degrees, positive to the left of the view direction. ``place`` is the room the
camera is in (``null`` outside every room).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import room_of, segments_cross
from .world import CAMERA_HEIGHT, CAMERA_PITCH_DEG, SIGN_RANGE, VFOV_DEG, VIEW_RANGE, World


@dataclass(frozen=True)
class Camera:
    """Field of view and placement of the simulated camera."""

    width: int = 320
    height: int = 240
    vfov_deg: float = VFOV_DEG
    pitch_deg: float = CAMERA_PITCH_DEG
    cam_height: float = CAMERA_HEIGHT
    view_range: float = VIEW_RANGE
    sign_range: float = SIGN_RANGE

    @property
    def tan_v(self) -> float:
        return math.tan(math.radians(self.vfov_deg) / 2)

    @property
    def tan_h(self) -> float:
        return self.tan_v * self.width / self.height

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.tan_h))


@dataclass(frozen=True)
class Sighting:
    id: str
    distance: float
    bearing: float  # degrees, positive to the left


class Sensor:
    """Answers "what does the camera see from this pose?" for one world (arrays prepared once)."""

    def __init__(self, world: World, camera: Camera | None = None) -> None:
        self.world = world
        self.camera = camera or Camera()
        objs = world.objects
        self.ids = [o.id for o in objs]
        self.xy = np.array([[o.x, o.y] for o in objs], dtype=np.float64).reshape(-1, 2)
        self.radius = np.array([o.radius for o in objs], dtype=np.float64)
        self.top = np.array([o.height for o in objs], dtype=np.float64)
        signs = world.signs
        self.sign_text = [s.text for s in signs]
        self.sign_xy = np.array([[s.x, s.y] for s in signs], dtype=np.float64).reshape(-1, 2)
        self.sign_elev = np.array([s.elev for s in signs], dtype=np.float64)
        self.sign_face = np.array([[math.cos(s.facing), math.sin(s.facing)] for s in signs]).reshape(-1, 2)

    def _in_view(self, x: float, y: float, yaw: float, pts: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Whether points (m, 2) at heights z (m,) project inside the image."""
        cam = self.camera
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = pts[:, 0] - x, pts[:, 1] - y
        fwd = dx * c + dy * s
        left = -dx * s + dy * c
        up = z - cam.cam_height
        p = math.radians(cam.pitch_deg)
        cf = fwd * math.cos(p) + up * math.sin(p)
        cu = -fwd * math.sin(p) + up * math.cos(p)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (cf > 0.05) & (np.abs(left) <= cam.tan_h * cf) & (np.abs(cu) <= cam.tan_v * cf)

    def visible(self, x: float, y: float, yaw: float) -> list[Sighting]:
        """Objects seen from (x, y) facing ``yaw``, nearest first."""
        if len(self.ids) == 0:
            return []
        d = np.hypot(self.xy[:, 0] - x, self.xy[:, 1] - y)
        cand = np.flatnonzero(d <= self.camera.view_range)
        if cand.size == 0:
            return []
        ctr = self.xy[cand]
        r = self.radius[cand]
        top = self.top[cand]
        # lateral unit vector (perpendicular to the line of sight) for the edge samples
        los = ctr - np.array([x, y])
        n = np.linalg.norm(los, axis=1, keepdims=True)
        perp = np.stack([-los[:, 1], los[:, 0]], axis=1) / np.maximum(n, 1e-9)
        samples = [
            (ctr, 0.5 * top),
            (ctr, top),
            (ctr, np.full_like(top, 0.05)),
            (ctr + 0.7 * r[:, None] * perp, 0.5 * top),
            (ctr - 0.7 * r[:, None] * perp, 0.5 * top),
        ]
        seen = np.zeros(cand.size, dtype=bool)
        walls = self.world.walls
        origin = np.array([[x, y]])
        for pts, z in samples:
            todo = ~seen & self._in_view(x, y, yaw, pts, z)
            if todo.any():
                idx = np.flatnonzero(todo)
                clear = ~segments_cross(np.repeat(origin, idx.size, axis=0), pts[idx], walls)
                seen[idx[clear]] = True
        c, s = math.cos(yaw), math.sin(yaw)
        out = []
        for k in np.flatnonzero(seen):
            i = cand[k]
            dx, dy = self.xy[i, 0] - x, self.xy[i, 1] - y
            bearing = math.degrees(math.atan2(-dx * s + dy * c, dx * c + dy * s))
            out.append(Sighting(self.ids[i], float(d[i]), bearing))
        out.sort(key=lambda v: (v.distance, v.id))
        return out

    def signs(self, x: float, y: float, yaw: float) -> list[str]:
        """Texts of the signs readable from (x, y) facing ``yaw``, nearest first."""
        if len(self.sign_text) == 0:
            return []
        rel = np.array([x, y]) - self.sign_xy
        d = np.linalg.norm(rel, axis=1)
        facing = (rel * self.sign_face).sum(axis=1) > np.cos(np.radians(70)) * d
        ok = (d <= self.camera.sign_range) & facing
        ok &= self._in_view(x, y, yaw, self.sign_xy, self.sign_elev)
        idx = np.flatnonzero(ok)
        if idx.size:
            front = self.sign_xy[idx] + 0.1 * self.sign_face[idx]
            clear = ~segments_cross(np.repeat([[x, y]], idx.size, axis=0), front, self.world.walls)
            idx = idx[clear]
        return [self.sign_text[i] for i in sorted(idx, key=lambda i: d[i])]

    def frame(self, timestamp: float, x: float, y: float, yaw: float) -> dict:
        """One ``visibility.jsonl`` line (as a dict) for the pose at ``timestamp``."""
        room = room_of(self.world.layout, x, y)
        return {
            "timestamp": round(float(timestamp), 6),
            "place": room.name if room else None,
            "visible": [
                {"id": v.id, "distance": round(v.distance, 3), "bearing": round(v.bearing, 1)}
                for v in self.visible(x, y, yaw)
            ],
            "signs": self.signs(x, y, yaw),
        }
