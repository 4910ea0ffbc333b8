"""What the campus is furnished with: object kinds, how each is drawn, and what each room type holds.

Every kind has a semantic name (what a caption or a question calls it) and is drawn from MiniWorld
primitives: coloured boxes, cylinders (our own prism entity) and the meshes MiniWorld ships
(``office_chair``, ``office_desk``, ``barrel``, ``cone``, ``duckie``, ``ball_*``, ``key_*``,
``keycard``, ``medkit``, ``potion``, ``tree``, ``tree_pine``, ``barrier``). :data:`RENDERED_AS`
says in words how each kind looks, for the README and the simulated perception.

Parts are given in the object's own frame: ``fwd`` along the direction it faces, ``left`` to its
left, ``elev`` above the floor (metres).
"""

from __future__ import annotations

from dataclasses import dataclass, field

RGB = tuple[float, float, float]

COLORS: dict[str, RGB] = {
    "red": (0.80, 0.10, 0.10),
    "green": (0.12, 0.55, 0.20),
    "blue": (0.12, 0.28, 0.80),
    "yellow": (0.95, 0.85, 0.10),
    "purple": (0.45, 0.15, 0.70),
    "grey": (0.50, 0.50, 0.50),
    "white": (0.93, 0.93, 0.93),
    "black": (0.10, 0.10, 0.10),
    "orange": (0.95, 0.50, 0.10),
    "brown": (0.45, 0.28, 0.12),
    "silver": (0.76, 0.76, 0.80),
}
#: the colours MiniWorld ships balls and keys in
MESH_COLORS = ("red", "green", "blue", "yellow", "purple", "grey")

_DARK: RGB = (0.15, 0.15, 0.15)
_GLASS: RGB = (0.70, 0.85, 0.95)
_WOOD: RGB = (0.55, 0.38, 0.20)


@dataclass(frozen=True)
class BoxPart:
    length: float  # along fwd
    width: float  # along left
    height: float
    rgb: RGB
    fwd: float = 0.0
    left: float = 0.0
    elev: float = 0.0


@dataclass(frozen=True)
class CylPart:
    radius: float
    height: float
    rgb: RGB
    fwd: float = 0.0
    left: float = 0.0
    elev: float = 0.0


@dataclass(frozen=True)
class MeshPart:
    mesh: str
    height: float
    fwd: float = 0.0
    left: float = 0.0
    elev: float = 0.0


@dataclass(frozen=True)
class TextPart:
    """Letters on a plate facing the object's forward direction turned by ``turn`` radians."""

    height: float
    fwd: float = 0.0
    left: float = 0.0
    elev: float = 0.0
    turn: float = 0.0


Part = BoxPart | CylPart | MeshPart | TextPart


@dataclass(frozen=True)
class Kind:
    """An object kind: its name, colours, drawn parts, footprint radius, height and rough size."""

    name: str
    colors: tuple[str, ...]
    radius: float  # footprint (m), for placement, collisions and visibility
    height: float  # top above the floor (m)
    size: float  # rough size of the object itself (m), for the perception's smallness
    against_wall: bool = False
    rendered_as: str = ""
    parts_fn: object = field(default=None, repr=False, compare=False)

    def parts(self, color: str) -> list[Part]:
        return self.parts_fn(color)  # type: ignore[operator]

    @property
    def slug(self) -> str:
        return self.name.replace(" ", "_")


def _rgb(color: str) -> RGB:
    return COLORS[color]


def _shade(rgb: RGB, f: float) -> RGB:
    r, g, b = rgb
    return (min(1.0, r * f), min(1.0, g * f), min(1.0, b * f))


def _vending(c: str) -> list[Part]:
    return [
        BoxPart(0.8, 1.0, 1.9, _rgb(c)),
        BoxPart(0.02, 0.6, 1.0, _GLASS, fwd=0.41, left=0.1, elev=0.7),
        BoxPart(0.02, 0.2, 0.15, _DARK, fwd=0.41, left=-0.35, elev=0.3),
    ]


def _fridge(c: str) -> list[Part]:
    return [BoxPart(0.7, 0.8, 1.8, _rgb(c)), BoxPart(0.04, 0.05, 0.6, _DARK, fwd=0.36, left=-0.3, elev=0.9)]


