"""The tool-calling agent: an LLM chooses tools until it calls ``final_answer``.

Step 1 forces the first tool (SSR); later steps require a tool call. Mistakes the model makes
(bad tool-call JSON, a plain-text reply, unknown tools or arguments, a final answer that is not
finite or not a time, cites unseen evidence or is rejected by ``validate_position`` /
``validate_value``) are shown back to it as observations and retried a bounded number of times.
Bugs in tools propagate. The answer comes only from the typed arguments of ``final_answer``,
whose shape is the kind of answer asked for (:mod:`.final_answer`).

The work one reply can cause is bounded: at most :data:`MAX_TOOL_CALLS_PER_REPLY` of its tool
calls are run (a reply with 300 once took 155 s and 1 GB); the model is told the rest were
ignored. ``max_model_calls`` is a budget for the whole question, the loop's own LLM calls plus
the model calls its tools make (a VLM checking candidates, an LLM ranking them, counted from the
``usage`` of ``llm`` and of the ``counted`` backends); it is checked before every LLM call and
every tool call, so a run stops at most one tool call past it, with a reason that says so.
Model text quoted in feedback and errors is clipped (:func:`~metamemory.quoting.clip`).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ..backends.base import LLM, Backend, ToolCall
from ..errors import MalformedReplyError, MetamemoryError
from ..language.parse.kind import KINDS, POSITION
from ..prompts import load_prompt
from ..quoting import clip
from ..tools.base import Tool, ToolError
from ..tools.schema import check_arguments
from ..trace import ModelCallRecord, ToolCallRecord, Trace
from .final_answer import (
    FINAL_ANSWER,
    FinalValue,
    PositionValidator,
    ValueValidator,
    final_answer_tool,
    needs_evidence,
    read_position,
    read_value,
)

#: tool calls of one reply that are run; the rest are ignored and the model is told so
MAX_TOOL_CALLS_PER_REPLY = 8


class AgentError(MetamemoryError):
    """The agent was set up wrongly: an unknown first tool, clashing tool names, bad limits."""


@dataclass
class AgentResult:
    """The outcome of one run: a position (or, for another kind, ``value``) with evidence, or
    neither with the ``reason``."""

    position: tuple[float, float] | None
    evidence_ids: list[str]
    reasoning: str
    reason: str
    trace: Trace
    value: FinalValue | None = None
    #: the model answered "not seen": nothing the tools returned shows the thing
    not_seen: bool = False

    @property
    def answered(self) -> bool:
        return self.position is not None or self.value is not None


def default_system_prompt(first_tool: str) -> str:
    """The agent's system prompt (``prompts/agent_system.txt``) naming the first tool."""
    return load_prompt("agent_system").replace("{first_tool}", first_tool or "the semantic search tool")


