"""The campus days later: what changes (and what must not), histories, time base, partial tours,
and the change questions' ground truth re-derived from the recorded files."""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import re
from collections import Counter, defaultdict

import numpy as np
import pytest

from metamemory.sim import BASE_TIME, MOVABLE, SimError, generate_world, start_time, tour_trajectory
from metamemory.sim.catalog import CONTENTS
from metamemory.sim.change import MIN_MOVE_M, change_world
from metamemory.sim.files import iter_visibility, load_world, write_world
from metamemory.sim.record import odometry_line
from metamemory.sim.sensor import Sensor
from metamemory.sim.vocabulary import display_kind
from metamemory.sim.world import Placer

SEED = 1


@pytest.fixture(scope="module")
def medium2():
    return generate_world("medium", SEED, day=2)


def _where(objects) -> dict[str, tuple]:
    return {o.id: (o.kind, o.color, round(o.x, 3), round(o.y, 3), o.room) for o in objects}


def test_day_one_is_todays_world_and_later_days_leave_it_alone():
    today = json.dumps(generate_world("small", 3).to_json())
    assert json.dumps(generate_world("small", 3, day=1).to_json()) == today
    assert not {"day", "tour", "removed_objects"} & set(json.loads(today))
    assert all("history" not in o for o in json.loads(today)["objects"])
    day1 = generate_world("small", 3)
    day3 = change_world(day1, 3)
    assert json.dumps(day1.to_json()) == today  # not mutated
    assert json.dumps(day3.days()[0].to_json()) == today
    # a day is the same asked for alone or on the way to a later one
    assert json.dumps(day3.previous.to_json()) == json.dumps(generate_world("small", 3, day=2).to_json())
    assert json.dumps(day3.to_json()) == json.dumps(generate_world("small", 3, day=3).to_json())


def test_day_two_changes_the_share_of_movable_things_and_nothing_else(medium2):
    before, after = _where(medium2.previous.objects), _where(medium2.objects)
    movable = [i for i, v in before.items() if v[0] in MOVABLE]
    moved = [i for i in before if i in after and after[i] != before[i]]
    removed = [i for i in before if i not in after]
    added = [i for i in after if i not in before]
    assert all(before[i][0] in MOVABLE for i in moved + removed)
    assert all(after[i][0] in MOVABLE for i in added)
    assert all(after[i] == before[i] for i in before if before[i][0] not in MOVABLE)
    assert len(moved) + len(removed) == pytest.approx(0.3 * len(movable), abs=2)
    assert 0 < len(removed) < len(moved) and 0 < len(added) < len(moved)
    assert medium2.changes == {
        **dict.fromkeys(moved, "moved"),
        **dict.fromkeys(removed, "removed"),
        **dict.fromkeys(added, "added"),
    }
    assert not set(added) & set(before), "an added thing never takes an old id"
    none = generate_world("medium", SEED, day=2, change_share=0.0)
    assert _where(none.objects) == before
    more = generate_world("medium", SEED, day=2, change_share=0.6)
    assert sum(v == "moved" or v == "removed" for v in more.changes.values()) > len(moved) + len(removed)
    with pytest.raises(SimError, match="between 0 and 1"):
        generate_world("small", 1, day=2, change_share=1.5)


def test_moved_things_land_on_free_spots_by_the_generators_rules(medium2):
    prev = medium2.previous
    moved = [o for o in medium2.objects if medium2.changes.get(o.id) == "moved"]
    was = {o.id: o for o in prev.objects}
    placer = Placer(medium2, np.random.default_rng(0))
    rooms = {r.name: r for r in medium2.rooms}
    for o in moved:
        placer.placed = [p for p in medium2.objects if p.id != o.id]
        assert placer.free(o.x, o.y, o.radius, rooms[o.room]), o
        assert math.hypot(o.x - was[o.id].x, o.y - was[o.id].y) >= MIN_MOVE_M
        assert o.kind in {k for k, _, _ in CONTENTS[rooms[o.room].type]}, (o.kind, o.room)
    assert sum(o.room != was[o.id].room for o in moved) > len(moved) / 2, "most moves go to another room"


