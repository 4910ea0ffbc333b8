"""The campus floor plan: rectangular rooms, the openings between them and the name signs.

A campus is one or more east-west streets (split into named segments) with a row of blocks on
each side. A block is a department (a corridor with rooms on both sides), a hall (one big room
with a restroom and a storeroom behind it) or an open area (field, court, parking lot, garden).
Between two streets, connector streets at the west and east ends join them.

All coordinates are in the recording frame: metres, x east, y north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._mw import SimError

WALL_HEIGHT = 3.0
DOOR_TOP = 2.2  # doors have a lintel; signs hang above it


@dataclass
class Room:
    name: str
    type: str
    rect: tuple[float, float, float, float]  # x0, y0, x1, y1
    building: str | None = None
    outdoor: bool = False
    floor_tex: str = "ceiling_tile_noborder"
    wall_tex: str = "concrete"
    ceil_tex: str = "ceiling_tiles"

    @property
    def polygon(self) -> list[tuple[float, float]]:
        x0, y0, x1, y1 = self.rect
        return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]

    @property
    def center(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.rect
        return (0.5 * (x0 + x1), 0.5 * (y0 + y1))

    @property
    def width(self) -> float:
        return self.rect[2] - self.rect[0]

    @property
    def depth(self) -> float:
        return self.rect[3] - self.rect[1]

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        x0, y0, x1, y1 = self.rect
        return x0 + margin <= x <= x1 - margin and y0 + margin <= y <= y1 - margin


@dataclass
class Portal:
    """An opening in the shared wall of rooms ``a`` and ``b``: the segment ``p0``-``p1`` on that wall."""

    a: str
    b: str
    p0: tuple[float, float]
    p1: tuple[float, float]
    top: float | None = None  # None: open to the full wall height

    @property
    def center(self) -> tuple[float, float]:
        return (0.5 * (self.p0[0] + self.p1[0]), 0.5 * (self.p0[1] + self.p1[1]))

    @property
    def width(self) -> float:
        return math.dist(self.p0, self.p1)

    @property
    def horizontal(self) -> bool:
        """True when the wall runs east-west (the opening is crossed going north or south)."""
        return abs(self.p0[1] - self.p1[1]) < 1e-9


@dataclass
class Sign:
    text: str
    x: float
    y: float
    elev: float
    facing: float  # yaw the lettering faces (radians, CCW from +x)
    height: float  # letter height (m); the sign is len(text) * height wide
    room: str  # the room it is read from
    labels: str  # the room or building it names


@dataclass
class Layout:
    rooms: list[Room] = field(default_factory=list)
    portals: list[Portal] = field(default_factory=list)
    signs: list[Sign] = field(default_factory=list)
    start_room: str = ""

    def room(self, name: str) -> Room:
        for r in self.rooms:
            if r.name == name:
                return r
        raise KeyError(name)


@dataclass(frozen=True)
class SizeSpec:
    streets: int
    blocks_per_row: int
    block_w: float
    block_d: float
    street_w: float
    margin: float
    dept_rows: int


SIZES: dict[str, SizeSpec] = {
    "small": SizeSpec(
        streets=1, blocks_per_row=2, block_w=16.0, block_d=14.0, street_w=8.0, margin=4.0, dept_rows=2
    ),
    "medium": SizeSpec(
        streets=1, blocks_per_row=5, block_w=30.0, block_d=22.0, street_w=10.0, margin=5.0, dept_rows=3
    ),
    "large": SizeSpec(
        streets=2, blocks_per_row=6, block_w=30.0, block_d=22.0, street_w=10.0, margin=8.0, dept_rows=3
    ),
}

DEPARTMENTS = [
    ("Department of EE", "EE"),
    ("Department of CS", "CS"),
    ("Administration Building", "Admin"),
    ("Department of Physics", "Physics"),
    ("Department of Biology", "Biology"),
    ("Department of Chemistry", "Chemistry"),
    ("Department of Mathematics", "Math"),
]
HALLS = [
    ("Library", "library"),
    ("Cafeteria", "cafeteria"),
    ("Gym", "gym"),
    ("Student Center", "student center"),
    ("Bank", "bank"),
]
OPEN_AREAS = [
    ("Basketball Court", "basketball court"),
    ("Soccer Field", "soccer field"),
    ("Parking Lot", "parking lot"),
    ("Garden", "garden"),
]
DEPT_ROOM_TYPES = [
    "office",
    "office",
    "classroom",
    "kitchen",
    "restroom",
    "lab",
    "meeting room",
    "lounge",
    "office",
]
STREET_NAMES = [
    ["West Walk", "Central Plaza", "East Walk"],
    ["North Avenue West", "North Avenue", "North Avenue East"],
]

_TEX = {
    "office": ("wood_planks", "drywall", "ceiling_tiles"),
    "classroom": ("floor_tiles_bw", "drywall", "ceiling_tiles"),
    "meeting room": ("wood", "stucco", "ceiling_tiles"),
    "kitchen": ("floor_tiles_bw", "white", "ceiling_tiles"),
    "restroom": ("ceiling_tile_noborder", "marble", "ceiling_tiles"),
    "lab": ("concrete_tiles", "white", "ceiling_tiles"),
    "lounge": ("wood", "stucco", "ceiling_tiles"),
    "storage": ("concrete", "cinder_blocks", "concrete"),
    "corridor": ("ceiling_tile_noborder", "concrete", "ceiling_tiles"),
    "library": ("wood", "stucco", "ceiling_tiles"),
    "gym": ("wood_planks", "cinder_blocks", "concrete_tiles"),
    "cafeteria": ("floor_tiles_bw", "stucco", "ceiling_tiles"),
    "student center": ("marble", "stucco", "ceiling_tiles"),
    "bank": ("marble", "white", "ceiling_tiles"),
    "street": ("concrete_tiles", "brick_wall", "concrete"),
    "soccer field": ("grass", "brick_wall", "concrete"),
    "garden": ("grass", "brick_wall", "concrete"),
    "basketball court": ("asphalt", "brick_wall", "concrete"),
    "parking lot": ("asphalt", "brick_wall", "concrete"),
}

OUTDOOR_TYPES = {"street", "soccer field", "garden", "basketball court", "parking lot"}


class _Block:
    """Maps a block's local frame (u along its street front, v inward from it) to the campus frame."""

    def __init__(self, x0: float, x1: float, y_front: float, north: bool) -> None:
        self.x0, self.x1, self.y_front, self.north = x0, x1, y_front, north

    def pt(self, u: float, v: float) -> tuple[float, float]:
        if self.north:  # block north of its street: front edge at its south side
            return (self.x0 + u, self.y_front + v)
        return (self.x1 - u, self.y_front - v)

    def rect(self, u0: float, v0: float, u1: float, v1: float) -> tuple[float, float, float, float]:
        (ax, ay), (bx, by) = self.pt(u0, v0), self.pt(u1, v1)
        return (min(ax, bx), min(ay, by), max(ax, bx), max(ay, by))

    def yaw(self, du: float, dv: float) -> float:
        """Campus yaw of the local direction (du, dv)."""
        if self.north:
            return math.atan2(dv, du)
        return math.atan2(-dv, -du)


