"""Wire format, retries and errors of the OpenAI-compatible backends (httpx.MockTransport)."""

from __future__ import annotations

import base64
import io
import json
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import pytest
from PIL import Image

from metamemory.backends import CaptionRequest, resolve
from metamemory.backends.openai_compat import (
    OpenAICompatibleClient,
    OpenAIEmbedder,
    OpenAILLM,
    OpenAIVLM,
    image_part,
)
from metamemory.errors import BackendError, EndpointUnreachableError, MalformedReplyError
from metamemory.prompts import load_prompt
from metamemory.types import MemoryRecord

Handler = Callable[[httpx.Request], httpx.Response]


@pytest.fixture(autouse=True)
def _no_user_endpoint(monkeypatch):
    """Tests rely on provider defaults: the developer's own endpoint settings must not leak in."""
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)


class Server:
    """A MockTransport that records every request and answers with ``handler``."""

    def __init__(self, handler: Handler) -> None:
        self.handler = handler
        self.requests: list[httpx.Request] = []
        self._lock = threading.Lock()
        self.transport = httpx.MockTransport(self._handle)

    def _handle(self, request: httpx.Request) -> httpx.Response:
        with self._lock:
            self.requests.append(request)
        return self.handler(request)

    def body(self, i: int = -1) -> dict[str, Any]:
        return json.loads(self.requests[i].content)