def run_agent(
    question: str,
    llm: LLM,
    tools: list[Tool],
    *,
    first_tool: str = "ssr",
    max_steps: int = 8,
    max_malformed: int = 2,
    validate_position: PositionValidator | None = None,
    context: str = "",
    system_prompt: str | None = None,
    max_model_calls: int | None = None,
    counted: Sequence[Backend] = (),
    kind: str = POSITION,
    validate_value: ValueValidator | None = None,
) -> AgentResult:
    """Answer ``question`` with ``llm`` calling ``tools``; at most ``max_steps`` model calls.

    ``first_tool`` is forced until it has returned a result ("" forces nothing). Up to ``max_malformed``
    unusable replies are retried with feedback; one more ends the run as failed.
    ``validate_position(x, y)`` returns an error message for an unacceptable answer, else None.
    ``context`` (e.g. the robot's current position) is appended to the question.
    ``system_prompt`` replaces the agent's own system message (a baseline's prompt, say).
    ``max_model_calls`` (None: no budget) bounds the model calls of the whole question, those the
    tools make through ``llm`` and the ``counted`` backends (e.g. the VLM) included; the trace
    ends with a note of how much of it was used.
    ``kind`` is the kind of answer asked for (:mod:`.final_answer`): ``final_answer`` takes that
    kind's arguments, and ``validate_value(kind, value)`` may reject a non-position answer.
    """
    by_name = _index_tools(tools, first_tool)
    if max_steps < 1 or max_malformed < 0:
        raise AgentError(f"need max_steps >= 1 and max_malformed >= 0, got {max_steps} and {max_malformed}")
    if max_model_calls is not None and max_model_calls < 1:
        raise AgentError(f"need max_model_calls >= 1 (or None), got {max_model_calls}")
    if kind not in KINDS:
        raise AgentError(f"unknown answer kind {kind!r}; one of {', '.join(KINDS)}")
    final_tool = final_answer_tool(kind)
    schemas = [tool.openai_schema() for tool in tools] + [final_tool.openai_schema()]
    user = question.strip() + (f"\n\nContext: {context.strip()}" if context.strip() else "")
    system = system_prompt if system_prompt is not None else default_system_prompt(first_tool)
    head = [{"role": "system", "content": system}, {"role": "user", "content": user}]

    trace = Trace(question)
    state = _RunState(first_done=not first_tool)
    budget = _Budget(max_model_calls, [llm, *counted])

    def failed(reason: str) -> AgentResult:
        budget.report(trace)
        trace.finish("failed", reason)
        return AgentResult(None, [], "", reason, trace)

    for step_number in range(1, max_steps + 1):
        if budget.spent():
            return failed(budget.reason())
        forced = not state.first_done
        choice: str | dict[str, Any] = (
            {"type": "function", "function": {"name": first_tool}} if forced else "required"
        )
        budget.llm_calls += 1  # counted before the call: a failed call is paid for too
        before = llm.usage.snapshot()
        start = time.perf_counter()
        try:
            reply = llm.chat(head + trace.to_messages(), tools=schemas, tool_choice=choice)
        except MalformedReplyError as exc:
            after = llm.usage.snapshot()
            call = ModelCallRecord(
                "llm",
                int(after["prompt_tokens"] - before["prompt_tokens"]),
                int(after["completion_tokens"] - before["completion_tokens"]),
                time.perf_counter() - start,
            )
            problem = f"the reply could not be read: {exc}"
            trace.add("error", model_call=call, feedback=_feedback(problem, first_tool if forced else ""))
            if state.malformed(problem) > max_malformed:
                return failed(state.give_up_reason(max_malformed))
            continue
        call = ModelCallRecord(
            "llm", reply.prompt_tokens, reply.completion_tokens, time.perf_counter() - start
        )

        if not reply.tool_calls:
            problem = "the reply called no tool"
            trace.add(
                "error",
                reply.content or "",
                model_call=call,
                feedback=_feedback(problem, first_tool if forced else ""),
            )
            if state.malformed(problem) > max_malformed:
                return failed(state.give_up_reason(max_malformed))
            continue

        records: list[ToolCallRecord] = []
        answer: _Final | None = None
        rejected: str | None = None
        honoured = reply.tool_calls[:MAX_TOOL_CALLS_PER_REPLY]
        ignored = len(reply.tool_calls) - len(honoured)
        for i, tool_call in enumerate(honoured, start=1):
            call_id = state.unique_id(tool_call.id, f"call_{step_number}_{i}")
            if answer is not None:
                records.append(
                    _record(tool_call, call_id, error="not run: final_answer was already accepted")
                )
            elif tool_call.name != FINAL_ANSWER and budget.spent():
                records.append(_record(tool_call, call_id, error=f"not run: {budget.reason()}"))
            elif tool_call.name == FINAL_ANSWER:
                start_final = time.perf_counter()
                try:
                    answer = _check_final(
                        tool_call, final_tool, state, first_tool, kind, validate_position, validate_value
                    )
                    result: dict[str, Any] = {"accepted": True}
                    records.append(_record(tool_call, call_id, result=result, start=start_final))
                except ToolError as exc:
                    rejected = str(exc)
                    records.append(_record(tool_call, call_id, error=rejected, start=start_final))
            else:
                with budget.tool_run():
                    record = _run_tool(by_name, tool_call, call_id)
                records.append(record)
                if record.result is not None:
                    # the first tool counts as done only once it has returned something
                    state.first_done = state.first_done or tool_call.name == first_tool
                    state.seen.update(_strings(record.observation))

        feedback = _ignored_feedback(len(reply.tool_calls), ignored) if ignored else ""
        if answer is not None:
            trace.add("final", reply.content or "", records, call, feedback=feedback)
            budget.report(trace)
            trace.finish("answered")
            return AgentResult(
                answer.position, answer.evidence_ids, answer.reasoning, "", trace, answer.value, answer.not_seen
            )
        trace.add("model", reply.content or "", records, call, feedback=feedback)
        if rejected is not None and state.malformed(f"final_answer rejected: {rejected}") > max_malformed:
            return failed(state.give_up_reason(max_malformed))

    if budget.spent():
        return failed(budget.reason())
    return failed(f"step limit ({max_steps}) reached without an answer")


