"""The spatial relations the offline planner ranks by, as plain geometry: a located landmark
(:class:`Place`), the relation a question asks for (:class:`Relation`: nearest, near a landmark,
on a route, in a direction), and the straight-line features used where MI's walking ones are not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..topomap import bearing_deg

if TYPE_CHECKING:
    from ..language.parse import ParsedQuestion
    from .scoring import Scored

#: a thing outside a direction's cone counts this many metres farther per degree outside it
DIRECTION_M_PER_DEGREE = 1.0


@dataclass(frozen=True)
class Place:
    """A located landmark: where it is (the centre of the verified memories that show it, near the
    best one) and the memories that say so."""

    name: str
    x: float
    y: float
    ids: tuple[str, ...]

    @property
    def position(self) -> tuple[float, float]:
        return (self.x, self.y)

    @property
    def id(self) -> str:
        return self.ids[0]

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "x": round(self.x, 3), "y": round(self.y, 3), "ids": list(self.ids)}


@dataclass(frozen=True)
class Relation:
    """The spatial relation a question ranks by, as straight lines between things: ``kind``
    "nearest" (to ``origin``), "landmark" (distance to ``point``), "route" (detour from
    ``origin`` to ``point``) or "direction" (``direction`` of ``origin``: the distance from it, plus
    :data:`DIRECTION_M_PER_DEGREE` for each degree outside the 60-degree cone around the direction,
    as the planner and MI's rule rank them)."""

    kind: str
    origin: tuple[float, float] | None = None
    point: tuple[float, float] | None = None
    direction: str | None = None

    def value(self, p: tuple[float, float]) -> float:
        """Smaller is better: the metres the relation measures for a thing at ``p``."""
        if self.kind == "nearest" and self.origin is not None:
            return math.dist(self.origin, p)
        if self.kind == "landmark" and self.point is not None:
            return math.dist(self.point, p)
        if self.kind == "route" and self.origin is not None and self.point is not None:
            return math.dist(self.origin, p) + math.dist(p, self.point) - math.dist(self.origin, self.point)
        if self.kind == "direction" and self.origin is not None and self.direction:
            if math.dist(self.origin, p) < 1e-9:
                return 0.0
            off = angle_outside(bearing_deg(p[0] - self.origin[0], p[1] - self.origin[1]), self.direction)
            return math.dist(self.origin, p) + DIRECTION_M_PER_DEGREE * off
        return 0.0


#: walking distance is about this much longer than the straight line where the map has no path
DETOUR_FACTOR = 1.4


def relation_of(q: ParsedQuestion, origin: tuple[float, float] | None, located: dict[str, Place]) -> Relation | None:
    """The relation :meth:`metamemory.agent.planner.RulePlanner._spatial` ranks by."""
    if "end" in located and origin is not None:
        return Relation("route", origin, located["end"].position)
    if q.direction:
        return Relation("direction", origin, direction=q.direction) if origin is not None else None
    if "landmark" in located:
        return Relation("landmark", point=located["landmark"].position)
    if q.nearest and origin is not None:
        return Relation("nearest", origin)
    return None


def walk(f: dict[str, float]) -> float:
    """Walking distance from the start; where the map does not connect the two (a sparse memory),
    the straight line times :data:`DETOUR_FACTOR`."""
    d = f.get("distance_from_start", math.inf)
    if d is not None and math.isfinite(d):
        return d
    straight = f.get("straight_line_from_start")
    return DETOUR_FACTOR * straight if straight is not None and math.isfinite(straight) else math.inf


def angle_outside(bearing: float | None, direction: str) -> float:
    """Degrees outside the 60-degree cone around ``direction`` (0 inside it)."""
    from ..tools.mi import angle_off

    if bearing is None or not direction:
        return math.inf
    return max(0.0, angle_off(bearing, direction) - 60.0)


def straight(
    p: tuple[float, float], start: tuple[float, float], end: tuple[float, float] | None
) -> dict[str, float]:
    d = math.dist(p, start)
    f = {
        "distance_from_start": d,
        "straight_line_from_start": d,
        "bearing_from_start": bearing_deg(p[0] - start[0], p[1] - start[1]),
    }
    if end is not None:
        f["detour"] = d + math.dist(end, p) - math.dist(end, start)
        f["distance_to_path"] = f["detour"]
    return f


def runners_up_of(ranked: list[Scored], best: Scored, relation: Relation | None, n: int) -> list[str]:
    """The candidates whose things the localiser weighs against the best's: the ``n`` next best of
    its tier, and the ``n`` where the robot stood best for the ``relation`` (the ranking went by
    where the robot stood; the relation is about where the things are)."""
    rivals = [s for s in ranked if s is not best and s.tier >= best.tier]
    closest = sorted(rivals, key=lambda s: relation.value(s.candidate.position))[:n] if relation else []
    return list(dict.fromkeys(s.candidate.id for s in [*rivals[:n], *closest]))