def _tex(rtype: str) -> dict[str, str]:
    f, w, c = _TEX[rtype]
    return {"floor_tex": f, "wall_tex": w, "ceil_tex": c}


class _Builder:
    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.layout = Layout()
        self.building_no = 1

    def room(self, name: str, rtype: str, rect, building: str | None) -> Room:
        r = Room(name, rtype, tuple(float(v) for v in rect), building, rtype in OUTDOOR_TYPES, **_tex(rtype))
        self.layout.rooms.append(r)
        return r

    def portal(self, a: Room, b: Room, p0, p1, top: float | None) -> Portal:
        p = Portal(a.name, b.name, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])), top)
        self.layout.portals.append(p)
        return p

    def sign(
        self,
        text: str,
        blk: _Block,
        u: float,
        v: float,
        toward: tuple[float, float],
        room: Room,
        labels: str,
        avail: float,
        elev: float | None = None,
        pref: float = 0.3,
    ) -> None:
        height = min(pref, 0.9 * avail / max(1, len(text)))
        x, y = blk.pt(u, v)
        self.layout.signs.append(
            Sign(
                text,
                x,
                y,
                DOOR_TOP + 0.05 + height / 2 if elev is None else elev,
                blk.yaw(*toward),
                height,
                room.name,
                labels,
            )
        )

    # --- block programs -------------------------------------------------------------------------

    def department(self, blk: _Block, street: Room, name: str, short: str, spec: SizeSpec) -> None:
        W, D, cw = spec.block_w, spec.block_d, 3.0
        corridor = self.room(name, "corridor", blk.rect(W / 2 - cw / 2, 0, W / 2 + cw / 2, D), name)
        self._front_door(blk, street, corridor, W / 2, 2.4, name, W)
        types = list(DEPT_ROOM_TYPES)
        self.rng.shuffle(types)
        k = spec.dept_rows
        depth = D / k
        n = 0
        for side in (-1, 1):
            for row in range(k):
                rtype = types[n % len(types)]
                n += 1
                if rtype in ("office", "classroom", "lab", "meeting room"):
                    rname = f"Room {self.building_no}{2 + row}{n}"
                else:
                    rname = f"{short} {rtype.title()}"
                    if rtype == "kitchen":
                        rname = f"{short} Pantry"
                v0, v1 = row * depth, (row + 1) * depth
                u0, u1 = (0.0, W / 2 - cw / 2) if side < 0 else (W / 2 + cw / 2, W)
                room = self.room(rname, rtype, blk.rect(u0, v0, u1, v1), name)
                uw = W / 2 - cw / 2 if side < 0 else W / 2 + cw / 2
                vm = 0.5 * (v0 + v1)
                self.portal(corridor, room, blk.pt(uw, vm - 0.7), blk.pt(uw, vm + 0.7), DOOR_TOP)
                self.sign(rname, blk, uw, vm, (-side, 0), corridor, rname, depth - 1.0, pref=0.35)
        self.building_no += 1

    def hall(self, blk: _Block, street: Room, name: str, rtype: str, spec: SizeSpec) -> None:
        W, D = spec.block_w, spec.block_d
        back = min(6.0, 0.35 * D)
        hall = self.room(name, rtype, blk.rect(0, 0, W, D - back), name)
        self._front_door(blk, street, hall, W / 2, 2.4, name, W)
        for i, (btype, label) in enumerate((("restroom", "Restroom"), ("storage", "Storage"))):
            u0, u1 = (0.0, W / 2) if i == 0 else (W / 2, W)
            rname = f"{name} {label}"
            room = self.room(rname, btype, blk.rect(u0, D - back, u1, D), name)
            um = 0.5 * (u0 + u1)
            self.portal(hall, room, blk.pt(um - 0.7, D - back), blk.pt(um + 0.7, D - back), DOOR_TOP)
            self.sign(rname, blk, um, D - back, (0, -1), hall, rname, W / 2 - 1.0, pref=0.35)
        self.building_no += 1

    def open_area(self, blk: _Block, street: Room, name: str, rtype: str, spec: SizeSpec) -> None:
        W, D = spec.block_w, spec.block_d
        area = self.room(name, rtype, blk.rect(0, 0, W, D), None)
        gap = min(8.0, 0.4 * W)
        self.portal(street, area, blk.pt(W / 2 - gap / 2, 0), blk.pt(W / 2 + gap / 2, 0), None)
        avail = W / 2 - gap / 2 - 1.0
        self.sign(name, blk, (W / 2 - gap / 2) / 2, 0, (0, -1), street, name, avail, elev=2.0, pref=0.5)

    def _front_door(
        self, blk: _Block, street: Room, inside: Room, u: float, width: float, name: str, avail: float
    ) -> None:
        self.portal(street, inside, blk.pt(u - width / 2, 0), blk.pt(u + width / 2, 0), DOOR_TOP)
        self.sign(name, blk, u, 0, (0, -1), street, name, avail - 2.0, pref=0.5)


