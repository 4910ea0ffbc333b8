"""Caption-only recordings: a JSON list of captioned, positioned segments built elsewhere.

Each entry (the layout ReMEmbR-style preprocessing writes)::

    {"caption": "a red vending machine by the stairs", "time": 1700000012.5,
     "position": [3.2, -1.0, 0.0], "start_time": 1700000011.0, "end_time": 1700000014.0}

``position`` may have two numbers (z = 0); ``start_time``/``end_time`` default to ``time``;
an optional ``yaw`` (or ``theta``) in radians is kept. The file may also be an object with the
list under ``"segments"``. Entries become one segment each, sorted by time. An entry whose values
no memory can hold (see :mod:`metamemory.validate`) is left out and counted in ``rejected``.

A segment's id is ``<recording id>-<entry key>``, the key a digest of what the memory stores of the
entry (:func:`entry_key`: its caption, span, position and yaw; the representative ``time`` is not
stored, the segment's time is its span's middle). So an entry keeps its id wherever entries are
inserted around it, a file edited anywhere adds just the entries the memory does not hold yet
(:mod:`metamemory.building.resume`), and an entry that repeats another is one segment.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .. import jsonio
from ..errors import RecordingError
from ..types import Frame, Segment
from ..validate import InvalidValueError, check_caption, check_position, check_span, check_time, check_yaw
from .base import Recording
from .poses import content_id


def _number(entry: dict[str, Any], key: str, where: str, default: float | None = None) -> Any:
    value = entry.get(key, default)
    if value is None:
        raise RecordingError(f"{where}: missing field {key!r}.")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RecordingError(f"{where}: field {key!r} must be a finite number, got {value!r:.40}.")
    return value


#: the version of caption segment ids memory.json records (a recording's ``segment_ids``); version 1
#: (a recording entry without the field) named a segment by its index in the time-sorted file
CONTENT_IDS = 2


def entry_key(
    start: float, end: float, xyz: tuple[float, float, float], yaw: float, caption: str
) -> str:
    """12 hex chars of sha1 over what a memory stores of an entry (the same for the stored row)."""
    fields = [float(start), float(end), *(float(v) for v in xyz), float(yaw), caption]
    return hashlib.sha1(json.dumps(fields).encode("utf-8")).hexdigest()[:12]


def parse_entry(
    entry: Any, where: str, cuts: list[str] | None = None
) -> tuple[float, float, float, tuple[float, float, float], float, str]:
    """``(time, start, end, position, yaw, caption)`` of one entry, or a RecordingError naming it.

    Values are checked by :mod:`metamemory.validate` (an out-of-range one raises its
    :class:`~metamemory.validate.InvalidValueError`); a caption too long is cut and ``where``
    appended to ``cuts``."""
    if not isinstance(entry, dict):
        raise RecordingError(
            f"{where}: expected an object with caption, time and position, got {type(entry).__name__}."
        )
    caption = entry.get("caption")
    if not isinstance(caption, str) or not caption.strip():
        raise RecordingError(f"{where}: field 'caption' must be a non-empty string, got {caption!r:.60}.")
    raw_t = _number(entry, "time", where)
    raw_start = _number(entry, "start_time", where, raw_t)
    raw_end = _number(entry, "end_time", where, raw_t)
    pos = entry.get("position")
    if (
        not isinstance(pos, list | tuple)
        or len(pos) not in (2, 3)
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in pos)
    ):
        raise RecordingError(f"{where}: field 'position' must be [x, y] or [x, y, z] numbers, got {pos!r:.60}.")
    yaw_key = "yaw" if "yaw" in entry else "theta"
    raw_yaw = _number(entry, yaw_key, where, 0.0)
    if raw_end < raw_start:
        raise RecordingError(f"{where}: end_time {raw_end} is before start_time {raw_start}.")
    t = check_time(raw_t, f"{where} time")
    start, end = check_span(raw_start, raw_end, where)
    xyz = check_position(pos, f"{where} position")
    yaw = check_yaw(raw_yaw, where)
    text, cut = check_caption(caption, where)
    if cut and cuts is not None:
        cuts.append(where)
    return t, start, end, xyz, yaw, text


class CaptionsRecording(Recording):
    """Ready-captioned segments from a JSON file; :meth:`frames` yields nothing."""

    format = "captions"

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        if not path.is_file():
            raise RecordingError(f"{path}: captions file not found.")
        data = path.read_bytes()
        try:
            doc = jsonio.loads(data)
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise RecordingError(f"{path}: not valid JSON ({err}).") from err
        if isinstance(doc, dict) and isinstance(doc.get("segments"), list):
            doc = doc["segments"]
        if not isinstance(doc, list):
            raise RecordingError(
                f"{path}: expected a JSON list of {{caption, time, position}} entries, got {type(doc).__name__}."
            )
        if not doc:
            raise RecordingError(f"{path}: the captions file has no entries.")
        entries, rejected, cuts = [], [], []
        for i, e in enumerate(doc):
            try:
                entries.append(parse_entry(e, f"{path} (entry {i})", cuts))
            except InvalidValueError as exc:  # a value no memory can hold: left out, counted
                rejected.append(str(exc))
        if not entries:
            raise RecordingError(f"{rejected[0]}; no entry of the captions file can be stored.")
        entries.sort(key=lambda e: (e[0], e[1]))
        # an entry the memory would store as another (the same in every stored field) is one segment
        unique = {entry_key(*e[1:]): e for e in reversed(entries)}  # the earliest one kept
        #: entries that repeat an earlier one in every stored field (stored once)
        self.duplicates = len(entries) - len(unique)
        self._entries = sorted(unique.items(), key=lambda ke: (ke[1][0], ke[1][1]))
        super().__init__(path, content_id(path.stem, [data]))
        self.rejected = rejected
        self.captions_cut = len(cuts)

    def __len__(self) -> int:
        return len(self._entries)

    def item_keys(self) -> list[str]:
        """Each entry, in time order, as its fields print: entries appended later in time sort last."""
        return [repr(e) for _, e in self._entries]

    def time_span(self) -> tuple[float, float]:
        return min(e[1] for _, e in self._entries), max(e[2] for _, e in self._entries)

    def segment_count(self, seconds: float) -> int:
        return len(self._entries)  # one segment per entry, whatever ``seconds``

    def frames(self) -> Iterator[Frame]:
        return iter(())

    def segments(self, seconds: float = 3.0) -> Iterator[Segment]:
        """One segment per entry, in time order, named by its :func:`entry_key` (``seconds`` does
        not apply)."""
        for i, (key, (_t, start, end, xyz, yaw, caption)) in enumerate(self._entries):
            yield Segment(self.id, i, start, end, xyz, yaw, frames=[], caption=caption, key=key)