class _Budget:
    """Model calls spent on one question: the loop's own LLM calls (counted as they are made) and
    the calls tools make, measured on the backends' usage counters around each tool run."""

    def __init__(self, limit: int | None, backends: Sequence[Backend]) -> None:
        self.limit = limit
        self.backends = list(dict.fromkeys(backends))  # the same object twice is counted once
        self.llm_calls = 0
        self.tool_calls = 0  # model calls made by tools

    def used(self) -> int:
        return self.llm_calls + self.tool_calls

    def spent(self) -> bool:
        return self.limit is not None and self.used() >= self.limit

    @contextmanager
    def tool_run(self) -> Iterator[None]:
        before = sum(b.usage.calls for b in self.backends)
        try:
            yield
        finally:
            self.tool_calls += sum(b.usage.calls for b in self.backends) - before

    def reason(self) -> str:
        return (
            f"model-call budget spent: {self.used()} calls of at most {self.limit} for this question "
            f"({self.llm_calls} by the agent, {self.tool_calls} by its tools); raise --max-model-calls "
            "to allow more"
        )

    def report(self, trace: Trace) -> None:
        if self.limit is not None:
            trace.note(
                "note",
                f"model calls: {self.used()} of {self.limit} ({self.llm_calls} agent LLM calls, "
                f"{self.tool_calls} made by tools)",
            )


@dataclass
class _RunState:
    first_done: bool
    malformed_count: int = 0
    last_problem: str = ""

    def __post_init__(self) -> None:
        self.seen: set[str] = set()  # every string a tool returned: the ids evidence may cite
        self.used_ids: set[str] = set()

    def unique_id(self, given: str, fallback: str) -> str:
        # servers that omit ids get "call_0" from the backend at every step; history needs unique ids
        call_id = given if given and given not in self.used_ids else fallback
        while call_id in self.used_ids:
            call_id += "_"
        self.used_ids.add(call_id)
        return call_id

    def malformed(self, problem: str) -> int:
        self.malformed_count += 1
        self.last_problem = problem
        return self.malformed_count

    def give_up_reason(self, max_malformed: int) -> str:
        return (
            f"{self.malformed_count} unusable model replies (at most {max_malformed} retried); "
            f"last problem: {self.last_problem}"
        )


def _index_tools(tools: list[Tool], first_tool: str) -> dict[str, Tool]:
    by_name: dict[str, Tool] = {}
    for tool in tools:
        if tool.name == FINAL_ANSWER:
            raise AgentError(f"a tool may not be named {FINAL_ANSWER!r}: the agent adds that tool itself")
        if tool.name in by_name:
            raise AgentError(f"two tools are named {tool.name!r}; tool names must be unique")
        by_name[tool.name] = tool
    if first_tool and first_tool not in by_name:
        raise AgentError(
            f"first tool {first_tool!r} is not among the tools given ({', '.join(by_name) or 'none'}); "
            "pass the tool or choose another first_tool"
        )
    return by_name


def _ignored_feedback(asked: int, ignored: int) -> str:
    return (
        f"Your reply asked for {asked} tool calls; only the first {asked - ignored} were run and the "
        f"other {ignored} were ignored. Ask for at most {MAX_TOOL_CALLS_PER_REPLY} tool calls per reply."
    )


def _feedback(problem: str, forced_tool: str) -> str:
    what = f"the {forced_tool} tool" if forced_tool else f"one of the tools or {FINAL_ANSWER}"
    return (
        f"Your last reply was not usable: {problem}. Reply by calling {what}, with arguments that are "
        "a valid JSON object matching the tool's parameters."
    )