def chat_reply(content: str | None = "ok", tool_calls: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    message: dict[str, Any] = {"role": "assistant", "content": content}
    if tool_calls is not None:
        message["tool_calls"] = tool_calls
    return {
        "id": "chatcmpl-1",
        "choices": [{"index": 0, "message": message, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 11, "completion_tokens": 7, "total_tokens": 18},
    }


def ok(data: dict[str, Any]) -> Handler:
    return lambda request: httpx.Response(200, json=data)


def record(caption: str = "a red chair by the window") -> MemoryRecord:
    return MemoryRecord(
        id="r-000001", caption=caption, embedding=None, time=1.0, start_time=0.0, end_time=2.0, x=1.0, y=2.0
    )


# ---------------------------------------------------------------------------------------------
# VLM


def test_vlm_request_carries_model_key_and_a_decodable_jpeg():
    server = Server(ok(chat_reply("A corridor with a red chair.")))
    vlm = resolve("vlm", "openai:gpt-4o", api_key="sk-test", transport=server.transport)
    image = Image.new("RGB", (64, 48), (200, 30, 30))

    text = vlm.chat("describe", [image], system="be brief")

    assert text == "A corridor with a red chair."
    (request,) = server.requests
    assert str(request.url) == "https://api.openai.com/v1/chat/completions"
    assert request.headers["Authorization"] == "Bearer sk-test"
    body = server.body()
    assert body["model"] == "gpt-4o"
    assert body["messages"][0] == {"role": "system", "content": "be brief"}
    user = body["messages"][1]
    assert user["role"] == "user"
    text_part, image_part_ = user["content"]
    assert text_part == {"type": "text", "text": "describe"}
    assert image_part_["type"] == "image_url"
    url = image_part_["image_url"]["url"]
    prefix = "data:image/jpeg;base64,"
    assert url.startswith(prefix)
    decoded = Image.open(io.BytesIO(base64.b64decode(url[len(prefix) :])))
    assert decoded.format == "JPEG"
    assert decoded.size == (64, 48)
    r, g, b = decoded.convert("RGB").getpixel((32, 24))
    assert r > 150 and g < 80 and b < 80
    snap = vlm.usage.snapshot()
    assert (snap["calls"], snap["prompt_tokens"], snap["completion_tokens"]) == (1, 11, 7)


def test_vlm_without_images_sends_plain_text_and_rgba_is_converted():
    server = Server(ok(chat_reply("fine")))
    vlm = OpenAIVLM("llava", provider="ollama", base_url="http://gpu:11434/v1", transport=server.transport)
    vlm.chat("just text", [])
    assert server.body()["messages"] == [{"role": "user", "content": "just text"}]
    assert "authorization" not in server.requests[0].headers
    vlm.chat("rgba", [Image.new("RGBA", (10, 10))])
    assert server.body()["messages"][0]["content"][1]["image_url"]["url"].startswith(
        "data:image/jpeg;base64,"
    )


def test_caption_uses_the_caption_prompt_and_strips():
    server = Server(ok(chat_reply("  An office.\n")))
    vlm = resolve("vlm", "vllm:Qwen/Qwen2-VL-7B", transport=server.transport, base_url="http://h:8000/v1")
    request = CaptionRequest(Image.new("RGB", (8, 8)), "rec-000003", 0.0, 3.0, (1.0, 2.0, 0.0))
    assert vlm.caption(request) == "An office."
    assert server.body()["messages"][0]["content"][0]["text"] == load_prompt("caption")


def test_verify_and_read_map_end_to_end_through_chat():
    replies = iter(
        [
            chat_reply(
                'Sure! Here it is:\n```json\n{"present": true, "caption": "a red chair and a plant"}\n```'
            ),
            chat_reply('I pick {"label": "C2", "reasoning": "closest"} as asked.'),
        ]
    )
    server = Server(lambda request: httpx.Response(200, json=next(replies)))
    vlm = resolve("vlm", "lmstudio:qwen2-vl", transport=server.transport)

    result = vlm.verify(Image.new("RGB", (8, 8)), record(), "red chair")
    assert result.present is True and result.caption == "a red chair and a plant"
    prompt = server.body()["messages"][0]["content"][0]["text"]
    assert "Target: red chair" in prompt and '"a red chair by the window"' in prompt

    candidates = [
        {"label": "C1", "x": 0.0, "y": 0.0, "description": "lobby"},
        {"label": "C2", "x": 3.5, "y": -1.25},
    ]
    choice = vlm.read_map(Image.new("RGB", (8, 8)), "where is the chair?", candidates)
    assert choice.label == "C2" and choice.reasoning == "closest"
    prompt = server.body()["messages"][0]["content"][0]["text"]
    assert "C1: (0.0, 0.0) lobby" in prompt and "C2: (3.5, -1.2)" in prompt
    assert str(server.requests[0].url) == "http://localhost:1234/v1/chat/completions"


def test_empty_or_refused_vlm_reply_is_malformed():
    server = Server(ok({"choices": [{"message": {"role": "assistant", "content": None, "refusal": "no"}}]}))
    vlm = OpenAIVLM("m", provider="vllm", transport=server.transport)
    with pytest.raises(MalformedReplyError, match="refused"):
        vlm.chat("x", [])


@pytest.mark.parametrize(
    "reply",
    [
        httpx.Response(200, text="<html>not json</html>"),
        httpx.Response(200, json=[1, 2]),
        httpx.Response(200, json={"object": "chat.completion"}),
        httpx.Response(200, json={"choices": [{"index": 0}]}),
    ],
)
def test_malformed_chat_replies(reply):
    server = Server(lambda request: reply)
    vlm = OpenAIVLM("m", provider="vllm", transport=server.transport)
    with pytest.raises(MalformedReplyError):
        vlm.chat("x", [])
    assert vlm.usage.calls == 0


# ---------------------------------------------------------------------------------------------
# Embedder


def embedding_server(dim: int = 3, shuffle: bool = True) -> Server:
    """Embeds "text <n>" as [n, 1, 0, ...], answering items in reverse order."""

    def handle(request: httpx.Request) -> httpx.Response:
        body = json.loads(request.content)
        data = [
            {"object": "embedding", "index": i, "embedding": [float(t.split()[-1]), 1.0] + [0.0] * (dim - 2)}
            for i, t in enumerate(body["input"])
        ]
        if shuffle:
            data.reverse()
        return httpx.Response(200, json={"data": data, "model": body["model"], "usage": {"prompt_tokens": 5}})

    return Server(handle)


def test_embeddings_are_batched_and_ordered_by_index():
    server = embedding_server()
    embedder = resolve("embedder", "vllm:BAAI/bge-small", transport=server.transport)
    texts = [f"text {n}" for n in range(600)]

    vectors = embedder.embed(texts)

    assert [len(server.body(i)["input"]) for i in range(len(server.requests))] == [256, 256, 88]
    assert server.body(0)["model"] == "BAAI/bge-small"
    assert str(server.requests[0].url) == "http://localhost:8000/v1/embeddings"
    assert vectors.shape == (600, 3) and vectors.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, rtol=1e-5)
    # unnormalised [n, 1, 0]: the ratio of the first two components recovers n
    np.testing.assert_allclose(vectors[:, 0] / vectors[:, 1], np.arange(600), rtol=1e-5)
    assert embedder.usage.calls == 3 and embedder.usage.prompt_tokens == 15
    assert embedder.dimension == 3 and len(server.requests) == 3  # learnt from the replies


def test_known_dimension_needs_no_request_and_unknown_is_probed_once():
    server = embedding_server(dim=5)
    known = resolve("embedder", "ollama:nomic-embed-text:latest", transport=server.transport)
    assert known.dimension == 768
    assert resolve("embedder", "openai:text-embedding-3-large", api_key="k").dimension == 3072
    assert server.requests == []

    unknown = OpenAIEmbedder("my-embedder", provider="vllm", transport=server.transport)
    server.handler = lambda request: httpx.Response(
        200, json={"data": [{"index": 0, "embedding": [0.5] * 5}]}
    )
    assert unknown.dimension == 5
    assert unknown.dimension == 5
    assert len(server.requests) == 1


def test_embedding_width_mismatch_and_count_mismatch_are_malformed():
    server = embedding_server(dim=4, shuffle=False)
    embedder = resolve("embedder", "ollama:mxbai-embed-large", transport=server.transport)
    with pytest.raises(MalformedReplyError, match="4-d embeddings, expected 1024-d"):
        embedder.embed(["text 1"])

    server.handler = lambda request: httpx.Response(200, json={"data": [{"index": 0, "embedding": [1.0]}]})
    with pytest.raises(MalformedReplyError, match="asked for 2 embeddings, got 1"):
        embedder.embed(["text 1", "text 2"])

    server.handler = lambda request: httpx.Response(200, json={"data": [{"index": 0}]})
    with pytest.raises(MalformedReplyError, match="embedding"):
        embedder.embed(["text 1"])


def test_client_is_safe_to_share_between_threads():
    server = embedding_server(dim=2)
    embedder = resolve("embedder", "vllm:e", transport=server.transport, batch_size=4)
    results: dict[int, np.ndarray] = {}

    def work(k: int) -> None:
        results[k] = embedder.embed([f"text {k * 10 + j}" for j in range(10)])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k, vectors in results.items():
        np.testing.assert_allclose(vectors[:, 0] / vectors[:, 1], np.arange(k * 10, k * 10 + 10), rtol=1e-5)
    assert len(server.requests) == 8 * 3 and embedder.usage.calls == 24


# ---------------------------------------------------------------------------------------------
# retries and errors


def make_client(server: Server, **kwargs: Any) -> tuple[OpenAICompatibleClient, list[float]]:
    client = OpenAICompatibleClient("http://model.test/v1", transport=server.transport, **kwargs)
    delays: list[float] = []
    client.sleep = delays.append
    return client, delays


def sequence(*responses: httpx.Response) -> Handler:
    queue = list(responses)
    return lambda request: queue.pop(0)


def test_429_is_retried_honouring_retry_after():
    server = Server(
        sequence(
            httpx.Response(429, headers={"Retry-After": "2"}, json={"error": {"message": "slow down"}}),
            httpx.Response(429, json={"error": {"message": "slow down"}}),
            httpx.Response(200, json={"fine": True}),
        )
    )
    client, delays = make_client(server, backoff=0.01, max_retries=4)
    assert client.post("/chat/completions", {"a": 1}) == {"fine": True}
    assert len(server.requests) == 3
    assert delays[0] == 2.0
    assert 0.02 <= delays[1] <= 0.025  # backoff * 2**1, plus at most 25% jitter
    assert all(json.loads(r.content) == {"a": 1} for r in server.requests)


def test_5xx_exhausts_bounded_retries_with_exponential_backoff():
    server = Server(lambda request: httpx.Response(500, json={"error": {"message": "CUDA out of memory"}}))
    client, delays = make_client(server, backoff=0.01, max_retries=3)
    with pytest.raises(BackendError, match="after 4 attempts.*HTTP 500: CUDA out of memory") as info:
        client.post("/chat/completions", {})
    assert not isinstance(info.value, EndpointUnreachableError)
    assert len(server.requests) == 4
    assert len(delays) == 3
    for attempt, delay in enumerate(delays):
        assert 0.01 * 2**attempt <= delay <= 0.0125 * 2**attempt


def test_retry_after_is_capped():
    server = Server(
        sequence(httpx.Response(503, headers={"Retry-After": "86400"}), httpx.Response(200, json={}))
    )
    client, delays = make_client(server, max_retries=1)
    client.post("/x", {})
    assert delays == [60.0]


@pytest.mark.parametrize(
    ("status", "body", "expected"),
    [
        (400, {"error": {"message": "model 'gpt-5o' not found"}}, "HTTP 400: model 'gpt-5o' not found"),
        (401, {"error": {"message": "Incorrect API key"}}, "Incorrect API key.*OPENAI_API_KEY"),
        (404, {"object": "error", "message": "The model `x` does not exist."}, "does not exist.*base URL"),
        (422, {"detail": "field required"}, "field required"),
        (
            429,
            {"error": {"message": "You exceeded your quota", "code": "insufficient_quota"}},
            "quota.*billing",
        ),
    ],
)
def test_other_4xx_fail_at_once_with_the_server_message(status, body, expected):
    server = Server(lambda request: httpx.Response(status, json=body))
    client, delays = make_client(server, max_retries=4)
    with pytest.raises(BackendError, match=expected):
        client.post("/chat/completions", {})
    assert len(server.requests) == 1 and delays == []


def test_connection_errors_are_retried_then_unreachable():
    def refuse(request: httpx.Request) -> httpx.Response:
        raise httpx.ConnectError("connection refused", request=request)

    server = Server(refuse)
    client, delays = make_client(server, backoff=0.01, max_retries=2)
    with pytest.raises(EndpointUnreachableError, match=r"http://model\.test/v1/embeddings.*OPENAI_BASE_URL"):
        client.post("/embeddings", {})
    assert len(server.requests) == 3 and len(delays) == 2


def test_timeout_then_success():
    calls = []

    def flaky(request: httpx.Request) -> httpx.Response:
        calls.append(1)
        if len(calls) == 1:
            raise httpx.ReadTimeout("read timed out", request=request)
        return httpx.Response(200, json={"ok": 1})

    client, delays = make_client(Server(flaky), backoff=0.01)
    assert client.post("/x", {}) == {"ok": 1} and len(delays) == 1


def closed_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_unreachable_real_endpoint_fails_quickly(monkeypatch):
    monkeypatch.delenv("METAMEMORY_BLOCK_REQUESTS", raising=False)
    port = closed_port()
    vlm = resolve(
        "vlm", "vllm:m", base_url=f"http://127.0.0.1:{port}/v1", timeout=2.0, max_retries=1, backoff=0.01
    )
    start = time.perf_counter()
    with pytest.raises(EndpointUnreachableError) as info:
        vlm.chat("hello", [])
    assert time.perf_counter() - start < 5.0
    message = str(info.value)
    assert f"http://127.0.0.1:{port}/v1/chat/completions" in message
    assert "server running" in message and "--base-url" in message and "after 2 attempts" in message


def test_block_switch_refuses_real_requests(monkeypatch):
    monkeypatch.setenv("METAMEMORY_BLOCK_REQUESTS", "1")
    llm = resolve("llm", "ollama:llama3.1", base_url="http://127.0.0.1:9/v1")
    with pytest.raises(BackendError, match="blocked in tests"):
        llm.chat([{"role": "user", "content": "hi"}])
    with pytest.raises(BackendError, match="blocked in tests"):
        resolve("embedder", "vllm:e").embed(["x"])
    # an injected transport is allowed through
    server = Server(ok(chat_reply("hi")))
    assert resolve("llm", "ollama:llama3.1", transport=server.transport).chat([]).content == "hi"


def test_payload_that_is_not_json_is_a_clear_error():
    llm = OpenAILLM("m", provider="vllm", transport=Server(ok(chat_reply())).transport)
    with pytest.raises(BackendError, match="not JSON-serialisable"):
        llm.chat([{"role": "user", "content": object()}])


# ---------------------------------------------------------------------------------------------
# configuration


def test_base_url_from_option_then_env_then_provider_default(monkeypatch):
    server = Server(ok(chat_reply()))
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    resolve("llm", "ollama:llama3", transport=server.transport).chat([])
    monkeypatch.setenv("OPENAI_BASE_URL", "http://env-host:9000/v1/")
    resolve("llm", "ollama:llama3", transport=server.transport).chat([])
    resolve("llm", "ollama:llama3", base_url="http://opt-host/v1", transport=server.transport).chat([])
    assert [str(r.url) for r in server.requests] == [
        "http://localhost:11434/v1/chat/completions",
        "http://env-host:9000/v1/chat/completions",
        "http://opt-host/v1/chat/completions",
    ]


def test_api_key_from_env_and_openai_requires_one(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(BackendError, match="needs an API key.*OPENAI_API_KEY"):
        resolve("vlm", "openai:gpt-4o")
    # a local server behind the openai provider does not need one
    assert resolve("vlm", "openai:gpt-4o", base_url="http://localhost:8000/v1").model == "gpt-4o"

    monkeypatch.setenv("OPENAI_API_KEY", "sk-env")
    server = Server(ok(chat_reply()))
    resolve("vlm", "openai:gpt-4o", transport=server.transport).chat("x", [])
    assert server.requests[0].headers["Authorization"] == "Bearer sk-env"


def test_unknown_options_are_ignored_and_bad_settings_rejected():
    server = Server(ok(chat_reply()))
    llm = resolve(
        "llm",
        "vllm:m",
        concurrency=8,
        recordings=["a"],
        api_key=None,
        timeout=None,
        transport=server.transport,
    )
    assert llm.chat([]).content == "ok"
    with pytest.raises(BackendError, match="names no model"):
        resolve("llm", "vllm")
    with pytest.raises(BackendError, match="must start with http"):
        resolve("llm", "vllm:m", base_url="localhost:8000/v1")


# ---------------------------------------------------------------------------------------------
# tool calling

TOOLS = [
    {
        "type": "function",
        "function": {
            "name": "search",
            "description": "search memory",
            "parameters": {
                "type": "object",
                "properties": {"query": {"type": "string"}},
                "required": ["query"],
            },
        },
    }
]


def test_tool_calling_wire_format_and_parsing():
    tool_calls = [
        {
            "id": "call_a",
            "type": "function",
            "function": {"name": "search", "arguments": '{"query": "sofa"}'},
        },
        {"id": "call_b", "type": "function", "function": {"name": "done", "arguments": ""}},
        {"type": "function", "function": {"name": "mi", "arguments": {"x": 1}}},
    ]
    server = Server(ok(chat_reply(None, tool_calls)))
    llm = resolve("llm", "openai:gpt-4o", api_key="sk-x", transport=server.transport)
    image = Image.new("RGB", (20, 10), "blue")
    messages = [
        {"role": "system", "content": "you find things"},
        {
            "role": "user",
            "content": [{"type": "text", "text": "where is the sofa?"}, image, image_part(image)],
        },
        {
            "role": "assistant",
            "content": None,
            "tool_calls": [
                {
                    "id": "call_0",
                    "type": "function",
                    "function": {"name": "search", "arguments": '{"query":"x"}'},
                }
            ],
        },
        {"role": "tool", "tool_call_id": "call_0", "content": '{"results": []}'},
    ]
    forced = {"type": "function", "function": {"name": "search"}}

    reply = llm.chat(messages, tools=TOOLS, tool_choice=forced)

    body = server.body()
    assert body["tools"] == TOOLS and body["tool_choice"] == forced and body["model"] == "gpt-4o"
    assert body["messages"][0] == messages[0]
    assert body["messages"][2:] == messages[2:]
    user_parts = body["messages"][1]["content"]
    assert user_parts[0] == {"type": "text", "text": "where is the sofa?"}
    for part in user_parts[1:]:
        url = part["image_url"]["url"]
        assert Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).size == (20, 10)
    assert messages[1]["content"][1] is image  # the caller's messages are not modified

    assert reply.content is None
    assert [(c.id, c.name, c.arguments) for c in reply.tool_calls] == [
        ("call_a", "search", {"query": "sofa"}),
        ("call_b", "done", {}),
        ("call_2", "mi", {"x": 1}),
    ]
    assert reply.tool_calls[0].raw_arguments == '{"query": "sofa"}'
    assert (reply.prompt_tokens, reply.completion_tokens) == (11, 7)
    assert reply.raw["id"] == "chatcmpl-1"
    assert llm.usage.calls == 1


def test_no_tools_means_no_tools_keys_and_text_reply():
    server = Server(ok(chat_reply("the sofa is in the lobby")))
    llm = resolve("llm", "vllm:m", transport=server.transport)
    reply = llm.chat([{"role": "user", "content": "hi"}])
    assert "tools" not in server.body() and "tool_choice" not in server.body()
    assert reply.content == "the sofa is in the lobby" and reply.tool_calls == []
    llm.chat([{"role": "user", "content": "hi"}], tools=TOOLS, tool_choice="required")
    assert server.body()["tool_choice"] == "required"


@pytest.mark.parametrize(
    ("arguments", "expected"),
    [
        ('{"query": "sofa"', "not valid JSON"),
        ('["sofa"]', "must be a JSON object"),
        ("sofa", "not valid JSON"),
    ],
)
def test_malformed_tool_arguments_raise_with_the_raw_text(arguments, expected):
    call = {"id": "c", "type": "function", "function": {"name": "search", "arguments": arguments}}
    llm = resolve("llm", "vllm:m", transport=Server(ok(chat_reply(None, [call]))).transport)
    with pytest.raises(MalformedReplyError, match=expected) as info:
        llm.chat([], tools=TOOLS)
    assert repr(arguments) in str(info.value) and "'search'" in str(info.value)


def test_tool_call_without_name_is_malformed():
    call = {"id": "c", "type": "function", "function": {"arguments": "{}"}}
    llm = resolve("llm", "vllm:m", transport=Server(ok(chat_reply(None, [call]))).transport)
    with pytest.raises(MalformedReplyError, match="without a function name"):
        llm.chat([], tools=TOOLS)


def test_real_http_round_trip_against_a_local_server(monkeypatch):
    """No transport injected: real sockets to a tiny local OpenAI-style server (503 once, then a reply)."""
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    seen: list[tuple[str, str, dict[str, Any]]] = []

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self):  # noqa: N802 (http.server's naming)
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            seen.append((self.path, self.headers.get("Authorization", ""), body))
            status, reply = (
                (503, {"error": {"message": "loading"}}) if len(seen) == 1 else (200, chat_reply("hi"))
            )
            data = json.dumps(reply).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        monkeypatch.delenv("METAMEMORY_BLOCK_REQUESTS", raising=False)
        base_url = f"http://127.0.0.1:{server.server_address[1]}/v1"
        llm = resolve("llm", "vllm:m", base_url=base_url, api_key="sk-local", timeout=5.0, backoff=0.01)
        assert llm.chat([{"role": "user", "content": "hello"}]).content == "hi"
    finally:
        server.shutdown()
        server.server_close()
    assert [(path, auth) for path, auth, _ in seen] == [("/v1/chat/completions", "Bearer sk-local")] * 2
    assert seen[1][2]["messages"] == [{"role": "user", "content": "hello"}]
