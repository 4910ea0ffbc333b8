"""The MCP server in process, through the SDK's own client: the tools, their schemas, their
results against a fake service, and service failures as tool errors."""

from __future__ import annotations

import logging

import anyio
import numpy as np
import pytest
from mcp import Client

from metamemory.errors import MetamemoryError
from metamemory.mcp_server import build_mcp
from metamemory.redact import forget_secrets, register_secret

pytestmark = pytest.mark.anyio

TOOLS = {"ask", "route", "search_memories", "memory_status"}


async def _call(service, tool: str, arguments: dict, mode: str = "auto"):
    with anyio.fail_after(20):
        async with Client(build_mcp(service), mode=mode) as client:
            return await client.call_tool(tool, arguments)


def _text(result) -> str:
    return " ".join(block.text for block in result.content)


@pytest.mark.parametrize("mode", ["auto", "legacy"])  # direct dispatch, and JSON-RPC over streams
async def test_the_four_tools_and_their_input_schemas(fake_service, mode):
    with anyio.fail_after(20):
        async with Client(build_mcp(fake_service), mode=mode) as client:
            tools = {t.name: t for t in (await client.list_tools()).tools}
            assert client.server_info.name == "metamemory"
            assert "memory_status" in (client.instructions or "")
    assert set(tools) == TOOLS
    for tool in tools.values():
        assert len(tool.description) > 100, tool.name  # what an agent reads to choose and call it
        assert tool.output_schema and tool.output_schema["type"] == "object", tool.name
        assert tool.annotations.read_only_hint is True

    ask = tools["ask"].input_schema
    assert ask["required"] == ["question"]
    assert set(ask["properties"]) == {"question", "at", "x", "y", "include_trace"}
    assert (
        ask["properties"]["question"]["minLength"] == 1 and ask["properties"]["question"]["maxLength"] == 2000
    )
    x = ask["properties"]["x"]["anyOf"][0]
    assert x["type"] == "number" and x["minimum"] == -1e6 and x["maximum"] == 1e6
    assert "answer" in tools["ask"].output_schema["properties"]

    route = tools["route"].input_schema
    assert sorted(route["required"]) == ["from_x", "from_y", "to_x", "to_y"]
    assert all(route["properties"][k]["type"] == "number" for k in route["required"])

    search = tools["search_memories"].input_schema
    assert not search.get("required")
    props = search["properties"]
    assert set(props) == {"text", "box", "time_min", "time_max", "limit", "offset"}
    assert props["limit"]["minimum"] == 1 and props["limit"]["maximum"] == 100
    assert props["offset"]["minimum"] == 0
    box = search["$defs"]["Box"]
    assert sorted(box["required"]) == ["x_max", "x_min", "y_max", "y_min"]
    assert box["additionalProperties"] is False
    assert set(tools["search_memories"].output_schema["required"]) == {"total", "items"}

    assert tools["memory_status"].input_schema["properties"] == {}


@pytest.mark.parametrize("mode", ["auto", "legacy"])
async def test_ask_passes_where_the_asker_is_and_returns_the_answer(fake_service, mode):
    result = await _call(
        fake_service, "ask", {"question": "Where is the red vending machine?", "x": 1, "y": -2}, mode
    )
    assert not result.is_error, _text(result)
    assert fake_service.calls == [("ask", ("Where is the red vending machine?",), {"at": (1.0, -2.0)})]
    answer = result.structured_content
    assert answer["answer"] == {"x": 10.0, "y": 0.0}
    assert answer["evidence"][0]["id"] == "rec-000005"
    assert answer["route"]["start"] == {"x": 1.0, "y": -2.0, "source": "at"}
    assert answer["trace"] is None  # only on request: it is large
    assert '"answer":{"x":10.0,"y":0.0}' in _text(result)  # compact JSON text for text-only hosts


async def test_ask_without_a_position_and_with_the_trace(fake_service):
    result = await _call(fake_service, "ask", {"question": "Where is the sofa?", "include_trace": True})
    assert not result.is_error
    assert fake_service.calls[0][2] == {"at": None}
    assert result.structured_content["trace"]["totals"] == {"tool_calls": 1}
    assert result.structured_content["route"]["start"]["source"] == "last_pose"


