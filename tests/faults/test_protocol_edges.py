"""Protocol edges: JSON-RPC error replies from ``metamemory mcp`` to lines that are no request,
over-deep JSON a 400 on every write route, a multipart body cut short a 400 with nothing spooled,
and the browser rules of the HTTP server (JSON or multipart writes only, no foreign ``Origin``, a
``Host`` that names the server)."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import pytest

DEEP = "[" * 100_000 + "]" * 100_000


# ---- MCP over stdio -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "code", "rid"),
    [
        ("not json at all", -32700, None),
        ("{truncated", -32700, None),
        (DEEP, -32700, None),  # too deep to parse here: a parse error
        ("{}", -32600, None),
        ('{"jsonrpc": "2.0", "id": 7}', -32600, 7),
        ('{"jsonrpc": "2.0", "id": "a", "params": {}}', -32600, "a"),
        ("5", -32600, None),
        ('"text"', -32600, None),
        ("[]", -32600, None),
    ],
)
def test_malformed_lines_get_json_rpc_errors(line, code, rid) -> None:
    from metamemory.mcp_server.lines import malformed_reply

    reply = json.loads(malformed_reply(line))
    assert reply["jsonrpc"] == "2.0" and reply["id"] == rid and reply["error"]["code"] == code


def test_a_batch_gets_one_invalid_request_reply_per_element() -> None:
    from metamemory.mcp_server.lines import malformed_reply

    batch = [{"jsonrpc": "2.0", "id": 1, "method": "ping"}, {"jsonrpc": "2.0", "id": "b", "method": "ping"}, 3]
    replies = json.loads(malformed_reply(json.dumps(batch)))
    assert [r["id"] for r in replies] == [1, "b", None]
    assert {r["error"]["code"] for r in replies} == {-32600}


@pytest.mark.parametrize(
    "line",
    [
        '{"jsonrpc": "2.0", "id": 1, "method": "ping"}',
        '{"jsonrpc": "2.0", "method": "notifications/initialized"}',
        '{"jsonrpc": "2.0", "id": 1, "result": {}}',
        "   ",
    ],
)
def test_requests_notifications_and_responses_go_to_the_sdk(line) -> None:
    from metamemory.mcp_server.lines import malformed_reply

    assert malformed_reply(line) is None


@pytest.mark.slow
def test_metamemory_mcp_answers_every_malformed_line_and_keeps_serving(tmp_path) -> None:
    from metamemory.memory import Memory

    mem = tmp_path / "mem"  # the replies need no stored segment: an in-process store starts at once
    Memory.create(mem, "fake:hash-64", 64, store_uri="memory://").close()
    init = {
        "jsonrpc": "2.0", "id": 99, "method": "initialize",
        "params": {"protocolVersion": "2025-06-18", "capabilities": {}, "clientInfo": {"name": "t", "version": "1"}},
    }  # fmt: skip
    lines = ["not json", "{}", '[{"jsonrpc": "2.0", "id": 1, "method": "ping"}]', json.dumps(init)]
    proc = subprocess.run(
        [sys.executable, "-m", "metamemory", "-q", "mcp", "--memory", str(mem), "--embedder", "fake:hash-64"],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ),
        cwd=tmp_path,
    )
    replies = [json.loads(x) for x in proc.stdout.splitlines() if x.strip()]  # every stdout line is JSON
    assert len(replies) == 4, (proc.stdout, proc.stderr[-2000:])
    assert replies[0]["error"]["code"] == -32700 and replies[0]["id"] is None
    assert replies[1]["error"]["code"] == -32600
    assert isinstance(replies[2], list) and replies[2][0]["id"] == 1 and replies[2][0]["error"]["code"] == -32600
    assert replies[3]["id"] == 99 and replies[3]["result"]["serverInfo"]["name"] == "metamemory"


# ---- HTTP -----------------------------------------------------------------------------------------


def _client(service, **options):
    from fastapi.testclient import TestClient

    from metamemory.serve.app import create_app

    return TestClient(create_app(service, **options), raise_server_exceptions=False)


@pytest.fixture
def service(hand_memory):
    from metamemory.backends.registry import resolve
    from metamemory.serve.service import MemoryService

    svc = MemoryService(hand_memory, vlm=resolve("vlm", "fake"), workers=1)
    yield svc
    svc.close()


SEGMENT = [{"caption": "a planted red door", "time": 5000.0, "position": [1.0, 2.0]}]


@pytest.mark.parametrize("path", ["/v1/segments", "/v1/ask"])
def test_over_deep_json_is_a_400_on_every_write_route(service, path, caplog) -> None:
    with _client(service) as client:
        reply = client.post(path, content=DEEP, headers={"content-type": "application/json"})
    assert reply.status_code == 400, reply.text
    assert "RecursionError" not in caplog.text


def _png() -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (16, 12), (200, 0, 0)).save(buf, format="PNG")
    return buf.getvalue()


def _multipart(boundary: str = "XyZ") -> bytes:
    poses = json.dumps([{"time": 5000.0, "position": [0.0, 0.0]}, {"time": 5001.0, "position": [1.0, 0.0]}])
    parts = [f'--{boundary}\r\nContent-Disposition: form-data; name="poses"\r\n\r\n{poses}\r\n'.encode()]
    for t in ("5000.0", "5000.5"):
        head = f'--{boundary}\r\nContent-Disposition: form-data; name="{t}"; filename="{t}.png"\r\n'
        parts.append(head.encode() + b"Content-Type: image/png\r\n\r\n" + _png() + b"\r\n")
    return b"".join(parts) + f"--{boundary}--\r\n".encode()


def test_a_multipart_body_cut_in_half_is_a_400_and_nothing_is_spooled(service) -> None:
    from metamemory.serve import frames

    body = _multipart()
    headers = {"content-type": "multipart/form-data; boundary=XyZ"}
    inbox = service._memory.root
    with _client(service) as client:
        before = frames.pending(inbox) if hasattr(frames, "pending") else []
        reply = client.post("/v1/segments", content=body[: len(body) // 2], headers=headers)
        assert reply.status_code == 400, reply.text
        assert "incomplete" in reply.json()["detail"]
        assert "BytesIO" not in reply.text
        assert (frames.pending(inbox) if hasattr(frames, "pending") else []) == before
        whole = client.post("/v1/segments", content=body, headers=headers)
    assert whole.status_code == 202, whole.text


@pytest.mark.parametrize("kind", ["text/plain", "application/x-www-form-urlencoded", None])
def test_writes_must_be_json_or_multipart(service, kind) -> None:
    with _client(service) as client:
        count = client.get("/v1/status").json()["count"]
        headers = {"content-type": kind} if kind else {}
        reply = client.post("/v1/segments", content=json.dumps(SEGMENT), headers=headers)
        assert reply.status_code == 415, reply.text
        assert "application/json" in reply.json()["detail"]
        assert client.get("/v1/status").json()["count"] == count
        ok = client.post("/v1/segments", json=SEGMENT)
        assert ok.status_code == 200 and client.get("/v1/status").json()["count"] == count + 1


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1:9999"])
def test_a_foreign_origin_cannot_write_or_read(service, origin) -> None:
    with _client(service) as client:
        count = client.get("/v1/status").json()["count"]
        reply = client.post("/v1/segments", json=SEGMENT, headers={"origin": origin})
        assert reply.status_code == 403, reply.text
        assert "--cors-origin" in reply.json()["detail"]
        assert client.get("/v1/status", headers={"origin": origin}).status_code == 403
        assert client.get("/v1/status").json()["count"] == count


def test_the_servers_own_origin_and_a_cors_origin_may_write(service) -> None:
    with _client(service, cors_origins=["http://localhost:3000"]) as client:
        same = client.post("/v1/segments", json=SEGMENT, headers={"origin": "http://testserver"})
        assert same.status_code == 200, same.text
        allowed = client.post("/v1/ask", json={"question": "where is the gym?"}, headers={"origin": "http://localhost:3000"})
        assert allowed.status_code == 200, allowed.text
        assert allowed.headers.get("access-control-allow-origin") == "http://localhost:3000"


@pytest.mark.parametrize(
    ("bind", "allowed", "host", "ok"),
    [
        ("127.0.0.1", [], "127.0.0.1:8765", True),
        ("127.0.0.1", [], "localhost:8765", True),
        ("127.0.0.1", [], "[::1]:8765", True),
        ("127.0.0.1", [], "rebound.evil.example:8765", False),
        ("127.0.0.1", ["robot.local"], "robot.local:8765", True),
        ("10.1.2.3", [], "10.1.2.3:8765", True),
        ("10.1.2.3", [], "localhost:8765", False),
        ("0.0.0.0", [], "anything.example", True),
        ("0.0.0.0", ["robot.local"], "anything.example", False),
    ],
)
def test_host_must_name_the_server(service, bind, allowed, host, ok) -> None:
    with _client(service, bind_host=bind, allowed_hosts=allowed) as client:
        reply = client.get("/v1/status", headers={"host": host})
    if ok:
        assert reply.status_code == 200, reply.text
    else:
        assert reply.status_code == 421, reply.text
        assert "--allowed-host" in reply.json()["detail"]


def test_an_undecodable_frame_is_a_422_without_python_object_reprs(service) -> None:
    files = {
        "poses": (None, json.dumps([{"time": 5000.0, "position": [0.0, 0.0]}])),
        "5000.0": ("5000.0.png", b"these bytes are no image", "image/png"),
    }
    with _client(service) as client:
        reply = client.post("/v1/segments", files=files)
    assert reply.status_code == 422, reply.text
    detail = reply.json()["detail"]
    assert "5000.0.png" in detail and "not a decodable image" in detail
    assert "BytesIO" not in detail and " at 0x" not in detail


def test_a_body_that_stalls_is_cut_off_at_the_deadline() -> None:
    """500 half-sent requests stayed open for 70 s and more: now each is answered 408 and closed."""
    import asyncio
    import time

    from metamemory.serve.guards import BodyLimit

    reached: list[str] = []

    async def app(scope, receive, send) -> None:  # pragma: no cover - must not be reached
        reached.append(scope["path"])

    sent: list[dict] = []

    async def stalled() -> dict:
        if not sent and not hasattr(stalled, "started"):
            stalled.started = True  # type: ignore[attr-defined]
            return {"type": "http.request", "body": b'[{"caption": ', "more_body": True}
        await asyncio.sleep(3600)  # the rest never comes
        return {"type": "http.disconnect"}

    async def send(message: dict) -> None:
        sent.append(message)

    scope = {"type": "http", "method": "POST", "path": "/v1/segments", "headers": [(b"content-length", b"500")]}
    started = time.monotonic()
    asyncio.run(BodyLimit(app, deadline=0.3)(scope, stalled, send))
    assert time.monotonic() - started < 2.0
    assert not reached
    assert sent[0]["status"] == 408 and (b"connection", b"close") in sent[0]["headers"]
    assert json.loads(sent[1]["body"])["error"] == "body_timeout"


def test_a_body_that_arrives_in_time_reaches_the_app(service) -> None:
    with _client(service) as client:
        assert client.post("/v1/segments", json=SEGMENT).status_code == 200
        assert client.get("/v1/status").status_code == 200


def test_an_over_long_memory_id_is_a_client_error_not_a_500(service) -> None:
    """Found by schemathesis: an id past the store's 128-byte limit reached the store (500)."""
    with _client(service) as client:
        for path in ("/v1/memories/" + "0" * 200, "/v1/memories/" + "0" * 200 + "/image", "/v1/memories/" + "a" * 129):
            reply = client.get(path)
            assert 400 <= reply.status_code < 500, (path, reply.text)
        doc = client.get("/openapi.json").json()
    error = doc["components"]["schemas"]["HTTPValidationError"]
    assert error["required"] == ["error", "detail"]  # the 422 shape the app really sends