def build_layout(size: str, seed: int) -> Layout:
    """The floor plan of a campus of ``size`` ("small", "medium", "large") for ``seed``."""
    if size not in SIZES:
        raise SimError(f"unknown world size {size!r}; choose one of {', '.join(SIZES)}.")
    spec = SIZES[size]
    rng = np.random.default_rng(seed)
    b = _Builder(rng)
    L = 2 * spec.margin + spec.blocks_per_row * spec.block_w
    pitch = spec.street_w + spec.block_d
    n_blocks = (spec.streets + 1) * spec.blocks_per_row
    programs = _programs(rng, n_blocks, size)

    streets: list[list[Room]] = []
    for j in range(spec.streets):
        y0 = j * pitch
        cuts = _street_cuts(spec, L)
        segs = []
        for s, (xa, xb) in enumerate(cuts):
            names = STREET_NAMES[j % len(STREET_NAMES)]
            nm = names[s] if len(cuts) == 3 else names[0 if s == 0 else 2]
            seg = b.room(nm, "street", (xa, y0, xb, y0 + spec.street_w), None)
            if segs:
                b.portal(segs[-1], seg, (xa, y0), (xa, y0 + spec.street_w), None)
            segs.append(seg)
        streets.append(segs)

    def street_at(j: int, x: float) -> Room:
        for seg in streets[j]:
            if seg.rect[0] <= x <= seg.rect[2]:
                return seg
        raise AssertionError(x)

    k = 0
    for row in range(spec.streets + 1):
        for i in range(spec.blocks_per_row):
            x0 = spec.margin + i * spec.block_w
            x1 = x0 + spec.block_w
            if row == 0:  # south of street 0
                j, north = 0, False
            elif row == spec.streets:  # north of the last street
                j, north = spec.streets - 1, True
            else:  # between streets row-1 and row: front on either
                north = bool(rng.integers(2))
                j = row - 1 if north else row
            y_front = j * pitch + (spec.street_w if north else 0.0)
            blk = _Block(x0, x1, y_front, north)
            street = street_at(j, 0.5 * (x0 + x1))
            kind, name, extra = programs[k]
            k += 1
            getattr(b, kind)(blk, street, name, extra, spec)

    for row in range(1, spec.streets):  # connectors in the margins between two streets
        south, north = streets[row - 1], streets[row]
        ya, yb = (row - 1) * pitch + spec.street_w, row * pitch
        for side, (xa, xb) in (("West", (0.0, spec.margin)), ("East", (L - spec.margin, L))):
            c = b.room(f"{side} Street {row}", "street", (xa, ya, xb, yb), None)
            s_seg = south[0] if side == "West" else south[-1]
            n_seg = north[0] if side == "West" else north[-1]
            b.portal(s_seg, c, (xa, ya), (xb, ya), None)
            b.portal(c, n_seg, (xa, yb), (xb, yb), None)

    b.layout.start_room = streets[0][0].name
    _check_unique(b.layout)
    return b.layout


