"""The tool-calling agent loop and its trace, against a scripted fake LLM and fake tools."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from metamemory.agent.loop import (
    FINAL_ANSWER,
    AgentError,
    check_arguments,
    final_answer_tool,
    run_agent,
)
from metamemory.backends.base import ChatReply, ToolCall
from metamemory.backends.fake import ScriptedLLM
from metamemory.errors import MalformedReplyError
from metamemory.tools.base import Tool, ToolError
from metamemory.trace import Trace

# ---------------------------------------------------------------------------------------------
# fakes


def raising(exc: Exception) -> Callable[..., ChatReply]:
    """A scripted reply that raises ``exc`` (what a backend does with unreadable tool calls)."""

    def reply(messages: Any, tools: Any, tool_choice: Any) -> ChatReply:
        raise exc

    return reply


def scripted(items: list[ChatReply | Exception]) -> ScriptedLLM:
    """The shared scripted fake LLM; exceptions in ``items`` are raised by that call."""
    return ScriptedLLM(replies=[raising(i) if isinstance(i, Exception) else i for i in items])


def call(name: str, call_id: str = "", **arguments: Any) -> ToolCall:
    return ToolCall(id=call_id, name=name, arguments=arguments, raw_arguments=json.dumps(arguments))


def reply(*calls: ToolCall, content: str | None = None, tokens: tuple[int, int] = (100, 10)) -> ChatReply:
    return ChatReply(
        content=content, tool_calls=list(calls), prompt_tokens=tokens[0], completion_tokens=tokens[1]
    )


def final(x: Any, y: Any, ids: list[str], reasoning: str = "seen there", call_id: str = "") -> ToolCall:
    return call(FINAL_ANSWER, call_id, x=x, y=y, evidence_ids=ids, reasoning=reasoning)


FAKE_MEMORIES = {
    "m1": {"x": 1.0, "y": 2.0, "caption": "a kitchen with a water dispenser"},
    "m2": {"x": 1.5, "y": 2.5, "caption": "a white ceramic cup on a table by the dispenser"},
    "m3": {"x": 40.0, "y": -3.0, "caption": "a corridor with a vending machine"},
}


def fake_tools(calls: list[tuple[str, dict[str, Any]]] | None = None) -> list[Tool]:
    """Fake SSR / SRR / MI: plain Tools over FAKE_MEMORIES; SSR returns numpy floats on purpose."""
    log = calls if calls is not None else []

    def fake_ssr(query: str, top_k: int = 2) -> dict[str, Any]:
        log.append(("ssr", {"query": query, "top_k": top_k}))
        hits = [("m1", 0.8), ("m3", 0.4)][:top_k]
        return {
            "memories": [
                {
                    "id": mid,
                    "x": np.float32(FAKE_MEMORIES[mid]["x"]),
                    "y": np.float64(FAKE_MEMORIES[mid]["y"]),
                    "score": np.float32(score),
                    "present": False,
                }
                for mid, score in hits
            ]
        }

    def fake_srr(x: float, y: float, radius: float, target: str) -> dict[str, Any]:
        log.append(("srr", {"x": x, "y": y, "radius": radius, "target": target}))
        if radius <= 0:
            raise ToolError(f"srr: radius must be positive, got {radius}")
        near = [
            {"id": mid, **m, "present": mid == "m2"}
            for mid, m in FAKE_MEMORIES.items()
            if math.hypot(m["x"] - x, m["y"] - y) <= radius
        ]
        return {"memories": near}

    def fake_mi_with_bug(start: list[str], candidates: list[str]) -> dict[str, Any]:
        raise KeyError("a bug inside the tool")

    return [
        Tool(
            "ssr",
            "semantic search (fake)",
            {
                "type": "object",
                "properties": {"query": {"type": "string"}, "top_k": {"type": "integer"}},
                "required": ["query"],
            },
            fake_ssr,
        ),
        Tool(
            "srr",
            "range search (fake)",
            {
                "type": "object",
                "properties": {
                    "x": {"type": "number"},
                    "y": {"type": "number"},
                    "radius": {"type": "number"},
                    "target": {"type": "string"},
                },
                "required": ["x", "y", "radius", "target"],
            },
            fake_srr,
        ),
        Tool(
            "mi",
            "memory integration (fake, buggy)",
            {
                "type": "object",
                "properties": {
                    "start": {"type": "array", "items": {"type": "string"}},
                    "candidates": {"type": "array", "items": {"type": "string"}},
                },
                "required": ["start", "candidates"],
            },
            fake_mi_with_bug,
        ),
    ]


def near_a_memory(x: float, y: float) -> str | None:
    """A validate_position like the lead's: the answer must be within 2 m of a stored memory."""
    best = min(math.hypot(m["x"] - x, m["y"] - y) for m in FAKE_MEMORIES.values())
    return None if best <= 2.0 else f"no memory within 2 m (nearest is {best:.1f} m away)"


