"""No cross-site writes, no DNS rebinding: what a browser may send to a served memory.

A page on another site can make the user's browser POST to ``http://127.0.0.1:8765`` without a
CORS preflight when the body is ``text/plain`` (a "simple" request): the server must not act on
it. And a page on a domain that re-resolves to 127.0.0.1 (DNS rebinding) talks to the server as
its own origin, which CORS cannot stop: only the ``Host`` header tells. So, for every request:

- a write (POST, PUT, PATCH) must have ``content-type`` ``application/json`` or
  ``multipart/form-data`` (415 otherwise): neither can be sent cross-site without a preflight
  (multipart can, but then the ``Origin`` rule below applies);
- an ``Origin`` header (browsers send it on every cross-site request and on same-site writes)
  must be the server itself (its scheme-less host equal to the ``Host`` header) or one of the
  ``--cors-origin`` origins (403 otherwise; ``Origin: null``, from sandboxed pages and files, too);
- when the server knows the address it listens on, ``Host`` must name it, a loopback name when
  it listens on loopback (``localhost``, ``127.0.0.1``, ``[::1]``), or an ``--allowed-host``
  (421 otherwise). On a wildcard address (0.0.0.0, ::) only ``--allowed-host`` names restrict
  it: the token is what guards such a server.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any
from urllib.parse import urlsplit

from .guards import ASGIApp, request_header, send_json
from .security import is_loopback

#: the request bodies a write may have
WRITE_TYPES = ("application/json", "multipart/form-data")
_WRITES = ("POST", "PUT", "PATCH")
_LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
_WILDCARDS = ("0.0.0.0", "::", "")


def _hostname(host_header: str) -> str:
    """``example.com:8765`` -> ``example.com``; ``[::1]:8765`` -> ``::1`` (lower case)."""
    text = host_header.strip().lower()
    if text.startswith("["):
        return text[1 : text.find("]")] if "]" in text else text
    return text.rsplit(":", 1)[0] if text.count(":") == 1 else text


def allowed_hostnames(bind_host: str | None, extra: Iterable[str] = ()) -> set[str] | None:
    """The host names a ``Host`` header may carry, or None for any (no address known, or a wildcard
    address with no ``--allowed-host``)."""
    names = {_hostname(h) for h in extra if h.strip()}
    if bind_host is None:
        return names or None
    host = bind_host.strip().strip("[]").lower()
    if host in _WILDCARDS:
        return names or None
    names.add(host)
    if is_loopback(host):
        names.update(_LOOPBACK_NAMES)
    return names


class RequestOrigin:
    """ASGI middleware applying the ``Host`` and ``Origin`` rules to HTTP requests (outermost)."""

    def __init__(
        self,
        app: ASGIApp,
        cors_origins: Iterable[str] = (),
        bind_host: str | None = None,
        allowed_hosts: Iterable[str] = (),
    ) -> None:
        self.app = app
        self.cors_origins = {o.strip().rstrip("/").lower() for o in cors_origins if o.strip()}
        self.hosts = allowed_hostnames(bind_host, allowed_hosts)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        refusal = self._refusal(scope)
        if refusal is None:
            await self.app(scope, receive, send)
            return
        status, code, detail = refusal
        await send_json(send, status, {"error": code, "detail": detail})

    def _refusal(self, scope: Any) -> tuple[int, str, str] | None:
        host = request_header(scope, b"host") or ""
        if self.hosts is not None and _hostname(host) not in self.hosts:
            return (
                421,
                "unknown_host",
                f"this server does not answer for Host {host[:80]!r}; it answers for "
                f"{', '.join(sorted(self.hosts))} (add names with --allowed-host)",
            )
        origin = request_header(scope, b"origin")
        if origin is not None and not self._origin_ok(origin, host):
            return (
                403,
                "forbidden_origin",
                f"requests from the page at {origin[:80]!r} are refused; start the server with "
                "--cors-origin ORIGIN to let a page on another origin call it",
            )
        return None

    def _origin_ok(self, origin: str, host: str) -> bool:
        value = origin.strip().rstrip("/").lower()
        if value in self.cors_origins:
            return True
        parts = urlsplit(value)
        return parts.scheme in ("http", "https") and bool(parts.netloc) and parts.netloc == host.strip().lower()



class WriteType:
    """ASGI middleware refusing a write whose body is neither JSON nor multipart (415); inside the
    token check, so a client without the token learns nothing more than 401."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http" and scope.get("method") in _WRITES:
            kind = (request_header(scope, b"content-type") or "").split(";")[0].strip().lower()
            if kind not in WRITE_TYPES:
                detail = (
                    "a write must be sent as application/json (or multipart/form-data for frames), "
                    f"got {kind[:60] or 'no content-type'!r}"
                )
                await send_json(send, 415, {"error": "unsupported_media_type", "detail": detail})
                return
        await self.app(scope, receive, send)


__all__ = ["WRITE_TYPES", "RequestOrigin", "WriteType", "allowed_hostnames"]