def test_histories_say_where_each_thing_was_on_each_day():
    day3 = generate_world("small", 4, day=3)
    data = day3.to_json()
    days = day3.days()
    assert [w.day for w in days] == [1, 2, 3] and data["day"] == 3
    everything = data["objects"] + data["removed_objects"]
    assert len({o["id"] for o in everything}) == len(everything)
    for o in everything:
        assert [h["day"] for h in o["history"]] == [1, 2, 3]
        for h, w in zip(o["history"], days, strict=True):
            there = {p.id: p for p in w.objects}.get(o["id"])
            assert h["present"] == (there is not None)
            if there is not None:
                assert (h["x"], h["y"], h["room"]) == (round(there.x, 3), round(there.y, 3), there.room)
            else:
                assert h["x"] is h["y"] is h["room"] is None
    for o in data["objects"]:
        assert (o["x"], o["y"], o["room"]) == tuple(o["history"][-1][k] for k in ("x", "y", "room"))
    assert all(not o["history"][-1]["present"] for o in data["removed_objects"])
    # day 3 counts what it removed itself: things still there on day 2
    assert data["change"]["removed"] == sum(o["history"][1]["present"] for o in data["removed_objects"]) > 0
    assert {o["change"] for o in data["removed_objects"]} == {"removed"}


def test_later_days_start_a_day_later_and_walk_part_of_the_tour():
    day1, day2 = generate_world("small", 3), generate_world("small", 3, day=2)
    assert start_time(day1) == BASE_TIME + 3 and start_time(day2) == BASE_TIME + 3 + 86400
    assert day1.tour_part is None
    full, part = tour_trajectory(day1), tour_trajectory(day2)
    a, b = day2.tour_part
    assert 0.6 - 1e-9 <= b - a <= 1.0 and a >= 0.0 and b <= 1.0
    assert part.duration == pytest.approx((b - a) * full.duration, abs=1.0)
    i0 = int(np.flatnonzero(full.t >= a * full.duration - 1e-9)[0])  # a contiguous run of the full tour
    assert np.array_equal(part.x, full.x[i0 : i0 + len(part)]) and np.array_equal(
        part.y, full.y[i0 : i0 + len(part)]
    )
    assert part.t[0] == 0.0 and np.allclose(np.diff(part.t), 0.5)
    half = generate_world("small", 3, day=2, partial=0.5)
    assert tour_trajectory(half).duration == pytest.approx(0.5 * full.duration, abs=1.0)
    assert _where(half.objects) == _where(day2.objects), "the tour does not change the world"
    assert json.loads(json.dumps(half.to_json()))["tour"]["share"] == 0.5
    one = generate_world("small", 3, partial=0.5)  # day 1 can walk part of it too
    assert one.day == 1 and tour_trajectory(one).duration == pytest.approx(0.5 * full.duration, abs=1.0)
    with pytest.raises(SimError, match="partial"):
        generate_world("small", 3, day=2, partial=0.0)


# --- the questions, checked against the files of both days -----------------------------------


def _write_day(root, world):
    """A day's folder as record_tour writes it, without the frames: the sensor's visibility."""
    traj, sensor, t0 = tour_trajectory(world), Sensor(world), start_time(world)
    poses = [(t0 + float(traj.t[i]), traj.x[i], traj.y[i], traj.yaw[i]) for i in range(len(traj))]
    root.mkdir(parents=True)
    (root / "odometry.txt").write_text("".join(odometry_line(*p) + "\n" for p in poses))
    (root / "visibility.jsonl").write_text("".join(json.dumps(sensor.frame(*p)) + "\n" for p in poses))
    write_world(root / "world.json", world.to_json())
    return root


@pytest.fixture(scope="module")
def two_days(tmp_path_factory, medium2):
    from metamemory.sim.change_questions import write_day_questions

    root = tmp_path_factory.mktemp("change")
    d1 = _write_day(root / "day1", medium2.previous)
    d2 = _write_day(root / "day2", medium2)
    write_day_questions(d2, medium2, 2.0, None, 15, seed=SEED)
    questions = json.loads((d2 / "questions.json").read_text())
    frames = {1: [f for _, f in iter_visibility(d1)], 2: [f for _, f in iter_visibility(d2)]}
    return load_world(d2), frames, questions


def _of(questions, category):
    out = [q for q in questions if q["category"] == category]
    assert len(out) >= 6, f"too few {category} questions"
    return out


def _ids_named(world, noun) -> set[str]:
    return {
        o["id"]
        for o in world["objects"] + world["removed_objects"]
        if noun in (display_kind(o["kind"]), f"{o['color']} {display_kind(o['kind'])}")
    }


