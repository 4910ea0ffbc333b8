"""What the serve tests share besides fixtures (imported as ``serve_helpers``, as tests/store does)."""

from __future__ import annotations

from typing import Any

#: a token good enough for the server (16+ printable characters)
TOKEN = "test-token-0123456789abcdef"
#: a fake API key: registered as a secret, it must never appear in a reply or a log
SECRET = "sk-test-SECRET-key-4242424242"


def make_client(service: Any, **options: Any) -> Any:
    from fastapi.testclient import TestClient

    from metamemory.serve.app import create_app

    # raise_server_exceptions=False: a 500 is the app's JSON reply, as a real client would see it
    return TestClient(create_app(service, **options), raise_server_exceptions=False)


def entry(i: int, caption: str | None = None, **extra: Any) -> dict[str, Any]:
    """One captions-file entry on a line 2 m north of the hand memory's corridor."""
    return {
        "caption": caption or f"a numbered door {i}",
        "time": 5000.0 + i,
        "position": [float(i), 2.0],
        **extra,
    }


def assert_error(
    reply: Any, status: int, code: str | None = None, field: str | None = None
) -> dict[str, Any]:
    """``reply`` is a JSON error of ``status`` in the API's shape; returns its body."""
    assert reply.status_code == status, reply.text
    assert reply.headers["content-type"].startswith("application/json"), reply.headers
    body = reply.json()
    assert set(body) >= {"error", "detail"}, body
    assert isinstance(body["detail"], str) and body["detail"], body
    if code is not None:
        assert body["error"] == code, body
    if field is not None:
        assert body.get("field") == field, body
        assert field.split("[")[0].split(".")[0] in body["detail"], body
    return body
