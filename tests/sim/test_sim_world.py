"""Seeded campus generation: determinism, world.json schema, coordinates, contents."""

from __future__ import annotations

import json
import re
from collections import Counter, defaultdict

import pytest

from metamemory.sim import SimError, generate_world, load_world
from metamemory.sim.geometry import point_segment_distance


@pytest.fixture(scope="module")
def medium():
    return generate_world("medium", 11)


def test_same_seed_same_world_other_seed_other_world():
    a = generate_world("small", 3).to_json()
    b = generate_world("small", 3).to_json()
    c = generate_world("small", 4).to_json()
    assert json.dumps(a) == json.dumps(b)
    assert a["objects"] != c["objects"]


def test_unknown_size_is_a_clear_error():
    with pytest.raises(SimError, match="unknown world size 'huge'"):
        generate_world("huge", 0)
    with pytest.raises(SimError, match="seed must be between"):
        generate_world("small", -1)


def test_world_json_schema_round_trips(tmp_path):
    world = generate_world("small", 5)
    data = load_world(world.save(tmp_path / "world.json"))
    assert data["seed"] == 5 and data["size"] == "small"
    for r in data["rooms"]:
        assert set(r) >= {"name", "type", "polygon"} and len(r["polygon"]) == 4
    for o in data["objects"]:
        assert set(o) >= {"id", "kind", "color", "x", "y", "room", "size"}
        assert isinstance(o["size"], float) and o["size"] > 0
    for s in data["signs"]:
        assert set(s) >= {"text", "x", "y", "room"}


def test_load_world_rejects_bad_files(tmp_path):
    with pytest.raises(SimError, match="no such file"):
        load_world(tmp_path / "missing.json")
    bad = tmp_path / "w.json"
    bad.write_text('{"version": 99}')
    with pytest.raises(SimError, match="version 99"):
        load_world(bad)
    bad.write_text("{not json")
    with pytest.raises(SimError, match="not a readable"):
        load_world(bad)


def _inside(poly, x, y):
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]
    return min(xs) < x < max(xs) and min(ys) < y < max(ys)


def test_objects_lie_inside_their_room_and_clear_of_walls(medium):
    data = medium.to_json()
    rooms = {r["name"]: r for r in data["rooms"]}
    assert len(rooms) == len(data["rooms"]), "room names are unique"
    for o in medium.objects:
        assert _inside(rooms[o.room]["polygon"], o.x, o.y), o
    d = point_segment_distance([[o.x, o.y] for o in medium.objects], medium.walls)
    assert (d > 0.1).all()
    ids = [o["id"] for o in data["objects"]]
    assert len(set(ids)) == len(ids)


def test_medium_is_a_campus(medium):
    x0, y0, x1, y1 = medium.extent
    assert max(x1 - x0, y1 - y0) >= 150.0
    names = {r.name for r in medium.rooms}
    assert {"Department of EE", "Library"} <= names
    assert any(re.fullmatch(r"Room \d{3}", n) for n in names)
    assert any(r.outdoor for r in medium.rooms) and any(not r.outdoor for r in medium.rooms)
    kinds = Counter(o.kind for o in medium.objects)
    assert len(kinds) >= 15
    # same-kind distractors: most kinds occur in more than one room
    rooms_of = defaultdict(set)
    for o in medium.objects:
        rooms_of[o.kind].add(o.room)
    assert sum(len(v) > 1 for v in rooms_of.values()) >= 10
    # signs name rooms, in letters MiniWorld can draw, and stand in the room they are read from
    for s in medium.signs:
        assert re.fullmatch(r"[A-Za-z0-9 ]+", s.text)
        assert s.room in names and s.labels in names
    labelled = {s.labels for s in medium.signs}
    assert "Department of EE" in labelled and "Library" in labelled


def test_rooms_hold_their_typical_objects(medium):
    by_room = defaultdict(set)
    for o in medium.objects:
        by_room[o.room].add(o.kind)
    kitchens = [r.name for r in medium.rooms if r.type == "kitchen"]
    parking = [r.name for r in medium.rooms if r.type == "parking lot"]
    for name in kitchens:
        assert {"refrigerator", "microwave"} <= by_room[name], name
    for name in parking:
        assert "car" in by_room[name]
    cars = [o for o in medium.objects if o.kind == "car"]
    assert all(o.text and re.fullmatch(r"[0-9][A-Z][0-9]{2}[A-Z]", o.text) for o in cars)
    assert sum(o.kind == "bus stop" for o in medium.objects) == 2
