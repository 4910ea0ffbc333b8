"""The asker's stated position: "I am at [x, y, z]", "my position is x=3, y=-4", a bare [x, y]."""

from __future__ import annotations

import re

from .common import NUM, F

_COORD = (
    rf"[\[(]\s*(?P<b1>{NUM})\s*,\s*(?P<b2>{NUM})(?:\s*,\s*{NUM})?\s*[\])]"
    rf"|x\s*[=:]\s*(?P<k1>{NUM})\s*,?\s*y\s*[=:]\s*(?P<k2>{NUM})(?:\s*,?\s*z\s*[=:]\s*{NUM})?"
    rf"|(?<![\w.])(?P<u1>{NUM})\s*,\s*(?P<u2>{NUM})(?:\s*,\s*{NUM})?(?![\w])"
)
_POS_LEAD = (
    r"(?:(?:i\s+am|i'm|we\s+are|we're)\s+(?:currently\s+|now\s+|right\s+now\s+|standing\s+right\s+)?"
    r"(?:located\s+|standing\s+|positioned\s+|sitting\s+|waiting\s+|parked\s+)?(?:at|in|on|by)\s+"
    r"(?:(?:the\s+)?(?:position|location|coordinates?|point|spot)\s+)?"
    r"|(?:my|our)\s+(?:current\s+)?(?:position|location|coordinates?|pose)\s*(?:is|are|:|=)?\s*(?:at\s+)?"
    r"|(?:current\s+)?(?:position|location|coordinates?|pose)\s*[:=]?\s*(?=[\[(x])"
    r"|(?:(?:starting|start)\s+)?(?:from|at)\s+)"
)
_POS_STATED = re.compile(rf"{_POS_LEAD}(?:{_COORD})(?:\s+(?:now|currently|right\s+now))?", F)
# "[25.0, 5.0, 0.5] is where I am"
_POS_AFTER = re.compile(
    rf"(?:{_COORD})\s+(?:is\s+)?(?:where\s+(?:i|we)\s+(?:am|are)|my\s+(?:position|location))", F
)
# a bare coordinate must be bracketed or x=/y= keyed; "1, 2" alone is too ambiguous
_POS_BARE = re.compile(
    rf"[\[(]\s*(?P<b1>{NUM})\s*,\s*(?P<b2>{NUM})(?:\s*,\s*{NUM})?\s*[\])]"
    rf"|x\s*[=:]\s*(?P<k1>{NUM})\s*,?\s*y\s*[=:]\s*(?P<k2>{NUM})(?:\s*,?\s*z\s*[=:]\s*{NUM})?",
    F,
)


def _xy(m: re.Match[str]) -> tuple[float, float]:
    for a, b in (("b1", "b2"), ("k1", "k2"), ("u1", "u2")):
        if m.groupdict().get(a) is not None:
            return float(m.group(a)), float(m.group(b))
    raise AssertionError("coordinate regex matched without numbers")  # pragma: no cover


def extract_position(text: str) -> tuple[tuple[float, float] | None, str, bool]:
    """(position, text without it, whether it was introduced as the speaker's position).

    "I am at [x, y, z]" clauses are cut out; a coordinate that is not introduced as the speaker's
    position becomes "my position", so that "nearest to [3, 4]" still reads as a clause. z is dropped.
    """
    m = _POS_STATED.search(text) or _POS_AFTER.search(text)
    if m:
        return _xy(m), (text[: m.start()] + text[m.end() :]).strip(), True
    m = _POS_BARE.search(text)
    if m:
        return _xy(m), (text[: m.start()] + "my position" + text[m.end() :]).strip(), False
    return None, text, False
