"""Location questions with exact ground truth, generated from a simulated world (``world.json``).

``questions.json`` is a list of
``{"id", "category": "basic"|"local"|"global", "question", "answer": [x, y], "template", "refs"}``
(``refs``: the object ids / room names the answer rests on). Templates:

basic
  ``attribute``       an object whose (kind, colour) pair is unique: "Where can I find the red chair?"
  ``unique_kind``     an object whose kind is unique: "Where is the sofa?"
local
  ``room_by_objects`` a room holding three kinds no other place holds together: "Which room has a
                      red chair, a blue bin and a sofa?" -> the area centroid of the room polygon
  ``where_am_i``      the same, each kind once in the room: "I see A, B and C. Where am I?" -> the
                      centroid of the three objects (where a person seeing them stands, roughly)
global
  ``nearest_from_point``   "I am at [x, y]. Where is the nearest bin?"; [x, y] is a room centroid
                           that lies inside its room (a walkable spot)
  ``on_route``             "Where is the bin on the route from A to B?": the object of that kind
                           with the least detour ``|AX| + |XB| - |AB|`` between the room centroids
  ``near_landmark``        "Where is the bin near L?"; L a room, a sign or a unique object
  ``direction_of_landmark`` "Where is the nearest bin west of L?": nearest among those west of L

Distances are Euclidean: world.json has no doors, so path distances cannot be computed. To keep
the ground truth valid for a reader who measures along paths, or who reads "west" as a 90-degree
cone rather than a half-plane, an instance is kept only when its answer wins by a clear margin
(see the ``*_MARGIN*`` constants) and, for directions, both readings agree. Templates without a
valid instance in a world are skipped, never approximated.
"""

from __future__ import annotations

import itertools
import math
import random
import re
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..categories import CATEGORIES
from ..compass import CARDINALS
from ..errors import RecordingError
from .files import WORLD_FILE, WorldFileError, load_world, write_questions_file
from .vocabulary import article, display_kind

#: the nearest object must be this much farther away from the second one, in metres and as a ratio
NEAREST_MARGIN_M = 2.0
NEAREST_MARGIN_RATIO = 1.25
#: the route's object must add at most max(ROUTE_MAX_DETOUR_M, fraction * |AB|) to the walk...
ROUTE_MAX_DETOUR_M = 3.0
ROUTE_MAX_DETOUR_FRACTION = 0.3
#: ...and the next one at least max(ROUTE_MARGIN_M, fraction * |AB|) more than that
ROUTE_MARGIN_M = 3.0
ROUTE_MARGIN_FRACTION = 0.25
ROUTE_MIN_LENGTH_M = 4.0
#: an object "west of L" must be at least this far west of it
DIRECTION_MIN_M = 1.0
#: combinations of three kinds tried per room (the pool is sampled, not exhausted)
MAX_COMBOS_PER_ROOM = 60

_PHRASES: dict[str, tuple[str, ...]] = {
    "attribute": (
        "Where can I find the {noun}?",
        "Where is the {noun}?",
        "I'm looking for {a_noun}. Where is it?",
        "Where did I see {a_noun}?",
    ),
    "unique_kind": (
        "Where is the {noun}?",
        "Where can I find {a_noun}?",
        "Is there {a_noun} somewhere? Where?",
    ),
    "room_by_objects": (
        "Which room has {objects}?",
        "Where is the room that has {objects}?",
        "Take me to the room with {objects}.",
    ),
    "where_am_i": (
        "I see {objects}. Where am I?",
        "I'm standing where I can see {objects}. Where am I?",
        "Around me I can see {objects}. Where am I?",
    ),
    "nearest_from_point": (
        "I am at [{x:.1f}, {y:.1f}]. Where is the nearest {kind}?",
        "I'm standing at [{x:.1f}, {y:.1f}]. Where can I find the closest {kind}?",
        "From [{x:.1f}, {y:.1f}], which {kind} is nearest?",
    ),
    "on_route": (
        "Where is the {kind} on the route from {a} to {b}?",
        "I'm going from {a} to {b}. Where can I find {a_kind} on my way?",
        "Where can I find {a_kind} on my way from {a} to {b}?",
    ),
    "near_landmark": (
        "Where is the {kind} near {landmark}?",
        "Where can I find {a_kind} close to {landmark}?",
        "Which {kind} is closest to {landmark}?",
    ),
    "direction_of_landmark": (
        "Where is the nearest {kind} {direction} of {landmark}?",
        "Which {kind} is closest to {landmark} on its {direction} side?",
        "I need {a_kind} {direction} of {landmark}. Where is the nearest one?",
    ),
}
TEMPLATES: dict[str, tuple[str, ...]] = {
    "basic": ("attribute", "unique_kind"),
    "local": ("room_by_objects", "where_am_i"),
    "global": ("nearest_from_point", "on_route", "near_landmark", "direction_of_landmark"),
}


