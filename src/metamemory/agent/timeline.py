"""The time of a non-position answer: the asker's clock, what a kind answer holds, what is stored
in a time window, and a window as a line of text (:mod:`.temporal` and :mod:`.motion` share them)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime, tzinfo
from typing import TYPE_CHECKING, Any

import numpy as np

from ..language.timeref import iso
from ..types import BinaryValue, DurationValue, TimeValue

if TYPE_CHECKING:
    from ..tools.context import MemoryView


@dataclass(frozen=True)
class Clock:
    """The asker's ``now`` (zone-aware; its zone writes the answer's times), where it came from
    ("given", "question", "memory" or "system"), and a stated start of the trip (unix), if any."""

    now: datetime
    source: str
    started: float | None = None

    @property
    def zone(self) -> tzinfo:
        return self.now.tzinfo or UTC

    @property
    def unix(self) -> float:
        return self.now.timestamp()

    def time_value(self, t: float) -> TimeValue:
        """Unix time ``t`` as an answer: written in the asker's zone, counted back from now."""
        return TimeValue(t, iso(t, self.zone), (self.unix - t) / 60.0, iso(self.unix, self.zone))

    def duration_value(self, start: float, end: float) -> DurationValue:
        """The stretch ``start`` .. ``end`` (unix) as an answer in minutes, its ends in the asker's zone."""
        return DurationValue((end - start) / 60.0, start, end, iso(start, self.zone), iso(end, self.zone))


@dataclass
class KindResult:
    """What :func:`answer_kind` found: a value (None when unanswered, with ``reason``) and the
    memories it rests on."""

    value: TimeValue | DurationValue | BinaryValue | None
    evidence_ids: list[str] = field(default_factory=list)
    reasoning: str = ""
    reason: str = ""


def memory_span(memory: MemoryView) -> tuple[float, float] | None:
    """(first start_time, last end_time) of the stored segments (unix), None for an empty memory."""
    store = memory.store
    ids, _, _ = store.positions()
    if not len(ids):
        return None
    first, last = store.get([ids[0]]), store.get([ids[-1]])
    if not first or not last:
        return None
    return float(first[0].start_time), float(last[0].end_time)


def stored_between(memory: MemoryView, window: tuple[float, float]) -> tuple[list[str], Any, Any]:
    """The ids, (n, 3) positions and times of the stored segments whose time lies in ``window``
    (inclusive): ``positions()`` is sorted by time, so a binary search cuts the window out."""
    ids, xyz, times = memory.store.positions()
    lo = int(np.searchsorted(times, window[0], side="left"))
    hi = int(np.searchsorted(times, window[1], side="right"))
    return [str(i) for i in ids[lo:hi]], xyz[lo:hi], times[lo:hi]


def window_text(window: tuple[float, float], clock: Clock) -> str:
    """``window`` (unix) written in the asker's zone: "the start" and "now" for its open ends."""
    lo, hi = window
    a = "the start" if not math.isfinite(lo) else iso(lo, clock.zone)
    b = "now" if not math.isfinite(hi) else iso(hi, clock.zone)
    return f"{a} .. {b}"