def _street_cuts(spec: SizeSpec, L: float) -> list[tuple[float, float]]:
    n = spec.blocks_per_row
    if n < 3:
        mid = spec.margin + (n // 2) * spec.block_w if n > 1 else L / 2
        return [(0.0, mid), (mid, L)]
    a = spec.margin + (n // 3) * spec.block_w
    c = spec.margin + (n - n // 3) * spec.block_w
    return [(0.0, a), (a, c), (c, L)]


def _programs(rng: np.random.Generator, n: int, size: str) -> list[tuple[str, str, str]]:
    """Which block is what: a fair mix of departments, halls and open areas, shuffled by seed."""
    depts = [("department", nm, short) for nm, short in DEPARTMENTS]
    halls = [("hall", nm, t) for nm, t in HALLS]
    opens = [("open_area", nm, t) for nm, t in OPEN_AREAS]
    if size == "small":
        chosen = [depts[0], halls[1], opens[0], halls[0]][:n]
    else:
        n_open = max(2, round(0.3 * n))
        n_hall = max(2, round(0.35 * n))
        n_dept = n - n_open - n_hall
        pick = lambda items, m: [items[i % len(items)] for i in range(m)]  # noqa: E731
        chosen = pick(depts, n_dept) + pick(halls, n_hall) + pick(opens, n_open)
        chosen = _uniquify(chosen)
    order = rng.permutation(len(chosen))
    return [chosen[i] for i in order]


def _uniquify(programs: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
    seen: dict[str, int] = {}
    out = []
    for kind, name, extra in programs:
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name} {seen[name]}"
            if kind == "department":
                extra = f"{extra}{seen[name]}"
        out.append((kind, name, extra))
    return out


def _check_unique(layout: Layout) -> None:
    names = [r.name for r in layout.rooms]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise AssertionError(f"room names not unique: {dupes}")
