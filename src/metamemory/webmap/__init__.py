"""The live web map served at ``/`` by ``metamemory serve``: one static page, no dependencies.

``static/index.html``, ``app.js`` and ``style.css`` are written small and shipped in the package
(no CDN, no build step: the page works with no network beyond the server). The page reads the
HTTP API under ``/v1`` (memories, status, ask, memory images), so the server needs nothing but these
files: :mod:`metamemory.serve.assemble` serves :data:`INDEX` at ``/`` and :data:`STATIC_DIR` at
``/web/``.
"""

from __future__ import annotations

from pathlib import Path

STATIC_DIR = Path(__file__).resolve().parent / "static"
INDEX = STATIC_DIR / "index.html"
