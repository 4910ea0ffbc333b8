"""What the front ends (``metamemory ask`` / ``route``, the HTTP server, MCP) send back, in one place
below all of them: the JSON of a failed answer and of a route, why there is no route, and the
default bound on model calls per question. Standard library only, so the command line's ``--help``
stays light."""

from __future__ import annotations

from typing import Any

#: model calls (agent LLM + the tools' VLM and LLM calls) one question may spend by default
MAX_MODEL_CALLS = 100


def failure_json(question: str, reason: str) -> dict[str, Any]:
    """What ``ask --json`` prints when the question failed with an error: the answer's shape,
    with no answer, no evidence, no route and no trace."""
    from .types import Answer

    return Answer(question, None, reason=reason).to_json()


def route_json(route: Any) -> dict[str, Any]:
    """What ``route --json`` prints for a route (the server's ``GET /v1/route`` too)."""
    return {"waypoints": [[float(x), float(y)] for x, y in route.waypoints], "length": float(route.length)}


def no_route_message(start: tuple[float, float], goal: tuple[float, float]) -> str:
    """Why there is no route between two points, and what to do."""
    return (
        f"no route from {start} to {goal}: they lie on parts of the map the recording never joined; "
        "record a path between them or choose another goal"
    )
