"""Reading a time a person or a model wrote: ISO 8601 or unix seconds, in one place.

Used by ``--now`` (:func:`metamemory.language.timeref.parse_now`) and by the tools' ``after`` /
``before`` bounds (:mod:`metamemory.tools.timebounds`), which word their own errors.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime, tzinfo

_ZONED = re.compile(r"(?P<iso>.+?)(?:\[(?P<b>[\w/+-]+)\]|\s+(?P<s>[A-Za-z_]+/[\w/+-]+|UTC))?")


def parse_time(text: str) -> datetime:
    """``text`` as a zone-aware datetime: unix seconds, or ISO 8601 with or without a zone (naive
    is UTC; a zone name may follow in brackets or after a space, ``2026-12-15T17:00[Europe/Paris]``).
    Raises ValueError saying why it is not a time."""
    text = str(text).strip()
    try:
        return datetime.fromtimestamp(float(text), UTC)
    except (ValueError, OverflowError, OSError):
        pass
    m = _ZONED.fullmatch(text)
    zone_name = (m.group("b") or m.group("s")) if m else None
    parsed = datetime.fromisoformat(m.group("iso") if m else text)
    zone = zone_named(zone_name) if zone_name else None
    if zone is not None:
        return parsed.replace(tzinfo=zone) if parsed.tzinfo is None else parsed.astimezone(zone)
    return parsed if parsed.tzinfo is not None else parsed.replace(tzinfo=UTC)


def zone_named(name: str) -> tzinfo:
    """The time zone called ``name`` ("UTC" or an IANA name); ValueError for an unknown one."""
    from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

    if name.upper() == "UTC":
        return UTC
    try:
        return ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError):
        raise ValueError(f"unknown time zone {name!r}") from None
