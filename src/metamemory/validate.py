"""The one check every value passes before it is stored or used as a position: a segment's
coordinates, times and caption; a question's stated position; ``--at`` / ``--from`` / ``--to``.

Why one home: a single coordinate of ``1e308`` accepted anywhere made every later ``ask`` and
``route`` fail (the spatial index overflows), and a time of ``1e15`` broke ``inspect`` (a year out
of range). Each entrance (the captions reader, ``build`` for every frame reader, ``POST
/v1/segments``, the frame spool, the CLI's positions) calls the functions here, so the bounds are
the same everywhere and nothing stored can break a later read.

Bounds:

- coordinates finite and within ``±world_bound()`` metres (default ``1e6``: a thousand
  kilometres; set ``METAMEMORY_WORLD_BOUND`` for a bigger world);
- times (unix seconds) finite and from 1970-01-01 to 2200-01-01;
- yaw finite;
- captions non-empty, cut to :data:`MAX_CAPTION_CHARS` characters (the cut is counted by the
  caller and reported in its summary, not raised as a Python warning).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from typing import Any

from .errors import MetamemoryError, RecordingError

log = logging.getLogger(__name__)

#: default bound on every coordinate, metres (override: ``METAMEMORY_WORLD_BOUND``)
DEFAULT_WORLD_BOUND = 1e6
WORLD_BOUND_ENV = "METAMEMORY_WORLD_BOUND"
#: earliest and latest accepted time, unix seconds (1970-01-01 and 2200-01-01, UTC)
MIN_TIME = 0.0
MAX_TIME = 7_258_118_400.0
#: longest caption kept; a longer one is cut (and the cut counted)
MAX_CAPTION_CHARS = 10_000


class InvalidValueError(RecordingError):
    """A value outside what a memory can hold: a non-finite or out-of-bound number, a bad time."""


def world_bound() -> float:
    """The coordinate bound in metres: ``$METAMEMORY_WORLD_BOUND`` or :data:`DEFAULT_WORLD_BOUND`."""
    raw = os.environ.get(WORLD_BOUND_ENV)
    if raw is None or not raw.strip():
        return DEFAULT_WORLD_BOUND
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise MetamemoryError(f"{WORLD_BOUND_ENV}={raw!r}: expected a positive number of metres, e.g. 1e6")
    return value


def _real(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        return float(value)
    except OverflowError:  # an int beyond float range
        return math.inf


def check_coordinate(value: Any, where: str, bound: float | None = None) -> float:
    """``value`` as a float: finite and within ``±bound`` (default :func:`world_bound`)."""
    bound = world_bound() if bound is None else bound
    v = _real(value)
    if v is None or not math.isfinite(v) or abs(v) > bound:
        raise InvalidValueError(
            f"{where}: {_show(value)} is not a coordinate; expected a finite number of metres within "
            f"±{bound:g} (set {WORLD_BOUND_ENV} for a bigger world)"
        )
    return v


def check_position(values: Any, where: str, bound: float | None = None) -> tuple[float, float, float]:
    """``[x, y]`` or ``[x, y, z]`` (z = 0) as a checked ``(x, y, z)``."""
    if not isinstance(values, Sequence) or isinstance(values, str) or len(values) not in (2, 3):
        raise InvalidValueError(f"{where}: expected [x, y] or [x, y, z] numbers, got {_show(values)}")
    xyz = [check_coordinate(v, f"{where}[{i}]", bound) for i, v in enumerate(values)]
    return (xyz[0], xyz[1], xyz[2] if len(xyz) == 3 else 0.0)


def check_point(x: Any, y: Any, where: str) -> tuple[float, float]:
    """A 2-D position given by a user (``--at``, ``--from``, a question's stated position)."""
    return check_coordinate(x, f"{where} x"), check_coordinate(y, f"{where} y")


def check_time(value: Any, where: str) -> float:
    """Unix seconds from 1970 to 2200."""
    v = _real(value)
    if v is None or not math.isfinite(v) or not MIN_TIME <= v <= MAX_TIME:
        raise InvalidValueError(
            f"{where}: {_show(value)} is not a time; expected unix seconds from {MIN_TIME:.0f} "
            f"(1970-01-01) to {MAX_TIME:.0f} (2200-01-01)"
        )
    return v


def check_yaw(value: Any, where: str) -> float:
    v = _real(value)
    if v is None or not math.isfinite(v):
        raise InvalidValueError(f"{where}: yaw must be a finite number of radians, got {_show(value)}")
    return v


def check_caption(value: Any, where: str) -> tuple[str, bool]:
    """The caption stripped and cut to :data:`MAX_CAPTION_CHARS`, and whether it was cut."""
    if not isinstance(value, str) or not value.strip():
        raise InvalidValueError(f"{where}: the caption must be a non-empty string, got {_show(value)}")
    text = value.strip()
    if len(text) <= MAX_CAPTION_CHARS:
        return text, False
    return text[:MAX_CAPTION_CHARS].rstrip(), True


def check_span(start: Any, end: Any, where: str) -> tuple[float, float]:
    """A checked ``(start, end)`` time span with ``end >= start``."""
    s, e = check_time(start, f"{where} start_time"), check_time(end, f"{where} end_time")
    if e < s:
        raise InvalidValueError(f"{where}: end_time {e} is before start_time {s}")
    return s, e


def check_segment(segment: Any) -> bool:
    """Check a :class:`~metamemory.types.Segment` in place (its caption cut if too long); raises
    :class:`InvalidValueError` naming it. Returns whether the caption was cut."""
    where = f"segment {segment.id}"
    check_span(segment.start_time, segment.end_time, where)
    check_position(segment.position, f"{where} position")
    check_yaw(segment.yaw, where)
    if segment.caption is None:
        return False
    segment.caption, cut = check_caption(segment.caption, where)
    return cut


def mappable(ids: list[str], xyz: Any, times: Any) -> tuple[list[str], Any, Any]:
    """The stored rows a map can hold: a row stored before values were checked at every entrance
    (a position of 1e308, a time of 1e15) is left out of the map, with a warning, not allowed to
    break every later ask."""
    import numpy as np

    xy = np.asarray(xyz, dtype=np.float64).reshape(len(ids), -1)[:, :2]
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    with np.errstate(all="ignore"):
        ok = np.isfinite(xy).all(axis=1) & (np.abs(xy) <= world_bound()).all(axis=1)
        ok &= np.isfinite(t) & (t >= MIN_TIME) & (t <= MAX_TIME)
    if ok.all():
        return ids, xyz, times
    log.warning(
        "%d stored memories have positions or times no map can hold (e.g. %s); they are left out of "
        "the map: delete them or rebuild the memory",
        int((~ok).sum()),
        ids[int(np.flatnonzero(~ok)[0])],
    )
    keep = np.flatnonzero(ok)
    return [ids[i] for i in keep], np.asarray(xyz)[keep], t[keep]


def _show(value: Any) -> str:
    try:
        text = repr(value)
    except ValueError:  # an int too long to print
        text = f"<a {type(value).__name__} too long to show>"
    return text if len(text) <= 40 else text[:37] + "..."


__all__ = [
    "DEFAULT_WORLD_BOUND",
    "MAX_CAPTION_CHARS",
    "MAX_TIME",
    "MIN_TIME",
    "WORLD_BOUND_ENV",
    "InvalidValueError",
    "check_caption",
    "check_coordinate",
    "check_point",
    "check_position",
    "check_segment",
    "check_span",
    "check_time",
    "check_yaw",
    "mappable",
    "world_bound",
]