# ---------------------------------------------------------------------------------------------
# the world, validated


@dataclass(frozen=True)
class _Object:
    id: str
    kind: str
    colour: str | None
    x: float
    y: float
    room: str | None

    @property
    def noun(self) -> str:
        return f"{self.colour} {self.kind}" if self.colour else self.kind


@dataclass(frozen=True)
class _Room:
    name: str
    polygon: tuple[tuple[float, float], ...]
    centroid: tuple[float, float]


def room_ref(name: str) -> str:
    """``"the Library"``, but ``"Room 101"`` and ``"Corridor 2"``."""
    if name[:1].isdigit() or re.search(r"[0-9]$", name):
        return name
    return f"the {name}"


def _listing(parts: list[str]) -> str:
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def polygon_centroid(polygon: tuple[tuple[float, float], ...]) -> tuple[float, float]:
    """Area centroid (shoelace); the vertex mean for a degenerate polygon."""
    a = cx = cy = 0.0
    n = len(polygon)
    for i in range(n):
        x0, y0 = polygon[i]
        x1, y1 = polygon[(i + 1) % n]
        cross = x0 * y1 - x1 * y0
        a += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    if abs(a) < 1e-9:
        return (sum(p[0] for p in polygon) / n, sum(p[1] for p in polygon) / n)
    return (cx / (3.0 * a), cy / (3.0 * a))


