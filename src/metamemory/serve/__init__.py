"""Serving a memory over HTTP: ``metamemory serve`` and its client.

- :mod:`.service`: :class:`MemoryService`, the one owner of an opened memory in a server process
  (models loaded once, asks in a bounded pool, segments appended durably, thread-safe); the HTTP
  app and the MCP server are thin layers over it;
- :mod:`.app`: the FastAPI app (:func:`create_app`), the ``/v1`` API and its JSON errors;
- :mod:`.guards`: the bearer token and the request body limit, as ASGI middleware;
- :mod:`.security`: which hosts are loopback, reading a token file (standard library only);
- :mod:`.ingest`, :mod:`.queries`, :mod:`.errors`: posted segments, reads, and the API's errors;
- :mod:`.client`: :class:`RemoteMemory`, asking a running server with the standard library only.

Names are imported on first use: the client (``ask --server``) must not pay for FastAPI, numpy
or the store.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .app import create_app
    from .client import RemoteMemory
    from .service import MemoryService

_EXPORTS = {"MemoryService": ".service", "RemoteMemory": ".client", "create_app": ".app"}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["MemoryService", "RemoteMemory", "create_app"]
