"""The whole served app: the HTTP API, the MCP server at ``/mcp`` and the live web map at ``/``.

:func:`create_app` builds the API alone (what the API tests use); :func:`service_app` adds the two
sub-applications ``metamemory serve`` offers. The MCP app's session manager must run for as long
as the host app does, and Starlette never runs a mounted app's lifespan, so the host's lifespan
starts it. The web page is public (a page must load before it can send a token); everything it
reads is under ``/v1``, which keeps the token.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI

from .app import MCP_PATH, WEB_PATH, create_app, mount
from .service import MemoryService

#: where the page's scripts and styles are served (index.html names them as web/...)
WEB_ASSETS = "/web"


def service_app(
    service: MemoryService,
    *,
    token: str | None = None,
    cors_origins: list[str] | None = None,
    host: str = "127.0.0.1",
    mcp: bool = True,
    web: bool = True,
    allowed_hosts: list[str] | None = None,
) -> FastAPI:
    """The API over ``service``, with the MCP server (``mcp``) and the web map (``web``).

    ``host`` is where the server listens: the MCP transport's DNS-rebinding protection accepts
    only local Host headers when it is a loopback address (the SDK's default), and the API checks
    ``Host`` against it and ``allowed_hosts`` (:mod:`.origin`)."""
    app = create_app(
        service, token=token, cors_origins=cors_origins, bind_host=host, allowed_hosts=allowed_hosts
    )
    if mcp:
        _add_mcp(app, service, host)
    if web:
        _add_web(app)
    return app


def _add_web(app: FastAPI) -> None:
    from starlette.responses import FileResponse
    from starlette.staticfiles import StaticFiles

    from ..webmap import INDEX, STATIC_DIR

    async def page(request: Any) -> FileResponse:
        return FileResponse(INDEX, media_type="text/html")

    app.add_route(WEB_PATH, page, methods=["GET"], include_in_schema=False)
    app.state.public_paths.add(WEB_PATH)  # the page loads before it can send a token
    mount(app, WEB_ASSETS, StaticFiles(directory=STATIC_DIR), public=True)


def _add_mcp(app: FastAPI, service: MemoryService, host: str) -> None:
    from ..mcp_server import mcp_asgi_app

    mcp_app = mcp_asgi_app(service, host=host)
    app.add_route(MCP_PATH, mcp_app, methods=["GET", "POST", "DELETE"], include_in_schema=False)
    mount(app, MCP_PATH, mcp_app)  # "/mcp/" too (a mount alone answers "/mcp" with a redirect)
    inner = app.router.lifespan_context

    @asynccontextmanager
    async def lifespan(scope_app: Any) -> AsyncIterator[Any]:
        async with mcp_app.session_manager.run(), inner(scope_app) as state:
            yield state

    app.router.lifespan_context = lifespan