def point_in_polygon(x: float, y: float, polygon: tuple[tuple[float, float], ...]) -> bool:
    inside = False
    n = len(polygon)
    for i in range(n):
        x0, y0 = polygon[i]
        x1, y1 = polygon[(i + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def _load(world: dict[str, Any], where: str) -> tuple[list[_Room], list[_Object], list[dict[str, Any]]]:
    if not isinstance(world, dict):
        raise RecordingError(f"{where}: a world must be a JSON object with rooms and objects")
    try:
        rooms = []
        for r in world.get("rooms", []):
            poly = tuple((float(p[0]), float(p[1])) for p in r["polygon"])
            if len(poly) < 3:
                raise ValueError(f"room {r['name']!r} has a polygon of {len(poly)} points")
            rooms.append(_Room(str(r["name"]), poly, polygon_centroid(poly)))
        objects = [
            _Object(
                str(o["id"]),
                display_kind(str(o["kind"])),
                (str(o["color"]).strip() or None) if o.get("color") else None,
                float(o["x"]),
                float(o["y"]),
                str(o["room"]) if o.get("room") else None,
            )
            for o in world.get("objects", [])
        ]
        signs = [
            {"text": str(s["text"]), "x": float(s["x"]), "y": float(s["y"])} for s in world.get("signs", [])
        ]
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise RecordingError(
            f"{where}: malformed world ({type(exc).__name__}: {exc}); expected rooms with name and "
            "polygon, objects with id, kind, x, y (color, room optional), signs with text, x, y"
        ) from exc
    if len({o.id for o in objects}) != len(objects):
        raise RecordingError(f"{where}: object ids are not unique")
    return sorted(rooms, key=lambda r: r.name), sorted(objects, key=lambda o: o.id), signs


# ---------------------------------------------------------------------------------------------
# instance builders: each returns candidate questions of one template


@dataclass
class _Instance:
    template: str
    question: str
    answer: tuple[float, float]
    refs: list[str]
    key: str  # instances sharing a key are alternatives: one is taken before any repeats


def _phrase(rng: random.Random, template: str, **values: Any) -> str:
    return rng.choice(_PHRASES[template]).format(**values)


def _basic(objects: list[_Object], rng: random.Random) -> dict[str, list[_Instance]]:
    pairs = Counter((o.kind, o.colour) for o in objects)
    kinds = Counter(o.kind for o in objects)
    out: dict[str, list[_Instance]] = {"attribute": [], "unique_kind": []}
    for o in objects:
        if o.colour and pairs[(o.kind, o.colour)] == 1 and kinds[o.kind] > 1:
            q = _phrase(rng, "attribute", noun=o.noun, a_noun=article(o.noun))
            out["attribute"].append(_Instance("attribute", q, (o.x, o.y), [o.id], o.id))
        if kinds[o.kind] == 1:
            q = _phrase(rng, "unique_kind", noun=o.kind, a_noun=article(o.kind))
            out["unique_kind"].append(_Instance("unique_kind", q, (o.x, o.y), [o.id], o.id))
    return out


def _local(rooms: list[_Room], objects: list[_Object], rng: random.Random) -> dict[str, list[_Instance]]:
    by_place: dict[str | None, list[_Object]] = defaultdict(list)
    for o in objects:
        by_place[o.room].append(o)
    kinds_of = {place: {o.kind for o in objs} for place, objs in by_place.items()}
    out: dict[str, list[_Instance]] = {"room_by_objects": [], "where_am_i": []}
    for room in rooms:
        objs = by_place.get(room.name, [])
        counts = Counter(o.kind for o in objs)
        combos = list(itertools.combinations(sorted(counts), 3))
        rng.shuffle(combos)
        for combo in combos[:MAX_COMBOS_PER_ROOM]:
            # no other place (another room, or outdoors) holds all three kinds
            if any(p != room.name and set(combo) <= ks for p, ks in kinds_of.items()):
                continue
            chosen = [rng.choice([o for o in objs if o.kind == k]) for k in combo]
            rng.shuffle(chosen)
            listing = _listing([article(o.noun) for o in chosen])
            refs = [room.name] + [o.id for o in chosen]
            q = _phrase(rng, "room_by_objects", objects=listing)
            out["room_by_objects"].append(_Instance("room_by_objects", q, room.centroid, refs, room.name))
            if all(counts[k] == 1 for k in combo):
                centre = (sum(o.x for o in chosen) / 3.0, sum(o.y for o in chosen) / 3.0)
                q = _phrase(rng, "where_am_i", objects=listing)
                out["where_am_i"].append(_Instance("where_am_i", q, centre, refs, room.name))
    return out


def _clear_nearest(origin: tuple[float, float], objs: list[_Object]) -> _Object | None:
    """The object nearest ``origin`` if it wins by the margins, else None."""
    if not objs:
        return None
    ranked = sorted(objs, key=lambda o: (math.dist(origin, (o.x, o.y)), o.id))
    if len(ranked) == 1:
        return ranked[0]
    d1 = math.dist(origin, (ranked[0].x, ranked[0].y))
    d2 = math.dist(origin, (ranked[1].x, ranked[1].y))
    if d2 >= max(d1 * NEAREST_MARGIN_RATIO, d1 + NEAREST_MARGIN_M):
        return ranked[0]
    return None


def _landmarks(rooms: list[_Room], objects: list[_Object], signs: list[dict[str, Any]]) -> list[tuple]:
    """(phrase, (x, y), kind or None, ref) for every room, sign and uniquely described object."""
    marks: list[tuple[str, tuple[float, float], str | None, str]] = [
        (room_ref(r.name), r.centroid, None, r.name) for r in rooms
    ]
    marks += [
        (f"the sign that reads '{s['text']}'", (s["x"], s["y"]), None, f"sign:{s['text']}") for s in signs
    ]
    kinds = Counter(o.kind for o in objects)
    pairs = Counter((o.kind, o.colour) for o in objects)
    for o in objects:
        if kinds[o.kind] == 1:
            marks.append((f"the {o.kind}", (o.x, o.y), o.kind, o.id))
        elif o.colour and pairs[(o.kind, o.colour)] == 1:
            marks.append((f"the {o.noun}", (o.x, o.y), o.kind, o.id))
    return marks


def _global(
    rooms: list[_Room], objects: list[_Object], signs: list[dict[str, Any]], rng: random.Random
) -> dict[str, list[_Instance]]:
    of_kind: dict[str, list[_Object]] = defaultdict(list)
    for o in objects:
        of_kind[o.kind].append(o)
    multi = sorted(k for k, objs in of_kind.items() if len(objs) >= 2)
    out: dict[str, list[_Instance]] = {t: [] for t in TEMPLATES["global"]}

    for room, kind in itertools.product(rooms, multi):
        x, y = round(room.centroid[0], 1), round(room.centroid[1], 1)
        if not point_in_polygon(x, y, room.polygon):
            continue
        best = _clear_nearest((x, y), of_kind[kind])
        if best is not None:
            q = _phrase(rng, "nearest_from_point", x=x, y=y, kind=kind)
            out["nearest_from_point"].append(
                _Instance("nearest_from_point", q, (best.x, best.y), [best.id, room.name], best.id)
            )

    for ra, rb in itertools.combinations(rooms, 2):
        length = math.dist(ra.centroid, rb.centroid)
        if length < ROUTE_MIN_LENGTH_M:
            continue
        if rng.random() < 0.5:
            ra, rb = rb, ra
        for kind in multi:
            detours = sorted(
                (math.dist(ra.centroid, (o.x, o.y)) + math.dist((o.x, o.y), rb.centroid) - length, o.id, o)
                for o in of_kind[kind]
            )
            (d1, _, best), (d2, _, _) = detours[0], detours[1]
            if d1 > max(ROUTE_MAX_DETOUR_M, ROUTE_MAX_DETOUR_FRACTION * length):
                continue
            if d2 - d1 < max(ROUTE_MARGIN_M, ROUTE_MARGIN_FRACTION * length):
                continue
            q = _phrase(
                rng, "on_route", kind=kind, a_kind=article(kind), a=room_ref(ra.name), b=room_ref(rb.name)
            )
            out["on_route"].append(
                _Instance("on_route", q, (best.x, best.y), [best.id, ra.name, rb.name], best.id)
            )

    for (phrase, (lx, ly), lkind, ref), kind in itertools.product(_landmarks(rooms, objects, signs), multi):
        if kind == lkind:
            continue
        best = _clear_nearest((lx, ly), of_kind[kind])
        if best is not None:
            q = _phrase(rng, "near_landmark", kind=kind, a_kind=article(kind), landmark=phrase)
            out["near_landmark"].append(
                _Instance("near_landmark", q, (best.x, best.y), [best.id, ref], best.id)
            )
        for direction, (ux, uy) in CARDINALS.items():
            best = _directional((lx, ly), (ux, uy), of_kind[kind])
            if best is not None:
                q = _phrase(
                    rng,
                    "direction_of_landmark",
                    kind=kind,
                    a_kind=article(kind),
                    direction=direction,
                    landmark=phrase,
                )
                out["direction_of_landmark"].append(
                    _Instance("direction_of_landmark", q, (best.x, best.y), [best.id, ref], best.id)
                )
    return out


def _directional(
    origin: tuple[float, float], unit: tuple[float, float], objs: list[_Object]
) -> _Object | None:
    """Nearest object on the ``unit`` side of ``origin``, if a half-plane and a 90-degree cone agree."""

    def along(o: _Object) -> float:
        return (o.x - origin[0]) * unit[0] + (o.y - origin[1]) * unit[1]

    def across(o: _Object) -> float:
        return abs((o.x - origin[0]) * unit[1] - (o.y - origin[1]) * unit[0])

    side = [o for o in objs if along(o) > 0]
    best = _clear_nearest(origin, side)
    if best is None or along(best) < DIRECTION_MIN_M or across(best) > along(best):
        return None
    return best


# ---------------------------------------------------------------------------------------------
# selection and output


def _select(pools: dict[str, list[_Instance]], n: int, rng: random.Random) -> list[_Instance]:
    """Up to ``n`` instances, round-robin over templates; new answers before repeated ones."""
    pools = {t: list(p) for t, p in pools.items() if p}
    for pool in pools.values():
        rng.shuffle(pool)
    order = sorted(pools)
    rng.shuffle(order)
    chosen: list[_Instance] = []
    used_keys: set[str] = set()
    used_questions: set[str] = set()
    allow_repeats = False
    while len(chosen) < n and any(pools.values()):
        progress = False
        for t in order:
            if len(chosen) >= n:
                break
            pool = pools[t]
            i = next((i for i, inst in enumerate(pool) if allow_repeats or inst.key not in used_keys), None)
            if i is None:
                continue
            inst = pool.pop(i)
            if inst.question in used_questions:
                continue
            chosen.append(inst)
            used_keys.add(inst.key)
            used_questions.add(inst.question)
            progress = True
        if not progress:
            allow_repeats = True
    return chosen


def generate_questions(
    world: dict[str, Any], n_per_category: int = 15, seed: int = 0
) -> list[dict[str, Any]]:
    """Questions with ground-truth answers for a world (the parsed ``world.json``).

    Each category gets ``n_per_category`` questions when the world has that many valid instances
    (fewer otherwise), spread over its templates. The same world and seed give the same list.
    """
    if n_per_category < 0:
        raise ValueError(f"n_per_category must be >= 0, got {n_per_category}")
    rooms, objects, signs = _load(world, "world")
    rng = random.Random(seed)
    builders = {
        "basic": lambda: _basic(objects, rng),
        "local": lambda: _local(rooms, objects, rng),
        "global": lambda: _global(rooms, objects, signs, rng),
    }
    questions: list[dict[str, Any]] = []
    for category in CATEGORIES:
        for i, inst in enumerate(_select(builders[category](), n_per_category, rng), 1):
            questions.append(
                {
                    "id": f"{category}-{i:03d}",
                    "category": category,
                    "question": inst.question,
                    "answer": [round(inst.answer[0], 3), round(inst.answer[1], 3)],
                    "template": inst.template,
                    "refs": inst.refs,
                }
            )
    return questions


def write_questions(world_dir: Path, n_per_category: int = 15, seed: int = 0) -> Path:
    """Read ``world_dir/world.json``, write ``world_dir/questions.json`` (atomically); return its path."""
    world_dir = Path(world_dir)
    path = world_dir / WORLD_FILE
    if not path.exists():
        raise WorldFileError(f"{path} does not exist; record a simulated tour into {world_dir} first")
    world = load_world(path)
    try:
        questions = generate_questions(world, n_per_category, seed)
    except RecordingError as exc:
        raise RecordingError(str(exc).replace("world:", f"{path}:", 1)) from exc
    if not questions:
        raise RecordingError(f"{path}: no valid question could be made from this world (too few objects?)")
    return write_questions_file(world_dir, questions)
