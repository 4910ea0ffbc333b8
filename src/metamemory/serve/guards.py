"""ASGI middleware guarding the served memory: the bearer token, the body size limit, and a last
catch that turns any unexpected exception into a JSON 500 (logged without secrets) instead of a
crashed request and a traceback in the server's log.

Pure ASGI (no FastAPI import) so each guard sees the request before any route parses a byte of it.
"""

from __future__ import annotations

import asyncio
import json
import logging
import traceback
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from typing import Any

from ..redact import scrub
from .security import token_matches

log = logging.getLogger("metamemory.serve")

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: the largest request body accepted (5000 posted segments are about 1 MiB)
MAX_BODY_BYTES = 8 << 20
#: seconds a request's whole body may take to arrive (8 MiB at 300 kB/s)
BODY_DEADLINE = 30.0


async def send_json(
    send: Send, status: int, body: dict[str, Any], headers: Iterable[tuple[bytes, bytes]] = ()
) -> None:
    data = scrub(json.dumps(body)).encode("utf-8")
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(data)).encode()),
                *headers,
            ],
        }
    )
    await send({"type": "http.response.body", "body": data})


def request_header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", []):
        if key.lower() == name:
            return value.decode("latin-1")
    return None


class BearerAuth:
    """Every HTTP request needs ``Authorization: Bearer <token>`` except those to a public path
    (exact ``public_paths``, or under one of ``public_prefixes``; both read on each request, so the
    app can add a static page later), and never under ``protected_prefixes`` (the API stays behind
    the token even below a public page mounted at ``/``). CORS preflights (OPTIONS) pass: the
    CORS layer answers them and they carry no credentials."""

    def __init__(
        self,
        app: ASGIApp,
        token: str,
        public_paths: set[str],
        public_prefixes: set[str],
        protected_prefixes: Iterable[str] = ("/v1",),
    ) -> None:
        self.app = app
        self.token = token
        self.public_paths = public_paths
        self.public_prefixes = public_prefixes
        self.protected_prefixes = tuple(protected_prefixes)

    def _public(self, path: str) -> bool:
        if any(_under(path, p) for p in self.protected_prefixes):
            return False
        return path in self.public_paths or any(_under(path, p) for p in self.public_prefixes)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("method") == "OPTIONS" or self._public(scope.get("path", "")):
            await self.app(scope, receive, send)
            return
        header = request_header(scope, b"authorization") or ""
        scheme, _, given = header.partition(" ")
        if scheme.lower() != "bearer" or not token_matches(given.strip(), self.token):
            detail = (
                "this server needs a token: send 'Authorization: Bearer <token>' (metamemory ask --server URL "
                "--token-file FILE, or METAMEMORY_TOKEN)"
                if not header
                else "the bearer token is wrong; use the one in the server's --token-file"
            )
            await send_json(
                send,
                401,
                {"error": "unauthorized", "detail": detail},
                [(b"www-authenticate", b'Bearer realm="metamemory"')],
            )
            return
        await self.app(scope, receive, send)


def _under(path: str, prefix: str) -> bool:
    prefix = prefix.rstrip("/")
    return not prefix or path == prefix or path.startswith(prefix + "/")


class BodyLimit:
    """Refuse bodies over ``max_bytes`` with a JSON 413 (at once from Content-Length), and bodies
    that do not arrive whole within ``deadline`` seconds with a 408 (a slow or stalled client must
    not hold a connection and its memory open); the body is read before the app sees any of it,
    then replayed."""

    def __init__(self, app: ASGIApp, max_bytes: int = MAX_BODY_BYTES, deadline: float = BODY_DEADLINE) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.deadline = deadline

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = request_header(scope, b"content-length")
        if length is not None:
            if not length.strip().isdigit():
                await send_json(
                    send, 400, {"error": "bad_request", "detail": "the Content-Length header is not a number"}
                )
                return
            if int(length) > self.max_bytes:
                await send_json(send, 413, self._too_large())
                return
            if int(length) == 0:
                await self.app(scope, receive, send)  # nothing to wait for (a GET, an SSE stream)
                return
        chunks: list[bytes] = []
        seen = 0
        try:
            async with asyncio.timeout(self.deadline):
                while True:  # read it whole, up to the limit
                    message = await receive()
                    if message["type"] != "http.request":  # the client went away
                        return
                    chunk = message.get("body", b"")
                    seen += len(chunk)
                    if seen > self.max_bytes:
                        await send_json(send, 413, self._too_large())
                        return
                    chunks.append(chunk)
                    if not message.get("more_body", False):
                        break
        except TimeoutError:
            detail = f"the request body did not arrive within {self.deadline:g} s; send it whole, faster"
            await send_json(send, 408, {"error": "body_timeout", "detail": detail, "field": "body"}, [(b"connection", b"close")])
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()  # after the body: wait for the disconnect, as the server would

        await self.app(scope, replay, send)

    def _too_large(self) -> dict[str, Any]:
        return {
            "error": "body_too_large",
            "detail": f"the request body is over {self.max_bytes} bytes; split it (e.g. post segments in "
            "smaller batches)",
            "field": "body",
        }


class CatchAll:
    """The last line: an exception no handler took becomes a JSON 500, logged (scrubbed) once."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracked(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, receive, tracked)
        except Exception as exc:
            log.error(
                "%s %s failed: %s",
                scope.get("method"),
                scope.get("path"),
                scrub("".join(traceback.format_exception(exc))),
            )
            if not started:
                await send_json(
                    send,
                    500,
                    {
                        "error": "internal_error",
                        "detail": "the server failed on this request; its log says why",
                    },
                )


__all__ = ["MAX_BODY_BYTES", "BearerAuth", "BodyLimit", "CatchAll", "request_header"]
