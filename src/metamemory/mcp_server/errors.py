"""How a failure of the service reaches an MCP client: a tool error with one clear message.

A :class:`~metamemory.errors.MetamemoryError` (and a ``ValueError``, what the service raises for
arguments it refuses) already says what to do, so its message goes to the client, scrubbed of
registered secrets (an endpoint may echo the API key back in an error). Anything else is a bug or
an environment failure: the client gets its type and the tool's name, never a traceback, and the
server's log (stderr) gets the message; the traceback only with ``-v``.
"""

from __future__ import annotations

import json
import logging
import traceback
from collections.abc import Callable
from typing import Any, TypeVar

from mcp.server.mcpserver.exceptions import ToolError
from pydantic import BaseModel, ValidationError

from ..errors import MetamemoryError
from ..redact import scrub

log = logging.getLogger("metamemory.mcp")

#: longest error message sent to a client (a model reads it; a page of text helps nobody)
MAX_MESSAGE_CHARS = 1000

M = TypeVar("M", bound=BaseModel)


def client_message(text: str) -> str:
    """``text`` as a client may see it: secrets masked, bounded in length."""
    text = scrub(text).strip() or "failed without a message"
    return text if len(text) <= MAX_MESSAGE_CHARS else text[: MAX_MESSAGE_CHARS - 1] + "…"


def plain_json(value: Any) -> Any:
    """``value`` as plain JSON data: numpy scalars and arrays (which ``Answer.to_json`` may hold)
    become numbers and lists, tuples become lists; anything else unserialisable becomes its str."""

    def default(obj: Any) -> Any:
        tolist = getattr(obj, "tolist", None)  # numpy scalars and arrays, without importing numpy
        return tolist() if callable(tolist) else str(obj)

    return json.loads(json.dumps(value, default=default))


def call_service(tool: str, model: type[M], fn: Callable[[], Any]) -> M:
    """Run ``fn`` (a service call) and check its result against ``model``; a failure becomes a
    :class:`ToolError`, which the SDK returns to the client as an ``isError`` result."""
    try:
        result = fn()
    except ToolError:
        raise
    except (MetamemoryError, ValueError) as exc:  # the SDK logs it (INFO, no traceback)
        raise ToolError(client_message(str(exc))) from None
    except Exception as exc:
        raise _internal(tool, exc, "failed") from None
    try:
        return model.model_validate(plain_json(result))
    except (ValidationError, TypeError, ValueError) as exc:
        raise _internal(tool, exc, "got a result of an unexpected shape from the memory service") from None


def _internal(tool: str, exc: BaseException, what: str) -> ToolError:
    """Log ``exc`` (scrubbed; the traceback at DEBUG) and return the error the client may see."""
    log.error("%s %s: %s: %s", tool, what, type(exc).__name__, client_message(str(exc)))
    if log.isEnabledFor(logging.DEBUG):  # formatted here: a traceback's text escapes the log filter
        log.debug("%s", scrub("".join(traceback.format_exception(exc))))
    return ToolError(
        f"internal error: {tool} {what} ({type(exc).__name__}); the server's log has the details"
    )
