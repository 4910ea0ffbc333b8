"""Serving the MCP server: over stdio (an agent host spawns ``metamemory mcp``) or as an ASGI app
for MCP's streamable HTTP transport, for the HTTP server to mount at ``/mcp``.

Mounting :func:`mcp_asgi_app` in a FastAPI/Starlette app — two things the SDK requires:

1. **Its session manager must run in the host app's lifespan.** Starlette never runs the lifespan
   of a mounted app, and without it every MCP request fails ("Task group is not initialized").
2. **One app per host app, started once.** The SDK's session manager cannot be restarted; build
   a new app (cheap) for each host app instance.

.. code-block:: python

    from contextlib import asynccontextmanager
    from fastapi import FastAPI
    from metamemory.mcp_server import mcp_asgi_app

    mcp_app = mcp_asgi_app(service)          # service: an open MemoryService, closed by its owner

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        async with mcp_app.session_manager.run():
            yield

    app = FastAPI(lifespan=lifespan)
    app.add_route("/mcp", mcp_app)           # POST/GET/DELETE /mcp, what clients are configured with
    app.mount("/mcp", mcp_app)               # and /mcp/ (else Starlette redirects it to /mcp)

The app answers on whatever path reaches it, so either line alone works too: with only
``mount``, Starlette answers ``/mcp`` with a 307 to ``/mcp/`` (the SDK's client follows it; not
every client may); with only ``add_route``, ``/mcp/`` is redirected to ``/mcp``. Run on its own
(``uvicorn`` on ``mcp_asgi_app(service)``), the app enters its session manager itself. The app
never closes the service: its owner does, after the host app has shut down.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import AsyncIterator

import anyio
from mcp.server.streamable_http_manager import StreamableHTTPASGIApp, StreamableHTTPSessionManager
from mcp.server.transport_security import TransportSecuritySettings
from starlette.applications import Starlette
from starlette.routing import Mount

from .app import build_mcp
from .protocol import MemoryServiceLike

log = logging.getLogger("metamemory.mcp")


def run_stdio(service: MemoryServiceLike) -> None:
    """Serve ``service`` over stdin/stdout until the client closes stdin (or Ctrl-C).

    stdout carries the protocol: file descriptor 1 points at stderr while it serves (as the SDK's
    own stdio transport does), so a stray print, or a native library's output, cannot corrupt a
    message; logs go to stderr. Lines that are not one JSON-RPC message are answered as JSON-RPC
    requires (:mod:`.lines`), which the SDK's transport does not do.
    """
    import os

    from mcp.server.stdio import stdio_server

    from .lines import FilteredLines

    server = build_mcp(service)
    lowlevel = server._lowlevel_server  # what MCPServer.run_stdio_async runs, given our streams
    saved = os.dup(1)  # the protocol's stdout (restored at the end)
    os.dup2(2, 1)  # anything else this process writes to fd 1 goes to stderr
    try:
        out = anyio.wrap_file(open(os.dup(saved), "w", encoding="utf-8", newline="\n", closefd=True))  # noqa: SIM115
        raw_in = anyio.wrap_file(open(os.dup(0), encoding="utf-8", errors="replace", closefd=True))  # noqa: SIM115

        async def serve() -> None:
            try:
                async with stdio_server(stdin=FilteredLines(raw_in, out), stdout=out) as (read, write):  # type: ignore[arg-type]
                    await lowlevel.run(read, write, lowlevel.create_initialization_options())
            finally:
                await raw_in.aclose()
                await out.aclose()

        anyio.run(serve)
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class McpHttpApp(Starlette):
    """The streamable-HTTP ASGI app of :func:`mcp_asgi_app`; see the module docstring for how to
    mount it. ``session_manager.run()`` is the context the host app's lifespan must enter."""

    def __init__(self, session_manager: StreamableHTTPSessionManager) -> None:
        self.session_manager = session_manager

        @contextlib.asynccontextmanager
        async def lifespan(_: Starlette) -> AsyncIterator[None]:
            async with session_manager.run():  # only when run on its own; a mount is not started
                yield

        # Mount("") matches every path, so the app works under mount() and add_route() alike
        super().__init__(routes=[Mount("", app=StreamableHTTPASGIApp(session_manager))], lifespan=lifespan)


def mcp_asgi_app(
    service: MemoryServiceLike,
    *,
    stateless: bool = True,
    json_response: bool = False,
    host: str = "127.0.0.1",
    transport_security: TransportSecuritySettings | None = None,
) -> McpHttpApp:
    """The MCP server over ``service`` as a streamable-HTTP ASGI app (see the module docstring).

    ``stateless`` (default): every request stands alone, as the SDK's stateless mode serves it —
    no session table, no idle timeout, and any worker process can answer any request; these tools
    never call back into the client, so sessions buy nothing. ``json_response``: plain JSON replies
    instead of one-event SSE streams. ``host`` is where the HTTP server listens: for 127.0.0.1,
    localhost or ::1 the SDK's DNS-rebinding protection is on (Host and Origin must be local), as
    in the SDK's own app; pass ``transport_security`` to set it yourself, e.g. for a public host.
    """
    server = build_mcp(service)
    # The SDK's own builder sets up the session manager (security defaults included); its app
    # routes only one fixed path, so it is replaced by a path-agnostic one around that manager.
    server.streamable_http_app(
        streamable_http_path="/",
        stateless_http=stateless,
        json_response=json_response,
        host=host,
        transport_security=transport_security,
    )
    return McpHttpApp(server.session_manager)