def _microwave(c: str) -> list[Part]:
    return [
        BoxPart(0.6, 1.2, 0.9, (0.55, 0.50, 0.45)),  # the counter it stands on
        BoxPart(0.4, 0.5, 0.3, _rgb(c), elev=0.9),
        BoxPart(0.01, 0.3, 0.2, _DARK, fwd=0.205, left=0.05, elev=0.95),
    ]


def _sofa(c: str) -> list[Part]:
    rgb = _rgb(c)
    return [
        BoxPart(0.9, 2.0, 0.45, rgb),
        BoxPart(0.2, 2.0, 0.5, _shade(rgb, 0.8), fwd=-0.35, elev=0.45),
        BoxPart(0.9, 0.2, 0.25, _shade(rgb, 0.8), left=0.9, elev=0.45),
        BoxPart(0.9, 0.2, 0.25, _shade(rgb, 0.8), left=-0.9, elev=0.45),
    ]


def _bookshelf(c: str) -> list[Part]:
    parts: list[Part] = [BoxPart(0.4, 1.2, 2.0, _rgb(c))]
    books = [COLORS["red"], COLORS["blue"], COLORS["green"], COLORS["yellow"]]
    for level in range(4):
        for j in range(4):
            parts.append(
                BoxPart(
                    0.02,
                    0.22,
                    0.3,
                    books[(level + j) % 4],
                    fwd=0.21,
                    left=-0.42 + 0.28 * j,
                    elev=0.2 + 0.45 * level,
                )
            )
    return parts


def _table(c: str) -> list[Part]:
    rgb = _rgb(c)
    parts: list[Part] = [BoxPart(0.8, 1.4, 0.05, rgb, elev=0.72)]
    for f in (-0.33, 0.33):
        for left in (-0.63, 0.63):
            parts.append(BoxPart(0.06, 0.06, 0.72, _shade(rgb, 0.7), fwd=f, left=left))
    return parts


def _bench(c: str) -> list[Part]:
    rgb = _rgb(c)
    return [
        BoxPart(0.45, 1.6, 0.08, rgb, elev=0.42),
        BoxPart(0.4, 0.08, 0.42, _DARK, left=0.7),
        BoxPart(0.4, 0.08, 0.42, _DARK, left=-0.7),
        BoxPart(0.06, 1.6, 0.4, rgb, fwd=-0.2, elev=0.55),
    ]


def _atm(c: str) -> list[Part]:
    return [
        BoxPart(0.6, 0.8, 1.7, _rgb(c)),
        BoxPart(0.02, 0.4, 0.3, (0.2, 0.7, 0.9), fwd=0.31, elev=1.15),
        BoxPart(0.02, 0.3, 0.15, _DARK, fwd=0.31, elev=0.9),
    ]


def _car(c: str) -> list[Part]:
    rgb = _rgb(c)
    parts: list[Part] = [
        BoxPart(4.2, 1.8, 0.75, rgb, elev=0.3),
        BoxPart(2.2, 1.6, 0.6, _shade(rgb, 0.85), fwd=-0.2, elev=1.05),
        BoxPart(0.02, 1.4, 0.45, _GLASS, fwd=0.91, elev=1.1),
        BoxPart(0.02, 1.4, 0.45, _GLASS, fwd=-1.31, elev=1.1),
    ]
    for f in (-1.3, 1.3):
        for left in (-0.8, 0.8):
            parts.append(BoxPart(0.6, 0.3, 0.55, _DARK, fwd=f, left=left))
    parts.append(BoxPart(0.02, 0.9, 0.26, COLORS["white"], fwd=-2.11, elev=0.45))  # plate
    parts.append(TextPart(0.2, fwd=-2.12, elev=0.58, turn=3.141592653589793))
    return parts


def _bus_stop(c: str) -> list[Part]:
    rgb = _rgb(c)
    return [
        BoxPart(1.6, 3.0, 0.1, rgb, elev=2.4),
        BoxPart(0.05, 3.0, 1.8, _GLASS, fwd=-0.75, elev=0.5),
        BoxPart(0.1, 0.1, 2.4, rgb, fwd=-0.75, left=1.45),
        BoxPart(0.1, 0.1, 2.4, rgb, fwd=-0.75, left=-1.45),
        BoxPart(0.4, 2.4, 0.08, _DARK, fwd=-0.5, elev=0.45),
        BoxPart(0.05, 1.2, 0.3, COLORS["white"], fwd=0.81, elev=2.1),
    ]


