"""An answer as what a robot does with it: a navigation goal, a path, markers, the answer's JSON.

The input is the answer's JSON (exactly what ``metamemory ask --json`` prints, what
:class:`~metamemory.serve.service.MemoryService` and a running ``metamemory serve`` return), so a
node answers the same from its own memory or from a server. Only a position answer gives a goal:
"not seen" (``answer`` null, ``reason`` "not seen ..."), a time, a duration, a yes/no or a failed
ask publish the JSON alone, and :attr:`Actions.no_goal` says why.

The goal is by default where the robot stood when it saw the thing (``seen_from``: a pose the
robot reached, so a planner can reach it again), facing the thing; ``goal_at="answer"`` puts it
at the thing itself. The route's waypoints become the path, each facing the next.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

#: the longest caption text a marker shows
MARKER_TEXT_CHARS = 60


@dataclass(frozen=True)
class Goal:
    x: float
    y: float
    yaw: float

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """The yaw as a unit quaternion (x, y, z, w) about +z."""
        return (0.0, 0.0, math.sin(self.yaw / 2), math.cos(self.yaw / 2))


@dataclass(frozen=True)
class Marker:
    """One RViz marker: ``kind`` "sphere" (at x, y), "text" (``text`` above x, y) or "line"
    (``points``); ``role`` "answer", "evidence" or "route"; ``rgba`` 0..1."""

    id: int
    kind: str
    role: str
    x: float = 0.0
    y: float = 0.0
    text: str = ""
    points: tuple[tuple[float, float], ...] = ()
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)


@dataclass
class Actions:
    goal: Goal | None
    #: (x, y, yaw) poses along the route, empty when there is none
    path: list[tuple[float, float, float]] = field(default_factory=list)
    markers: list[Marker] = field(default_factory=list)
    #: the whole answer, as JSON text
    answer_json: str = ""
    #: why there is no goal ("" when there is one)
    no_goal: str = ""


_COLOURS = {"answer": (0.1, 0.8, 0.2, 1.0), "evidence": (0.2, 0.4, 1.0, 0.9), "route": (1.0, 0.6, 0.0, 1.0)}


def _heading(a: tuple[float, float], b: tuple[float, float], default: float) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    return math.atan2(dy, dx) if math.hypot(dx, dy) > 1e-3 else default


def goal_of(result: dict[str, Any], goal_at: str = "seen_from") -> tuple[Goal | None, str]:
    """The goal an answer's JSON gives, or None and why not."""
    if result.get("error"):
        return None, f"the ask failed: {result.get('error')}"
    kind = result.get("kind", "position")
    answer = result.get("answer")
    if kind != "position":
        return None, f"a {kind} answer has no position"
    if not isinstance(answer, dict) or answer.get("x") is None:
        return None, str(result.get("reason") or "no position was answered")
    thing = (float(answer["x"]), float(answer["y"]))
    seen = result.get("seen_from")
    if goal_at == "answer" or not isinstance(seen, dict):
        waypoints = (result.get("route") or {}).get("waypoints") or []
        before = tuple(waypoints[-1][:2]) if waypoints else (seen["x"], seen["y"]) if seen else thing
        return Goal(*thing, _heading(before, thing, 0.0)), ""
    stood = (float(seen["x"]), float(seen["y"]))
    return Goal(*stood, _heading(stood, thing, float(seen.get("yaw") or 0.0))), ""


def actions_of(result: dict[str, Any], goal_at: str = "seen_from") -> Actions:
    """What to publish for one answer's JSON (see the module docstring)."""
    goal, why = goal_of(result, goal_at)
    route = [tuple(map(float, p[:2])) for p in ((result.get("route") or {}).get("waypoints") or [])]
    if goal is not None and (not route or math.dist(route[-1], (goal.x, goal.y)) > 1e-3):
        route.append((goal.x, goal.y))
    path = []
    for i, p in enumerate(route):
        before = path[-1][2] if path else 0.0
        yaw = _heading(p, route[i + 1], before) if i + 1 < len(route) else (goal.yaw if goal else before)
        path.append((p[0], p[1], yaw))
    markers: list[Marker] = []
    if goal is not None:
        answer = result["answer"]
        markers.append(
            Marker(0, "sphere", "answer", float(answer["x"]), float(answer["y"]), rgba=_COLOURS["answer"])
        )
    for e in result.get("evidence") or []:
        n = len(markers)
        x, y = float(e["x"]), float(e["y"])
        text = str(e.get("caption", ""))
        text = text if len(text) <= MARKER_TEXT_CHARS else text[: MARKER_TEXT_CHARS - 3] + "..."
        markers.append(Marker(n, "sphere", "evidence", x, y, rgba=_COLOURS["evidence"]))
        markers.append(Marker(n + 1, "text", "evidence", x, y, text=text, rgba=_COLOURS["evidence"]))
    if len(route) > 1:
        markers.append(Marker(len(markers), "line", "route", points=tuple(route), rgba=_COLOURS["route"]))
    return Actions(goal, path, markers, json.dumps(result, default=str), why)


__all__ = ["MARKER_TEXT_CHARS", "Actions", "Goal", "Marker", "actions_of", "goal_of"]