async def test_an_answer_of_numpy_numbers_is_sent_as_plain_json(fake_service):
    fake_service.returns["ask"] = {
        "question": "q", "answer": {"x": np.float32(1.5), "y": np.float64(2.0)}, "reason": None, "reasoning": "",
        "evidence": [], "route": {"start": None, "waypoints": np.array([[0.0, 0.0], [1.5, 2.0]]), "length": 2.5},
        "trace": None,
    }  # fmt: skip
    result = await _call(fake_service, "ask", {"question": "q"})
    assert not result.is_error, _text(result)
    assert result.structured_content["answer"] == {"x": 1.5, "y": 2.0}
    assert result.structured_content["route"]["waypoints"] == [[0.0, 0.0], [1.5, 2.0]]


async def test_no_answer_is_a_result_with_its_reason_not_an_error(fake_service):
    fake_service.returns["ask"] = {
        "question": "Where is the piano?", "answer": None, "reason": "nothing in the memory matches 'piano'",
        "reasoning": "", "evidence": [], "route": {"start": None, "waypoints": [], "length": None}, "trace": None,
    }  # fmt: skip
    result = await _call(fake_service, "ask", {"question": "Where is the piano?"})
    assert not result.is_error
    assert result.structured_content["answer"] is None
    assert "piano" in result.structured_content["reason"]


@pytest.mark.parametrize(
    ("arguments", "says"),
    [
        ({"question": "Where is it?", "x": 3}, "both x and y"),
        ({"question": "   "}, "field 'question' must be a non-empty text"),
        ({"question": ""}, "field 'question' must be a non-empty text"),
        ({"question": "q" * 2001}, "ask in at most 2000"),
        ({"question": "Where?", "x": 1e9, "y": 0}, "x: Input should be less than or equal to 1000000"),
        ({"x": 1, "y": 2}, "question: Field required"),
        ({"question": "Where?", "at": [1]}, "at: List should have at least 2 items"),
        ({"question": "Where?", "at": [1, 2], "x": 1, "y": 2}, "give where the asker is once"),
        ({"question": "Where?", "where": [1, 2]}, "unknown argument(s) 'where': this tool takes question, at"),
    ],
)
async def test_bad_ask_arguments_are_refused_before_the_service(fake_service, arguments, says):
    result = await _call(fake_service, "ask", arguments)
    text = _text(result)
    assert result.is_error and says in text, text
    assert "pydantic" not in text and "input_value" not in text  # the service's words, not a dump
    assert fake_service.calls == []


@pytest.mark.parametrize("where", [{"at": [1, -2]}, {"at": [1, -2, 0.5]}, {"x": 1, "y": -2}])
async def test_ask_takes_at_like_http_with_x_and_y_as_aliases(fake_service, where):
    result = await _call(fake_service, "ask", {"question": "Where is the sofa?", **where})
    assert not result.is_error, _text(result)
    assert fake_service.calls[0][2] == {"at": (1.0, -2.0)}


async def test_route(fake_service):
    result = await _call(fake_service, "route", {"from_x": 0, "from_y": 0, "to_x": 3, "to_y": 4})
    assert not result.is_error
    assert fake_service.calls == [("route", ((0.0, 0.0), (3.0, 4.0)), {})]
    assert result.structured_content == {"waypoints": [[0.0, 0.0], [3.0, 4.0]], "length": 5.0}


async def test_route_needs_all_four_coordinates(fake_service):
    result = await _call(fake_service, "route", {"from_x": 0, "from_y": 0, "to_x": 3})
    assert result.is_error and "to_y" in _text(result)
    assert fake_service.calls == []


