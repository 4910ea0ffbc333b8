"""A model endpoint that echoes the request's Authorization header in its error body: the key it
was sent must not come back out of ``ask`` (text and ``--json``), the server's ``/v1/ask``, the MCP
server or the log. The endpoint is a fake OpenAI-compatible server on 127.0.0.1."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from metamemory import redact
from metamemory.cli import main
from recording_fixtures import write_corridor_captions

KEY = "sk-ECHOED-secret-0123456789abcdef"
OTHER = "sk-UNREGISTERED-bearer-9876543210zyxw"


class _Echo(BaseHTTPRequestHandler):
    """Answers every POST with a 400 whose body quotes the request's headers, as some proxies do."""

    def do_POST(self) -> None:  # noqa: N802 - http.server's name
        length = int(self.headers.get("content-length") or 0)
        self.rfile.read(length)
        auth = self.headers.get("authorization", "")
        body = json.dumps(
            {"error": {"message": f"invalid request; you sent Authorization: {auth} and x-other: Bearer {OTHER}"}}
        ).encode()
        self.send_response(400)
        self.send_header("content-type", "application/json")
        self.send_header("content-length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def echo_url(monkeypatch) -> Iterator[str]:
    monkeypatch.delenv("METAMEMORY_BLOCK_REQUESTS", raising=False)  # the one real endpoint: ours
    server = ThreadingHTTPServer(("127.0.0.1", 0), _Echo)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/v1"
    server.shutdown()
    server.server_close()


@pytest.fixture(autouse=True)
def _fresh_registry():
    redact.forget_secrets()
    yield
    redact.forget_secrets()


@pytest.fixture
def memory(tmp_path):
    mem = tmp_path / "mem"
    captions = write_corridor_captions(tmp_path / "captions.json", n=12)
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    return mem


def _ask(memory, echo_url, *extra: str) -> list[str]:
    return [
        "ask", "where is the red vending machine?", "--memory", str(memory), "--embedder", "fake:hash-64",
        "--llm", "openai:gpt-4o", "--base-url", echo_url, "--max-retries", "0", *extra,
    ]  # fmt: skip


@pytest.mark.parametrize("how", ["flag", "env"])
@pytest.mark.parametrize("json_out", [False, True])
def test_ask_never_prints_an_echoed_key(memory, echo_url, capsys, caplog, monkeypatch, how, json_out) -> None:
    capsys.readouterr()
    extra = ["--json"] if json_out else []
    if how == "flag":
        extra += ["--api-key", KEY]
    else:
        monkeypatch.setenv("OPENAI_API_KEY", KEY)
    main(_ask(memory, echo_url, *extra))
    out, err = capsys.readouterr()
    assert "invalid request" in out + err + caplog.text, "the endpoint's error was not reported at all"
    for text in (out, err, caplog.text):
        assert KEY not in text
        assert OTHER not in text  # a bearer token is masked even when it is not a registered key
    if json_out:
        json.loads(out)


@pytest.mark.anyio
async def test_the_server_and_mcp_never_send_an_echoed_key(memory, echo_url, caplog) -> None:
    import anyio
    from fastapi.testclient import TestClient
    from mcp import Client

    from metamemory.backends.registry import resolve
    from metamemory.mcp_server import build_mcp
    from metamemory.memory import Memory
    from metamemory.serve.app import create_app
    from metamemory.serve.service import MemoryService

    redact.register_secret(KEY)
    llm = resolve("llm", "openai:gpt-4o", base_url=echo_url, api_key=KEY, max_retries=0)
    service = MemoryService(Memory.open(memory), llm=llm, workers=1, owns_memory=True)
    question = {"question": "where is the red vending machine?"}
    try:
        with TestClient(create_app(service), raise_server_exceptions=False) as client:
            reply = client.post("/v1/ask", json=question)
        assert "invalid request" in reply.text
        assert KEY not in reply.text and OTHER not in reply.text
        with anyio.fail_after(30):
            async with Client(build_mcp(service)) as mcp:
                result = await mcp.call_tool("ask", question)
        text = json.dumps(result.model_dump(mode="json"))
        assert "invalid request" in text
        assert KEY not in text and OTHER not in text
    finally:
        service.close()
    assert KEY not in caplog.text and OTHER not in caplog.text
