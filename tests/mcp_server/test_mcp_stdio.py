"""``metamemory mcp`` end to end: the SDK's stdio client starts the command on a real memory
(built from a captions file with the fake embedder), lists the tools, asks, and stops it."""

from __future__ import annotations

import json
import os
import sys
import time

import anyio
import pytest
from mcp import Client, StdioServerParameters

from metamemory.cli import main
from recording_fixtures import VENDING, write_corridor_captions

pytestmark = [pytest.mark.anyio, pytest.mark.slow]


@pytest.fixture
def memory_dir(tmp_path):
    captions = write_corridor_captions(
        tmp_path / "captions.json", specials={5: VENDING, 25: "a blue sofa in a lounge"}
    )
    mem = tmp_path / "mem"
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    return mem


def _reopen(mem) -> int:
    """The memory's count, opened again by this process: only possible once the server (and its
    Milvus Lite process) let go of it, so the server was stopped."""
    from metamemory.memory import Memory

    deadline = time.monotonic() + 15
    while True:
        try:
            with Memory.open(mem) as memory:
                return memory.store.count()
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


async def test_mcp_over_stdio_on_a_real_memory(memory_dir, tmp_path):
    server = StdioServerParameters(
        command=sys.executable,
        args=["-m", "metamemory", "mcp", "--memory", str(memory_dir), "--embedder", "fake:hash-64"],
        env=dict(os.environ),  # the SDK passes only a few variables by default; the test's off-switches too
        cwd=str(tmp_path),
    )
    with anyio.fail_after(60):
        async with Client(server) as client:
            tools = {t.name for t in (await client.list_tools()).tools}
            assert tools == {"ask", "route", "search_memories", "memory_status"}

            status = await client.call_tool("memory_status", {})
            assert not status.is_error, status.content
            assert status.structured_content["count"] == 30
            assert status.structured_content["embedder"]["name"] == "fake:hash-64"

            result = await client.call_tool(
                "ask", {"question": "Where is the red vending machine?", "x": 0, "y": 0}
            )
            assert not result.is_error, result.content
            answer = result.structured_content
            assert answer["answer"] == {"x": 10.0, "y": 0.0}
            assert answer["evidence"][0]["caption"].startswith("a red vending machine")
            assert answer["route"]["start"]["source"] == "at"
            assert answer["route"]["waypoints"][0] == [0.0, 0.0]
            assert json.loads(result.content[0].text) == answer  # the text is the same JSON

            found = await client.call_tool("search_memories", {"text": "sofa", "limit": 5})
            assert not found.is_error, found.content
            assert [i["caption"] for i in found.structured_content["items"]] == ["a blue sofa in a lounge"]

            refused = await client.call_tool("ask", {"question": "Where?", "x": 0})
            assert refused.is_error and "both x and y" in refused.content[0].text
    assert _reopen(memory_dir) == 30


def test_mcp_reports_a_missing_memory_in_one_line(tmp_path, capsys):
    assert main(["mcp", "--memory", str(tmp_path / "nowhere"), "--embedder", "fake:hash-64"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1 and "Traceback" not in err
