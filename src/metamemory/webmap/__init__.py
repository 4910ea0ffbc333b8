"""The live web map served at ``/`` by ``metamemory serve``: one static page, no dependencies.

``static/index.html``, ``app.js`` and ``style.css`` are written small and shipped in the package
(no CDN, no build step: the page works with no network beyond the server). The page reads the
HTTP API under ``/v1`` (memories, status, ask, memory images), so it needs nothing server-side but
these files: :func:`mount_webmap` adds ``/`` (the page) and ``/web/*`` (its assets) to an app.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

STATIC_DIR = Path(__file__).resolve().parent / "static"


def mount_webmap(app: Any) -> None:
    """Serve the page at ``/`` and its assets at ``/web/`` on a Starlette / FastAPI ``app``."""
    from starlette.responses import FileResponse
    from starlette.staticfiles import StaticFiles

    index = STATIC_DIR / "index.html"

    async def page(request: Any) -> FileResponse:
        return FileResponse(index, media_type="text/html")

    app.add_route("/", page, methods=["GET"], include_in_schema=False)
    app.mount("/web", StaticFiles(directory=STATIC_DIR), name="web")
