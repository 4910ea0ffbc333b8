"""The campus days later: movable things moved, removed or added, and a tour over part of it.

Memory has to cope with a world that changes between two visits, so day N is day N-1 with, of
the movable objects present (:data:`~metamemory.sim.catalog.MOVABLE`), ``share`` changed:
``REMOVED_FRACTION`` of those taken away, the rest moved to a free spot found by the generator's
own placement rules (the :class:`~metamemory.sim.world.Placer`), in another room that holds that
kind ``OTHER_ROOM_P`` of the time, at least ``MIN_MOVE_M`` from where it stood. Objects of a
look no other shares are picked more often (see :func:`_change_order`). Then
``ADDED_FRACTION`` of that count new ones appear in rooms that hold their kind. Everything else
stays where it is. Each day draws from its own seeded stream, so day 2 is the same whether
asked for alone or on the way to day 3.

The tour of a later day covers a seeded contiguous part of the full tour (``PARTIAL_RANGE`` of
its duration), as a robot that does not walk the whole campus every day.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import replace
from typing import Any

import numpy as np

from ._mw import SimError
from .catalog import CONTENTS, KINDS, MOVABLE
from .world import Placer, SimObject, World

REMOVED_FRACTION = 0.3
ADDED_FRACTION = 1 / 3
OTHER_ROOM_P = 0.8
MIN_MOVE_M = 2.0
DISTINCT_WEIGHT = 8.0
#: the share of the full tour a later day walks, when not given
PARTIAL_RANGE = (0.6, 1.0)
#: rooms tried per move, besides the object's own
_ROOMS_PER_MOVE = 4


def change_world(world: World, day: int, share: float = 0.3) -> World:
    """``world`` on ``day``: each day after its own, ``share`` of the movable objects moved or removed
    and a few added, and the day's seeded part of the tour. ``world`` itself is left as it is."""
    if not 0.0 <= share <= 1.0:
        raise SimError(f"the change share must be between 0 and 1, got {share}.")
    if day < world.day:
        raise SimError(f"cannot go back from day {world.day} to day {day}.")
    while world.day < day:
        world = _next_day(world, share)
    return world


def with_partial_tour(world: World, share: float) -> World:
    """``world`` with a tour over ``share`` of the full one (a seeded contiguous part)."""
    if not 0.0 < share <= 1.0:
        raise SimError(f"the partial tour share must be in (0, 1], got {share}.")
    return replace(world, tour_part=tour_part(world.seed, world.day, share))


def tour_part(seed: int, day: int, share: float | None = None) -> tuple[float, float]:
    """The (start, end) fractions of the full tour walked on ``day``; ``share`` seeded when None."""
    rng = np.random.default_rng([seed, 3, day])
    drawn, u = float(rng.uniform(*PARTIAL_RANGE)), float(rng.uniform())
    share = drawn if share is None else float(share)
    start = u * (1.0 - share)
    return (start, start + share)


def history_entry(day: int, obj: SimObject | None) -> dict[str, Any]:
    """One day of an object's ``history``: where it stood, or ``present: false`` and no place."""
    if obj is None:
        return {"day": day, "x": None, "y": None, "room": None, "present": False}
    return {"day": day, "x": round(obj.x, 3), "y": round(obj.y, 3), "room": obj.room, "present": True}


def _next_day(prev: World, share: float) -> World:
    day = prev.day + 1
    rng = np.random.default_rng([prev.seed, 2, day])
    placer = Placer(prev, rng)
    placer.counts = _id_counts(prev.objects + prev.gone)
    movable = [o for o in prev.objects if o.kind in MOVABLE]
    order = _change_order(movable, rng)
    n_change = round(share * len(movable))
    n_removed = round(REMOVED_FRACTION * n_change)
    removed = {o.id for o in order[:n_removed]}
    changes = dict.fromkeys(removed, "removed")
    placer.placed = [o for o in prev.objects if o.id not in removed]
    n_moved = 0
    for obj in order[n_removed:]:
        if n_moved >= n_change - n_removed:
            break
        if _move(prev, placer, obj, rng):
            changes[obj.id] = "moved"
            n_moved += 1
    homes = [r for r in prev.rooms if any(k in MOVABLE for k, _, _ in CONTENTS.get(r.type, []))]
    for _ in range(round(ADDED_FRACTION * n_change) if homes else 0):
        for _try in range(20):
            room = homes[int(rng.integers(len(homes)))]
            kinds = sorted({k for k, _, _ in CONTENTS[room.type] if k in MOVABLE})
            new = placer.place(KINDS[kinds[int(rng.integers(len(kinds)))]], room)
            if new is not None:
                changes[new.id] = "added"
                break
    gone = prev.gone + [o for o in prev.objects if o.id in removed]
    history = {k: list(v) for k, v in prev.history.items()}
    if not history:  # day 1 had none written
        history = {o.id: [history_entry(prev.day, o)] for o in prev.objects}
    now = {o.id: o for o in placer.placed}
    for oid in [*history, *(i for i in now if i not in history)]:
        past = history.setdefault(oid, [history_entry(d, None) for d in range(1, day)])
        past.append(history_entry(day, now.get(oid)))
    return replace(
        prev,
        objects=list(placer.placed),
        day=day,
        tour_part=tour_part(prev.seed, day),
        change_share=share,
        gone=gone,
        history=history,
        changes=changes,
        previous=prev,
    )


def _move(world: World, placer: Placer, obj: SimObject, rng: np.random.Generator) -> bool:
    """Move ``obj`` (in ``placer.placed``) to a free spot elsewhere; False when none is found."""
    kind = KINDS[obj.kind]
    others = [
        r
        for r in world.rooms
        if r.name != obj.room and any(k == obj.kind for k, _, _ in CONTENTS.get(r.type, []))
    ]
    rooms = []
    if others and rng.random() < OTHER_ROOM_P:
        rooms = [others[i] for i in rng.permutation(len(others))[:_ROOMS_PER_MOVE]]
    rooms.append(world.layout.room(obj.room))
    i = placer.placed.index(obj)
    placer.placed.pop(i)

    def far(x: float, y: float) -> bool:
        return math.hypot(x - obj.x, y - obj.y) >= MIN_MOVE_M

    for room in rooms:
        found = placer.spot(kind, room, accept=far)
        if found is not None:
            x, y, yaw = found
            placer.placed.insert(i, replace(obj, x=x, y=y, yaw=yaw, room=room.name))
            return True
    placer.placed.insert(i, obj)
    return False


def _change_order(movable: list[SimObject], rng: np.random.Generator) -> list[SimObject]:
    """The movable objects in the seeded order they are changed in; those of a (kind, colour) no
    other has come first ``DISTINCT_WEIGHT`` times as often, because only they can be asked about
    by name ("the blue ball") after they moved."""
    if not movable:
        return []
    looks = Counter((o.kind, o.color) for o in movable)
    w = np.array([DISTINCT_WEIGHT if looks[(o.kind, o.color)] == 1 else 1.0 for o in movable])
    picks = rng.choice(len(movable), size=len(movable), replace=False, p=w / w.sum())
    return [movable[i] for i in picks]


def _id_counts(objects: list[SimObject]) -> dict[str, int]:
    """The highest number of each kind's ids, so that an added object never takes an old id."""
    counts: dict[str, int] = {}
    for o in objects:
        slug, _, n = o.id.rpartition("-")
        if n.isdigit():
            counts[slug] = max(counts.get(slug, 0), int(n))
    return counts
