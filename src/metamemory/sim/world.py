"""A seeded campus: floor plan, tour path and furnished rooms; saved as ``world.json``.

``world.json`` (recording frame: metres, x east, y north, yaw CCW from +x)::

    {"version": 1, "seed": 7, "size": "medium",
     "extent": [x0, y0, x1, y1],
     "camera": {"height": 1.5, "pitch_deg": -5, "vfov_deg": 60, "range_m": 12, "sign_range_m": 10},
     "rooms":   [{"name", "type", "building", "outdoor", "polygon": [[x, y], ...]}],
     "doors":   [{"rooms": [a, b], "x", "y", "width"}],
     "objects": [{"id", "kind", "color", "x", "y", "room", "size", "height", "yaw", "text"?}],
     "signs":   [{"text", "x", "y", "room", "labels", "facing"}]}

``text`` is set only for objects that carry lettering (a car's licence plate). ``size`` is the
object's rough size in metres; ``height`` its top above the floor; ``room`` the room it stands in;
a sign's ``room`` is the room it is read from and ``labels`` the room or building it names.
:func:`metamemory.sim.record_tour` adds ``"recording": {"fps", "width", "height", "frames",
"start_time", "duration_s", "tour_length_m", "hfov_deg"}``.

A later day (``generate_world(..., day=N)``, :mod:`metamemory.sim.change`) adds ``"day": N``,
``"change": {"share", "moved", "removed", "added"}`` (since day N-1), per object ``"change"``
and ``"history": [{"day", "x", "y", "room", "present"}, ...]`` for days 1..N (no place on a day
it was absent), ``"removed_objects"`` (gone by day N, same fields) and, as any partial tour,
``"tour": {"part": [start, end], "share", "rooms_visited"}`` (fractions of the full tour's
duration; ``rooms_visited`` written by the recording). Day 1's file has none of these.
"""

from __future__ import annotations

import math
import string
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._mw import SimError
from .catalog import CONTENTS, KINDS, Kind
from .files import FORMAT_VERSION, write_world
from .files import load_world as load_world  # where readers have always found it
from .geometry import point_segment_distance, polyline_segments, wall_array
from .layout import SIZES, Layout, Portal, Room, Sign, build_layout
from .tour import plan_route, smooth_route

CAMERA_HEIGHT = 1.5
CAMERA_PITCH_DEG = -5.0
VFOV_DEG = 60.0
VIEW_RANGE = 12.0
SIGN_RANGE = 10.0


@dataclass
class SimObject:
    id: str
    kind: str
    color: str
    x: float
    y: float
    room: str
    size: float
    height: float
    yaw: float
    radius: float
    text: str | None = None

    def to_json(self) -> dict[str, Any]:
        d = {
            "id": self.id,
            "kind": self.kind,
            "color": self.color,
            "x": round(self.x, 3),
            "y": round(self.y, 3),
            "room": self.room,
            "size": self.size,
            "height": self.height,
            "yaw": round(self.yaw, 4),
            "radius": round(self.radius, 3),
        }
        if self.text:
            d["text"] = self.text
        return d


