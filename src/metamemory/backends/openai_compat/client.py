"""The provider side of the OpenAI-compatible backends: base URL, key, the HTTP client and its
bounded retries, and the test off-switch that refuses real requests.

``timeout`` bounds a whole request (connect, send, the reply's headers and body), not each socket
read as httpx's own timeouts do: a server that trickles a byte every few seconds would otherwise
never time out. Two mechanisms enforce it. Each request sets a deadline that the client's network
streams read before every socket operation (:class:`_DeadlineBackend`, wrapped around httpcore's
backend in the client's connection pools), so no read, write or connect may outlast it; and the
body is read in chunks, checking the deadline and :data:`MAX_REPLY_BYTES` after each one, which
holds for any transport (an injected one included).
"""

from __future__ import annotations

import email.utils
import json
import math
import os
import random
import time
from collections.abc import Callable
from contextvars import ContextVar
from datetime import UTC, datetime
from typing import Any

import httpx

from ... import jsonio
from ...errors import BackendError, EndpointUnreachableError, MalformedReplyError
from ...quoting import clip

#: provider -> default base URL
PROVIDERS: dict[str, str] = {
    "openai": "https://api.openai.com/v1",
    "vllm": "http://localhost:8000/v1",
    "ollama": "http://localhost:11434/v1",
    "lmstudio": "http://localhost:1234/v1",
}
_OPENAI_HOST = "api.openai.com"

#: longest single wait between retries, whatever Retry-After says
MAX_RETRY_DELAY = 60.0
#: largest reply body read (bytes, after decompression); 256 embeddings of 3072 floats are ~15 MB
MAX_REPLY_BYTES = 64 * 1024 * 1024


def requests_blocked() -> bool:
    """True when the test off-switch ``METAMEMORY_BLOCK_REQUESTS=1`` is set."""
    return os.environ.get("METAMEMORY_BLOCK_REQUESTS", "").strip() == "1"