def _cardboard(c: str) -> list[Part]:
    return [
        BoxPart(0.5, 0.5, 0.45, (0.62, 0.45, 0.25)),
        BoxPart(0.52, 0.08, 0.01, (0.8, 0.7, 0.5), elev=0.45),
    ]


def _locker(c: str) -> list[Part]:
    rgb = _rgb(c)
    return [BoxPart(0.5, 0.9, 1.9, rgb), BoxPart(0.02, 0.03, 1.8, _DARK, fwd=0.26, elev=0.05)]


def _chess_table(c: str) -> list[Part]:
    parts: list[Part] = [BoxPart(0.3, 0.3, 0.7, _rgb(c)), BoxPart(0.8, 0.8, 0.05, _rgb(c), elev=0.7)]
    for i in range(4):
        for j in range(4):
            tone = COLORS["black"] if (i + j) % 2 else COLORS["white"]
            parts.append(
                BoxPart(0.18, 0.18, 0.01, tone, fwd=-0.27 + 0.18 * i, left=-0.27 + 0.18 * j, elev=0.75)
            )
    parts.append(CylPart(0.18, 0.45, _rgb(c), fwd=0.75))
    parts.append(CylPart(0.18, 0.45, _rgb(c), fwd=-0.75))
    return parts


def _trash_bin(c: str) -> list[Part]:
    return [CylPart(0.25, 0.8, _rgb(c)), CylPart(0.27, 0.05, _DARK, elev=0.8)]


def _hydrant(c: str) -> list[Part]:
    rgb = _rgb(c)
    return [
        CylPart(0.15, 0.6, rgb),
        CylPart(0.18, 0.08, _shade(rgb, 0.8), elev=0.6),
        CylPart(0.1, 0.12, rgb, elev=0.68),
        BoxPart(0.1, 0.4, 0.1, rgb, elev=0.4),
    ]


def _water_dispenser(c: str) -> list[Part]:
    return [BoxPart(0.35, 0.35, 1.0, _rgb(c)), CylPart(0.15, 0.4, (0.45, 0.65, 1.0), elev=1.0)]


def _extinguisher(c: str) -> list[Part]:
    return [CylPart(0.1, 0.55, _rgb(c)), CylPart(0.04, 0.1, _DARK, elev=0.55)]


def _mesh(name: str, height: float, elev: float = 0.0) -> object:
    return lambda c: [MeshPart(name, height, elev=elev)]


def _colored_mesh(prefix: str, height: float, stand: bool = False) -> object:
    def parts(c: str) -> list[Part]:
        base: list[Part] = [BoxPart(0.5, 0.5, 0.7, _WOOD)] if stand else []
        return [*base, MeshPart(f"{prefix}_{c}", height, elev=0.7 if stand else 0.0)]

    return parts


def _on_stand(mesh: str, height: float) -> object:
    return lambda c: [BoxPart(0.5, 0.5, 0.7, _WOOD), MeshPart(mesh, height, elev=0.7)]


def _potted_plant(c: str) -> list[Part]:
    return [CylPart(0.22, 0.35, (0.55, 0.3, 0.15)), MeshPart("tree", 1.1, elev=0.3)]


def _k(name, colors, radius, height, size, fn, rendered_as, wall=False) -> Kind:
    return Kind(name, tuple(colors), radius, height, size, wall, rendered_as, fn)


