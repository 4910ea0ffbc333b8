"""Bounded work under hostile input: a server that trickles its reply, a model that asks for 300
tool calls or k=50, a question that would spend calls without end, captions of megabytes, replies
of megabytes quoted in errors, nonsense settings and token counts, escape sequences bound for a
terminal, and ``--json`` failures that printed nothing.

Servers here listen on 127.0.0.1 only, serve a bounded number of bytes and are stopped by the test.
New names are imported inside the tests, so that each test fails on its own without its fix.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import httpx
import numpy as np
import pytest

from metamemory.backends.base import Backend, ChatReply, Embedder, ToolCall, parse_json_object
from metamemory.backends.fake import ScriptedLLM, ScriptedVLM
from metamemory.backends.openai_compat import OpenAICompatibleClient, OpenAIEmbedder, OpenAILLM
from metamemory.cli import main
from metamemory.errors import BackendError, EndpointUnreachableError, MalformedReplyError
from metamemory.tools.base import Tool
from metamemory.tools.schema import check_arguments
from recording_fixtures import VENDING, write_corridor_captions

# ---------------------------------------------------------------------------------------------
# a raw loopback server: full control over when each byte is sent


@contextmanager
def loopback_server(respond: Callable[[socket.socket, threading.Event], None]) -> Iterator[str]:
    """Serve ``respond(connection, stop)`` to each client on 127.0.0.1; yields the base URL.

    The accept loop polls ``stop`` every 0.1 s; leaving the block sets it, closes the socket and
    joins the thread, so nothing outlives the test.
    """
    stop = threading.Event()
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen(4)
    listener.settimeout(0.1)
    workers: list[threading.Thread] = []

    def handle(conn: socket.socket) -> None:
        with conn:
            conn.settimeout(1.0)
            try:
                _read_request(conn)
                respond(conn, stop)
            except OSError:
                pass  # the client hung up: what a deadline does

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            worker = threading.Thread(target=handle, args=(conn,), daemon=True)
            workers.append(worker)
            worker.start()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{listener.getsockname()[1]}/v1"
    finally:
        stop.set()
        thread.join(timeout=2)
        listener.close()
        for worker in workers:
            worker.join(timeout=2)


def _read_request(conn: socket.socket) -> None:
    data = b""
    while b"\r\n\r\n" not in data and len(data) < 1_000_000:
        chunk = conn.recv(65536)
        if not chunk:
            return
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    length = 0
    for line in head.split(b"\r\n"):
        if line.lower().startswith(b"content-length:"):
            length = int(line.split(b":", 1)[1])
    while len(body) < length:
        chunk = conn.recv(65536)
        if not chunk:
            return
        body += chunk


def trickle(data: bytes, every: float) -> Callable[[socket.socket, threading.Event], None]:
    """Send ``data`` one byte every ``every`` seconds (well under any per-read timeout)."""

    def respond(conn: socket.socket, stop: threading.Event) -> None:
        for i in range(len(data)):
            if stop.wait(every):
                return
            conn.sendall(data[i : i + 1])

    return respond


def http_reply(body: bytes, status: str = "200 OK") -> bytes:
    return (
        f"HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n".encode()
        + body
    )


def send_all(data: bytes) -> Callable[[socket.socket, threading.Event], None]:
    return lambda conn, stop: conn.sendall(data)


REPLY = json.dumps({"choices": [{"message": {"role": "assistant", "content": "ok"}}]}).encode()


@pytest.fixture
def real_requests(monkeypatch):
    """These tests talk to their own loopback servers: lift the off-switch for them only."""
    monkeypatch.delenv("METAMEMORY_BLOCK_REQUESTS", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)


# ---------------------------------------------------------------------------------------------
# 1. a whole-request deadline


@pytest.mark.parametrize(
    "where",
    ["body", "headers"],
)
def test_a_trickling_server_is_cut_off_at_the_whole_request_deadline(real_requests, where):
    # 30 bytes at 0.25 s each: 7.5 s in all, each byte well inside httpx's per-read timeout of 1 s
    if where == "body":
        head = http_reply(REPLY)[: -len(REPLY)]
        respond: Callable[..., None] = lambda conn, stop: (  # noqa: E731
            conn.sendall(head),
            trickle(REPLY[:30], 0.25)(conn, stop),
        )
    else:
        respond = trickle(http_reply(REPLY)[:30], 0.25)
    with loopback_server(respond) as base_url:
        client = OpenAICompatibleClient(base_url, timeout=1.0, max_retries=0)
        start = time.perf_counter()
        with pytest.raises(EndpointUnreachableError, match=r"within --timeout \(1 s\)") as info:
            client.post("/chat/completions", {"model": "m"})
        elapsed = time.perf_counter() - start
        client.close()
    assert elapsed < 2.5, f"took {elapsed:.1f} s with --timeout 1"
    assert "timed out" in str(info.value)


def test_the_deadline_holds_for_an_injected_transport_too():
    def slow_body() -> Iterator[bytes]:
        for _ in range(30):  # 6 s in all, unless cut off
            time.sleep(0.2)
            yield b" "

    transport = httpx.MockTransport(lambda request: httpx.Response(200, content=slow_body()))
    client = OpenAICompatibleClient("http://model.test/v1", timeout=0.5, max_retries=0, transport=transport)
    start = time.perf_counter()
    with pytest.raises(EndpointUnreachableError, match="no complete reply"):
        client.post("/chat/completions", {})
    assert time.perf_counter() - start < 2.0


def test_a_reply_larger_than_the_cap_is_not_read(monkeypatch):
    from metamemory.backends.openai_compat import client as client_module

    monkeypatch.setattr(client_module, "MAX_REPLY_BYTES", 1000)
    chunks = [b"x" * 600] * 50
    transport = httpx.MockTransport(lambda request: httpx.Response(200, content=iter(chunks)))
    client = OpenAICompatibleClient("http://model.test/v1", max_retries=3, transport=transport)
    client.sleep = lambda seconds: None
    with pytest.raises(MalformedReplyError, match="larger than"):
        client.post("/chat/completions", {})


def test_a_prompt_reply_is_read_as_before(real_requests):
    with loopback_server(send_all(http_reply(REPLY))) as base_url:
        llm = OpenAILLM("m", provider="vllm", base_url=base_url, timeout=2.0, max_retries=0)
        assert llm.chat([{"role": "user", "content": "hi"}]).content == "ok"
        llm.client.close()


# ---------------------------------------------------------------------------------------------
# 2a. at most N tool calls per reply


def _counting_tool(runs: list[dict[str, Any]]) -> Tool:
    def ssr(target: str, k: int = 5) -> dict[str, Any]:
        runs.append({"target": target, "k": k})
        return {"candidates": [{"id": "m1", "x": 1.0, "y": 2.0}]}

    return Tool(
        "ssr",
        "search",
        {"type": "object", "properties": {"target": {"type": "string"}, "k": {"type": "integer"}}},
        ssr,
    )


def _final(call_id: str = "f") -> ToolCall:
    args = {"x": 1.0, "y": 2.0, "evidence_ids": ["m1"], "reasoning": "seen"}
    return ToolCall(call_id, "final_answer", args, json.dumps(args))


def test_only_the_first_tool_calls_of_a_reply_are_run_and_the_model_is_told(capsys):
    from metamemory.agent.loop import MAX_TOOL_CALLS_PER_REPLY, run_agent

    runs: list[dict[str, Any]] = []
    flood = [ToolCall(f"c{i}", "ssr", {"target": f"t{i}"}, "") for i in range(300)]
    llm = ScriptedLLM(replies=[ChatReply(None, flood), ChatReply(None, [_final()])])
    result = run_agent("where?", llm, [_counting_tool(runs)])

    assert result.answered
    assert len(runs) == MAX_TOOL_CALLS_PER_REPLY <= 10
    step = result.trace.steps[0]
    assert len(step.tool_calls) == MAX_TOOL_CALLS_PER_REPLY
    assert "300" in step.feedback and "ignored" in step.feedback
    # the model sees it: the history sent with the second call carries the feedback
    history = llm.calls[1]["messages"]
    assert any(m["role"] == "user" and "ignored" in str(m["content"]) for m in history)
    # and every tool call in that history has its tool message (the protocol requires it)
    asked = [c["id"] for m in history if m["role"] == "assistant" for c in m.get("tool_calls") or []]
    answered = [m["tool_call_id"] for m in history if m["role"] == "tool"]
    assert asked == answered and len(asked) == MAX_TOOL_CALLS_PER_REPLY


# ---------------------------------------------------------------------------------------------
# 2b. a cap on the k an LLM may choose


def test_the_llm_facing_retrieval_tools_cap_k_below_the_schema(hand_memory):
    from metamemory.tools.base import LLM_MAX_K
    from metamemory.tools.context import ToolContext
    from metamemory.tools.srr import srr_tool
    from metamemory.tools.ssr import semantic_retrieval, ssr_tool

    ctx = ToolContext(hand_memory)
    assert LLM_MAX_K <= 20
    ssr, srr = ssr_tool(ctx), srr_tool(ctx)
    for tool, args in ((ssr, {"target": "vending machine"}), (srr, {"x": 0, "y": 0, "radius": 50, "target": "sofa"})):
        assert tool.parameters["properties"]["k"]["maximum"] == LLM_MAX_K
        problem = check_arguments(tool.parameters, {**args, "k": 50})
        assert problem is not None and str(LLM_MAX_K) in problem
        assert check_arguments(tool.parameters, {**args, "k": LLM_MAX_K}) is None
    assert len(ssr.run(target="vending machine", k=LLM_MAX_K).candidates) == LLM_MAX_K
    # planners calling the function directly keep the wider bound
    assert len(semantic_retrieval(ctx, "vending machine", k=30, check=False).candidates) == 30


# ---------------------------------------------------------------------------------------------
# 2c. a per-question budget of model calls


class _Paid(Backend):
    """Stands in for a VLM the tools call (only its usage counter matters here)."""

    provider = "paid"


def test_the_loop_stops_when_the_model_call_budget_is_spent():
    from metamemory.agent.loop import run_agent

    vlm = _Paid("v")
    runs: list[dict[str, Any]] = []

    def ssr(target: str) -> dict[str, Any]:
        runs.append({"target": target})
        for _ in range(3):
            vlm.usage.add()
        return {"candidates": [{"id": f"m{len(runs)}"}]}

    tool = Tool("ssr", "search", {"type": "object", "properties": {"target": {"type": "string"}}}, ssr)
    llm = ScriptedLLM(replies=[ChatReply(None, [ToolCall(f"c{i}", "ssr", {"target": "x"}, "")]) for i in range(8)])
    result = run_agent("where?", llm, [tool], max_steps=8, max_model_calls=10, counted=[vlm])

    assert not result.answered
    assert "budget" in result.reason and "10" in result.reason
    # 1 LLM + 3 VLM calls per step: the third step spends 12 >= 10, the fourth LLM call is never made
    assert len(llm.calls) == 3 and len(runs) == 3
    assert result.trace.reason == result.reason
    assert any("model calls" in note and "of 10" in note for note in result.trace.notes())


def test_a_question_through_answer_question_reports_and_respects_the_budget(hand_memory):
    from metamemory.agent.ask import answer_question

    vlm = ScriptedVLM()
    ssr = ToolCall("c", "ssr", {"target": "vending machine", "k": 20}, "")
    llm = ScriptedLLM(replies=[ChatReply(None, [ssr])] * 8)
    answer = answer_question(hand_memory, "Where is the vending machine?", llm=llm, vlm=vlm, max_model_calls=15)

    assert answer.position is None and "budget" in answer.reason
    assert len(llm.calls) == 1  # 1 LLM call + 20 checks spent the budget of 15
    assert vlm.usage.calls == 20


def test_the_cli_has_a_model_call_budget_flag():
    from metamemory.cli import build_parser

    args = build_parser().parse_args(["ask", "q", "--memory", "m", "--max-model-calls", "7"])
    assert args.max_model_calls == 7


# ---------------------------------------------------------------------------------------------
# 2d. texts are cut before any embedder sees them

HUGE = "a red vending machine " * 500_000  # 11 MB


class _Recording(Embedder):
    provider = "rec"
    dimension = 4

    def __init__(self) -> None:
        super().__init__("r")
        self.lengths: list[int] = []

    def _embed(self, texts: list[str]) -> Any:
        self.lengths += [len(t) for t in texts]
        return np.ones((len(texts), 4), dtype=np.float32)


def test_the_base_embedder_cuts_every_text_first():
    from metamemory.backends.base import MAX_EMBED_CHARS

    embedder = _Recording()
    embedder.embed([HUGE, "short"])
    assert embedder.lengths == [MAX_EMBED_CHARS, 5]


def test_the_openai_embedder_sends_cut_texts():
    from metamemory.backends.base import MAX_EMBED_CHARS

    sent: list[int] = []

    def handle(request: httpx.Request) -> httpx.Response:
        texts = json.loads(request.content)["input"]
        sent.extend(len(t) for t in texts)
        data = [{"index": i, "embedding": [1.0, 0.0]} for i in range(len(texts))]
        return httpx.Response(200, json={"data": data})

    embedder = OpenAIEmbedder("e", provider="vllm", transport=httpx.MockTransport(handle))
    embedder.embed([HUGE])
    embedder._embed([HUGE])  # the direct path too
    assert sent == [MAX_EMBED_CHARS, MAX_EMBED_CHARS]


def test_the_sentence_transformers_runtimes_get_cut_texts():
    from metamemory.backends import onnx_st
    from metamemory.backends.base import MAX_EMBED_CHARS
    from metamemory.backends.sentence_transformers import SentenceTransformerEmbedder, _TorchEncoder

    seen: list[int] = []

    class Model:  # a SentenceTransformer stand-in
        def encode(self, texts: list[str], **_: Any) -> Any:
            seen.extend(len(t) for t in texts)
            return np.ones((len(texts), 3), dtype=np.float32)

    torch_like = _TorchEncoder.__new__(_TorchEncoder)
    torch_like.model, torch_like.dimension = Model(), 3
    torch_like.encode([HUGE], batch_size=8)

    class Encoding:
        ids = attention_mask = type_ids = [1, 2]

    class Tokenizer:
        def encode_batch(self, texts: list[str]) -> list[Encoding]:
            seen.extend(len(t) for t in texts)
            return [Encoding() for _ in texts]

    class Session:
        def run(self, outputs: Any, feed: dict[str, Any]) -> Any:
            return [np.ones((len(feed["input_ids"]), 3), dtype=np.float32)]

    onnx = onnx_st.OnnxEncoder.__new__(onnx_st.OnnxEncoder)
    onnx.lowercase, onnx.tokenizer, onnx.session = True, Tokenizer(), Session()
    onnx.inputs, onnx.output, onnx.dimension = ["input_ids", "attention_mask"], "sentence_embedding", 3
    onnx.encode([HUGE, "x"], batch_size=8)

    embedder = SentenceTransformerEmbedder()
    embedder._model = torch_like
    embedder.embed([HUGE])
    assert seen == [MAX_EMBED_CHARS, MAX_EMBED_CHARS, 1, MAX_EMBED_CHARS]


# ---------------------------------------------------------------------------------------------
# 2e. error messages quote a bad reply briefly

MEGA = "{" + "x" * 1_000_000


def test_errors_quote_at_most_a_few_hundred_characters_of_a_reply():
    messages = []
    call = {"id": "c", "type": "function", "function": {"name": "ssr", "arguments": MEGA}}
    reply = {"choices": [{"message": {"role": "assistant", "content": None, "tool_calls": [call]}}]}
    llm = OpenAILLM("m", provider="vllm", transport=httpx.MockTransport(lambda r: httpx.Response(200, json=reply)))
    with pytest.raises(MalformedReplyError) as info:
        llm.chat([])
    messages.append(str(info.value))

    for text in (MEGA, "no json here " * 100_000, "{" * 100_000):
        start = time.perf_counter()
        with pytest.raises(MalformedReplyError) as info:
            parse_json_object(text, "vlm")
        assert time.perf_counter() - start < 1.0  # no quadratic search either
        messages.append(str(info.value))

    error = httpx.Response(400, json={"error": {"message": "bad " * 100_000}})
    client = OpenAICompatibleClient("http://model.test/v1", transport=httpx.MockTransport(lambda r: error))
    with pytest.raises(BackendError) as info:
        client.post("/chat/completions", {})
    messages.append(str(info.value))
    messages.append(check_arguments({"type": "object", "properties": {"k": {"type": "integer"}}}, {"k": MEGA}) or "")
    messages.append(check_arguments({"type": "object", "properties": {}}, {MEGA: 1}) or "")

    for message in messages:
        assert 0 < len(message) < 1000, message[:200]


def test_an_unknown_tool_and_unseen_evidence_are_reported_briefly():
    from metamemory.agent.loop import run_agent

    runs: list[dict[str, Any]] = []
    bad_final = {"x": 1.0, "y": 2.0, "evidence_ids": [f"id-{i}" for i in range(20_000)], "reasoning": "r"}
    llm = ScriptedLLM(
        replies=[
            ChatReply(None, [ToolCall("a", "ssr", {"target": "t"}, "")]),
            ChatReply(None, [ToolCall("b", "z" * 100_000, {}, "")]),
            ChatReply(None, [ToolCall("c", "final_answer", bad_final, "")]),
            ChatReply(None, [_final()]),
        ]
    )
    result = run_agent("where?", llm, [_counting_tool(runs)], max_malformed=3)
    assert result.answered
    errors = [c.error for c in result.trace.tool_calls() if c.error]
    assert len(errors) == 2 and all(len(e) < 1000 for e in errors)


# ---------------------------------------------------------------------------------------------
# 3. no tracebacks for nonsense settings and token counts


@pytest.fixture
def tiny_memory(tmp_path, capsys):
    planted = "a sofa \x1b]0;pwned\x07in a \x1b[2J\x1b[31mlounge\x9b1m with \x07 a bell\r"
    path = write_corridor_captions(tmp_path / "captions.json", n=12, specials={5: VENDING, 8: planted})
    mem = tmp_path / "mem"
    assert main(["-q", "build", str(path), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    capsys.readouterr()
    return mem


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--timeout", "-1"], "--timeout"),
        (["--timeout", "nan"], "--timeout"),
        (["--timeout", "inf"], "--timeout"),
        (["--timeout", "0"], "--timeout"),
        (["--max-retries", "-1"], "--max-retries"),
    ],
)
def test_nonsense_timeouts_and_retries_are_one_line(real_requests, tiny_memory, capsys, flags, named):
    argv = ["ask", "Where is the red vending machine?", "--memory", str(tiny_memory), "--llm", "vllm:m"]
    assert main([*argv, "--base-url", f"http://127.0.0.1:{_closed_port()}/v1", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1, err
    assert named in err and "connection failed" not in err


@pytest.mark.parametrize("bad", [float("nan"), -1, 0, "soon", True])
def test_the_client_refuses_a_nonsense_timeout(bad):
    with pytest.raises(BackendError, match="timeout must be"):
        OpenAICompatibleClient("http://model.test/v1", timeout=bad)


@pytest.mark.parametrize(
    "usage",
    [
        {"prompt_tokens": "12", "completion_tokens": None},
        {"prompt_tokens": None, "completion_tokens": {"n": 3}},
        {"prompt_tokens": {"cached": 4}, "completion_tokens": "7"},
        {"prompt_tokens": [1], "completion_tokens": 2.5, "total_tokens": "x"},
        {"prompt_tokens": -5, "completion_tokens": True},
        "lots",
    ],
)
def test_token_counts_that_are_not_integers_count_as_unknown(usage):
    reply = {"choices": [{"message": {"role": "assistant", "content": "fine"}}], "usage": usage}
    llm = OpenAILLM("m", provider="vllm", transport=httpx.MockTransport(lambda r: httpx.Response(200, json=reply)))
    answer = llm.chat([])
    assert answer.content == "fine"
    assert (answer.prompt_tokens, answer.completion_tokens) == (0, 0)
    assert llm.usage.calls == 1


# ---------------------------------------------------------------------------------------------
# 4. model text printed to a terminal is stripped of control and escape sequences


def test_the_terminal_sanitiser_strips_escape_and_control_sequences():
    from metamemory.cli.terminal import terminal_safe

    planted = "red\x1b[31m machine\x1b[0m\x1b]0;title\x07 by \x1b]8;;http://x\x1b\\door\x9b2J\r\x00\x7f\x85\x1bc\u202e!"
    assert terminal_safe(planted) == "red machine by door!"
    assert terminal_safe("two\nlines\tand tab") == "two\nlines\tand tab"
    assert terminal_safe("plain ünïcödé 東京") == "plain ünïcödé 東京"


def test_ask_prints_no_escape_sequences_from_captions_or_replies(tiny_memory, capsys):
    assert main(["ask", "Where is the sofa in the lounge?", "--memory", str(tiny_memory), "--at", "0,0"]) == 0
    out = capsys.readouterr().out
    assert "sofa" in out and "lounge" in out
    assert not any(c in out for c in "\x1b\x07\x9b\r"), repr(out)


def test_format_answer_strips_a_planted_reply():
    from metamemory.cli.ask import format_answer
    from metamemory.types import Answer, Evidence

    answer = Answer(
        "q",
        (1.0, 2.0),
        [Evidence("m1", "a cup\x1b[8m hidden", None, 1.0, 2.0)],
        reasoning="because\x1b]52;c;ZXZpbA==\x07 it is there",
    )
    text = format_answer(answer)
    assert "\x1b" not in text and "because it is there" in text and "a cup hidden" in text
    failed = format_answer(Answer("q", None, reason="model said \x1b[2Jno"))
    assert failed.startswith("no answer: model said no")


# ---------------------------------------------------------------------------------------------
# 5. --json prints the failure on stdout too


def _closed_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.parametrize("endpoint", ["dead", "malformed"])
def test_ask_json_prints_a_failure_object_when_the_model_fails(real_requests, tiny_memory, capsys, endpoint):
    normal_argv = ["ask", "Where is the red vending machine?", "--memory", str(tiny_memory), "--json"]
    assert main(normal_argv) == 0
    normal = json.loads(capsys.readouterr().out)

    def run(role: str, base_url: str) -> int:
        flags = [role, "vllm:m", "--base-url", base_url, "--timeout", "2", "--max-retries", "0"]
        return main([*normal_argv, *flags])

    if endpoint == "dead":
        code = run("--llm", f"http://127.0.0.1:{_closed_port()}/v1")
    else:  # the agent retries an unreadable LLM reply; a VLM's fails the question
        with loopback_server(send_all(http_reply(b"<html>not json</html>"))) as base_url:
            code = run("--vlm", base_url)
    captured = capsys.readouterr()
    assert code == 2
    failure = json.loads(captured.out)
    assert set(failure) == set(normal)
    assert failure["answer"] is None and failure["question"] == "Where is the red vending machine?"
    assert failure["reason"] and ("unreachable" in failure["reason"] or "invalid JSON" in failure["reason"])
    assert failure["evidence"] == [] and failure["route"]["waypoints"] == []
    assert captured.err.startswith("error:")
