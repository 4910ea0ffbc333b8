"""Quoting untrusted text (a model's reply, a file's line) in an error message.

A reply of megabytes must not become a message of megabytes, and escape sequences in it must not
reach a terminal through a log line: :func:`clip` bounds and escapes it.
"""

from __future__ import annotations

from typing import Any

#: most characters of a model's reply an error message quotes
QUOTE_LIMIT = 300


def clip(text: Any, limit: int = QUOTE_LIMIT) -> str:
    """``text`` for an error message: at most ``limit`` characters, control characters escaped.

    A reply of megabytes must not become a message of megabytes, and escape sequences in it must
    not reach a terminal through a log line.
    """
    text = text if isinstance(text, str) else str(text)
    cut = text[:limit]
    if not cut.isprintable():
        cut = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in cut)
    return cut if len(text) <= limit else f"{cut}... ({len(text)} characters in all)"


__all__ = ["QUOTE_LIMIT", "clip"]