def tool_messages(request: dict[str, Any]) -> list[dict[str, Any]]:
    return [m for m in request["messages"] if m["role"] == "tool"]


# ---------------------------------------------------------------------------------------------
# the loop


def test_first_call_forces_first_tool_and_offers_final_answer_schema():
    llm = scripted([reply(call("ssr", "c1", query="cup")), reply(final(1.0, 2.0, ["m1"]))])
    result = run_agent("Where is my cup?", llm, fake_tools(), context="I am at [0.0, 0.0, 0.5].")

    first, second = llm.calls
    assert first["tool_choice"] == {"type": "function", "function": {"name": "ssr"}}
    assert second["tool_choice"] == "required"
    names = [t["function"]["name"] for t in first["tools"]]
    assert names == ["ssr", "srr", "mi", FINAL_ANSWER]
    schema = first["tools"][-1]
    assert schema == final_answer_tool().openai_schema()
    params = schema["function"]["parameters"]
    assert params["properties"]["x"]["type"] == "number"
    assert params["properties"]["evidence_ids"] == {
        "type": "array",
        "items": {"type": "string"},
        "description": params["properties"]["evidence_ids"]["description"],
    }
    assert set(params["required"]) == {"evidence_ids", "reasoning"}  # x, y or not_seen
    assert params["properties"]["not_seen"]["type"] == "boolean"
    system, user = first["messages"]
    assert system["role"] == "system" and "ssr" in system["content"] and "final_answer" in system["content"]
    assert "{first_tool}" not in system["content"]
    assert user == {"role": "user", "content": "Where is my cup?\n\nContext: I am at [0.0, 0.0, 0.5]."}
    assert result.position == (1.0, 2.0) and result.answered


def test_multi_step_run_answers_and_builds_openai_history():
    calls: list[tuple[str, dict[str, Any]]] = []
    llm = scripted(
        [
            reply(call("ssr", "c1", query="white ceramic cup")),
            reply(
                call("srr", "c2", x=1.0, y=2.0, radius=3.0, target="cup"),
                content="Nothing verified; look nearby.",
            ),
            reply(final(1.5, 2.5, ["m2", "m2"], "The cup was verified next to the dispenser.")),
        ]
    )
    result = run_agent("Where is my white ceramic cup?", llm, fake_tools(calls))

    assert result.position == (1.5, 2.5)
    assert result.evidence_ids == ["m2"]  # de-duplicated
    assert result.reasoning == "The cup was verified next to the dispenser."
    assert result.reason == ""
    assert [c[0] for c in calls] == ["ssr", "srr"]
    assert calls[1][1] == {"x": 1.0, "y": 2.0, "radius": 3.0, "target": "cup"}

    history = llm.calls[2]["messages"][2:]
    assert [m["role"] for m in history] == ["assistant", "tool", "assistant", "tool"]
    assistant = history[2]
    assert assistant["content"] == "Nothing verified; look nearby."
    (tc,) = assistant["tool_calls"]
    assert tc["id"] == "c2" and tc["type"] == "function" and tc["function"]["name"] == "srr"
    assert json.loads(tc["function"]["arguments"]) == {"x": 1.0, "y": 2.0, "radius": 3.0, "target": "cup"}
    observation = history[3]
    assert observation["tool_call_id"] == "c2"
    near_ids = [m["id"] for m in json.loads(observation["content"])["memories"]]
    assert near_ids == ["m1", "m2"]
    # numpy floats from the fake SSR reach the model as plain JSON numbers
    ssr_obs = json.loads(history[1]["content"])
    assert ssr_obs["memories"][0]["x"] == 1.0 and isinstance(ssr_obs["memories"][0]["score"], float)
    assert result.trace.status == "answered"
    assert [s.kind for s in result.trace.steps] == ["model", "model", "final"]


def test_step_limit_fails_without_inventing_a_position():
    llm = scripted([reply(call("ssr", query=f"cup {i}")) for i in range(3)])
    result = run_agent("Where is my cup?", llm, fake_tools(), max_steps=3)

    assert result.position is None and not result.answered
    assert result.evidence_ids == []
    assert result.reason == "step limit (3) reached without an answer"
    assert len(llm.calls) == 3
    assert result.trace.status == "failed" and result.trace.reason == result.reason
    # ids were generated for calls the model sent without one, and match their tool messages
    last = llm.calls[2]["messages"]
    ids = [tc["id"] for m in last if m["role"] == "assistant" for tc in m["tool_calls"]]
    assert ids == ["call_1_1", "call_2_1"]
    assert [m["tool_call_id"] for m in tool_messages(llm.calls[2])] == ids


