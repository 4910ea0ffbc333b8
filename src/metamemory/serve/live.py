"""Segments a robot bridge cut and posted (frames + poses + a ``segment`` part, :mod:`.frames`).

A bridge (:mod:`metamemory.robot`) cuts its drive into the build's time bins itself and posts each
kept segment with the recording, the bin and the bins' origin. :class:`SpooledSegment` reads such
a spooled batch back as a recording of exactly that one segment, ``<recording>-<index>``, in the
recording the bridge names (format ``live``, appending, as a local bridge's), so the build
pipeline stores it under the id a local build gives it and skips it when it is already stored:
a segment sent again (a lost reply, a bridge restarted and fed the same drive) is stored once.

:func:`recording_state` tells a (re)starting bridge where its recording's bins start (recorded,
or named by a batch still waiting in the inbox) and how the memory segments, so it continues the
same bins; :func:`check_origin` refuses a segment whose bins start elsewhere.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..building.resume import DEFAULT_CONSOLIDATE, DEFAULT_SEGMENT_SECONDS
from ..recordings.base import Recording
from ..recordings.bins import make_segment
from ..recordings.folder import FolderRecording
from ..types import Segment
from . import frames
from .errors import ServiceError

if TYPE_CHECKING:
    from ..memory_dir import MemoryDir

#: the format a live recording is recorded as (a local bridge's :class:`~metamemory.robot.live.LiveRecording`)
LIVE_FORMAT = "live"


class OriginMismatchError(ServiceError):
    """A posted segment's bins start elsewhere than its recording's."""

    status = 409
    code = "origin_mismatch"


class SpooledSegment(Recording):
    """A spooled batch with a ``segment`` manifest entry, read as that one segment."""

    format = LIVE_FORMAT
    appends = True

    def __init__(self, folder: Path, segment: dict[str, Any]) -> None:
        super().__init__(Path("/live") / segment["recording"], segment["recording"])
        self._folder = FolderRecording(folder)
        self._segment = segment
        self.origin = float(segment["origin"])

    def segments(self, seconds: float = DEFAULT_SEGMENT_SECONDS) -> Iterator[Segment]:
        cut = make_segment(list(self._folder.frames()), self.id, int(self._segment["index"]))
        yield dataclasses.replace(cut, start_time=min(cut.start_time, float(self._segment["start_time"])))


def batch_recording(folder: Path) -> Recording:
    """The recording a spooled batch is: its one segment, or a frame folder the build cuts."""
    segment = frames.manifest_of(folder).get("segment")
    return SpooledSegment(folder, segment) if isinstance(segment, dict) else FolderRecording(folder)


def _spooled_origin(root: Path, recording: str) -> float | None:
    for batch, _ in frames.pending(root):
        segment = frames.manifest_of(root / frames.INBOX_DIR / batch).get("segment")
        if isinstance(segment, dict) and segment.get("recording") == recording:
            return float(segment["origin"])
    return None


def recording_state(memory: MemoryDir, recording: str) -> dict[str, Any]:
    """What a bridge needs to continue ``recording``: where its bins start (None: new), how many
    of its segments are stored, and the memory's segment length and consolidation choice."""
    entry = memory.recordings().get(recording, {})
    origin = entry.get("origin")
    if not isinstance(origin, int | float):
        origin = _spooled_origin(memory.root, recording)
    consolidate = memory.consolidate
    return {
        "id": recording,
        "origin": None if origin is None else float(origin),
        "format": entry.get("format"),
        "segments_stored": int(entry.get("segments_stored", 0)),
        "segment_seconds": memory.segment_seconds or DEFAULT_SEGMENT_SECONDS,
        "consolidate": DEFAULT_CONSOLIDATE if consolidate is None else bool(consolidate),
    }


def check_origin(memory: MemoryDir, segment: dict[str, Any]) -> None:
    """Refuse (409) a segment of a recording whose bins start elsewhere, before it is spooled."""
    known = recording_state(memory, segment["recording"])["origin"]
    if known is not None and abs(known - segment["origin"]) > 1e-6:
        raise OriginMismatchError(
            f"recording {segment['recording']!r} has its bins starting at t={known!r}, this segment "
            f"at t={segment['origin']!r}: its id would name another time span. Send it as another "
            "recording, or start the bridge with the origin GET /v1/recordings/{id} gives",
            field="segment.origin",
        )


__all__ = [
    "LIVE_FORMAT",
    "OriginMismatchError",
    "SpooledSegment",
    "batch_recording",
    "check_origin",
    "recording_state",
]