def test_the_question_file_has_each_new_kind(two_days):
    _, _, questions = two_days
    kinds = Counter((q["category"], q.get("kind")) for q in questions)
    assert kinds[("when", "time")] == 15
    for category, kind in [("now", "position"), ("before", "position"), ("how_long", "duration")]:
        assert 10 <= kinds[(category, kind)] <= 15, category
    assert kinds[("did_you", "binary")] == 14  # 15 cannot be balanced
    assert {"basic", "local", "global"} <= {q["category"] for q in questions}
    assert len({q["id"] for q in questions}) == len(questions)
    for q in questions:
        assert len(q["answer"]) == 2 and all(isinstance(v, float | int) for v in q["answer"])


def test_now_and_before_answers_are_the_positions_of_that_day(two_days):
    world, frames, questions = two_days
    hist = {o["id"]: o["history"] for o in world["objects"] + world["removed_objects"]}
    seen = {d: {v["id"] for f in fs for v in f["visible"]} for d, fs in frames.items()}
    for q in _of(questions, "now"):
        (oid,) = q["refs"]
        h = hist[oid]
        assert h[1]["present"] and q["answer"] == [h[1]["x"], h[1]["y"]]
        last = max(d for d in (1, 2) if oid in seen[d])  # where the tours last saw it is where it is
        assert (h[last - 1]["x"], h[last - 1]["y"]) == (h[1]["x"], h[1]["y"])
        if q["movable"]:
            want = "added" if not h[0]["present"] else "moved" if h[0]["x"] != h[1]["x"] else "unchanged"
            assert q["change"] == want
    befores = _of(questions, "before")
    for q in befores:
        (oid,) = q["refs"]
        h = hist[oid][q["day"] - 1]
        assert "yesterday" in q["question"] and q["day"] == 1 and oid in seen[1]
        assert q["answer"] == [h["x"], h["y"]]
        if q["movable"]:
            now = hist[oid][1]
            want = "removed" if not now["present"] else "moved" if now["x"] != h["x"] else "unchanged"
            assert q["change"] == want
    changes = Counter(q.get("change") for q in _of(questions, "now") + befores)
    assert changes["moved"] >= 3 and changes["unchanged"] + changes[None] >= 3


def test_when_answers_are_the_last_frame_that_showed_one(two_days):
    world, frames, questions = two_days
    timeline = frames[1] + frames[2]
    for q in _of(questions, "when"):
        noun = re.search(r"saw (?:the|an?) (.+)\?$|see (?:the|an?) (.+)\?$", q["question"])
        ids = _ids_named(world, noun.group(1) or noun.group(2))
        assert ids, q["question"]
        showing = [f["timestamp"] for f in timeline if ids & {v["id"] for v in f["visible"]}]
        assert showing and q["answer_time"] == max(showing)
        assert q["day"] == (2 if q["answer_time"] >= BASE_TIME + SEED + 86400 else 1)
        assert set(q["refs"]) <= ids


def test_how_long_answers_are_the_minutes_in_that_room_on_the_last_day_there(two_days):
    _, frames, questions = two_days
    for q in _of(questions, "how_long"):
        (room,) = q["refs"]
        days = [d for d in (1, 2) if any(f["place"] == room for f in frames[d])]
        assert q["day"] == max(days)
        assert ("today" in q["question"]) == (q["day"] == 2)
        minutes = sum(f["place"] == room for f in frames[q["day"]]) * 0.5 / 60.0
        assert q["answer_minutes"] == pytest.approx(minutes, abs=1e-3)


