"""JSON-RPC's answers to lines that are not one request, for the stdio transport.

The SDK's stdio transport stays silent on a line that is not JSON, on an object without
``method`` and on a batch array (it logs them and reads on), so a client waits for a reply that
never comes. JSON-RPC 2.0 requires one: ``-32700`` (parse error, ``id`` null) for text that is not
JSON, ``-32600`` (invalid request) for JSON that is no request object, and for a batch an array of
replies (MCP does not take batches: each element is refused as an invalid request, with its id).
:func:`malformed_reply` decides; :class:`FilteredLines` answers such lines itself and passes every
other line to the SDK unchanged.
"""

from __future__ import annotations

import json
from typing import Any

PARSE_ERROR = -32700
INVALID_REQUEST = -32600


def _error(code: int, message: str, request_id: Any = None) -> dict[str, Any]:
    rid = request_id if isinstance(request_id, str | int) and not isinstance(request_id, bool) else None
    return {"jsonrpc": "2.0", "id": rid, "error": {"code": code, "message": message}}


def malformed_reply(line: str) -> str | None:
    """The JSON-RPC error reply (one line of JSON) to ``line``, or None when the SDK should read it
    (a request, a notification, a response, or a blank line)."""
    if not line.strip():
        return None
    try:
        message = json.loads(line)
    except (ValueError, RecursionError):
        return json.dumps(_error(PARSE_ERROR, "Parse error: the line is not JSON; send one JSON-RPC object per line"))
    if isinstance(message, list):
        if not message:
            return json.dumps(_error(INVALID_REQUEST, "Invalid request: an empty batch"))
        why = "Invalid request: batches are not supported; send one JSON-RPC object per line"
        return json.dumps([_error(INVALID_REQUEST, why, m.get("id") if isinstance(m, dict) else None) for m in message])
    if not isinstance(message, dict):
        return json.dumps(_error(INVALID_REQUEST, "Invalid request: expected a JSON-RPC object"))
    if "method" in message or "result" in message or "error" in message:
        return None  # a request, notification or response: the SDK validates the rest
    return json.dumps(_error(INVALID_REQUEST, "Invalid request: no 'method'", message.get("id")))


class FilteredLines:
    """An async iterator over ``lines`` (an anyio text file) that answers malformed lines on
    ``reply`` (an anyio text file) and yields the others."""

    def __init__(self, lines: Any, reply: Any) -> None:
        self._lines = lines.__aiter__()
        self._reply = reply

    def __aiter__(self) -> FilteredLines:
        return self

    async def __anext__(self) -> str:
        while True:
            line = await self._lines.__anext__()
            answer = malformed_reply(line)
            if answer is None:
                return str(line)
            await self._reply.write(answer + "\n")
            await self._reply.flush()


__all__ = ["INVALID_REQUEST", "PARSE_ERROR", "FilteredLines", "malformed_reply"]
