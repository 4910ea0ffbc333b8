"""Segments posted to a served memory: parsing, validation and their stable ids.

A posted entry has the shape of one entry of a captions file (see
:func:`metamemory.recordings.captions.parse_entry`: ``caption``, ``time``, ``position`` and
optionally ``start_time``, ``end_time``, ``yaw``), plus an optional ``recording`` name that groups
the entries of one robot or run (default :data:`DEFAULT_RECORDING`): the topological map links
consecutive segments of one recording, so two robots posting at once should name theirs.

An entry's id is ``<slug of recording>-<12 hex chars of sha1 over its parsed fields>``
(:func:`~metamemory.recordings.poses.content_id`, as a captions recording's id is made), so the
same entry posted twice gets the same id and the service stores it once; and the part before the
last ``-`` is the recording, as for every segment id (``<recording id>-<index>``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import RecordingError
from ..recordings.captions import parse_entry
from ..recordings.poses import content_id, slug
from .errors import InvalidRequestError

#: the recording posted entries belong to when they name none
DEFAULT_RECORDING = "api"
#: the most entries one request may post (a bigger upload is split by the client)
MAX_SEGMENTS_PER_REQUEST = 5000
#: the longest recording name accepted
MAX_RECORDING_CHARS = 40
#: the fields an entry may have (an unknown field is refused: it is most likely a typo)
ENTRY_FIELDS = frozenset(
    {"caption", "time", "position", "start_time", "end_time", "yaw", "theta", "recording"}
)


@dataclass(frozen=True)
class PostedSegment:
    """One validated posted entry and its stable id."""

    id: str
    recording_id: str
    time: float
    start_time: float
    end_time: float
    position: tuple[float, float, float]
    yaw: float
    caption: str


def unwrap(body: Any) -> list[Any]:
    """The entries of a request body: a JSON list, or an object with the list under ``segments``."""
    if isinstance(body, dict):
        if set(body) != {"segments"}:
            raise InvalidRequestError(
                'the body must be a JSON list of segments or {"segments": [...]}; got an object with '
                f"keys {sorted(body)[:5]}",
                field="segments",
            )
        body = body["segments"]
    elif not isinstance(body, list):
        raise InvalidRequestError(
            'the body must be a JSON list of {caption, time, position} objects or {"segments": [...]}, '
            f"got {type(body).__name__}",
            field="body",
        )
    if not isinstance(body, list):
        raise InvalidRequestError(
            f"field 'segments' must be a list of {{caption, time, position}} objects, got {type(body).__name__}",
            field="segments",
        )
    return body


def parse_segments(entries: Sequence[Any]) -> list[PostedSegment]:
    """Validate every entry (all or nothing: one bad entry refuses the request, naming it) and
    give each its id; an entry repeated within the request is kept once."""
    if not entries:
        raise InvalidRequestError(
            "no segments given: post at least one {caption, time, position}", field="segments"
        )
    if len(entries) > MAX_SEGMENTS_PER_REQUEST:
        raise InvalidRequestError(
            f"{len(entries)} segments in one request; post at most {MAX_SEGMENTS_PER_REQUEST} per request",
            field="segments",
        )
    out: dict[str, PostedSegment] = {}
    for i, entry in enumerate(entries):
        where = f"segments[{i}]"
        if isinstance(entry, dict) and (unknown := set(entry) - ENTRY_FIELDS):
            raise InvalidRequestError(
                f"{where}: unknown field(s) {sorted(unknown)[:5]}; an entry has {sorted(ENTRY_FIELDS)}",
                field=f"{where}.{sorted(unknown)[0]}",
            )
        try:
            t, start, end, xyz, yaw, caption = parse_entry(entry, where)
        except RecordingError as exc:
            raise InvalidRequestError(str(exc), field=where) from exc
        recording = _recording(entry.get("recording", DEFAULT_RECORDING), where)
        key = json.dumps([recording, t, start, end, list(xyz), yaw, caption])
        sid = content_id(recording, [key])
        out.setdefault(sid, PostedSegment(sid, slug(recording), t, start, end, xyz, yaw, caption))
    return list(out.values())


def _recording(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip() or len(value) > MAX_RECORDING_CHARS:
        raise InvalidRequestError(
            f"{where}: field 'recording' must be a non-empty name of at most {MAX_RECORDING_CHARS} "
            f"characters, got {value!r:.60}",
            field=f"{where}.recording",
        )
    return value.strip()


__all__ = [
    "DEFAULT_RECORDING",
    "MAX_SEGMENTS_PER_REQUEST",
    "PostedSegment",
    "parse_segments",
    "unwrap",
]