KINDS: dict[str, Kind] = {
    k.name: k
    for k in [
        _k(
            "vending machine",
            ["red", "blue", "black"],
            0.65,
            1.9,
            1.9,
            _vending,
            "a 1.9 m box, 1 m wide, with a pale glass panel and a dark slot on its front",
            True,
        ),
        _k(
            "refrigerator",
            ["white", "silver", "black"],
            0.55,
            1.8,
            1.8,
            _fridge,
            "a 1.8 m box with a dark vertical handle",
            True,
        ),
        _k(
            "microwave",
            ["white", "black", "silver"],
            0.7,
            1.2,
            0.5,
            _microwave,
            "a small box with a dark window standing on a 0.9 m kitchen counter",
            True,
        ),
        _k(
            "sofa",
            ["red", "blue", "green", "black", "grey", "brown"],
            1.1,
            0.95,
            2.0,
            _sofa,
            "a 2 m seat box with a backrest and two arms",
            True,
        ),
        _k(
            "bookshelf",
            ["brown", "white", "black"],
            0.65,
            2.0,
            2.0,
            _bookshelf,
            "a 2 m tall box with rows of coloured book spines on its front",
            True,
        ),
        _k("table", ["brown", "white", "black"], 0.85, 0.77, 1.4, _table, "a 1.4 m table top on four legs"),
        _k(
            "bench",
            ["brown", "green", "grey"],
            0.85,
            0.95,
            1.6,
            _bench,
            "a 1.6 m slatted seat with a backrest",
        ),
        _k(
            "atm",
            ["grey", "blue"],
            0.55,
            1.7,
            1.7,
            _atm,
            "a 1.7 m box with a cyan screen and a dark keypad (cash machine)",
            True,
        ),
        _k(
            "car",
            ["red", "blue", "white", "black", "silver", "yellow"],
            2.3,
            1.65,
            4.2,
            _car,
            "a 4.2 m body with a cabin, windows, four wheels and a licence plate at the rear",
        ),
        _k(
            "bus stop",
            ["blue", "green"],
            1.7,
            2.5,
            3.0,
            _bus_stop,
            "a 3 m shelter: roof on two posts, a glass back panel and a seat",
            True,
        ),
        _k("cardboard box", ["brown"], 0.4, 0.46, 0.5, _cardboard, "a 0.5 m brown box with a tape strip"),
        _k("locker", ["grey", "blue", "green"], 0.55, 1.9, 1.9, _locker, "a 1.9 m metal cabinet", True),
        _k(
            "chess table",
            ["grey", "brown"],
            0.95,
            0.76,
            0.8,
            _chess_table,
            "a square table with a black-and-white board on top and two round stools",
        ),
        _k(
            "trash bin",
            ["green", "grey", "blue", "black"],
            0.3,
            0.85,
            0.8,
            _trash_bin,
            "a 0.8 m cylinder with a dark rim",
        ),
        _k(
            "fire hydrant",
            ["red", "yellow"],
            0.25,
            0.8,
            0.8,
            _hydrant,
            "a short cylinder with a cap and side nozzles",
        ),
        _k(
            "water dispenser",
            ["white", "grey"],
            0.3,
            1.4,
            1.4,
            _water_dispenser,
            "a 1 m cabinet with a blue water bottle on top",
            True,
        ),
        _k("fire extinguisher", ["red"], 0.15, 0.65, 0.6, _extinguisher, "a small red cylinder", True),
        _k(
            "office chair",
            ["grey"],
            0.45,
            1.0,
            1.0,
            _mesh("office_chair", 1.0),
            "MiniWorld's office_chair mesh",
        ),
        _k("desk", ["brown"], 0.9, 0.8, 1.4, _mesh("office_desk", 0.8), "MiniWorld's office_desk mesh", True),
        _k("barrel", ["blue"], 0.45, 1.0, 1.0, _mesh("barrel", 1.0), "MiniWorld's barrel mesh"),
        _k("traffic cone", ["orange"], 0.3, 0.75, 0.75, _mesh("cone", 0.75), "MiniWorld's cone mesh"),
        _k("rubber duck", ["yellow"], 0.25, 0.4, 0.4, _mesh("duckie", 0.4), "MiniWorld's duckie mesh"),
        _k(
            "ball",
            list(MESH_COLORS),
            0.3,
            0.45,
            0.45,
            _colored_mesh("ball", 0.45),
            "MiniWorld's ball_<colour> mesh",
        ),
        _k(
            "key",
            list(MESH_COLORS),
            0.35,
            0.95,
            0.25,
            _colored_mesh("key", 0.25, stand=True),
            "MiniWorld's key_<colour> mesh on a 0.7 m wooden stand",
        ),
        _k(
            "keycard",
            ["blue"],
            0.35,
            0.9,
            0.15,
            _on_stand("keycard", 0.2),
            "MiniWorld's keycard mesh on a 0.7 m wooden stand",
        ),
        _k("first aid kit", ["red"], 0.35, 0.4, 0.4, _mesh("medkit", 0.4), "MiniWorld's medkit mesh", True),
        _k(
            "bottle",
            ["red"],
            0.35,
            1.05,
            0.35,
            _on_stand("potion", 0.35),
            "MiniWorld's potion mesh on a 0.7 m wooden stand",
        ),
        _k("tree", ["green"], 1.2, 4.0, 4.0, _mesh("tree", 4.0), "MiniWorld's tree mesh, 4 m"),
        _k(
            "pine tree",
            ["green"],
            1.0,
            4.5,
            4.5,
            _mesh("tree_pine", 4.5),
            "MiniWorld's tree_pine mesh, 4.5 m",
        ),
        _k("road barrier", ["grey"], 0.9, 1.0, 1.5, _mesh("barrier", 1.0), "MiniWorld's barrier mesh"),
        _k("potted plant", ["green"], 0.45, 1.4, 1.2, _potted_plant, "a small tree mesh in a brown pot"),
    ]
}

