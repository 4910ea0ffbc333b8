"""The errors of a served memory, each with the HTTP status and the short code the API reports.

They are :class:`~metamemory.errors.MetamemoryError`\\ s, so the CLI and the MCP server can show
them as one line; the HTTP app (:mod:`.app`) turns them into ``{"error": code, "detail": text}``
with their ``status``. ``field`` names the request field at fault, when one is.
"""

from __future__ import annotations

from typing import Any

from ..errors import MetamemoryError


class ServiceError(MetamemoryError):
    """A request the service cannot serve as asked."""

    status = 400
    code = "bad_request"

    def __init__(self, detail: str, *, field: str | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.field = field


class InvalidRequestError(ServiceError):
    """A field of the request is missing or malformed (the caller must change it)."""

    status = 422
    code = "invalid_request"


class UnknownMemoryError(ServiceError, KeyError):
    """No stored memory has this id (also a KeyError, as a mapping lookup would raise)."""

    status = 404
    code = "unknown_memory"

    def __str__(self) -> str:  # KeyError would quote the message
        return self.detail


class NoImageError(ServiceError):
    """The memory exists but has no tile image (caption-only memories have none)."""

    status = 404
    code = "no_image"


class NoRouteError(ServiceError):
    """The two points lie on parts of the map the recordings never joined, or the map is empty."""

    status = 404
    code = "no_route"


class BusyError(ServiceError):
    """Every ask worker is busy and the queue is full: try again shortly."""

    status = 503
    code = "busy"


class AskFailedError(ServiceError):
    """A question failed with an error (a model endpoint down, an unreadable reply)."""

    status = 502
    code = "ask_failed"


class IngestFailedError(ServiceError):
    """Posted segments could not be stored (the embedder or the store failed); nothing of the
    request is acknowledged, and posting it again is safe."""

    status = 502
    code = "ingest_failed"


class NoVLMError(ServiceError):
    """Frames were posted to a server without a VLM to caption them."""

    status = 409
    code = "no_vlm"


class ClosedError(ServiceError):
    """The service was closed (the server is shutting down)."""

    status = 503
    code = "closed"


#: the shape of every error reply, as the OpenAPI document states it
ERROR_SCHEMA: dict[str, Any] = {
    "title": "Error",
    "type": "object",
    "required": ["error", "detail"],
    "properties": {
        "error": {"type": "string", "description": "a short code, e.g. invalid_request"},
        "detail": {"type": "string", "description": "what went wrong and what to do"},
        "field": {"type": "string", "description": "the request field at fault, when one is"},
    },
}


def document_errors(app: Any) -> None:
    """Make ``app``'s OpenAPI document describe its 422 replies as they are ({error, detail,
    field}), not as FastAPI's default list of validation errors, which the app never sends."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = build()
            schema.setdefault("components", {}).setdefault("schemas", {})["HTTPValidationError"] = ERROR_SCHEMA
            schema["components"]["schemas"].pop("ValidationError", None)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi


__all__ = [
    "ERROR_SCHEMA",
    "document_errors",
    "AskFailedError",
    "BusyError",
    "ClosedError",
    "IngestFailedError",
    "InvalidRequestError",
    "NoImageError",
    "NoRouteError",
    "NoVLMError",
    "ServiceError",
    "UnknownMemoryError",
]
