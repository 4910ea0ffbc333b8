"""The HTTP API of a served memory: FastAPI over one :class:`~.service.MemoryService`.

Routes (all JSON; the OpenAPI document is at ``/openapi.json``, the interactive docs at ``/docs``):

- ``POST /v1/ask`` ``{"question", "at"?: [x, y], "map"?: true}`` -> exactly what ``metamemory ask --json``
  prints (with ``map``: plus ``"cognitive_map"``, the last map MI drew as a PNG data URL, or null);
- ``GET /v1/route?from=x,y&to=x,y`` -> exactly what ``metamemory route --json`` prints;
- ``GET /v1/memories?box=&time_min=&time_max=&q=&limit=&offset=`` -> ``{"total", "truncated", "items"}``;
- ``GET /v1/memories/{id}`` and ``GET /v1/memories/{id}/image`` (the JPEG tile);
- ``POST /v1/segments`` (a captions-file list, or ``{"segments": [...]}``) -> ids added / already stored;
  or multipart frames + ``poses`` (server with ``--vlm``) -> 202, spooled, captioned in the background;
- ``GET /v1/status``; ``GET /healthz`` (open even with a token: for load balancers).

Every error is ``{"error": code, "detail": what to do, "field"?: the field at fault}`` with a 4xx
status for a bad request (FastAPI's 422 shape is replaced), 502 when a model backend failed, 503
when busy, and a JSON 500, logged without secrets, for anything unexpected. Every body passes
:func:`metamemory.redact.scrub` on its way out.

Extending it (the hook for the MCP server and the web page): :func:`create_app` returns the app
and claims neither ``/`` nor ``/mcp``; :func:`mount` adds a sub-application there, behind the
token unless ``public=True`` (a static page must load before it can send a token)::

    app = create_app(service, token=token)
    mount(app, MCP_PATH, mcp_asgi_app)                       # token required
    mount(app, WEB_PATH, StaticFiles(directory=..., html=True), public=True)
"""

from __future__ import annotations

import asyncio
import json
import logging
from concurrent.futures import Future
from typing import Annotated, Any

from fastapi import FastAPI, Path, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp

from .. import jsonio
from ..errors import MetamemoryError
from ..redact import scrub
from ..validate import InvalidValueError, check_point
from . import queries
from .errors import InvalidRequestError, ServiceError, document_errors
from .frames import MAX_RECORDING_CHARS
from .guards import MAX_BODY_BYTES, BearerAuth, BodyLimit, CatchAll
from .ingest import unwrap
from .origin import RequestOrigin, WriteType
from .service import MAX_QUESTION_CHARS, MemoryService
from .upload import SEGMENTS_BODY, read_frames

log = logging.getLogger("metamemory.serve")

API_PREFIX = "/v1"
#: where the MCP server is to be mounted (see :func:`mount`)
MCP_PATH = "/mcp"
#: where the web page is to be mounted (see :func:`mount`)
WEB_PATH = "/"
#: paths that need no token: liveness and the API's own description
PUBLIC_PATHS = frozenset({"/healthz", "/openapi.json", "/docs", "/docs/oauth2-redirect"})

_STATUS_CODES = {
    400: "bad_request",
    401: "unauthorized",
    404: "not_found",
    405: "method_not_allowed",
    413: "body_too_large",
}

Finite = Annotated[float, Field(allow_inf_nan=False)]
MemoryId = Annotated[str, Path(description="an id as GET /v1/memories lists it", max_length=queries.MAX_ID_CHARS)]


class JSON(JSONResponse):
    """JSON as ``ask --json`` writes it (NaN kept, numpy numbers as floats), secrets masked."""

    def render(self, content: Any) -> bytes:
        return scrub(json.dumps(content, default=float, ensure_ascii=False)).encode("utf-8")


class AskRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    question: str = Field(
        min_length=1,
        max_length=MAX_QUESTION_CHARS,
        description="the question, e.g. 'Where is the nearest fire extinguisher?'",
    )
    at: list[Finite] | None = Field(
        default=None,
        min_length=2,
        max_length=3,
        description="where the asker is, [x, y] in metres (route start; default: the question's or the last pose)",
    )
    map: bool = Field(
        default=False,
        description="also return the last cognitive map MI drew for the answer as 'cognitive_map', a PNG "
        "data URL (null when MI drew none)",
    )