class OpenAICompatibleClient:
    """A thread-safe JSON-over-HTTP client with bounded retries.

    Retries (``max_retries`` times after the first attempt) on 429, 5xx, connection errors and
    timeouts, waiting ``backoff * 2**attempt`` seconds (plus up to 25% jitter) or what the
    server's ``Retry-After`` asks for. Other 4xx replies fail at once with the server's message.
    Each attempt, from connecting to the last byte of the reply, has ``timeout`` seconds in all.
    """

    def __init__(
        self,
        base_url: str,
        api_key: str | None = None,
        timeout: float = 60.0,
        max_retries: int = 4,
        backoff: float = 0.5,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        if not base_url or not base_url.startswith(("http://", "https://")):
            raise BackendError(
                f"base URL {base_url!r} must start with http:// or https:// "
                "(for example http://localhost:11434/v1); set --base-url or OPENAI_BASE_URL"
            )
        self.timeout = check_timeout(timeout)
        self.max_retries = check_max_retries(max_retries)
        self.base_url = base_url.rstrip("/")
        self.backoff = float(backoff)
        #: how the client waits between attempts (tests replace it to record the delays)
        self.sleep: Callable[[float], None] = time.sleep
        self._blocked = transport is None and requests_blocked()
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if api_key:
            headers["Authorization"] = f"Bearer {api_key}"
        self._http = httpx.Client(
            headers=headers,
            timeout=httpx.Timeout(self.timeout, connect=min(self.timeout, 10.0)),
            transport=transport,
        )
        if transport is None:
            _enforce_deadlines(self._http)

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> OpenAICompatibleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def url(self, path: str) -> str:
        return f"{self.base_url}/{path.lstrip('/')}"

    def post(self, path: str, payload: dict[str, Any]) -> dict[str, Any]:
        """POST ``payload`` as JSON to ``base_url/path`` and return the decoded JSON object."""
        url = self.url(path)
        if self._blocked:
            raise BackendError(
                f"real model requests are blocked in tests (METAMEMORY_BLOCK_REQUESTS=1): refused POST {url}; "
                "inject an httpx transport (httpx.MockTransport) or use a fake backend"
            )
        try:
            body = json.dumps(payload)
        except (TypeError, ValueError) as exc:
            raise BackendError(
                f"request to {url} is not JSON-serialisable ({exc}); pass images as image_part(image)"
            ) from exc

        attempts = self.max_retries + 1
        last_problem = ""
        for attempt in range(attempts):
            retry_after: float | None = None
            try:
                reply = self._send(url, body)
            except httpx.UnsupportedProtocol as exc:
                raise BackendError(f"cannot POST {url}: {exc}; check --base-url / OPENAI_BASE_URL") from exc
            except httpx.TransportError as exc:
                kind = "timed out" if isinstance(exc, httpx.TimeoutException) else "connection failed"
                last_problem = f"{kind} ({type(exc).__name__}: {clip(exc)})"
            else:
                status = reply.status_code
                if status < 400:
                    return _decode(reply, url)
                message = _server_message(reply)
                # a spent quota is a 429 that no amount of waiting fixes
                if (status != 429 and status < 500) or b"insufficient_quota" in reply.body:
                    raise BackendError(f"POST {url} failed with HTTP {status}: {message}{_hint(status)}")
                last_problem = f"HTTP {status}: {message}"
                retry_after = _retry_after(reply.headers)
            if attempt + 1 < attempts:
                delay = self.backoff * (2**attempt) * (1.0 + 0.25 * random.random())
                if retry_after is not None:
                    delay = retry_after
                self.sleep(min(delay, MAX_RETRY_DELAY))

        if last_problem.startswith("HTTP"):
            raise BackendError(
                f"POST {url} still failing after {attempts} attempts; last reply {last_problem}"
            )
        if last_problem.startswith("timed out"):
            raise EndpointUnreachableError(
                f"model endpoint {url} gave no complete reply within --timeout ({self.timeout:g} s), "
                f"{attempts} attempt(s): {last_problem}. Is the server overloaded or stuck? For a slow "
                "model raise --timeout; check --base-url / OPENAI_BASE_URL "
                f"(currently {self.base_url})."
            )
        raise EndpointUnreachableError(
            f"model endpoint {url} is unreachable after {attempts} attempts: {last_problem}. "
            f"Is the server running and listening there? Check --base-url / OPENAI_BASE_URL "
            f"(currently {self.base_url}) and --timeout ({self.timeout:g} s)."
        )

    def _send(self, url: str, body: str) -> _Reply:
        """One attempt: POST and read the whole reply within ``timeout`` seconds in all."""
        deadline = time.monotonic() + self.timeout
        request = self._http.build_request("POST", url, content=body)
        token = _DEADLINE.set(deadline)
        try:
            return self._read(self._http.send(request, stream=True), url, request, deadline)
        finally:
            _DEADLINE.reset(token)

    def _read(self, response: httpx.Response, url: str, request: httpx.Request, deadline: float) -> _Reply:
        """The whole body of ``response``, by ``deadline`` and at most MAX_REPLY_BYTES."""
        try:
            chunks: list[bytes] = []
            size = 0
            for chunk in response.iter_bytes():
                size += len(chunk)
                if size > MAX_REPLY_BYTES:
                    raise MalformedReplyError(
                        f"{url} sent a reply larger than {MAX_REPLY_BYTES // 2**20} MiB; it was not read"
                    )
                chunks.append(chunk)
                if time.monotonic() > deadline:  # whatever the transport did with the timeouts
                    raise httpx.ReadTimeout(
                        f"the reply was not complete after {self.timeout:g} s", request=request
                    )
        finally:
            response.close()
        return _Reply(response.status_code, response.reason_phrase, response.headers, b"".join(chunks))


#: when the request being made in this thread (context) must be over, by time.monotonic()
_DEADLINE: ContextVar[float | None] = ContextVar("metamemory_request_deadline", default=None)


def _bounded(timeout: float | None, error: str) -> float | None:
    """``timeout`` for one socket operation, cut to what is left of the request's deadline."""
    deadline = _DEADLINE.get()
    if deadline is None:
        return timeout
    left = deadline - time.monotonic()
    if left <= 0:
        import httpcore

        raise getattr(httpcore, error)("the whole request took longer than its timeout")
    return left if timeout is None else min(timeout, left)


class _DeadlineStream:
    """An httpcore network stream whose every read and write ends by the request's deadline."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def read(self, max_bytes: int, timeout: float | None = None) -> bytes:
        return self._stream.read(max_bytes, _bounded(timeout, "ReadTimeout"))

    def write(self, buffer: bytes, timeout: float | None = None) -> None:
        self._stream.write(buffer, _bounded(timeout, "WriteTimeout"))

    def close(self) -> None:
        self._stream.close()

    def start_tls(self, ssl_context: Any, server_hostname: str | None = None, timeout: float | None = None) -> Any:
        return _DeadlineStream(self._stream.start_tls(ssl_context, server_hostname, _bounded(timeout, "ConnectTimeout")))

    def get_extra_info(self, info: str) -> Any:
        return self._stream.get_extra_info(info)


class _DeadlineBackend:
    """httpcore's network backend, with streams that keep to the request's deadline."""

    def __init__(self, backend: Any) -> None:
        self._backend = backend

    def connect_tcp(
        self,
        host: str,
        port: int,
        timeout: float | None = None,
        local_address: str | None = None,
        socket_options: Any = None,
    ) -> _DeadlineStream:
        timeout = _bounded(timeout, "ConnectTimeout")
        return _DeadlineStream(self._backend.connect_tcp(host, port, timeout, local_address, socket_options))

    def connect_unix_socket(self, path: str, timeout: float | None = None, socket_options: Any = None) -> Any:
        timeout = _bounded(timeout, "ConnectTimeout")
        return _DeadlineStream(self._backend.connect_unix_socket(path, timeout, socket_options))

    def sleep(self, seconds: float) -> None:
        self._backend.sleep(seconds)


def _enforce_deadlines(client: httpx.Client) -> int:
    """Wrap the network backend of each connection pool of ``client`` (its default transport and
    any proxy mounts) in :class:`_DeadlineBackend`; returns how many were wrapped.

    httpx offers no public hook for this, so it reaches ``_transport._pool._network_backend``; if a
    later httpx moves them, nothing is wrapped and the per-chunk check in ``_send`` still holds.
    """
    transports = [getattr(client, "_transport", None), *getattr(client, "_mounts", {}).values()]
    wrapped = 0
    for transport in transports:
        pool = getattr(transport, "_pool", None)
        backend = getattr(pool, "_network_backend", None)
        if backend is not None and not isinstance(backend, _DeadlineBackend):
            pool._network_backend = _DeadlineBackend(backend)  # type: ignore[union-attr]
            wrapped += 1
    return wrapped


class _Reply:
    """A reply read in full: status, headers and body bytes."""

    def __init__(self, status_code: int, reason_phrase: str, headers: httpx.Headers, body: bytes) -> None:
        self.status_code = status_code
        self.reason_phrase = reason_phrase
        self.headers = headers
        self.body = body

    @property
    def text(self) -> str:
        return self.body.decode("utf-8", errors="replace")

    def json(self) -> Any:
        return jsonio.loads(self.body)  # bytes: UTF-8/16/32 detected as the JSON spec allows


def check_timeout(value: Any) -> float:
    """``value`` as a timeout in seconds, or BackendError: a finite number above zero."""
    try:
        seconds = float(value)
    except (TypeError, ValueError):
        seconds = math.nan
    if isinstance(value, bool) or not math.isfinite(seconds) or seconds <= 0:
        raise BackendError(
            f"timeout must be a number of seconds above 0 (e.g. 60), got {clip(repr(value), 60)}; "
            "set --timeout or timeout in the config file"
        )
    return seconds


def check_max_retries(value: Any) -> int:
    """``value`` as a retry count, or BackendError: a whole number >= 0."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise BackendError(
            f"max_retries must be a whole number >= 0 (e.g. 4), got {clip(repr(value), 60)}; "
            "set --max-retries or max_retries in the config file"
        )
    return value


