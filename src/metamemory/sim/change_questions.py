"""Questions about a changing world, with exact answers from the ground truth of days 1..N.

A memory built from day 1 and day N must tell *now* from *before*, and answer *when* and *how
long*; the question file of day N therefore covers every day's tour. Each entry is a
:mod:`metamemory.sim.questions` entry (``id``, ``category``, ``question``, ``answer`` [x, y],
``template``, ``refs``) plus ``kind`` and the exact answer of that kind:

=============  ==========  =====================================================================
category       kind        answer
=============  ==========  =====================================================================
``now``        position    ``answer``: where the thing stands on day N ("Where is the X now?")
``before``     position    ``answer``: where it stood on ``day`` ("Where was the X yesterday?")
``when``       time        ``answer_time``: unix time of the last frame that showed one
``how_long``   duration    ``answer_minutes``: time spent in the room on the last day there
``did_you``    binary      ``answer_bool``: whether one was in view (before entering a room) today
``gone``       position    ``answer``: where it was last seen, which day N's tour looked at and
                           found empty ("Where is the X now?", worded as *now*)
=============  ==========  =====================================================================

Position questions carry ``movable`` and, for movable things, ``change`` ("moved", "removed",
"added", "unchanged": on day N against ``day``, or against day N-1 for *now*). For the other
kinds ``answer`` is the place the answer rests on (where the camera was at ``answer_time``, the
room's centre, the thing's place), so a reader that knows only positions still reads the file.
``day`` says which day an answer is about.

Only what the tours could have shown is asked: *now* about things whose last sighting is where
they stand now, *before* about things seen on that day, *gone* about things the last tour did not
see anywhere although it looked clearly (:data:`CLEAR_FRAMES` frames, one within
:data:`CLEAR_DISTANCE_M`; the sensor's own view and walls, ``Frame.looked``) at where an earlier
tour last saw them. The right answer to a *gone* question is not a place but the news that the
thing is no longer where it was seen (an answer's sighting "superseded"); a memory that ignores
change answers the old place as if nothing had happened. Yes/no questions are balanced, and a
"yes" needs a clear sighting (``CLEAR_FRAMES`` frames, one within ``CLEAR_DISTANCE_M``), a "no"
no sighting at all. The earlier days' tours are simulated as ``metamemory sim world --day K``
records them by default (same fps, every frame), so record those days that way.
"""

from __future__ import annotations

import random
from collections import defaultdict
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .catalog import MOVABLE
from .files import load_world, write_questions_file
from .questions import generate_questions, room_ref
from .vocabulary import article, display_kind
from .world import SimObject, World

CHANGE_CATEGORIES: dict[str, str] = {
    "now": "position",
    "before": "position",
    "when": "time",
    "how_long": "duration",
    "did_you": "binary",
    "gone": "position",
}
CLEAR_FRAMES = 3
CLEAR_DISTANCE_M = 8.0
MIN_STAY_S = 20.0
#: "on the way to R" needs this much of the day's tour before R is first entered
MIN_WAY_S = 30.0

_PHRASES: dict[str, tuple[str, ...]] = {
    "now": (
        "Where is the {noun} now?",
        "Where can I find the {noun} now?",
        "Where is the {noun} at the moment?",
    ),
    "before": ("Where was the {noun} {when}?", "Where did the {noun} stand {when}?"),
    "when": ("When did I last see {a_noun}?", "When was the last time I saw {a_noun}?"),
    "how_long": ("How long was I in {room} {when}?", "How many minutes did I spend in {room} {when}?"),
    "on_the_way": (
        "Did I pass {a_noun} on the way to {room} today?",
        "On my way to {room} today, did I see {a_noun}?",
    ),
    "seen_today": ("Did I see {a_noun} today?", "Have I seen {a_noun} today?"),
}


@dataclass(frozen=True)
class Frame:
    t: float
    x: float
    y: float
    place: str | None
    seen: dict[str, float]  # object id -> distance (m)
    #: things of earlier days no longer standing where they were last seen: id -> distance (m)
    #: of that empty place, when this frame would have shown them there
    looked: dict[str, float] = field(default_factory=dict)


@dataclass
class DayLog:
    """One day's ground truth: the objects standing that day and its tour's frames."""

    day: int
    objects: dict[str, SimObject]
    frames: list[Frame]
    dt: float  # seconds between frames

    def pos(self, oid: str) -> tuple[float, float] | None:
        o = self.objects.get(oid)
        return None if o is None else (round(o.x, 3), round(o.y, 3))


