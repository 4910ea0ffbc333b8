"""The scripted fakes other tests build on: they must behave as documented."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from metamemory.backends import CaptionRequest, ChatReply, MapChoice, ToolCall, resolve
from metamemory.backends.fake import (
    FakeEmbedder,
    ScriptedFailure,
    ScriptedLLM,
    ScriptedVLM,
    ScriptExhaustedError,
)
from metamemory.errors import BackendError
from metamemory.types import MemoryRecord


def record(id: str = "r-000001", caption: str = "a red chair next to a vending machine") -> MemoryRecord:
    return MemoryRecord(
        id=id, caption=caption, embedding=None, time=0.0, start_time=0.0, end_time=1.0, x=2.0, y=3.0
    )


def request(segment_id: str = "rec-000004", position=(1.25, -2.0, 0.0)) -> CaptionRequest:
    return CaptionRequest(image=None, segment_id=segment_id, start_time=0.0, end_time=3.0, position=position)


# ---------------------------------------------------------------------------------------------
# FakeEmbedder


def test_fake_embedder_similarity_follows_shared_words():
    embedder = resolve("embedder", "fake:hash-64")
    assert isinstance(embedder, FakeEmbedder) and embedder.dimension == 64 and embedder.name == "fake:hash-64"
    chair, room, parking = embedder.embed(["a red chair", "red chair in a room", "parking lot"])
    assert chair @ room > 0.5
    assert chair @ room > chair @ parking + 0.3
    vectors = embedder.embed(["Vending machines!", "the vending machine", "blue sofa"])
    assert vectors.shape == (3, 64) and vectors.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, rtol=1e-6)
    assert vectors[0] @ vectors[1] == pytest.approx(1.0)  # case, plural and stopwords ignored
    assert vectors[0] @ vectors[2] < 0.9


def test_fake_embedder_is_stable_across_processes():
    code = "from metamemory.backends.fake import FakeEmbedder; print(FakeEmbedder('hash-16').embed(['red chair'])[0].tolist())"
    outputs = {
        subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONHASHSEED": seed},
        ).stdout
        for seed in ("1", "2")
    }
    assert len(outputs) == 1
    assert json.loads(outputs.pop()) == pytest.approx(
        FakeEmbedder("hash-16").embed(["red chair"])[0].tolist()
    )


def test_fake_embedder_dimension_and_bad_model():
    assert resolve("embedder", "fake").dimension == 64
    assert resolve("embedder", "fake:hash-384", concurrency=3).embed(["x"]).shape == (1, 384)
    assert FakeEmbedder().embed([]).shape == (0, 64)
    with pytest.raises(BackendError, match="hash-<dimension"):
        resolve("embedder", "fake:minilm")


# ---------------------------------------------------------------------------------------------
# ScriptedVLM


def test_scripted_vlm_captions():
    default = resolve("vlm", "fake")
    assert default.caption(request()) == "segment rec-000004 at (1.2, -2.0)"
    assert default.caption(request("rec-000005")) != default.caption(request())
    by_id = ScriptedVLM(captions={"rec-000004": "a lobby"})
    assert by_id.caption(request()) == "a lobby"
    assert by_id.caption(request("rec-000009")).startswith("segment rec-000009")
    computed = ScriptedVLM(captions=lambda r: f"place {r.segment_id[-1]}")
    assert computed.caption(request()) == "place 4"
    assert computed.usage.calls == 1 and computed.calls[0][0] == "caption"


def test_scripted_vlm_verify_default_by_caption_words():
    vlm = ScriptedVLM()
    yes = vlm.verify(None, record(), "Red chairs")
    assert yes.present and yes.caption == "a red chair next to a vending machine (verified: Red chairs)"
    no = vlm.verify(None, record(), "red sofa")
    assert not no.present and no.caption == record().caption
    assert vlm.usage.calls == 2


def test_scripted_vlm_verify_by_ids_or_callable():
    by_ids = resolve("vlm", "fake", present={"r-000002"})
    assert not by_ids.verify(None, record("r-000001"), "chair").present
    assert by_ids.verify(None, record("r-000002", "a wall"), "chair").present
    by_fn = ScriptedVLM(present=lambda rec, target: rec.x > 1 and target == "door")
    assert by_fn.verify(None, record(), "door").present
    assert not by_fn.verify(None, record(), "chair").present


def test_scripted_vlm_read_map():
    candidates = [{"label": "C1", "x": 0.0, "y": 0.0}, {"label": "C2", "x": 1.0, "y": 1.0}]
    assert ScriptedVLM().read_map(None, "where?", candidates).label == "C1"
    chooser = ScriptedVLM(choose=lambda question, cands: cands[-1]["label"])
    assert chooser.read_map(None, "where?", candidates) == MapChoice("C2", "scripted")
    explained = ScriptedVLM(choose=lambda q, c: MapChoice("C1", "nearest"))
    assert explained.read_map(None, "q", candidates).reasoning == "nearest"
    with pytest.raises(BackendError, match="no candidates"):
        ScriptedVLM().read_map(None, "q", [])


def test_scripted_vlm_fails_the_first_n_calls():
    vlm = ScriptedVLM(fail_times=2)
    for n in (1, 2):
        with pytest.raises(ScriptedFailure, match=f"failure {n} of 2"):
            vlm.caption(request())
    assert isinstance(ScriptedFailure("x"), BackendError)
    assert vlm.caption(request()).startswith("segment")
    assert len(vlm.calls) == 3 and vlm.usage.calls == 1


# ---------------------------------------------------------------------------------------------
# ScriptedLLM


def test_scripted_llm_replays_and_records():
    call = ToolCall(id="c1", name="search", arguments={"query": "sofa"}, raw_arguments='{"query": "sofa"}')
    llm = resolve(
        "llm",
        "fake",
        replies=[
            ChatReply(content=None, tool_calls=[call], prompt_tokens=5, completion_tokens=2),
            lambda messages, tools, tool_choice: ChatReply(
                content=f"{len(messages)} messages, {tool_choice}"
            ),
            "final text",
        ],
    )
    messages = [{"role": "user", "content": "where is the sofa?"}]
    tools = [{"type": "function", "function": {"name": "search"}}]

    first = llm.chat(messages, tools=tools, tool_choice="required")
    messages.append({"role": "assistant", "content": None})
    second = llm.chat(messages, tools=tools, tool_choice="auto")
    third = llm.chat(messages)

    assert first.tool_calls == [call]
    assert second.content == "2 messages, auto"
    assert third == ChatReply(content="final text")
    assert [len(c["messages"]) for c in llm.calls] == [1, 2, 2]  # copies, not the growing list
    assert llm.calls[0]["tools"] == tools and llm.calls[0]["tool_choice"] == "required"
    assert llm.calls[2]["tools"] is None
    assert llm.usage.snapshot()["calls"] == 3 and llm.usage.prompt_tokens == 5


def test_scripted_llm_runs_out_clearly():
    llm = ScriptedLLM(replies=["only one"])
    llm.chat([{"role": "user", "content": "a"}])
    with pytest.raises(ScriptExhaustedError, match="ran out: call 2 but only 1"):
        llm.chat([{"role": "user", "content": "b"}])
    with pytest.raises(ScriptExhaustedError):
        resolve("llm", "fake").chat([])
    assert issubclass(ScriptExhaustedError, BackendError)
