"""The streamable-HTTP ASGI app, mounted in a FastAPI app at /mcp as the module docstring of
:mod:`metamemory.mcp_server.transports` says (and run on its own), served by uvicorn on a local
port and reached with the SDK's own HTTP client."""

from __future__ import annotations

import socket
import threading
import time
from contextlib import asynccontextmanager, contextmanager

import anyio
import pytest
import uvicorn
from fastapi import FastAPI
from mcp import Client

from metamemory.mcp_server import mcp_asgi_app

pytestmark = pytest.mark.anyio


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def _serving(app):
    port = _free_port()
    server = uvicorn.Server(
        uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="on")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(10)


def _host_app(service, **options) -> FastAPI:
    mcp_app = mcp_asgi_app(service, **options)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        async with mcp_app.session_manager.run():
            yield

    app = FastAPI(lifespan=lifespan)

    @app.get("/health")
    def health() -> dict:
        return {"ok": True}

    app.add_route("/mcp", mcp_app)
    app.mount("/mcp", mcp_app)
    return app


async def _status_and_ask(url: str) -> None:
    with anyio.fail_after(30):
        async with Client(url) as client:
            assert {t.name for t in (await client.list_tools()).tools} == {
                "ask", "route", "search_memories", "memory_status"
            }  # fmt: skip
            status = await client.call_tool("memory_status", {})
            assert not status.is_error and status.structured_content["count"] == 30
            answer = await client.call_tool("ask", {"question": "Where is the red vending machine?"})
            assert answer.structured_content["answer"] == {"x": 10.0, "y": 0.0}


@pytest.mark.parametrize(
    "options", [{}, {"stateless": False}, {"json_response": True}], ids=["stateless", "sessions", "json"]
)
async def test_mounted_at_mcp_in_a_fastapi_app(fake_service, options):
    with _serving(_host_app(fake_service, **options)) as base:
        await _status_and_ask(f"{base}/mcp")
        await _status_and_ask(f"{base}/mcp/")
        import httpx

        assert httpx.get(f"{base}/health").json() == {"ok": True}  # the host's own routes still answer


async def test_run_on_its_own_the_app_runs_its_own_lifespan(fake_service):
    with _serving(mcp_asgi_app(fake_service)) as base:
        await _status_and_ask(f"{base}/mcp")


async def test_local_hosts_only_by_default(fake_service):
    import httpx

    with _serving(_host_app(fake_service)) as base:
        initialize = {"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {
            "protocolVersion": "2025-06-18", "capabilities": {}, "clientInfo": {"name": "t", "version": "0"}}}  # fmt: skip
        headers = {"Accept": "application/json, text/event-stream"}
        ok = httpx.post(f"{base}/mcp", json=initialize, headers=headers)
        assert ok.status_code == 200, ok.text
        rebound = httpx.post(f"{base}/mcp", json=initialize, headers={**headers, "Host": "evil.example:80"})
        assert rebound.status_code in (400, 403, 421), rebound.status_code