def day_logs(world: World, fps: float = 2.0, frames: int | None = None) -> list[DayLog]:
    """The tours of days 1..N of ``world`` (day N cut after ``frames``), seen by the sensor."""
    from .record import start_time, tour_trajectory
    from .sensor import Sensor

    logs: list[DayLog] = []
    for w in world.days():
        traj = tour_trajectory(w, fps)
        n = len(traj) if w is not world or frames is None else min(len(traj), frames)
        sensor, t0 = Sensor(w), start_time(w)
        ghosts = Sensor(replace(w, objects=_ghosts(logs, w)))  # the places things were left empty
        out = []
        for i in range(n):
            f = sensor.frame(t0 + float(traj.t[i]), traj.x[i], traj.y[i], traj.yaw[i])
            seen = {v["id"]: v["distance"] for v in f["visible"]}
            looked = {v.id: v.distance for v in ghosts.visible(traj.x[i], traj.y[i], traj.yaw[i])}
            out.append(Frame(f["timestamp"], float(traj.x[i]), float(traj.y[i]), f["place"], seen, looked))
        logs.append(DayLog(w.day, {o.id: o for o in w.objects}, out, 1.0 / fps))
    return logs


def _ghosts(earlier: list[DayLog], today: World) -> list[SimObject]:
    """Each thing of the ``earlier`` days not standing today where it last stood, put back there."""
    last: dict[str, SimObject] = {}
    for log in earlier:
        last.update(log.objects)
    now = {o.id: o for o in today.objects}
    return [
        o for oid, o in last.items()
        if oid not in now or (round(now[oid].x, 3), round(now[oid].y, 3)) != (round(o.x, 3), round(o.y, 3))
    ]


def _when(day: int, today: int) -> str:
    return "today" if day == today else "yesterday" if day == today - 1 else f"on day {day}"


class _Truth:
    """What the logs say: every object ever, its descriptions, and on which days it was seen."""

    def __init__(self, logs: list[DayLog]) -> None:
        self.logs = logs
        self.today = logs[-1]
        self.things: dict[str, SimObject] = {}
        for log in logs:
            self.things.update(log.objects)
        self.nouns: dict[str, set[str]] = defaultdict(set)
        for o in self.things.values():
            self.nouns[display_kind(o.kind)].add(o.id)
            self.nouns[f"{o.color} {display_kind(o.kind)}"].add(o.id)
        for noun in [n for n in self.nouns if " " in n]:  # "orange traffic cone" when all cones are
            kind = noun.split(" ", 1)[1]
            if kind in self.nouns and self.nouns[noun] == self.nouns[kind] and noun != kind:
                del self.nouns[noun]
        #: the words that name one thing and nothing else, ever: "the sofa" before "the red sofa"
        self.unique: dict[str, str] = {}
        for noun, ids in sorted(self.nouns.items(), key=lambda kv: (len(kv[0]), kv[0])):
            if len(ids) == 1:
                self.unique.setdefault(next(iter(ids)), noun)
        self.seen_on: dict[str, set[int]] = defaultdict(set)
        for log in logs:
            for f in log.frames:
                for oid in f.seen:
                    self.seen_on[oid].add(log.day)

    def log(self, day: int) -> DayLog:
        return self.logs[day - 1]

    def knowable_now(self, oid: str) -> bool:
        """Present today, and where the tours last saw it."""
        days = self.seen_on.get(oid)
        return (
            bool(days) and oid in self.today.objects and self.log(max(days)).pos(oid) == self.today.pos(oid)
        )

    def left_empty(self, oid: str) -> bool:
        """Seen on an earlier day, not seen today, and today's tour looked clearly at the place it
        was last seen: it is no longer there."""
        days = self.seen_on.get(oid)
        if not days or self.today.day in days:
            return False
        near = [f.looked[oid] for f in self.today.frames if oid in f.looked]
        return len(near) >= CLEAR_FRAMES and min(near) <= CLEAR_DISTANCE_M

    def last_place(self, oid: str) -> tuple[float, float]:
        return next(log.pos(oid) for log in reversed(self.logs) if oid in log.objects)  # type: ignore[return-value]


def _q(template: str, rng: random.Random, **values: Any) -> str:
    return rng.choice(_PHRASES[template]).format(**values)


def _now(truth: _Truth, rng: random.Random) -> dict[str, list[dict]]:
    pools: dict[str, list[dict]] = defaultdict(list)
    n, prev = truth.today.day, truth.log(truth.today.day - 1)
    for oid, o in truth.today.objects.items():
        noun = truth.unique.get(oid)
        if noun is None or not truth.knowable_now(oid):
            continue
        movable = o.kind in MOVABLE
        change = (
            "added"
            if oid not in prev.objects
            else "moved"
            if prev.pos(oid) != truth.today.pos(oid)
            else "unchanged"
        )
        entry = _position("now", _q("now", rng, noun=noun), truth.today.pos(oid), oid, n, movable, change)
        pools[change if movable else "fixed"].append(entry)
    return pools


