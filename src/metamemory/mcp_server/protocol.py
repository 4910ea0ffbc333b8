"""What the MCP server needs from the memory service: the five methods of
:class:`metamemory.serve.service.MemoryService`, as a Protocol.

The server depends on this shape only, so tests (and the HTTP server) can hand it any object
that has these methods; the real service is opened by the CLI. No SDK import here: the HTTP
server can import the Protocol without loading the MCP stack.
"""

from __future__ import annotations

from typing import Any, Protocol


class MemoryServiceLike(Protocol):
    """A memory behind a service: answers questions, routes, searches and reports its state.

    Every method returns plain JSON-shaped data (the dicts ``metamemory ask --json`` and
    ``route --json`` print, ``{"total", "items"}`` for a search) and raises
    :class:`~metamemory.errors.MetamemoryError` for a failure a caller can act on.
    """

    def ask(self, question: str, at: tuple[float, float] | None = None) -> dict[str, Any]: ...

    def route(self, start: tuple[float, float], end: tuple[float, float]) -> dict[str, Any]: ...

    def search(
        self,
        text: str | None = None,
        box: Any = None,
        time_min: float | None = None,
        time_max: float | None = None,
        limit: int = 50,
        offset: int = 0,
    ) -> dict[str, Any]: ...

    def status(self) -> dict[str, Any]: ...

    def close(self) -> None: ...