def _record(
    tool_call: ToolCall,
    call_id: str,
    result: Any = None,
    error: str | None = None,
    start: float | None = None,
) -> ToolCallRecord:
    arguments = (
        tool_call.arguments if isinstance(tool_call.arguments, dict) else {"_raw": tool_call.arguments}
    )
    seconds = time.perf_counter() - start if start is not None else 0.0
    # an absurd name (OpenAI allows 64 characters) would be sent back in every later request
    name = tool_call.name if len(tool_call.name) <= 64 else clip(tool_call.name, 64)
    return ToolCallRecord(name, arguments, result, error, seconds, call_id)


def _run_tool(by_name: dict[str, Tool], tool_call: ToolCall, call_id: str) -> ToolCallRecord:
    """Run one call; the model's mistakes become an error record, other exceptions propagate."""
    start = time.perf_counter()
    tool = by_name.get(tool_call.name)
    if tool is None:
        known = ", ".join([*by_name, FINAL_ANSWER])
        error = f"unknown tool {clip(tool_call.name, 64)!r}; the tools are {known}"
        return _record(tool_call, call_id, error=error)
    problem = check_arguments(tool.parameters, tool_call.arguments)
    if problem:
        return _record(tool_call, call_id, error=f"{tool.name}: {problem}", start=start)
    try:
        result = tool.run(**tool_call.arguments)
    except ToolError as exc:
        return _record(tool_call, call_id, error=str(exc), start=start)
    if not (isinstance(result, dict) or callable(getattr(result, "to_json", None))):
        raise TypeError(
            f"tool {tool.name!r} returned {type(result).__name__}, not a result with to_json() (a bug in the tool)"
        )
    return _record(tool_call, call_id, result=result, start=start)


@dataclass(frozen=True)
class _Final:
    position: tuple[float, float] | None
    value: FinalValue | None
    evidence_ids: list[str]
    reasoning: str
    not_seen: bool = False


def _check_final(
    tool_call: ToolCall,
    final_tool: Tool,
    state: _RunState,
    first_tool: str,
    kind: str,
    validate_position: PositionValidator | None,
    validate_value: ValueValidator | None,
) -> _Final:
    """The typed answer of a ``final_answer`` call, or :class:`ToolError` saying what is wrong."""
    arguments = tool_call.arguments
    problem = check_arguments(final_tool.parameters, arguments)
    if problem:
        raise ToolError(f"{FINAL_ANSWER}: {problem}")
    position = read_position(arguments) if kind == POSITION else None
    value = None if kind == POSITION else read_value(kind, arguments)
    if not state.first_done:
        raise ToolError(f"call {first_tool} before answering")
    evidence_ids = list(dict.fromkeys(arguments["evidence_ids"]))
    if not evidence_ids and needs_evidence(kind, arguments):
        raise ToolError(f"{FINAL_ANSWER}: give the id of at least one memory a tool returned in evidence_ids")
    unseen = [i for i in evidence_ids if i not in state.seen]
    if unseen:
        raise ToolError(
            f"{FINAL_ANSWER}: evidence ids {clip(unseen)} were not returned by any tool; cite returned ids only"
        )
    if position is not None and validate_position is not None:
        message = validate_position(*position)
        if message:
            raise ToolError(f"{FINAL_ANSWER}: position ({position[0]:g}, {position[1]:g}) rejected: {message}")
    if value is not None and validate_value is not None:
        message = validate_value(kind, value)
        if message:
            raise ToolError(f"{FINAL_ANSWER}: {kind} answer rejected: {message}")
    not_seen = kind == POSITION and position is None
    return _Final(position, value, evidence_ids, str(arguments["reasoning"]), not_seen)


def _strings(value: Any) -> set[str]:
    """All strings (values and keys) inside a JSON-like value."""
    if isinstance(value, str):
        return {value}
    if isinstance(value, dict):
        out = {str(k) for k in value}
        for v in value.values():
            out |= _strings(v)
        return out
    if isinstance(value, list | tuple):
        out = set()
        for v in value:
            out |= _strings(v)
        return out
    return set()