def _before(truth: _Truth, rng: random.Random) -> dict[str, list[dict]]:
    pools: dict[str, list[dict]] = defaultdict(list)
    n = truth.today.day
    for day in sorted({n - 1, 1}):
        log = truth.log(day)
        for oid, o in log.objects.items():
            noun = truth.unique.get(oid)
            if noun is None or day not in truth.seen_on.get(oid, ()):
                continue
            now = truth.today.pos(oid)
            change = "removed" if now is None else "moved" if now != log.pos(oid) else "unchanged"
            movable = o.kind in MOVABLE
            q = _q("before", rng, noun=noun, when=_when(day, n) if day == n - 1 else "on the first day")
            pools[change if movable else "fixed"].append(
                _position("before", q, log.pos(oid), oid, day, movable, change)
            )
    return pools


def _gone(truth: _Truth, rng: random.Random) -> dict[str, list[dict]]:
    """*now* questions whose answer is that the thing is gone from where it was last seen."""
    pools: dict[str, list[dict]] = defaultdict(list)
    for oid, o in truth.things.items():
        noun = truth.unique.get(oid)
        if noun is None or o.kind not in MOVABLE or not truth.left_empty(oid):
            continue
        day = max(truth.seen_on[oid])
        change = "removed" if oid not in truth.today.objects else "moved"
        pools[change].append(_position("gone", _q("now", rng, noun=noun), truth.log(day).pos(oid), oid, day, True, change))
    return pools


def _position(cat: str, q: str, xy: Any, oid: str, day: int, movable: bool, change: str) -> dict:
    e = {
        "category": cat,
        "question": q,
        "answer": list(xy),
        "template": cat,
        "refs": [oid],
        "day": day,
        "movable": movable,
    }
    if movable:
        e["change"] = change
    return e


def _last_sighting(truth: _Truth, ids: set[str]) -> tuple[DayLog, Frame] | None:
    for log in reversed(truth.logs):
        for f in reversed(log.frames):
            if ids & f.seen.keys():
                return log, f
    return None


def _when_seen(truth: _Truth, rng: random.Random) -> dict[str, list[dict]]:
    pools: dict[str, list[dict]] = defaultdict(list)
    for noun, ids in sorted(truth.nouns.items()):
        hit = _last_sighting(truth, ids)
        if hit is None:
            continue
        log, f = hit
        a_noun = f"the {noun}" if len(ids) == 1 else article(noun)
        e = {"category": "when", "question": _q("when", rng, a_noun=a_noun), "answer": [round(f.x, 3), round(f.y, 3)],
             "template": "last_seen", "refs": sorted(ids & f.seen.keys()), "answer_time": f.t, "day": log.day}  # fmt: skip
        pools["today" if log.day == truth.today.day else "earlier"].append(e)
    return pools


def _stay_s(log: DayLog, room: str) -> float:
    fr = log.frames
    return sum(
        (fr[i + 1].t - fr[i].t) if i + 1 < len(fr) else log.dt for i in range(len(fr)) if fr[i].place == room
    )


def _how_long(
    truth: _Truth, centres: dict[str, tuple[float, float]], rng: random.Random
) -> dict[str, list[dict]]:
    pools: dict[str, list[dict]] = defaultdict(list)
    n = truth.today.day
    for room, centre in sorted(centres.items()):
        days = [log for log in truth.logs if any(f.place == room for f in log.frames)]
        if not days:
            continue
        last = days[-1]
        stay = _stay_s(last, room)
        if stay < MIN_STAY_S:
            continue
        q = _q("how_long", rng, room=room_ref(room), when=_when(last.day, n))
        e = {"category": "how_long", "question": q, "answer": [round(centre[0], 3), round(centre[1], 3)],
             "template": "time_in_room", "refs": [room], "answer_minutes": round(stay / 60.0, 4), "day": last.day}  # fmt: skip
        pools["today" if last.day == n else "earlier"].append(e)
    return pools


