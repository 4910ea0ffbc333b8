"""Why a hand-written truth is the one right answer: the ``basis`` of a suite truth, re-checked
against the world so an edited world (or a slip by the author) fails loudly instead of scoring
questions against a wrong answer.

A basis names the reasoning, in the world's own terms (an *item* is a kind, optionally preceded by
a colour: ``"trash bin"``, ``"red sofa"``; a *place* is a ref (object id, room, ``sign:TEXT``) or
``[x, y]``):

- ``{"unique": ITEM}``: exactly one object is that item (``"text": PLATE`` narrows by lettering);
- ``{"nearest": ITEM, "from": PLACE}``: the nearest such object to PLACE, by a clear margin;
- ``{"route": ITEM, "from": PLACE, "to": PLACE}``: the one with the least detour
  ``|AX| + |XB| - |AB|``, small enough to be "on the way" and by a clear margin;
- ``{"direction": "west", "of": PLACE, "item": ITEM}``: the nearest one on that side (a half-plane
  and a 90-degree cone agree), by a clear margin;
- ``{"only_room_with": [ITEM, ...]}``: the one room holding all the items;
- ``{"seen_together": [ITEM, ...]}``: one room holds them all, each exactly once (refs: those objects);
- ``{"all": [ITEM, ...], "room_types": [TYPE, ...]}``: every object of the items and every room of
  the types (the ``any_of`` truth of a need).
- ``{"absent": [ITEM, ...]}``: the world holds none of the items: no object is one (nor one of
  its synonyms, nor a kind naming it: "fountain" is in "water fountain"), and no room name or
  type or sign reads it (:func:`absent_violations`; an ``absent`` truth, refs ``[]``).

Margins are the question generator's (:mod:`metamemory.sim.questions`), distances straight-line.
"""

from __future__ import annotations

import math
from typing import Any

from ..compass import unit_vector
from ..errors import MetamemoryError
from ..sim.catalog import COLORS
from ..sim.questions import (
    DIRECTION_MIN_M,
    NEAREST_MARGIN_M,
    NEAREST_MARGIN_RATIO,
    ROUTE_MARGIN_FRACTION,
    ROUTE_MARGIN_M,
    ROUTE_MAX_DETOUR_FRACTION,
    ROUTE_MAX_DETOUR_M,
)
from ..sim.vocabulary import kind_phrases, tokens

Point = tuple[float, float]
Scored = list[tuple[float, dict[str, Any]]]


class BasisError(MetamemoryError):
    """A truth's basis does not hold in its world: the answer is not the unique right one."""


def split_item(item: str) -> tuple[str, str]:
    """("red", "sofa") for "red sofa"; ("", "trash bin") for "trash bin"."""
    colour, _, kind = item.partition(" ")
    return (colour, kind) if colour in COLORS else ("", item)


def matching(world: dict[str, Any], item: str, text: str | None = None) -> list[dict[str, Any]]:
    """The objects of ``world`` that are ``item`` (and carry ``text``, when given)."""
    colour, kind = split_item(item)
    return [
        o
        for o in world.get("objects", [])
        if o["kind"] == kind
        and (not colour or o["color"] == colour)
        and (text is None or o.get("text") == text)
    ]


def position(o: dict[str, Any]) -> Point:
    return (float(o["x"]), float(o["y"]))


def by_distance(origin: Point, objs: list[dict[str, Any]]) -> Scored:
    return sorted(((math.dist(origin, position(o)), o) for o in objs), key=lambda s: (s[0], s[1]["id"]))


def by_detour(a: Point, b: Point, objs: list[dict[str, Any]]) -> Scored:
    length = math.dist(a, b)
    scored = ((math.dist(a, position(o)) + math.dist(position(o), b) - length, o) for o in objs)
    return sorted(scored, key=lambda s: (s[0], s[1]["id"]))


def on_side(origin: Point, direction: str, objs: list[dict[str, Any]]) -> tuple[Scored, bool]:
    """Objects on the ``direction`` side of ``origin`` by distance, and whether the nearest is in the cone."""
    vector = unit_vector(direction)
    if vector is None:
        raise BasisError(f"unknown direction {direction!r}")
    ux, uy = vector

    def along(o: dict[str, Any]) -> float:
        return (o["x"] - origin[0]) * ux + (o["y"] - origin[1]) * uy

    side = by_distance(origin, [o for o in objs if along(o) > 0])
    if not side:
        return side, False
    best = side[0][1]
    across = abs((best["x"] - origin[0]) * uy - (best["y"] - origin[1]) * ux)
    return side, along(best) >= DIRECTION_MIN_M and across <= along(best)


def nearest_margin_ok(scored: Scored) -> bool:
    """The best beats the runner-up by the generator's nearest margins (or stands alone)."""
    if len(scored) < 2:
        return bool(scored)
    d1, d2 = scored[0][0], scored[1][0]
    return d2 >= max(d1 * NEAREST_MARGIN_RATIO, d1 + NEAREST_MARGIN_M)


def route_margin_ok(scored: Scored, length: float) -> bool:
    """The least detour is on the way and beats the next by the generator's route margins."""
    if not scored or scored[0][0] > max(ROUTE_MAX_DETOUR_M, ROUTE_MAX_DETOUR_FRACTION * length):
        return False
    return len(scored) < 2 or scored[1][0] - scored[0][0] >= max(
        ROUTE_MARGIN_M, ROUTE_MARGIN_FRACTION * length
    )


