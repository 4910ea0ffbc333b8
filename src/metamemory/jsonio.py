"""JSON reading that fails cleanly on hostile nesting.

Python's ``json`` recurses once per nesting level and raises ``RecursionError`` (a traceback, not an
error a user can act on) on input nested about a thousand levels deep. :func:`loads` turns that
into a :class:`json.JSONDecodeError`, which every reader here already reports as "not readable
JSON" with what to do.

An integer literal too long for Python's ``int`` conversion limit (a "time" of 5,000 digits) is
read as a float (``inf`` when beyond range), so the value checks of :mod:`metamemory.validate`
refuse it by name instead of the reader dying on a ``ValueError``.
"""

from __future__ import annotations

import json
from typing import Any

#: longest integer literal read as an int (Python refuses to convert beyond 4300 digits)
_MAX_INT_DIGITS = 4000


def _int(literal: str) -> int | float:
    return int(literal) if len(literal) <= _MAX_INT_DIGITS else float(literal)


def loads(text: str | bytes) -> Any:
    """``json.loads``, with too-deep nesting raised as :class:`json.JSONDecodeError` and huge
    integers read as floats."""
    try:
        return json.loads(text, parse_int=_int)
    except RecursionError:
        doc = text if isinstance(text, str) else text.decode("utf-8", "replace")
        raise json.JSONDecodeError("nested too deeply (beyond Python's recursion limit)", doc, 0) from None
