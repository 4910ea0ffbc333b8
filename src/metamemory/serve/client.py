"""Asking a running ``metamemory serve`` from another process: :func:`connect` gives a
:class:`RemoteMemory`.

Standard library only (``urllib``): ``metamemory ask --server URL`` must start and answer in well
under a second, without numpy, the store or any model. The replies are the server's JSON, the
same that ``ask --json`` prints locally; :func:`answer_view` lets the CLI print one the way it
prints a local answer.
"""

from __future__ import annotations

import http.client
import json
import urllib.error
import urllib.request
import uuid
from types import SimpleNamespace
from typing import Any
from urllib.parse import quote, urlsplit

from ..errors import MetamemoryError

#: seconds one request may take (an LLM agent's question may take a minute)
DEFAULT_TIMEOUT = 300.0


class RemoteError(MetamemoryError):
    """The server refused or failed a request; ``status`` and ``code`` are its HTTP status and error code."""

    def __init__(self, message: str, status: int = 0, code: str = "") -> None:
        super().__init__(message)
        self.status = status
        self.code = code


class UnreachableError(MetamemoryError):
    """The server could not be reached or did not answer (down, restarting, a lost reply): a
    request that is safe to repeat may be sent again later."""


def connect(url: str, token: str | None = None) -> RemoteMemory:
    """A memory served by ``metamemory serve`` at ``url``: ``.ask(question, at=None)`` returns the
    answer's JSON (what ``ask --json`` prints), ``.status()`` the server's status. ``token``
    defaults to ``$METAMEMORY_TOKEN``. Needs nothing but the standard library (no store, no models
    in this process)."""
    from .security import client_token

    return RemoteMemory(url, token if token is not None else client_token(None))


