"""metamemory as an MCP server (the official MCP Python SDK, 2.x): the tools ``ask``, ``route``,
``search_memories`` and ``memory_status`` over a memory service, served over stdio
(``metamemory mcp --memory MEM``) or as a streamable-HTTP ASGI app the HTTP server mounts at
``/mcp`` (:func:`mcp_asgi_app`; its module docstring says how).

:mod:`.protocol` is the one thing the server needs from the service; :mod:`.schemas` holds the
tools' typed arguments and results; :mod:`.app` registers the tools; :mod:`.errors` turns service
failures into tool errors; :mod:`.transports` serves them. Importing this package loads the SDK:
the CLI imports it only when ``metamemory mcp`` runs.
"""

from __future__ import annotations

from .app import build_mcp
from .protocol import MemoryServiceLike
from .transports import McpHttpApp, mcp_asgi_app, run_stdio

__all__ = ["McpHttpApp", "MemoryServiceLike", "build_mcp", "mcp_asgi_app", "run_stdio"]