RENDERED_AS: dict[str, str] = {name: k.rendered_as for name, k in KINDS.items()}

#: room type -> (kind, min count, max count)
CONTENTS: dict[str, list[tuple[str, int, int]]] = {
    "office": [
        ("desk", 1, 2),
        ("office chair", 1, 2),
        ("bookshelf", 0, 1),
        ("potted plant", 0, 1),
        ("trash bin", 0, 1),
        ("key", 0, 1),
        ("keycard", 0, 1),
    ],
    "classroom": [("table", 2, 3), ("office chair", 6, 10), ("trash bin", 0, 1)],
    "meeting room": [("table", 1, 1), ("office chair", 4, 6), ("potted plant", 0, 1)],
    "kitchen": [
        ("refrigerator", 1, 1),
        ("microwave", 1, 1),
        ("water dispenser", 0, 1),
        ("table", 1, 1),
        ("trash bin", 1, 1),
    ],
    "restroom": [("trash bin", 1, 1), ("first aid kit", 0, 1)],
    "lab": [
        ("desk", 1, 2),
        ("barrel", 1, 2),
        ("first aid kit", 1, 1),
        ("bottle", 1, 2),
        ("fire extinguisher", 0, 1),
        ("office chair", 1, 2),
    ],
    "lounge": [("sofa", 1, 2), ("vending machine", 0, 1), ("potted plant", 1, 1), ("table", 1, 1)],
    "storage": [
        ("cardboard box", 2, 4),
        ("barrel", 1, 2),
        ("traffic cone", 1, 2),
        ("locker", 1, 1),
        ("rubber duck", 0, 1),
    ],
    "corridor": [
        ("trash bin", 1, 1),
        ("water dispenser", 0, 1),
        ("fire extinguisher", 1, 1),
        ("potted plant", 0, 1),
        ("vending machine", 0, 1),
    ],
    "library": [
        ("bookshelf", 4, 6),
        ("table", 2, 2),
        ("office chair", 3, 4),
        ("sofa", 0, 1),
        ("potted plant", 1, 1),
    ],
    "gym": [
        ("ball", 3, 4),
        ("traffic cone", 2, 3),
        ("bench", 1, 2),
        ("water dispenser", 1, 1),
        ("locker", 1, 2),
        ("road barrier", 0, 1),
    ],
    "cafeteria": [
        ("table", 3, 4),
        ("office chair", 4, 6),
        ("vending machine", 1, 2),
        ("refrigerator", 1, 1),
        ("microwave", 1, 1),
        ("trash bin", 1, 2),
    ],
    "student center": [
        ("sofa", 2, 2),
        ("vending machine", 1, 1),
        ("atm", 1, 1),
        ("potted plant", 1, 2),
        ("chess table", 1, 1),
        ("table", 1, 1),
    ],
    "bank": [("atm", 2, 2), ("sofa", 1, 1), ("potted plant", 1, 1), ("table", 1, 1)],
    "street": [("bench", 1, 2), ("tree", 1, 2), ("trash bin", 1, 2), ("fire hydrant", 1, 1)],
    "soccer field": [("ball", 2, 3), ("traffic cone", 3, 4), ("bench", 1, 2)],
    "basketball court": [("ball", 2, 3), ("bench", 1, 1), ("water dispenser", 0, 1), ("trash bin", 1, 1)],
    "parking lot": [("car", 3, 5), ("traffic cone", 1, 2), ("road barrier", 1, 2)],
    "garden": [
        ("tree", 2, 3),
        ("pine tree", 2, 3),
        ("bench", 2, 2),
        ("chess table", 1, 1),
        ("potted plant", 1, 2),
        ("rubber duck", 0, 1),
    ],
}