def test_did_you_answers_follow_todays_visibility_and_are_balanced(two_days):
    world, frames, questions = two_days
    asked = _of(questions, "did_you")
    assert Counter(q["answer_bool"] for q in asked) == {True: len(asked) // 2, False: len(asked) // 2}
    for q in asked:
        m = re.search(
            r"(?:pass|see|seen) (?:the|an?) (.+?)(?: on the way to .+)?(?: today)?\?$", q["question"]
        )
        ids = _ids_named(world, m.group(1))
        assert ids, q["question"]
        window = frames[2]
        if q["template"] == "on_the_way":
            room = q["refs"][-1]
            window = window[: next(i for i, f in enumerate(window) if f["place"] == room)]
            assert window, "a room entered at the start has no way to it"
        assert q["answer_bool"] == any(ids & {v["id"] for v in f["visible"]} for f in window), q


def test_gone_questions_ask_for_things_the_last_tour_looked_for_and_did_not_find(two_days, medium2):
    """Re-derived from the files: seen on day 1, not on day 2, no longer at its day-1 place, and
    day 2's camera had that place clearly in view (the sensor, with the thing put back there)."""
    from dataclasses import replace

    from metamemory.sim.change_questions import CLEAR_DISTANCE_M, CLEAR_FRAMES

    world, frames, questions = two_days
    gone = [q for q in questions if q["category"] == "gone"]
    assert len(gone) >= 3
    hist = {o["id"]: o["history"] for o in world["objects"] + world["removed_objects"]}
    seen = {d: {v["id"] for f in fs for v in f["visible"]} for d, fs in frames.items()}
    traj = tour_trajectory(medium2)
    old = {o.id: o for o in medium2.previous.objects}
    for q in gone:
        (oid,) = q["refs"]
        day1, day2 = hist[oid]
        assert oid in seen[1] and oid not in seen[2] and q["day"] == 1 and q["kind"] == "position"
        assert q["answer"] == [day1["x"], day1["y"]] and (day2["x"], day2["y"]) != (day1["x"], day1["y"])
        assert q["change"] == ("removed" if not day2["present"] else "moved")
        assert re.fullmatch(r"Where (?:is|can I find) the .+ (?:now|at the moment)\?", q["question"])
        ghost = Sensor(replace(medium2, objects=[old[oid]]))
        near = [v.distance for i in range(len(traj)) for v in ghost.visible(traj.x[i], traj.y[i], traj.yaw[i])]
        assert len(near) >= CLEAR_FRAMES and min(near) <= CLEAR_DISTANCE_M


def test_location_questions_of_a_later_day_rest_on_what_was_seen_where_it_is(two_days):
    world, frames, questions = two_days
    where = {o["id"]: (o["x"], o["y"]) for o in world["objects"]}
    for q in questions:
        if q["category"] == "basic":
            assert q["answer"] == list(where[q["refs"][0]])


# --- recording and the CLI --------------------------------------------------------------------

needs_miniworld = pytest.mark.skipif(
    importlib.util.find_spec("miniworld") is None, reason="MiniWorld is not installed"
)


@needs_miniworld
def test_cli_records_a_later_day(tmp_path, capsys):
    from metamemory.eval.datasets import load_dataset
    from metamemory.sim.cli import add_parser, run

    parser = argparse.ArgumentParser(prog="metamemory")
    add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "day2"
    argv = ["sim", "world", "--size", "small", "--seed", "3", "--day", "2", "--partial", "0.7"]
    argv += ["--out", str(out), "--frames", "4", "--width", "64", "--height", "48", "--no-progress"]
    args = parser.parse_args(argv)
    assert (args.day, args.partial, args.change_share) == (2, 0.7, 0.3)
    assert run(args) == 0
    assert re.search(
        r"day 2: \d+ moved, \d+ removed, \d+ added since day 1; the tour walks 70%", capsys.readouterr().out
    )
    stamps = [float(line.split()[0]) for line in (out / "odometry.txt").read_text().splitlines()]
    assert len(stamps) == 4 and stamps[0] == BASE_TIME + 3 + 86400
    data = load_world(out)
    places = {f["place"] for _, f in iter_visibility(out)} - {None}
    assert (
        data["day"] == 2 and data["tour"]["share"] == 0.7 and data["tour"]["rooms_visited"] == sorted(places)
    )
    cats = {q["category"] for q in json.loads((out / "questions.json").read_text())}
    assert {"now", "before", "when"} <= cats
    assert len(load_dataset(out).cases) > 0  # today's reader still reads the file
    for bad in (["--day", "0"], ["--change-share", "2"], ["--partial", "-1"]):
        with pytest.raises(SystemExit):
            parser.parse_args(["sim", "world", "--out", str(tmp_path / "x"), *bad])


def test_every_movable_kind_has_rooms_to_go_to_and_fixtures_stay():
    """A move goes to a room whose type holds the kind: each movable kind has one; fixtures never move."""
    homes = defaultdict(set)
    for room_type, wishes in CONTENTS.items():
        for kind, _, _ in wishes:
            homes[kind].add(room_type)
    assert all(homes[k] for k in MOVABLE)
    assert not MOVABLE & {"tree", "vending machine", "fire hydrant", "bus stop", "locker", "atm"}