async def test_search_memories_passes_the_filters_on(fake_service):
    arguments = {
        "text": "  vending machine ", "box": {"x_min": -1, "y_min": -2, "x_max": 20, "y_max": 2},
        "time_min": 100, "time_max": 200, "limit": 100, "offset": 5,
    }  # fmt: skip
    result = await _call(fake_service, "search_memories", arguments)
    assert not result.is_error, _text(result)
    assert fake_service.calls == [
        ("search", (), {"text": "vending machine", "box": (-1.0, -2.0, 20.0, 2.0), "time_min": 100.0,
                        "time_max": 200.0, "limit": 100, "offset": 5})
    ]  # fmt: skip
    found = result.structured_content
    assert found["total"] == 1 and found["items"][0]["id"] == "rec-000005"
    assert found["items"][0]["image"] is None  # the service's extra fields pass through


async def test_search_memories_defaults(fake_service):
    result = await _call(fake_service, "search_memories", {})
    assert not result.is_error
    assert fake_service.calls[0][2] == {
        "text": None,
        "box": None,
        "time_min": None,
        "time_max": None,
        "limit": 20,
        "offset": 0,
    }


@pytest.mark.parametrize(
    ("arguments", "says"),
    [
        ({"limit": 101}, "limit"),
        ({"limit": 0}, "limit"),
        ({"offset": -1}, "offset"),
        ({"box": {"x_min": 5, "y_min": 0, "x_max": 1, "y_max": 1}}, "x_min <= x_max"),
        ({"box": {"x_min": 0, "y_min": 0, "x_max": 1}}, "y_max"),
        ({"time_min": 200, "time_max": 100}, "time_min is after time_max"),
        ({"text": "w" * 501}, "text"),
    ],
)
async def test_bad_search_arguments_are_refused_before_the_service(fake_service, arguments, says):
    result = await _call(fake_service, "search_memories", arguments)
    assert result.is_error and says in _text(result)
    assert fake_service.calls == []


async def test_memory_status(fake_service):
    result = await _call(fake_service, "memory_status", {})
    assert not result.is_error
    assert result.structured_content == {"memory": "mem", "count": 30, "embedder": {"name": "fake:hash-64"}}


SECRET = "sk-test-0123456789abcdef"


@pytest.fixture
def secret():
    register_secret(SECRET)
    yield SECRET
    forget_secrets()


@pytest.mark.parametrize("tool", sorted(TOOLS))
async def test_a_service_error_is_a_tool_error_with_its_message_and_no_secret(fake_service, secret, tool):
    fake_service.raises = MetamemoryError(f"the endpoint said: invalid key {secret}; check --api-key")
    arguments = {"ask": {"question": "q"}, "route": {"from_x": 0, "from_y": 0, "to_x": 1, "to_y": 1}}.get(
        tool, {}
    )
    result = await _call(fake_service, tool, arguments)
    text = _text(result)
    assert result.is_error and result.structured_content is None
    assert "the endpoint said: invalid key ***; check --api-key" in text
    assert secret not in text and "Traceback" not in text


async def test_a_crash_in_the_service_is_an_internal_error_without_its_details(fake_service, secret, caplog):
    fake_service.raises = RuntimeError(f"connection string postgres://u:{secret}@db")
    with caplog.at_level(logging.INFO):
        result = await _call(fake_service, "memory_status", {})
    text = _text(result)
    assert result.is_error
    assert "internal error" in text and "RuntimeError" in text and "server's log" in text
    assert secret not in text and "postgres" not in text and "Traceback" not in text
    assert secret not in caplog.text and "RuntimeError" in caplog.text


async def test_a_result_of_the_wrong_shape_is_an_internal_error(fake_service):
    fake_service.returns["route"] = {"path": [[0, 0]]}
    result = await _call(fake_service, "route", {"from_x": 0, "from_y": 0, "to_x": 1, "to_y": 1})
    assert result.is_error and "unexpected shape" in _text(result)


def test_building_the_server_leaves_logging_to_the_host(fake_service, monkeypatch):
    root = logging.getLogger()
    monkeypatch.setattr(root, "handlers", [])
    build_mcp(fake_service)
    assert root.handlers == []  # the SDK would otherwise install a Rich handler on the root logger