def error_body(code: str, detail: str, field: str | None = None, **extra: Any) -> dict[str, Any]:
    body: dict[str, Any] = {"error": code, "detail": scrub(detail)}
    if field:
        body["field"] = field
    body.update(extra)
    return body


def _field(loc: tuple[Any, ...] | list[Any]) -> str:
    """``("body", "at", 0)`` -> ``at[0]``; ``("query", "limit")`` -> ``limit``."""
    parts = [p for p in loc if p not in ("body", "query", "path", "header")] or ["body"]
    out = str(parts[0])
    for p in parts[1:]:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def _validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = exc.errors()
    first = errors[0] if errors else {"loc": ("body",), "msg": "invalid request", "type": ""}
    field = _field(first.get("loc", ()))
    if first.get("type") == "json_invalid":
        return JSON(
            error_body("invalid_json", f"the body is not valid JSON: {first.get('msg')}", "body"), 400
        )
    more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
    detail = f"field {field!r}: {first.get('msg', 'invalid')}{more}"
    return JSON(error_body("invalid_request", detail, field), 422)


def _service_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServiceError)
    extra = {"result": exc.result} if hasattr(exc, "result") else {}
    if exc.status >= 500:
        log.warning("%s %s: %s", request.method, request.url.path, scrub(exc.detail))
    return JSON(error_body(exc.code, exc.detail, exc.field, **extra), exc.status)


def _metamemory_error(request: Request, exc: Exception) -> JSONResponse:
    # a store or map failure the service did not foresee: the server's problem, said plainly
    log.error("%s %s: %s", request.method, request.url.path, scrub(str(exc)))
    return JSON(error_body("server_error", str(exc)), 500)


def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    code = _STATUS_CODES.get(exc.status_code, "http_error")
    detail = str(exc.detail)
    if exc.status_code == 404:
        detail = f"no such endpoint: {request.method} {request.url.path}; see /openapi.json"
    return JSON(error_body(code, detail), exc.status_code, headers=getattr(exc, "headers", None))


async def _disconnected(connection: Request) -> None:
    """Returns when the client has gone (the body is read by then: the next message is the end)."""
    while (await connection.receive())["type"] != "http.disconnect":
        pass