class RemoteMemory:
    """A memory served by ``metamemory serve`` at ``url`` (e.g. ``http://127.0.0.1:8765``)."""

    def __init__(self, url: str, token: str | None = None, *, timeout: float = DEFAULT_TIMEOUT) -> None:
        parts = urlsplit(url.strip())
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise MetamemoryError(
                f"--server must be an http(s) URL such as http://127.0.0.1:8765, got {url!r}"
            )
        self.url = url.strip().rstrip("/")
        self._token = token
        self.timeout = float(timeout)

    def with_timeout(self, timeout: float) -> RemoteMemory:
        """The same server and token, another time limit per request."""
        return RemoteMemory(self.url, self._token, timeout=timeout)

    def __repr__(self) -> str:  # never the token
        return f"RemoteMemory({self.url!r})"

    def ask(self, question: str, at: tuple[float, float] | None = None) -> dict[str, Any]:
        """The server's answer: exactly what ``metamemory ask --json`` prints."""
        body: dict[str, Any] = {"question": question}
        if at is not None:
            body["at"] = [float(at[0]), float(at[1])]
        return self._request("POST", "/v1/ask", body)

    def route(self, start: tuple[float, float], end: tuple[float, float]) -> dict[str, Any]:
        """The walkable route: exactly what ``metamemory route --json`` prints."""
        query = f"from={start[0]!r},{start[1]!r}&to={end[0]!r},{end[1]!r}"
        return self._request("GET", f"/v1/route?{query}")

    def memory(self, memory_id: str) -> dict[str, Any]:
        return self._request("GET", f"/v1/memories/{quote(memory_id, safe='')}")

    def add_segments(self, entries: list[dict[str, Any]]) -> dict[str, Any]:
        """Post captions-file-shaped entries; stored on the server before this returns."""
        return self._request("POST", "/v1/segments", entries)

    def add_frames(
        self, poses: list[dict[str, Any]], frames: list[tuple[str, bytes]], segment: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        """Post frames (``(file name <unix-timestamp>.jpg|png, bytes)``) and their ``poses`` as one
        upload, optionally as the one ``segment`` its sender cut; spooled on the server (captioned
        there later) before this returns. Sending the same upload again stores nothing twice."""
        boundary = f"metamemory-{uuid.uuid4().hex}"
        texts = [("poses", json.dumps(poses))] + ([("segment", json.dumps(segment))] if segment else [])
        chunks = [
            f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n{text}\r\n'.encode()
            for name, text in texts
        ]
        for filename, data in frames:
            kind = "image/png" if filename.endswith(".png") else "image/jpeg"
            head = (
                f'--{boundary}\r\nContent-Disposition: form-data; name="frame"; filename="{filename}"\r\n'
                f"Content-Type: {kind}\r\n\r\n"
            )
            chunks += [head.encode(), data, b"\r\n"]
        chunks.append(f"--{boundary}--\r\n".encode())
        return self._request("POST", "/v1/segments", b"".join(chunks), f"multipart/form-data; boundary={boundary}")

    def recording(self, recording_id: str) -> dict[str, Any]:
        """Where a recording's time bins start and how the memory segments (``GET /v1/recordings/ID``)."""
        return self._request("GET", f"/v1/recordings/{quote(recording_id, safe='')}")

    def status(self) -> dict[str, Any]:
        return self._request("GET", "/v1/status")

    def _request(self, method: str, path: str, body: Any = None, content_type: str = "") -> dict[str, Any]:
        headers = {"Accept": "application/json"}
        data = None
        if isinstance(body, bytes):
            data = body
            headers["Content-Type"] = content_type
        elif body is not None:
            data = json.dumps(body).encode("utf-8")
            headers["Content-Type"] = "application/json"
        if self._token:
            headers["Authorization"] = f"Bearer {self._token}"
        request = urllib.request.Request(self.url + path, data=data, headers=headers, method=method)
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as reply:  # noqa: S310 - http(s) checked
                return json.loads(reply.read())
        except urllib.error.HTTPError as exc:
            raise self._refused(exc) from None
        except (urllib.error.URLError, ConnectionError, http.client.HTTPException) as exc:
            reason = getattr(exc, "reason", exc)
            raise UnreachableError(
                f"cannot reach a metamemory server at {self.url} ({reason}); start one with "
                "`metamemory serve --memory DIR`, or check --server"
            ) from None
        except TimeoutError:
            raise UnreachableError(
                f"{self.url} did not answer within {self.timeout:g} s; pass a longer --timeout"
            ) from None
        except ValueError as exc:  # not JSON: not a metamemory server
            raise MetamemoryError(
                f"{self.url} did not reply with JSON ({exc}); is it a metamemory server?"
            ) from None

    def _refused(self, exc: urllib.error.HTTPError) -> RemoteError:
        try:
            error = json.loads(exc.read())
            code, detail = str(error.get("error", "")), str(error.get("detail", ""))
        except (ValueError, AttributeError, OSError):
            code, detail = "", exc.reason or ""
        hint = ""
        if exc.code == 401 and "token" not in detail:
            hint = " (pass --token-file FILE with the server's token, or set METAMEMORY_TOKEN)"
        return RemoteError(
            f"the server at {self.url} refused: {detail or code or exc.code}{hint}", exc.code, code
        )


def answer_view(result: dict[str, Any]) -> Any:
    """An answer's JSON (``ask --json``) as an object :func:`metamemory.cli.ask.format_answer` prints
    the way it prints a local :class:`~metamemory.types.Answer`."""
    ns = SimpleNamespace
    answer = result.get("answer")
    route = result.get("route") or {}
    start = route.get("start")
    totals = (result.get("trace") or {}).get("totals")
    loc = result.get("localization")
    seen = result.get("seen_from")
    kind = result.get("kind") or "position"
    return ns(
        kind=kind,
        value=None if kind == "position" or answer is None else _value_view(kind, answer),
        sighting=result.get("sighting"),
        position=None if answer is None or kind != "position" else (answer["x"], answer["y"]),
        localization=None if loc is None else ns(method=loc.get("method"), uncertainty_m=loc.get("uncertainty_m")),
        seen_from=None if seen is None else (seen["x"], seen["y"], seen.get("yaw", 0.0)),
        reason=result.get("reason") or "",
        reasoning=result.get("reasoning") or "",
        evidence=[ns(**e) for e in result.get("evidence", [])],
        route=[tuple(p) for p in route.get("waypoints", [])],
        route_length=route.get("length"),
        route_reason=route.get("reason"),
        route_start=None
        if start is None
        else ns(
            x=start["x"],
            y=start["y"],
            source=start["source"],
            name=start.get("name", ""),
            note=start.get("note", ""),
        ),
        trace=None if totals is None else ns(totals=lambda: totals),
    )


def _value_view(kind: str, answer: dict[str, Any]) -> Any:
    """A time / duration / yes-no / text answer's JSON as an object that describes itself the way the
    local values (:mod:`metamemory.types`) do, without importing them (the client stays light)."""
    if kind == "time":
        text = f"{answer['time']} ({float(answer['minutes_ago']):.1f} minutes ago)"
    elif kind == "duration":
        text = f"{float(answer['minutes']):.1f} minutes (from {answer['from']} to {answer['to']})"
    elif kind == "text":
        text = str(answer.get("text", ""))
    else:
        text = "yes" if answer.get("value") else "no"
    return SimpleNamespace(describe=lambda: text)


__all__ = ["DEFAULT_TIMEOUT", "RemoteError", "RemoteMemory", "UnreachableError", "answer_view", "connect"]