@dataclass
class World:
    """A campus: ``layout`` (rooms, doors, signs), ``objects``, the smoothed tour ``path`` and walls."""

    seed: int
    size: str
    layout: Layout
    objects: list[SimObject] = field(default_factory=list)
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    walls: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    #: the day this is (1: as generated); later days come from :func:`metamemory.sim.change.change_world`
    day: int = 1
    #: the part of the full tour walked this day, as fractions of its duration; None: all of it
    tour_part: tuple[float, float] | None = None
    #: what the days since day 1 did: the share changed each day, the objects gone by now, each
    #: object's place per day (``history``) and its change since the day before (``changes``)
    change_share: float | None = None
    gone: list[SimObject] = field(default_factory=list)
    history: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    changes: dict[str, str] = field(default_factory=dict)
    previous: World | None = field(default=None, repr=False, compare=False)

    @property
    def rooms(self) -> list[Room]:
        return self.layout.rooms

    @property
    def signs(self) -> list[Sign]:
        return self.layout.signs

    @property
    def portals(self) -> list[Portal]:
        return self.layout.portals

    @property
    def extent(self) -> tuple[float, float, float, float]:
        xs = [v for r in self.rooms for v in (r.rect[0], r.rect[2])]
        ys = [v for r in self.rooms for v in (r.rect[1], r.rect[3])]
        return (min(xs), min(ys), max(xs), max(ys))

    def days(self) -> list[World]:
        """This world on days 1..day, oldest first (the chain :func:`change_world` left)."""
        out: list[World] = []
        node: World | None = self
        while node is not None:
            out.append(node)
            node = node.previous
        return out[::-1]

    def to_json(self) -> dict[str, Any]:
        data = self._base_json()
        if self.day > 1:
            data["day"] = self.day
            counts = {c: sum(v == c for v in self.changes.values()) for c in ("moved", "removed", "added")}
            data["change"] = {"share": self.change_share, **counts}
            data["objects"] = [self._changed_json(o, "unchanged") for o in self.objects]
            data["removed_objects"] = [self._changed_json(o, "removed") for o in self.gone]
        if self.tour_part is not None:
            a, b = self.tour_part
            data["tour"] = {"part": [round(a, 4), round(b, 4)], "share": round(b - a, 4)}
        return data

    def _changed_json(self, o: SimObject, default: str) -> dict[str, Any]:
        return {**o.to_json(), "change": self.changes.get(o.id, default), "history": self.history[o.id]}

    def _base_json(self) -> dict[str, Any]:
        return {
            "version": FORMAT_VERSION,
            "seed": self.seed,
            "size": self.size,
            "extent": list(self.extent),
            "camera": {
                "height": CAMERA_HEIGHT,
                "pitch_deg": CAMERA_PITCH_DEG,
                "vfov_deg": VFOV_DEG,
                "range_m": VIEW_RANGE,
                "sign_range_m": SIGN_RANGE,
            },
            "rooms": [
                {
                    "name": r.name,
                    "type": r.type,
                    "building": r.building,
                    "outdoor": r.outdoor,
                    "polygon": [list(p) for p in r.polygon],
                }
                for r in self.rooms
            ],
            "doors": [
                {"rooms": [p.a, p.b], "x": p.center[0], "y": p.center[1], "width": round(p.width, 3)}
                for p in self.portals
            ],
            "objects": [o.to_json() for o in self.objects],
            "signs": [
                {
                    "text": s.text,
                    "x": round(s.x, 3),
                    "y": round(s.y, 3),
                    "room": s.room,
                    "labels": s.labels,
                    "facing": round(s.facing, 4),
                }
                for s in self.signs
            ],
        }

    def save(self, path: str | Path) -> Path:
        """Write the world as a ``world.json`` at ``path``; :func:`load_world` reads it back."""
        return write_world(path, self.to_json())


def generate_world(
    size: str = "small",
    seed: int = 0,
    day: int = 1,
    change_share: float = 0.3,
    partial: float | None = None,
) -> World:
    """Build the campus of ``size`` ("small", "medium", "large") for ``seed``: same inputs, same world.

    ``day`` > 1 is the same campus that many days later: each day ``change_share`` of its movable
    objects moved or removed and a few added (:func:`metamemory.sim.change.change_world`), and a
    tour over a seeded part of the campus; ``partial`` fixes the share of the tour walked on the
    last day (day 1 walks all of it unless given).
    """
    if day < 1:
        raise SimError(f"day must be 1 or more, got {day}.")
    world = _generate(size, seed)
    if day > 1:
        from .change import change_world

        world = change_world(world, day, change_share)
    if partial is not None:
        from .change import with_partial_tour

        world = with_partial_tour(world, partial)
    return world


def _generate(size: str, seed: int) -> World:
    if size not in SIZES:
        raise SimError(f"unknown world size {size!r}; choose one of {', '.join(SIZES)}.")
    seed = int(seed)
    if not 0 <= seed < 2**32:
        raise SimError(f"seed must be between 0 and {2**32 - 1}, got {seed}.")
    layout = build_layout(size, seed)
    walls = wall_array(layout)
    path = smooth_route(plan_route(layout))
    world = World(seed, size, layout, [], path, walls)
    _furnish(world, np.random.default_rng([seed, 1]))
    return world


# --- furnishing -----------------------------------------------------------------------------------