def check_basis(truth: dict[str, Any], world: dict[str, Any], points: dict[str, Point], where: str) -> None:
    """Raise :class:`BasisError` unless ``truth["basis"]`` (if any) holds and yields ``truth["refs"]``."""
    basis = truth.get("basis")
    if basis is None:
        return
    implied = basis_refs(basis, world, points, where)
    ordered = "seen_together" not in basis and "all" not in basis and "room_types" not in basis
    if (implied if ordered else sorted(implied)) != (truth["refs"] if ordered else sorted(truth["refs"])):
        raise BasisError(f"{where}: basis {basis} gives {implied}, but the refs say {truth['refs']}")


def basis_refs(
    basis: dict[str, Any], world: dict[str, Any], points: dict[str, Point], where: str
) -> list[str]:
    """The refs ``basis`` implies in ``world``; :class:`BasisError` when it has no clear answer."""

    def place(value: Any) -> Point:
        if isinstance(value, list) and len(value) >= 2:
            return (float(value[0]), float(value[1]))
        if value not in points:
            raise BasisError(f"{where}: basis place {value!r} is not a ref or [x, y] of this world")
        return points[value]

    def winner(scored: Scored, ok: bool, what: str) -> list[str]:
        if not ok:
            detail = ", ".join(f"{o['id']} {d:.1f}" for d, o in scored[:3]) or "none"
            raise BasisError(f"{where}: basis {basis} has no clear winner ({what}: {detail})")
        return [scored[0][1]["id"]]

    if "unique" in basis:
        found = matching(world, basis["unique"], basis.get("text"))
        if len(found) != 1:
            raise BasisError(f"{where}: basis {basis}: {len(found)} objects match, not one")
        return [found[0]["id"]]
    if "nearest" in basis:
        scored = by_distance(place(basis["from"]), matching(world, basis["nearest"]))
        return winner(scored, nearest_margin_ok(scored), "distances")
    if "route" in basis:
        a, b = place(basis["from"]), place(basis["to"])
        scored = by_detour(a, b, matching(world, basis["route"]))
        return winner(scored, route_margin_ok(scored, math.dist(a, b)), "detours")
    if "direction" in basis:
        scored, in_cone = on_side(place(basis["of"]), basis["direction"], matching(world, basis["item"]))
        return winner(scored, in_cone and nearest_margin_ok(scored), "distances on that side")
    if "only_room_with" in basis:
        rooms = rooms_holding(world, basis["only_room_with"])
        if len(rooms) != 1:
            raise BasisError(f"{where}: basis {basis}: rooms holding them all are {sorted(rooms)}, not one")
        return sorted(rooms)
    if "seen_together" in basis:
        items = basis["seen_together"]
        rooms = rooms_holding(world, items)
        if len(rooms) != 1:
            raise BasisError(f"{where}: basis {basis}: rooms holding them all are {sorted(rooms)}, not one")
        room = next(iter(rooms))
        chosen = []
        for item in items:
            inside = [o["id"] for o in matching(world, item) if o["room"] == room]
            if len(inside) != 1:
                raise BasisError(f"{where}: basis {basis}: {room} holds {len(inside)} of {item!r}, not one")
            chosen.append(inside[0])
        return chosen
    if "absent" in basis:
        for item in basis["absent"]:
            found = absent_violations(world, item)
            if found:
                raise BasisError(
                    f"{where}: basis {basis}: {item!r} is not absent from this world: {', '.join(found[:5])}"
                )
        return []
    if "all" in basis or "room_types" in basis:
        refs = [o["id"] for item in basis.get("all", []) for o in matching(world, item)]
        refs += [r["name"] for r in world.get("rooms", []) if r["type"] in basis.get("room_types", [])]
        if not refs:
            raise BasisError(f"{where}: basis {basis}: nothing in this world serves it")
        return refs
    raise BasisError(f"{where}: unknown basis {basis}; see metamemory.eval.truth_checks")


def rooms_holding(world: dict[str, Any], items: list[str]) -> set[str]:
    """Rooms holding at least one object of every item."""
    held = [{o["room"] for o in matching(world, item)} for item in items]
    return set.intersection(*held) if held else set()


def absent_violations(world: dict[str, Any], item: str) -> list[str]:
    """What in ``world`` is (or may be read as) ``item``; empty when the item is absent.

    Words are compared as :func:`metamemory.sim.vocabulary.tokens` (lower case, singular) and a kind
    stands for its synonyms (:func:`~metamemory.sim.vocabulary.kind_phrases`: a "fridge" is a
    refrigerator). An object counts when one of its kind's phrases holds one of the item's as
    consecutive words ("fountain" is in "water fountain", a water dispenser's synonym; "table" in
    "chess table") and, for a coloured item, it has that colour; a room counts when its name or
    type holds the item's words, a sign when its text does.
    """
    colour, kind = split_item(item)
    phrases = kind_phrases(kind)
    if not phrases:
        raise BasisError(f"absent item {item!r} names no kind")

    def holds(words: tuple[str, ...], wanted: set[tuple[str, ...]]) -> bool:
        return any(words[i : i + len(w)] == w for w in wanted for i in range(len(words) - len(w) + 1))

    found = [
        f"object {o['id']} ({o['color']} {o['kind']}, in {o['room']})"
        for o in world.get("objects", [])
        if (not colour or o["color"] == colour)
        and any(holds(own, phrases) for own in kind_phrases(str(o["kind"])))
    ]
    named = {tuple(tokens(colour)) + p for p in phrases}
    for r in world.get("rooms", []):
        if holds(tuple(tokens(str(r["name"]))), named) or holds(tuple(tokens(str(r.get("type", "")))), named):
            found.append(f"room {r['name']!r} ({r.get('type')})")
    found += [
        f"sign {s['text']!r}" for s in world.get("signs", []) if holds(tuple(tokens(str(s["text"]))), named)
    ]
    return found