async def answer_or_drop(future: Future[Any], connection: Request) -> Any:
    """The result of an ask's ``future``, or, if the client hangs up first, the ask cancelled (a
    queued ask never runs; one already running finishes, and its reply goes nowhere): a client
    that timed out must not keep the workers from the asks still wanted."""
    waiting = asyncio.wrap_future(future)
    gone = asyncio.ensure_future(_disconnected(connection))
    try:
        await asyncio.wait({waiting, gone}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        gone.cancel()
    if waiting.done():
        return waiting.result()
    future.cancel()
    waiting.cancel()
    log.info("an ask was dropped: its client disconnected before the answer")
    return Response(status_code=499)  # nobody reads it: nginx's "client closed request"


def _point(text: str, field: str) -> tuple[float, float]:
    x, y = queries.parse_numbers(text, 2, field, "12.5,-3")
    try:
        return check_point(x, y, f"query parameter {field!r}")
    except InvalidValueError as exc:
        raise InvalidRequestError(str(exc), field=field) from None


def create_app(
    service: MemoryService,
    *,
    token: str | None = None,
    cors_origins: list[str] | None = None,
    max_body_bytes: int = MAX_BODY_BYTES,
    bind_host: str | None = None,
    allowed_hosts: list[str] | None = None,
) -> FastAPI:
    """The API over ``service``. With ``token`` every path but :data:`PUBLIC_PATHS` needs
    ``Authorization: Bearer <token>``; ``cors_origins`` allows those browser origins (none:
    CORS off). Writes must be JSON or multipart, a foreign ``Origin`` is refused, and with
    ``bind_host`` the ``Host`` header must name it or one of ``allowed_hosts`` (:mod:`.origin`).
    See the module docstring for mounting the MCP server and a web page."""
    from .. import __version__

    app = FastAPI(
        title="metamemory",
        version=__version__,
        summary="Ask a robot's semantic-spatial memory where things are.",
        default_response_class=JSON,
        redoc_url=None,
    )
    app.state.service = service
    app.state.public_paths = set(PUBLIC_PATHS)
    app.state.public_prefixes = set()

    app.add_exception_handler(RequestValidationError, _validation)
    app.add_exception_handler(ServiceError, _service_error)
    app.add_exception_handler(MetamemoryError, _metamemory_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)

    @app.get("/healthz", tags=["service"])
    def healthz() -> dict[str, str]:
        """Liveness: the process answers (needs no token)."""
        return {"status": "ok"}

    @app.post(f"{API_PREFIX}/ask", tags=["ask"])
    async def ask(request: AskRequest, connection: Request) -> Any:
        """Answer a location question: a position, the evidence and a route, exactly as
        ``metamemory ask --json`` prints it. 502 (with the answer-shaped failure as ``result``)
        when a model backend failed; 503 when every worker is busy."""
        future = service.submit_ask(
            request.question, tuple(request.at) if request.at is not None else None, want_map=request.map
        )
        return await answer_or_drop(future, connection)

    @app.get(f"{API_PREFIX}/route", tags=["ask"])
    def route(
        start: Annotated[str, Query(alias="from", description="start, x,y in metres", examples=["0,0"])],
        to: Annotated[str, Query(description="goal, x,y in metres", examples=["40,12"])],
    ) -> dict[str, Any]:
        """The walkable route over the topological map, as ``metamemory route --json`` prints it
        (404 ``no_route`` when the two points are not joined)."""
        return service.route(_point(start, "from"), _point(to, "to"))

    @app.get(f"{API_PREFIX}/memories", tags=["memories"])
    def memories(
        box: Annotated[
            str | None, Query(description="min_x,min_y,max_x,max_y in metres", examples=["0,-5,20,5"])
        ] = None,
        time_min: Annotated[Finite | None, Query(description="earliest time (unix seconds)")] = None,
        time_max: Annotated[Finite | None, Query(description="latest time (unix seconds)")] = None,
        q: Annotated[
            str | None,
            Query(max_length=queries.MAX_TEXT_CHARS, description="caption text filter, best match first"),
        ] = None,
        limit: Annotated[int, Query(ge=1, le=queries.MAX_PAGE)] = 50,
        offset: Annotated[int, Query(ge=0)] = 0,
    ) -> dict[str, Any]:
        """Stored memories in a box and time window, in time order (with ``q``: by caption match)."""
        bounds = tuple(queries.parse_numbers(box, 4, "box", "0,-5,20,5")) if box is not None else None
        return service.search(q, bounds, time_min, time_max, limit, offset)  # type: ignore[arg-type]

    @app.get(f"{API_PREFIX}/memories/{{memory_id}}", tags=["memories"])
    def memory(memory_id: MemoryId) -> dict[str, Any]:
        """One memory: position, times, caption, recording and its image's URL path."""
        return service.memory(memory_id)

    @app.get(
        f"{API_PREFIX}/memories/{{memory_id}}/image",
        tags=["memories"],
        response_class=FileResponse,
        responses={
            200: {"content": {"image/jpeg": {}}, "description": "the 2x2 tile of the segment's frames"}
        },
    )
    def image(memory_id: MemoryId) -> FileResponse:
        """The memory's tile image (JPEG); 404 ``no_image`` for caption-only memories."""
        return FileResponse(service.image_path(memory_id), media_type="image/jpeg")

    @app.post(
        f"{API_PREFIX}/segments",
        tags=["memories"],
        responses={202: {"description": "frames and poses spooled durably; captioned in the background"}},
        openapi_extra=SEGMENTS_BODY,
    )
    async def segments(request: Request) -> Any:
        """Append segments. As JSON: captioned, positioned segments as in a captions file (at most
        5000 per request), ``[{caption, time, position: [x, y(, z)], start_time?, end_time?, yaw?,
        recording?}]`` or ``{"segments": [...]}``, stored (and flushed) before the reply; a segment
        posted again is not stored twice (its id derives from its content).

        As ``multipart/form-data`` (a server started with ``--vlm``): a ``poses`` part and image parts
        named by their timestamps, written durably to the memory's inbox before the 202 reply and
        captioned, embedded and stored in the background (progress in ``GET /v1/status``, ``frames``)."""
        kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if kind == "multipart/form-data":
            return await _post_frames(request)
        raw = await request.body()
        if not raw.strip():
            raise InvalidRequestError(
                "the body is empty: post a JSON list of {caption, time, position} segments, or frames "
                "and poses as multipart/form-data",
                field="body",
            )
        try:
            body = jsonio.loads(raw)
        except ValueError as exc:
            return JSON(error_body("invalid_json", f"the body is not valid JSON: {exc}", "body"), 400)
        return await asyncio.to_thread(service.add_segments, unwrap(body))

    async def _post_frames(request: Request) -> JSONResponse:
        poses, images, segment, form = await read_frames(request)
        try:
            reply = await asyncio.to_thread(service.add_frames, poses, images, segment)
        finally:
            await form.close()
        return JSON(reply, 202)

    @app.get(f"{API_PREFIX}/recordings/{{recording_id}}", tags=["memories"])
    def recording(
        recording_id: Annotated[str, Path(description="a recording's name", max_length=MAX_RECORDING_CHARS)],
    ) -> dict[str, Any]:
        """Where a recording's time bins start (``origin``, null for a new one), its stored segments,
        and the memory's ``segment_seconds`` and ``consolidate``: what a robot bridge that posts its
        own segments needs to continue the same bins after a restart."""
        return service.recording(recording_id)

    @app.get(f"{API_PREFIX}/status", tags=["service"])
    def status() -> dict[str, Any]:
        """What the memory holds (count, extent, time span), its embedder and text search, and
        what the service is doing (asks, ingestion)."""
        return service.status()

    # innermost first: the catch-all sees every exception; the token is checked before the body is read
    app.add_middleware(CatchAll)
    app.add_middleware(BodyLimit, max_bytes=max_body_bytes)
    app.add_middleware(WriteType)
    if token:
        app.add_middleware(
            BearerAuth,
            token=token,
            public_paths=app.state.public_paths,
            public_prefixes=app.state.public_prefixes,
            protected_prefixes=(API_PREFIX, MCP_PATH),
        )
    if cors_origins:
        from starlette.middleware.cors import CORSMiddleware

        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(cors_origins),
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type"],
        )
    app.add_middleware(
        RequestOrigin, cors_origins=cors_origins or (), bind_host=bind_host, allowed_hosts=allowed_hosts or ()
    )
    document_errors(app)
    return app


def closing_service(app: ASGIApp, service: MemoryService) -> ASGIApp:
    """``app``, closing ``service`` (flushing and unlocking the store) when the server shuts down,
    before it reports the shutdown complete: uvicorn ends the process by the signal it caught, so
    code after ``Server.run`` may never run."""

    async def wrapped(scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "lifespan":
            await app(scope, receive, send)
            return

        async def on_send(message: Any) -> None:
            if message["type"] in ("lifespan.shutdown.complete", "lifespan.shutdown.failed"):
                await asyncio.to_thread(service.close)
                log.info("closed the memory")
            await send(message)

        await app(scope, receive, on_send)

    return wrapped


def mount(app: FastAPI, path: str, sub_app: ASGIApp, *, public: bool = False) -> None:
    """Serve ``sub_app`` under ``path`` (e.g. :data:`MCP_PATH`, or :data:`WEB_PATH` for a static
    page; the ``/v1`` routes keep precedence). Behind the app's token unless ``public``."""
    app.mount(path, sub_app)
    if public:
        app.state.public_prefixes.add(path)


__all__ = ["API_PREFIX", "MCP_PATH", "PUBLIC_PATHS", "WEB_PATH", "closing_service", "create_app", "mount"]