class Placer:
    def __init__(self, world: World, rng: np.random.Generator) -> None:
        self.world = world
        self.rng = rng
        self.path_segs = polyline_segments(world.path) if len(world.path) > 1 else np.zeros((0, 2, 2))
        self.doors = np.asarray([p.center for p in world.portals], dtype=np.float64).reshape(-1, 2)
        self.placed: list[SimObject] = []
        self.counts: dict[str, int] = {}

    def free(self, x: float, y: float, r: float, room: Room) -> bool:
        p = np.array([[x, y]])
        if not room.contains(x, y, margin=0.1):
            return False
        if len(self.doors) and np.min(np.linalg.norm(self.doors - p, axis=1)) < r + 1.0:
            return False
        if point_segment_distance(p, self.path_segs)[0] < r + 0.6:
            return False
        return all(math.hypot(o.x - x, o.y - y) >= r + o.radius + 0.25 for o in self.placed)

    def spot(
        self, kind: Kind, room: Room, tries: int = 80, accept: Callable[[float, float], bool] | None = None
    ) -> tuple[float, float, float] | None:
        """A free ``(x, y, yaw)`` for ``kind`` in ``room`` (and, given ``accept``, one it accepts)."""
        r = kind.radius
        x0, y0, x1, y1 = room.rect
        for _ in range(tries):
            if kind.against_wall:
                inset = 0.5 * r + 0.1
                side = int(self.rng.integers(4))
                if side in (0, 2):  # south / north wall
                    if x1 - x0 < 2 * r + 0.6:
                        continue
                    x = float(self.rng.uniform(x0 + r + 0.3, x1 - r - 0.3))
                    y, yaw = (y0 + inset, math.pi / 2) if side == 0 else (y1 - inset, -math.pi / 2)
                else:  # east / west wall
                    if y1 - y0 < 2 * r + 0.6:
                        continue
                    y = float(self.rng.uniform(y0 + r + 0.3, y1 - r - 0.3))
                    x, yaw = (x1 - inset, math.pi) if side == 1 else (x0 + inset, 0.0)
                # a wall must be behind it (not a wide opening)
                if point_segment_distance(np.array([[x, y]]), self.world.walls)[0] > inset + 0.05:
                    continue
            else:
                if x1 - x0 < 2 * r + 0.4 or y1 - y0 < 2 * r + 0.4:
                    return None
                x = float(self.rng.uniform(x0 + r + 0.2, x1 - r - 0.2))
                y = float(self.rng.uniform(y0 + r + 0.2, y1 - r - 0.2))
                yaw = float(self.rng.uniform(-math.pi, math.pi))
                if kind.name == "car":
                    yaw = float(self.rng.integers(4)) * math.pi / 2
            if accept is not None and not accept(x, y):
                continue
            if not self.free(x, y, r, room):
                continue
            return x, y, yaw
        return None

    def next_id(self, kind: Kind) -> str:
        n = self.counts.get(kind.slug, 0) + 1
        self.counts[kind.slug] = n
        return f"{kind.slug}-{n:03d}"

    def place(self, kind: Kind, room: Room, tries: int = 80) -> SimObject | None:
        """A new object of ``kind`` on a free spot of ``room`` (None when none is found)."""
        found = self.spot(kind, room, tries)
        if found is None:
            return None
        x, y, yaw = found
        color = str(kind.colors[int(self.rng.integers(len(kind.colors)))])
        oid = self.next_id(kind)
        text = _plate(self.rng) if kind.name == "car" else None
        obj = SimObject(
            oid, kind.name, color, x, y, room.name, kind.size, kind.height, yaw, kind.radius, text
        )
        self.placed.append(obj)
        return obj


def _plate(rng: np.random.Generator) -> str:
    letters = string.ascii_uppercase
    d = lambda: str(int(rng.integers(10)))  # noqa: E731
    c = lambda: letters[int(rng.integers(26))]  # noqa: E731
    return d() + c() + d() + d() + c()


def _furnish(world: World, rng: np.random.Generator) -> None:
    placer = Placer(world, rng)
    streets = [r for r in world.rooms if r.type == "street"]
    bus_rooms = {streets[0].name, streets[-1].name} if streets else set()
    for room in world.rooms:
        wishes = list(CONTENTS.get(room.type, []))
        if room.name in bus_rooms:
            wishes.insert(0, ("bus stop", 1, 1))
        for kind_name, lo, hi in wishes:
            kind = KINDS[kind_name]
            for _ in range(int(rng.integers(lo, hi + 1))):
                placer.place(kind, room)
    world.objects = placer.placed
