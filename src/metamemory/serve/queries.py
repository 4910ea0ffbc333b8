"""Reading a served memory: memories as JSON, listing and filtering them, checking ids and points.

Pure functions over a :class:`~metamemory.store.base.MemoryStore`; :class:`.service.MemoryService`
adds the locking and the limits' defaults.
"""

from __future__ import annotations

import math
import re
import unicodedata
from typing import TYPE_CHECKING, Any
from urllib.parse import quote

from .errors import InvalidRequestError

if TYPE_CHECKING:
    from ..store.base import MemoryStore
    from ..types import MemoryRecord

#: the most memories one page of a listing holds
MAX_PAGE = 500
#: the most text matches a text-filtered listing ranks (its ``total`` says if it was reached)
MAX_TEXT_MATCHES = 10_000
#: the longest text filter accepted
MAX_TEXT_CHARS = 500
#: the farthest a point may lie from the origin, per axis, in metres (farther is a mistake, and its
#: squared distances overflow)
MAX_COORDINATE = 1e7
#: what a memory id may look like: ids are ``<recording slug>-<index or hash>``; anything with a
#: slash, a backslash, a leading dot or ``..`` is refused before it reaches the store or a path
#: ids are ASCII, so this is also the store's limit in bytes (metamemory.store.rows.MAX_ID_BYTES)
MAX_ID_CHARS = 128
MEMORY_ID = re.compile(rf"^[A-Za-z0-9_][A-Za-z0-9._-]{{0,{MAX_ID_CHARS - 1}}}$")


def check_id(memory_id: Any) -> str:
    """``memory_id`` if it can name a stored memory, else an InvalidRequestError (never a path)."""
    if not isinstance(memory_id, str) or not MEMORY_ID.match(memory_id) or ".." in memory_id:
        raise InvalidRequestError(
            f"{str(memory_id)[:80]!r} is not a memory id: ids are letters, digits, '.', '_' and '-' "
            "(e.g. main-000012), as GET /v1/memories lists them",
            field="id",
        )
    return memory_id


def check_point(value: Any, field: str) -> tuple[float, float] | None:
    """``value`` as an (x, y) of finite numbers within :data:`MAX_COORDINATE` (a z is dropped),
    None for None."""
    if value is None:
        return None
    ok = isinstance(value, list | tuple) and len(value) in (2, 3)
    if ok and all(
        isinstance(v, int | float)
        and not isinstance(v, bool)
        and math.isfinite(v)
        and abs(v) <= MAX_COORDINATE
        for v in value
    ):
        return float(value[0]), float(value[1])
    raise InvalidRequestError(
        f"field {field!r} must be [x, y] in metres (finite numbers within ±{MAX_COORDINATE:g}), got {value!r:.80}",
        field=field,
    )