def _decode(response: _Reply, url: str) -> dict[str, Any]:
    try:
        data = response.json()
    except ValueError as exc:
        raise MalformedReplyError(f"{url} replied with invalid JSON: {clip(response.text)!r}") from exc
    if not isinstance(data, dict):
        raise MalformedReplyError(f"{url} replied with JSON that is not an object: {clip(response.text)!r}")
    return data


def _server_message(response: _Reply) -> str:
    """The error text an OpenAI-style server put in its reply (``error.message`` and variants),
    clipped: it is quoted in an error message."""
    return clip(_full_server_message(response), 500)


def _full_server_message(response: _Reply) -> str:
    try:
        data = response.json()
    except ValueError:
        return response.text[:500].strip() or response.reason_phrase
    if isinstance(data, dict):
        error = data.get("error")
        if isinstance(error, dict) and error.get("message"):
            return str(error["message"])
        if isinstance(error, str):
            return error
        if data.get("message"):
            return str(data["message"])
        if data.get("detail"):
            return str(data["detail"])
    return json.dumps(data)[:500]


def _hint(status: int) -> str:
    if status in (401, 403):
        return " (check the API key: --api-key or OPENAI_API_KEY)"
    if status == 429:
        return " (the account's quota is spent: check billing or use a local server)"
    if status == 404:
        return " (check the model name and the base URL; OpenAI-compatible URLs usually end in /v1)"
    return ""


def _retry_after(headers: httpx.Headers) -> float | None:
    """Seconds the server asked us to wait (``retry-after-ms``, ``Retry-After`` seconds or date)."""
    ms = headers.get("retry-after-ms")
    if ms:
        try:
            return max(0.0, float(ms) / 1000.0)
        except ValueError:
            pass
    value = headers.get("retry-after")
    if not value:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return max(0.0, (when - datetime.now(UTC)).total_seconds())


def make_client(
    provider: str,
    base_url: str | None = None,
    api_key: str | None = None,
    timeout: float | None = None,
    max_retries: int | None = None,
    backoff: float = 0.5,
    transport: httpx.BaseTransport | None = None,
    **_ignored: Any,
) -> OpenAICompatibleClient:
    """Build the client for ``provider`` from options, else the environment, else defaults."""
    if provider not in PROVIDERS:
        raise BackendError(f"unknown OpenAI-compatible provider {provider!r}; known: {', '.join(PROVIDERS)}")
    url = base_url or os.environ.get("OPENAI_BASE_URL") or PROVIDERS[provider]
    key = api_key or os.environ.get("OPENAI_API_KEY") or None
    if provider == "openai" and not key and _OPENAI_HOST in httpx.URL(url).host:
        raise BackendError(
            "the openai provider needs an API key: set OPENAI_API_KEY or pass --api-key "
            "(for a local server use vllm:, ollama: or lmstudio:, or set --base-url)"
        )
    return OpenAICompatibleClient(
        url,
        api_key=key,
        timeout=60.0 if timeout is None else timeout,  # checked by the client
        max_retries=4 if max_retries is None else max_retries,
        backoff=backoff,
        transport=transport,
    )
