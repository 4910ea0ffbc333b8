"""The agent's ``final_answer`` tool, one shape per kind of answer, and the reading of its arguments.

A position question is answered with ``x, y``; the other kinds (:mod:`.parse.kind`) with what
they ask for, so the model never has to squeeze a time into a place:

========  ===================================================================================
kind      arguments besides ``evidence_ids`` and ``reasoning``
========  ===================================================================================
position  ``x``, ``y``: metres in the memory's frame; or ``not_seen``: true when nothing
          the tools returned shows the thing (an unsupported answer is refused, not guessed)
time      ``time``: ISO 8601 (with its UTC offset) or unix seconds, as the tools show times
duration  ``start``, ``end``: the same kind of times; the answer is the minutes between them
binary    ``answer``: true or false
text      ``text``: a short free-text answer
========  ===================================================================================

A duration is asked as its two ends rather than a number of minutes because the tools show
times, not lengths: a model that reads "from 10:02:10 to 10:14:40" off the memories is less
likely to get the subtraction wrong than one asked to state minutes. A "no" may rest on no
memory (nothing found is the evidence); every other answer cites at least one memory.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..clock import parse_time
from ..language.parse.kind import BINARY, DURATION, KINDS, POSITION, TEXT, TIME
from ..tools.base import Tool, ToolError

FINAL_ANSWER = "final_answer"
#: a free-text answer is clipped to this many characters
MAX_TEXT_CHARS = 2000

PositionValidator = Callable[[float, float], str | None]
#: checks a non-position answer (kind, the value read from the call): an error message, or None
ValueValidator = Callable[[str, "FinalValue"], str | None]

_TIME_HELP = "ISO 8601 with its UTC offset (e.g. 2026-12-15T10:02:10+00:00) or unix seconds"
_EVIDENCE = {
    "type": "array",
    "items": {"type": "string"},
    "description": "ids of the memories (returned by tools) the answer rests on",
}
_FIELDS: dict[str, tuple[str, dict[str, Any], str]] = {
    POSITION: (
        "the position (x, y) in the memory's frame of a memory or candidate a tool returned",
        {
            "x": {"type": "number", "description": "x coordinate in metres"},
            "y": {"type": "number", "description": "y coordinate in metres"},
            "not_seen": {
                "type": "boolean",
                "description": "true when no memory the tools returned shows the thing asked about: the "
                "answer is 'not seen' (give no x, y; cite the closest miss in evidence_ids if any)",
            },
        },
        "why here, or what came closest when not seen",
    ),
    TIME: (
        "the time asked for: when the memory that answers it was recorded",
        {"time": {"type": "string", "description": _TIME_HELP}},
        "why then",
    ),
    DURATION: (
        "the start and end of the stretch asked about (the first and last memory of it); the "
        "answer is the minutes between them",
        {
            "start": {"type": "string", "description": "when it began: " + _TIME_HELP},
            "end": {"type": "string", "description": "when it ended: " + _TIME_HELP},
        },
        "which memories begin and end it",
    ),
    BINARY: (
        "yes (true) or no (false); a 'no' may cite no memory when nothing was found",
        {"answer": {"type": "boolean", "description": "true for yes, false for no"}},
        "what was or was not found",
    ),
    TEXT: (
        "a short free-text answer (a colour, a count, a name) read from the memories",
        {"text": {"type": "string", "description": "the answer in a few words"}},
        "which memories show it",
    ),
}


#: arguments a final answer may leave out: a position answer is x, y or not_seen (:func:`read_position`)
_OPTIONAL = frozenset(["x", "y", "not_seen"])


@dataclass(frozen=True)
class FinalValue:
    """A non-position answer read from a ``final_answer`` call: ``time`` (unix), ``start``/``end``
    (unix), ``answer`` (bool) or ``text``, whichever its kind has."""

    kind: str
    time: float | None = None
    start: float | None = None
    end: float | None = None
    answer: bool | None = None
    text: str | None = None


def final_answer_tool(kind: str = POSITION) -> Tool:
    """The tool the model calls to answer a question of ``kind``; the loop handles it, it is never
    run as a function."""
    if kind not in KINDS:
        raise ValueError(f"unknown answer kind {kind!r}; one of {', '.join(KINDS)}")
    what, fields, why = _FIELDS[kind]

    def _not_callable(**_: Any) -> dict[str, Any]:
        raise ToolError("final_answer is handled by the agent loop")

    return Tool(
        name=FINAL_ANSWER,
        description=f"Give the answer: {what}, the ids of the memories it rests on, and a short reasoning.",
        parameters={
            "type": "object",
            "properties": {
                **fields,
                "evidence_ids": _EVIDENCE,
                "reasoning": {"type": "string", "description": f"one or two sentences: {why}"},
            },
            "required": [*(f for f in fields if f not in _OPTIONAL), "evidence_ids", "reasoning"],
            "additionalProperties": False,
        },
        fn=_not_callable,
    )


def read_position(arguments: dict[str, Any]) -> tuple[float, float] | None:
    """``x, y`` of a position answer, finite; None for a "not seen" answer; or :class:`ToolError`."""
    if arguments.get("not_seen") is True:
        return None
    if "x" not in arguments or "y" not in arguments:
        missing = " and ".join(repr(k) for k in ("x", "y") if k not in arguments)
        raise ToolError(f"{FINAL_ANSWER}: {missing} required: give x and y, or not_seen: true when no memory shows the thing")
    x, y = float(arguments["x"]), float(arguments["y"])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ToolError(
            f"{FINAL_ANSWER}: x and y must be finite numbers, got {arguments['x']!r}, {arguments['y']!r}"
        )
    return x, y


def read_value(kind: str, arguments: dict[str, Any]) -> FinalValue:
    """The answer of a non-position ``final_answer`` call (arguments already match its schema),
    or :class:`ToolError` saying what is wrong with it."""
    if kind == TIME:
        return FinalValue(kind, time=_unix(arguments["time"], "time"))
    if kind == DURATION:
        start, end = _unix(arguments["start"], "start"), _unix(arguments["end"], "end")
        if end < start:
            raise ToolError(f"{FINAL_ANSWER}: end ({arguments['end']}) is before start ({arguments['start']})")
        return FinalValue(kind, start=start, end=end)
    if kind == BINARY:
        return FinalValue(kind, answer=bool(arguments["answer"]))
    text = " ".join(str(arguments["text"]).split())
    if not text:
        raise ToolError(f"{FINAL_ANSWER}: text is empty; answer in a few words")
    return FinalValue(kind, text=text[:MAX_TEXT_CHARS])


def needs_evidence(kind: str, arguments: dict[str, Any]) -> bool:
    """Whether an answer must cite a memory: every one but a "no" and a "not seen"."""
    return not (kind == BINARY and arguments.get("answer") is False) and arguments.get("not_seen") is not True


def _unix(value: Any, name: str) -> float:
    try:
        t = parse_time(str(value)).timestamp()
    except (ValueError, OverflowError, OSError) as exc:
        raise ToolError(f"{FINAL_ANSWER}: {name} {str(value)[:60]!r} is not a time ({exc}); give {_TIME_HELP}") from None
    if not math.isfinite(t):
        raise ToolError(f"{FINAL_ANSWER}: {name} must be a finite time")
    return t