def _did_you(truth: _Truth, rng: random.Random) -> dict[str, list[dict]]:
    """Yes/no: was one in view on today's tour, or on it before first entering a room."""
    frames = truth.today.frames
    ends: list[tuple[str, str | None, int]] = [("seen_today", None, len(frames))]
    first: dict[str, int] = {}
    for i, f in enumerate(frames):
        if f.place is not None:
            first.setdefault(f.place, i)
    for room, i in sorted(first.items()):
        if i > 0 and frames[i].t - frames[0].t >= MIN_WAY_S:
            ends.append(("on_the_way", room, i))
    pools: dict[str, list[dict]] = defaultdict(list)
    for noun, ids in sorted(truth.nouns.items()):
        # (frame index, nearest distance, an id seen) of each frame that shows one
        hits = [
            (i, min(f.seen[o] for o in both), max(both))
            for i, f in enumerate(frames)
            if (both := ids & f.seen.keys())
        ]
        a_noun = f"the {noun}" if len(ids) == 1 else article(noun)
        for template, room, end in ends:
            before = [h for h in hits if h[0] < end]
            if before and (len(before) < CLEAR_FRAMES or min(h[1] for h in before) > CLEAR_DISTANCE_M):
                continue  # a glimpse: neither a clear yes nor a clear no
            oid = before[-1][2] if before else sorted(ids)[0]
            q = _q(template, rng, a_noun=a_noun, room=room_ref(room) if room else "")
            e = {"category": "did_you", "question": q, "answer": list(truth.last_place(oid)), "template": template,
                 "refs": [oid] + ([room] if room else []), "answer_bool": bool(before), "day": truth.today.day}  # fmt: skip
            pools[f"{template}-{bool(before)}"].append(e)
    return pools


def _pick(pools: dict[str, list[dict]], n: int, rng: random.Random) -> list[dict]:
    """Up to ``n`` entries, round-robin over the pools (so each kind of case gets its share)."""
    pools = {k: rng.sample(v, len(v)) for k, v in sorted(pools.items()) if v}
    chosen: list[dict] = []
    seen: set[str] = set()
    while len(chosen) < n and any(pools.values()):
        for pool in pools.values():
            while pool and len(chosen) < n:
                e = pool.pop()
                if e["question"] not in seen:
                    seen.add(e["question"])
                    chosen.append(e)
                    break
    return chosen


def _balanced(pools: dict[str, list[dict]], n: int, rng: random.Random) -> list[dict]:
    """As many "yes" as "no" answers, ``n`` at most."""
    yes = _pick({k: v for k, v in pools.items() if k.endswith("True")}, n // 2, rng)
    no = _pick({k: v for k, v in pools.items() if k.endswith("False")}, n // 2, rng)
    m = min(len(yes), len(no))
    mixed = yes[:m] + no[:m]
    rng.shuffle(mixed)
    return mixed


def generate_change_questions(
    world: World, logs: list[DayLog], n_per_category: int = 15, seed: int = 0
) -> list[dict]:
    """The *now*, *before*, *when*, *how long*, *did you* and *gone* questions of ``logs`` (days 1..N)."""
    if n_per_category < 0:
        raise ValueError(f"n_per_category must be >= 0, got {n_per_category}")
    if len(logs) < 2:
        return []
    truth = _Truth(logs)
    rng = random.Random(f"change-{seed}-{truth.today.day}")
    centres = {r.name: r.center for r in world.rooms}
    made = {
        "now": _pick(_now(truth, rng), n_per_category, rng),
        "before": _pick(_before(truth, rng), n_per_category, rng),
        "when": _pick(_when_seen(truth, rng), n_per_category, rng),
        "how_long": _pick(_how_long(truth, centres, rng), n_per_category, rng),
        "did_you": _balanced(_did_you(truth, rng), n_per_category, rng),
        "gone": _pick(_gone(truth, rng), n_per_category, rng),
    }
    out = []
    for cat, entries in made.items():
        for i, e in enumerate(entries, 1):
            out.append({"id": f"{cat}-{i:03d}", "kind": CHANGE_CATEGORIES[cat], **e})
    return out


def write_day_questions(
    world_dir: str | Path, world: World, fps: float, frames: int | None, n_per_category: int, seed: int = 0
) -> Path:
    """``questions.json`` of a later day: the location questions of today's world (only those whose
    objects the tours saw where they stand now) and the change questions of days 1..N."""
    world_dir = Path(world_dir)
    logs = day_logs(world, fps, frames)
    truth = _Truth(logs)
    ids = set(truth.things)
    questions = [
        q
        for q in generate_questions(load_world(world_dir), n_per_category, seed)
        if all(truth.knowable_now(r) for r in q["refs"] if r in ids)
    ]
    questions += generate_change_questions(world, logs, n_per_category, seed)
    return write_questions_file(world_dir, questions)
