"""JSON inputs nested far beyond any real file are refused with one clear line, never a
RecursionError traceback."""

from __future__ import annotations

import json

import pytest

from metamemory import jsonio
from metamemory.cli import main

DEEP = "[" * 100_000 + "]" * 100_000


def test_deep_nesting_is_a_decode_error_not_a_recursion_error():
    with pytest.raises(json.JSONDecodeError, match="nested too deeply"):
        jsonio.loads(DEEP)
    with pytest.raises(json.JSONDecodeError, match="nested too deeply"):
        jsonio.loads(DEEP.encode())
    assert jsonio.loads('{"a": [[1]]}') == {"a": [[1]]}


def test_eval_on_a_deeply_nested_dataset_is_one_line(tmp_path, hand_memory_lite, capsys):
    dataset = tmp_path / "questions.json"
    dataset.write_text(DEEP)
    root = str(hand_memory_lite.root)
    hand_memory_lite.close()
    code = main(["eval", "--dataset", str(dataset), "--memory", root, "--format", "cases", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error:") and "nested too deeply" in err and "Traceback" not in err


def test_build_from_a_deeply_nested_captions_file_is_one_line(tmp_path, capsys):
    captions = tmp_path / "captions.json"
    captions.write_text(DEEP)
    code = main(["build", str(captions), "--memory", str(tmp_path / "m"), "--embedder", "fake:hash-64"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error:") and "nested too deeply" in err and "Traceback" not in err


def test_a_deeply_nested_model_reply_is_a_malformed_reply():
    from metamemory.backends.base import parse_json_object
    from metamemory.errors import MalformedReplyError

    with pytest.raises(MalformedReplyError, match="nested too deeply"):
        parse_json_object('{"a": ' + DEEP + "}", who="vlm")


def test_a_deeply_nested_endpoint_body_is_a_malformed_reply():
    import httpx

    from metamemory.backends.openai_compat.client import OpenAICompatibleClient
    from metamemory.errors import MalformedReplyError

    body = ('{"choices": ' + DEEP + "}").encode()
    transport = httpx.MockTransport(lambda request: httpx.Response(200, content=body))
    client = OpenAICompatibleClient("http://127.0.0.1:9/v1", max_retries=0, transport=transport)
    with pytest.raises(MalformedReplyError, match="invalid JSON"):
        client.post("/chat/completions", {"model": "m", "messages": []})