def parse_numbers(text: str, n: int, field: str, example: str) -> list[float]:
    """``n`` comma-separated finite numbers from a query parameter, else an error naming it."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise InvalidRequestError(
            f"parameter {field!r} must be {n} comma-separated numbers, e.g. {field}={example}; got {text!r:.80}",
            field=field,
        )
    return values


def image_url(memory_id: str) -> str:
    return f"/v1/memories/{quote(memory_id, safe='')}/image"


def memory_json(record: MemoryRecord, score: float | None = None) -> dict[str, Any]:
    """One memory as the API shows it: no embedding, the image as the URL path that serves it."""
    out: dict[str, Any] = {
        "id": record.id,
        "x": float(record.x),
        "y": float(record.y),
        "z": float(record.z),
        "yaw": float(record.yaw),
        "time": float(record.time),
        "start_time": float(record.start_time),
        "end_time": float(record.end_time),
        "caption": record.caption,
        "recording_id": record.recording_id,
        "image": image_url(record.id) if record.image_path else None,
    }
    if score is not None:
        out["score"] = float(score)
    return out


def check_page(limit: int, offset: int) -> None:
    if isinstance(limit, bool) or not isinstance(limit, int) or not 1 <= limit <= MAX_PAGE:
        raise InvalidRequestError(
            f"parameter 'limit' must be a whole number from 1 to {MAX_PAGE}, got {limit!r}", field="limit"
        )
    if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
        raise InvalidRequestError(
            f"parameter 'offset' must be a whole number >= 0, got {offset!r}", field="offset"
        )


def check_window(
    box: tuple[float, float, float, float] | None, time_min: float | None, time_max: float | None
) -> None:
    if box is not None:
        if len(box) != 4 or not all(isinstance(v, int | float) and math.isfinite(v) for v in box):
            raise InvalidRequestError(
                f"parameter 'box' must be min_x,min_y,max_x,max_y, got {box!r:.80}", field="box"
            )
        if box[0] > box[2] or box[1] > box[3]:
            raise InvalidRequestError(
                f"parameter 'box' must be min_x,min_y,max_x,max_y with min <= max, got {list(box)}",
                field="box",
            )
    for name, value in (("time_min", time_min), ("time_max", time_max)):
        if value is not None and not (isinstance(value, int | float) and math.isfinite(value)):
            raise InvalidRequestError(
                f"parameter {name!r} must be a finite number (unix seconds), got {value!r}", field=name
            )
    if time_min is not None and time_max is not None and time_min > time_max:
        raise InvalidRequestError(f"time_min {time_min} is after time_max {time_max}", field="time_min")


def search(
    store: MemoryStore,
    text: str | None,
    box: tuple[float, float, float, float] | None,
    time_min: float | None,
    time_max: float | None,
    limit: int,
    offset: int,
) -> dict[str, Any]:
    """Memories inside ``box`` and the time window, in time order; with ``text``, those whose
    caption matches it, best match first (BM25 where the store has a text index, else every word
    of ``text`` in the caption)."""
    import numpy as np

    from ..store.base import Filter

    check_page(limit, offset)
    check_window(box, time_min, time_max)
    if text is not None and (not isinstance(text, str) or len(text) > MAX_TEXT_CHARS):
        raise InvalidRequestError(
            f"parameter 'q' must be a text of at most {MAX_TEXT_CHARS} characters", field="q"
        )
    if text is not None and any(unicodedata.category(c) == "Cc" for c in text):
        raise InvalidRequestError("parameter 'q' must not contain control characters", field="q")
    text = text.strip() if text else None
    if text and getattr(store, "supports_text", False):
        window = Filter(
            *((box[0], box[2], box[1], box[3]) if box is not None else (None,) * 4), time_min, time_max
        )
        hits = store.search_text(text, MAX_TEXT_MATCHES, window)
        page = hits[offset : offset + limit]
        return {
            "total": len(hits),
            "truncated": len(hits) >= MAX_TEXT_MATCHES,
            "items": [memory_json(h.record, h.score) for h in page],
        }
    ids, xyz, times = store.positions()
    keep = np.ones(len(ids), dtype=bool)
    if box is not None:
        keep &= (xyz[:, 0] >= box[0]) & (xyz[:, 0] <= box[2]) & (xyz[:, 1] >= box[1]) & (xyz[:, 1] <= box[3])
    if time_min is not None:
        keep &= times >= time_min
    if time_max is not None:
        keep &= times <= time_max
    selected = [i for i, k in zip(ids, keep.tolist(), strict=True) if k]
    if text:  # no text index: a plain word filter over the captions
        words = text.lower().split()
        all_ids, captions = store.captions()
        by_id = dict(zip(all_ids, captions, strict=True))
        selected = [i for i in selected if all(w in by_id.get(i, "").lower() for w in words)]
    page_ids = selected[offset : offset + limit]
    return {
        "total": len(selected),
        "truncated": False,
        "items": [memory_json(r) for r in store.get(page_ids)],
    }


__all__ = [
    "MAX_PAGE",
    "MAX_TEXT_CHARS",
    "MAX_TEXT_MATCHES",
    "check_id",
    "check_point",
    "image_url",
    "memory_json",
    "parse_numbers",
    "search",
]
