"""JSON reading that fails cleanly on hostile nesting.

Python's ``json`` recurses once per nesting level and raises ``RecursionError`` (a traceback, not an
error a user can act on) on input nested about a thousand levels deep. :func:`loads` turns that
into a :class:`json.JSONDecodeError`, which every reader here already reports as "not readable
JSON" with what to do.
"""

from __future__ import annotations

import json
from typing import Any


def loads(text: str | bytes) -> Any:
    """``json.loads``, with too-deep nesting raised as :class:`json.JSONDecodeError`."""
    try:
        return json.loads(text)
    except RecursionError:
        doc = text if isinstance(text, str) else text.decode("utf-8", "replace")
        raise json.JSONDecodeError("nested too deeply (beyond Python's recursion limit)", doc, 0) from None