def test_repeated_tool_call_ids_are_made_unique_in_history():
    llm = scripted(
        [
            reply(call("ssr", "call_0", query="cup")),
            reply(call("srr", "call_0", x=1.0, y=2.0, radius=3.0, target="cup")),
            reply(final(1.5, 2.5, ["m2"])),
        ]
    )
    run_agent("Where is my cup?", llm, fake_tools())
    messages = llm.calls[2]["messages"]
    ids = [tc["id"] for m in messages if m["role"] == "assistant" for tc in m["tool_calls"]]
    assert ids == ["call_0", "call_2_1"]
    assert [m["tool_call_id"] for m in tool_messages(llm.calls[2])] == ids


def test_malformed_tool_call_json_is_retried_with_feedback_then_recovers():
    llm = scripted(
        [
            MalformedReplyError("tool call 'ssr' has invalid JSON arguments: '{\"query\": '"),
            reply(call("ssr", "c1", query="cup")),
            reply(final(1.0, 2.0, ["m1"])),
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools())

    assert result.position == (1.0, 2.0)
    retry = llm.calls[1]
    assert retry["tool_choice"] == {"type": "function", "function": {"name": "ssr"}}  # still forced
    feedback = retry["messages"][-1]
    assert feedback["role"] == "user"
    assert "invalid JSON arguments" in feedback["content"] and "ssr" in feedback["content"]
    assert [s.kind for s in result.trace.steps] == ["error", "model", "final"]


def test_malformed_replies_exhaust_retries_and_fail():
    llm = scripted(
        [
            reply(call("ssr", "c1", query="cup")),
            reply(final(float("nan"), 2.0, ["m1"], call_id="f1")),
            reply(call(FINAL_ANSWER, "f2", x=1.0, evidence_ids=["m1"], reasoning="no y")),
            MalformedReplyError("unparseable tool call"),
            reply(final(1.0, 2.0, ["m1"])),  # never reached
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools(), max_malformed=2)

    assert result.position is None
    assert len(llm.calls) == 4
    assert "3 unusable model replies" in result.reason and "unparseable tool call" in result.reason
    errors = [json.loads(m["content"])["error"] for m in tool_messages(llm.calls[3])[1:]]
    assert "finite" in errors[0]
    assert "'y'" in errors[1] and "required" in errors[1]


def test_final_answer_not_seen_is_an_answer_without_position_or_evidence():
    llm = scripted([reply(call("ssr", query="harp")), reply(call(FINAL_ANSWER, not_seen=True, evidence_ids=[], reasoning="no harp"))])
    result = run_agent("Where is the harp?", llm, fake_tools())
    assert result.not_seen and result.position is None and result.reason == ""
    assert not result.answered


def test_final_answer_without_position_or_not_seen_is_sent_back():
    llm = scripted(
        [
            reply(call("ssr", query="cup")),
            reply(call(FINAL_ANSWER, "f1", evidence_ids=["m1"], reasoning="somewhere")),
            reply(final(1.0, 2.0, ["m1"])),
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools())
    assert result.position == (1.0, 2.0) and not result.not_seen
    error = json.loads(tool_messages(llm.calls[2])[1]["content"])["error"]
    assert "not_seen" in error and "'x' and 'y' required" in error


def test_final_answer_x_as_string_is_rejected_not_parsed():
    llm = scripted([reply(call("ssr", query="cup")), reply(final("1.0", 2.0, ["m1"]))])
    result = run_agent("Where is my cup?", llm, fake_tools(), max_malformed=0)
    assert result.position is None
    assert "x must be of type number" in result.reason


def test_tool_error_becomes_observation_and_run_continues():
    llm = scripted(
        [
            reply(call("ssr", "c1", query="cup")),
            reply(
                call("srr", "c2", x=1.0, y=2.0, radius=-1.0, target="cup"),
                call("teleport", "c3", x=0),
                call("srr", "c4", x=1.0, y=2.0, radius="3", target="cup"),
                call("srr", "c5", x=1.0, y=2.0, radius=3.0, target="cup"),
            ),
            reply(final(1.5, 2.5, ["m2"])),
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools(), max_malformed=0)

    assert result.position == (1.5, 2.5)  # tool errors are not malformed replies
    observations = {m["tool_call_id"]: json.loads(m["content"]) for m in tool_messages(llm.calls[2])}
    assert observations["c2"] == {"error": "srr: radius must be positive, got -1.0"}
    assert "unknown tool 'teleport'" in observations["c3"]["error"]
    assert "radius must be of type number" in observations["c4"]["error"]
    assert [m["id"] for m in observations["c5"]["memories"]] == ["m1", "m2"]  # all four ran, in order
    step = result.trace.steps[1]
    assert [(c.id, c.error is None) for c in step.tool_calls] == [
        ("c2", False),
        ("c3", False),
        ("c4", False),
        ("c5", True),
    ]


def test_tool_bug_propagates():
    llm = scripted([reply(call("ssr", query="cup")), reply(call("mi", start=["m1"], candidates=["m3"]))])
    with pytest.raises(KeyError, match="a bug inside the tool"):
        run_agent("Where is the vending machine?", llm, fake_tools())


def test_answer_far_from_memories_is_rejected_then_corrected():
    llm = scripted(
        [
            reply(call("ssr", query="vending machine")),
            reply(final(100.0, 100.0, ["m3"], call_id="f1")),
            reply(final(40.0, -3.0, ["m3"], call_id="f2")),
        ]
    )
    result = run_agent("Where is the vending machine?", llm, fake_tools(), validate_position=near_a_memory)

    assert result.position == (40.0, -3.0) and result.evidence_ids == ["m3"]
    rejection = tool_messages(llm.calls[2])[-1]
    assert rejection["tool_call_id"] == "f1"
    error = json.loads(rejection["content"])["error"]
    assert "(100, 100) rejected" in error and "no memory within 2 m" in error


def test_position_rejections_count_toward_max_malformed():
    llm = scripted(
        [reply(call("ssr", query="machine"))] + [reply(final(100.0, 100.0, ["m3"])) for _ in range(2)]
    )
    result = run_agent("Where?", llm, fake_tools(), validate_position=near_a_memory, max_malformed=1)
    assert result.position is None and "no memory within 2 m" in result.reason
    assert len(llm.calls) == 3


def test_evidence_must_be_ids_a_tool_returned_and_first_tool_must_come_first():
    llm = scripted(
        [
            reply(final(1.0, 2.0, ["m1"], call_id="f0")),  # ignores the forced SSR
            reply(call("ssr", query="cup")),
            reply(final(1.5, 2.5, ["m2"], call_id="f1")),  # m2 was never returned by a tool
            reply(final(1.0, 2.0, ["m1"])),
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools(), max_malformed=2)

    assert result.position == (1.0, 2.0)
    assert llm.calls[1]["tool_choice"] == {"type": "function", "function": {"name": "ssr"}}
    assert "call ssr before answering" in tool_messages(llm.calls[1])[0]["content"]
    assert "['m2'] were not returned by any tool" in tool_messages(llm.calls[3])[-1]["content"]


def test_plain_text_reply_is_told_to_call_a_tool_and_never_parsed():
    llm = scripted(
        [
            reply(call("ssr", query="cup")),
            reply(content="The cup is at (9, 9)."),
            reply(final(1.0, 2.0, ["m1"])),
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools())
    assert result.position == (1.0, 2.0)
    tail = llm.calls[2]["messages"][-2:]
    assert tail[0] == {"role": "assistant", "content": "The cup is at (9, 9)."}
    assert tail[1]["role"] == "user" and "called no tool" in tail[1]["content"]

    text_only = scripted([reply(call("ssr", query="cup")), reply(content="(1.0, 2.0)")])
    failed = run_agent("Where is my cup?", text_only, fake_tools(), max_malformed=0)
    assert failed.position is None and "called no tool" in failed.reason


def test_trace_json_is_serialisable_with_correct_totals():
    llm = scripted(
        [
            reply(call("ssr", query="cup"), tokens=(120, 15)),
            reply(call("srr", x=1.0, y=2.0, radius=-1.0, target="cup"), tokens=(200, 20)),
            MalformedReplyError("bad JSON"),
            reply(final(1.5, 2.5, ["m1"]), tokens=(300, 30)),
        ]
    )
    result = run_agent("Where is my cup?", llm, fake_tools())
    data = json.loads(json.dumps(result.trace.to_json(), allow_nan=False))

    totals = data["totals"]
    assert totals["model_calls"] == totals["llm_calls"] == 4
    assert totals["prompt_tokens"] == 620 and totals["completion_tokens"] == 65
    assert totals["tool_calls"] == 3 and totals["tool_errors"] == 1
    assert totals["steps"] == 4
    assert data["status"] == "answered" and data["reason"] is None
    assert data["seconds"] >= totals["model_seconds"] >= 0
    assert isinstance(data["steps"][0]["tool_calls"][0]["result"]["memories"][0]["x"], float)
    assert [s["kind"] for s in data["steps"]] == ["model", "model", "error", "final"]
    assert data["steps"][2]["feedback"].startswith("Your last reply was not usable")


def test_setup_errors_are_clear():
    tools = fake_tools()
    with pytest.raises(AgentError, match="first tool 'search'"):
        run_agent("q", scripted([]), tools, first_tool="search")
    with pytest.raises(AgentError, match="two tools are named 'ssr'"):
        run_agent("q", scripted([]), tools + tools[:1])
    clash = Tool(FINAL_ANSWER, "x", {"type": "object", "properties": {}}, lambda: {})
    with pytest.raises(AgentError, match="may not be named"):
        run_agent("q", scripted([]), [*tools, clash])
    with pytest.raises(AgentError, match="unknown answer kind 'colour'"):
        run_agent("q", scripted([]), tools, kind="colour")


def test_a_position_is_not_an_answer_to_a_time_question():
    """The final answer takes the kind's arguments: x, y for "when" is sent back, a time accepted."""
    llm = scripted(
        [
            reply(call("ssr", query="vending machine")),
            reply(final(40.0, -3.0, ["m3"])),
            reply(call(FINAL_ANSWER, time="2026-12-15T10:00:00+01:00", evidence_ids=["m3"], reasoning="then")),
        ]
    )
    result = run_agent("When did I see the machine?", llm, fake_tools(), kind="time")
    assert result.answered and result.position is None and result.value.time == 1797325200.0
    assert "lacks required field(s) ['time']" in llm.calls[2]["messages"][-1]["content"]


def test_no_forced_first_tool_when_first_tool_is_empty():
    llm = scripted(
        [reply(call("srr", x=40.0, y=-3.0, radius=1.0, target="machine")), reply(final(40.0, -3.0, ["m3"]))]
    )
    result = run_agent("Where?", llm, fake_tools(), first_tool="")
    assert llm.calls[0]["tool_choice"] == "required"
    assert result.position == (40.0, -3.0)


def test_check_arguments_nested_schema():
    schema = {
        "type": "object",
        "properties": {
            "landmarks": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {"x": {"type": "number"}, "role": {"enum": ["start", "end"]}},
                    "required": ["x"],
                    "additionalProperties": False,
                },
            }
        },
    }
    assert check_arguments(schema, {"landmarks": [{"x": 1, "role": "start"}]}) is None
    assert "landmarks[0] lacks required field(s) ['x']" in check_arguments(schema, {"landmarks": [{}]})
    assert "must be one of" in check_arguments(schema, {"landmarks": [{"x": 1, "role": "middle"}]})
    assert "unknown field(s) ['z']" in check_arguments(schema, {"landmarks": [{"x": 1, "z": 0}]})
    assert "must be a JSON object" in check_arguments(schema, ["x"])


# ---------------------------------------------------------------------------------------------
# the trace on its own, as the rule-based planner uses it


def test_trace_records_planner_steps_without_a_model():
    trace = Trace("Where is the nearest restroom?")
    trace.note("note", "parsed: target=restroom, start=(0, 0)")
    trace.record_tool("ssr", {"query": "restroom"}, {"memories": [{"id": "m1", "x": np.float32(1.5)}]}, 0.25)
    trace.record_tool("srr", {"x": 1, "y": 2, "radius": -1}, None, 0.01, error="radius must be positive")
    trace.record_model_call("vlm", 500, 40, 1.5)
    trace.finish("answered")

    data = json.loads(json.dumps(trace.to_json(), allow_nan=False))
    assert [s["kind"] for s in data["steps"]] == ["note", "tool", "tool", "note"]
    assert data["steps"][1]["tool_calls"][0]["result"] == {"memories": [{"id": "m1", "x": 1.5}]}
    totals = data["totals"]
    assert totals["tool_calls"] == 2 and totals["tool_errors"] == 1 and totals["tool_seconds"] == 0.26
    assert totals["vlm_calls"] == 1 and totals["llm_calls"] == 0 and totals["prompt_tokens"] == 500
    assert data["status"] == "answered" and data["seconds"] >= 0
    # tool steps render as a valid assistant/tool exchange; notes render nothing
    messages = trace.to_messages()
    assert [m["role"] for m in messages] == ["assistant", "tool", "assistant", "tool"]
    assert messages[3]["tool_call_id"] == messages[2]["tool_calls"][0]["id"]
    assert json.loads(messages[3]["content"]) == {"error": "radius must be positive"}
    with pytest.raises(ValueError, match="step kind"):
        trace.note("thinking", "x")
