"""Answer one question over a memory: pick the planner, run it, attach evidence and a route.

The route starts where the asker is, decided by one rule for every planner (:func:`route_start`):
``at`` given by the caller; else a position stated in the question; else the start landmark of a
"from A to B" question, located as MI locates it; else the recording's last pose.

Questions that ask when, how long or whether (:func:`.parse.question_kind`) are answered by the
rules in :mod:`.temporal` offline, and by the LLM agent when one is given (its ``final_answer``
takes the kind's own arguments, :mod:`.final_answer`); a free-text question needs the LLM. Time phrases in a position question ("Where was the toolbox this morning?") restrict its
retrieval to their window.
"""

from __future__ import annotations

import math
from datetime import datetime
from typing import TYPE_CHECKING, Any

from ..errors import MetamemoryError
from ..language.parse import ParsedQuestion, parse_question
from ..language.parse.kind import POSITION
from ..language.timeref import parse_now
from ..replies import MAX_MODEL_CALLS
from ..tools.context import ToolContext
from ..tools.mi import mi_tool
from ..tools.srr import srr_tool
from ..tools.ssr import semantic_retrieval, ssr_tool
from ..trace import Trace
from ..types import (
    NOT_SEEN,
    Answer,
    BinaryValue,
    DurationValue,
    Evidence,
    MemoryRecord,
    RouteStart,
    TextValue,
    TimeValue,
    recording_of,
)
from ..validate import check_point
from .final_answer import FinalValue
from .localizing import landmark_finder, localize_answer
from .planner import RulePlanner
from .temporal import Clock, answer_kind, memory_span, question_window, resolve_clock

if TYPE_CHECKING:
    from ..backends.base import LLM, VLM
    from ..memory_dir import MemoryDir

#: an LLM's answer must lie within this distance (m) of a stored memory or a retrieved candidate
MAX_OFF_MAP = 10.0
PLANNERS = ("auto", "rules", "llm")


def answer_question(
    memory: MemoryDir,
    question: str,
    *,
    llm: LLM | None = None,
    vlm: VLM | None = None,
    at: tuple[float, float] | None = None,
    planner: str = "auto",
    use_images: bool = True,
    tools: tuple[str, ...] = ("ssr", "srr", "mi"),
    time_window: tuple[float, float] | None = None,
    max_steps: int = 8,
    map_reader: str = "auto",
    max_model_calls: int | None = MAX_MODEL_CALLS,
    localize: bool = True,
    use_depth: bool = True,
    now: datetime | float | str | None = None,
    track_change: bool = True,
) -> Answer:
    """Answer ``question``: the LLM agent when an LLM is given (``planner`` auto/llm), else the rules.

    ``at`` is the asker's position (the route's first choice of start). ``use_images=False`` and a
    reduced ``tools`` tuple are the paper's ablations. ``map_reader`` "rules" reads MI's cognitive
    maps by the scoring rule even when a VLM is present. ``max_model_calls`` bounds the LLM agent's
    model calls for the question, the VLM checks its tools make included (None: no bound).

    With ``localize`` (and a VLM and raw images) the answer is the thing's own position, found
    by grounding it in the frames of the memory the answer rests on (:mod:`.localizing`; depth
    maps used unless ``use_depth`` is False); ``seen_from`` is where it was seen from, and the
    route goes there.

    In a memory of several visits (recordings) a sighting a later visit superseded is not the
    answer to "where is X" (:mod:`.change`), unless ``track_change`` is False (the ``no-update``
    ablation, which also stops near-ties going to the latest sighting) or the question names a time; ``answer.sighting`` says when the answer's thing was
    seen and whether it may have moved.

    ``now`` is the asker's time (ISO 8601, unix seconds or a datetime; default: the current time
    the question states, else the end of the memory): time phrases and "minutes ago" count from it.
    """
    if planner not in PLANNERS:
        raise MetamemoryError(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    if planner == "llm" and llm is None:
        raise MetamemoryError("--planner llm needs an LLM: pass --llm (e.g. openai:gpt-4o)")
    if now is not None:
        parse_now(now)  # a bad value fails before any work
    # the one parse of the question: every step below reads it, none reads the text again
    question_parse = parse_question(question)
    kind = question_parse.kind
    if kind == POSITION:
        time_window = _position_window(memory, question_parse, now, time_window)
    ctx = ToolContext(
        memory, vlm=vlm, llm=llm, use_images=use_images, time_window=time_window, map_reader=map_reader
    )
    vlm_before = vlm.usage.snapshot() if vlm is not None else None
    if kind != POSITION and (llm is None or planner == "rules"):
        return _answer_kind(ctx, question_parse, kind, now, vlm, vlm_before, tools)
    if kind != POSITION:
        return _agent_kind(
            ctx, question_parse, kind, now, llm, vlm, vlm_before, tools, at, max_steps, max_model_calls
        )
    landmarks: dict[str, tuple[float, float]] | None = None
    runner_ids: list[str] = []
    relation = None
    standing = None
    parsed = None
    if llm is not None and planner != "rules":
        result = _run_agent(
            ctx, question, llm, vlm, tools, at, now, max_steps, max_model_calls,
            validate_position=lambda x, y: _validate(ctx, x, y), parsed=question_parse,
        )
        position, ids, reasoning, reason, trace = (
            result.position,
            result.evidence_ids,
            result.reasoning,
            NOT_SEEN if result.not_seen else result.reason,
            result.trace,
        )
    else:
        trace = Trace(question)
        tracking = track_change and ctx.time_window is None  # a question about a time asks about then
        finder = landmark_finder(memory, vlm, use_depth=use_depth, trace=trace) if localize and use_images and vlm else None
        rules = RulePlanner(
            ctx, trace, at=at, tools=tools, track_change=tracking, recency=track_change, place_finder=finder
        )
        plan = rules.run(question_parse)
        position, ids, reasoning, reason = plan.position, plan.evidence_ids, plan.reasoning, plan.reason
        landmarks = plan.landmarks
        runner_ids, relation, standing = plan.runners_up, plan.relation, plan.standing
        parsed = plan.parsed
        trace.finish("answered" if position is not None else "failed", reason)
    records = _records(ctx, memory, ids)
    located = None
    if position is not None and localize and use_images:
        located = localize_answer(
            memory, vlm, question, position, records, use_depth=use_depth, trace=trace,
            runners_up=_records(ctx, memory, runner_ids), relation=relation, parsed=parsed or question_parse,
        )
        if located.record_id and located.record_id not in {r.id for r in records[:1]}:
            # a runner-up's thing met the question's relation better: it is the evidence now
            records = [*_records(ctx, memory, [located.record_id]), *(r for r in records if r.id != located.record_id)]
    _record_vlm(trace, vlm, vlm_before)
    evidence = [Evidence(r.id, r.caption, r.image_path, r.x, r.y) for r in records]
    answer = Answer(question, position, evidence, reasoning=reasoning, reason=reason, trace=trace)
    answer.cognitive_map = ctx.maps[-1] if ctx.maps else None
    if position is not None and records:
        answer.sighting = _sighting(memory, records[0], standing, now)
    if located is not None:
        answer.position = (located.estimate.x, located.estimate.y)
        answer.seen_from = located.seen_from
        answer.localization = located.estimate
    elif position is not None:
        answer.seen_from = (float(position[0]), float(position[1]), _yaw_at(records, position))
    if position is not None and answer.seen_from is not None:
        start = route_start(ctx, parsed or question_parse, at, landmarks)
        if start is not None:
            goal = (answer.seen_from[0], answer.seen_from[1])
            route = memory.topomap().shortest_path((start.x, start.y), goal)
            answer.route_start = start
            if route is not None:
                answer.route, answer.route_length = list(route.waypoints), float(route.length)
    return answer


def _sighting(memory: MemoryDir, record: MemoryRecord, standing: Any, now: Any) -> dict[str, Any]:
    """When the answer's thing was seen, and whether it may have moved since: it may when a later
    visit superseded the sighting, or when a later visit happened and none looked at its place."""
    from ..language.timeref import iso, parse_now

    zone = parse_now(now).tzinfo if now is not None else None
    status = standing.status if standing is not None else "unconfirmed"
    later_visit = False
    if len(memory.recordings()) > 1:  # one visit has no later one: skip the store-wide scan
        ids, _, _ = memory.store.positions()  # sorted by time: the last is of the latest visit
        later_visit = bool(ids) and recording_of(ids[-1]) != record.recording_id
    return {
        "time": iso(record.time, zone),
        "unix": round(float(record.time), 3),
        "status": status,
        "may_have_moved": status == "superseded" or (status == "unconfirmed" and later_visit),
        "superseded_by": [] if standing is None else list(standing.superseded_by),
    }


def _run_agent(
    ctx: ToolContext,
    question: str,
    llm: LLM,
    vlm: VLM | None,
    tools: tuple[str, ...],
    at: tuple[float, float] | None,
    now: Any,
    max_steps: int,
    max_model_calls: int | None,
    **answer: Any,
) -> Any:
    """The LLM agent over ``tools``, told where the asker is, the memory's span and now; ``answer``
    holds what the kind of answer needs (its validator; ``kind``)."""
    from .loop import run_agent

    makers = {"ssr": ssr_tool, "srr": srr_tool, "mi": mi_tool}
    parsed: ParsedQuestion = answer.pop("parsed")
    parts = (
        f"The asker is at ({at[0]:.2f}, {at[1]:.2f})." if at is not None else "",
        _time_context(ctx, parsed, now),
        parsed.summary(),
    )
    return run_agent(
        question,
        llm,
        [makers[name](ctx) for name in tools],
        max_steps=max_steps,
        context=" ".join(part for part in parts if part),
        max_model_calls=max_model_calls,
        counted=[vlm] if vlm is not None else [],
        **answer,
    )


def _agent_kind(
    ctx: ToolContext,
    question: ParsedQuestion,
    kind: str,
    now: datetime | float | str | None,
    llm: LLM,
    vlm: VLM | None,
    vlm_before: dict[str, float] | None,
    tools: tuple[str, ...],
    at: tuple[float, float] | None,
    max_steps: int,
    max_model_calls: int | None,
) -> Answer:
    """A time, duration, yes/no or free-text question answered by the LLM agent: its
    ``final_answer`` of that kind, times checked against the memory's span and ``now``."""
    clock = resolve_clock(ctx.memory, question.time.stated, now)
    result = _run_agent(
        ctx, question.text, llm, vlm, tools, at, now, max_steps, max_model_calls,
        kind=kind, validate_value=lambda _kind, v: _check_times(ctx, v, clock), parsed=question,
    )
    value = None if result.value is None else kind_value(result.value, clock)
    return _valued_answer(
        ctx, question.text, kind, value, result.evidence_ids, result.reasoning, result.reason, result.trace, vlm, vlm_before
    )


def kind_value(value: FinalValue, clock: Clock) -> TimeValue | DurationValue | BinaryValue | TextValue:
    """The answer value of an agent's non-position ``final_answer``, its times written in the
    asker's zone and counted back from the asker's now."""
    if value.time is not None:
        return clock.time_value(value.time)
    if value.start is not None and value.end is not None:
        return clock.duration_value(value.start, value.end)
    if value.answer is not None:
        return BinaryValue(value.answer)
    return TextValue(value.text or "")


#: an agent's time may lie this far (s) outside the memory's span (a segment's own length)
TIME_SLACK_S = 60.0


def _check_times(ctx: ToolContext, value: FinalValue, clock: Clock) -> str | None:
    """None if every time of ``value`` lies within the memory's span and not after now."""
    from ..language.timeref import iso

    span = memory_span(ctx.memory)
    for name in ("time", "start", "end"):
        t = getattr(value, name)
        if t is None or span is None:
            continue
        if t > clock.unix + TIME_SLACK_S:
            return f"{name} {iso(t, clock.zone)} is after now ({iso(clock.unix, clock.zone)})"
        if not span[0] - TIME_SLACK_S <= t <= span[1] + TIME_SLACK_S:
            return (
                f"{name} {iso(t, clock.zone)} is outside the memory ({iso(span[0], clock.zone)} to "
                f"{iso(span[1], clock.zone)}); answer with the time of a memory a tool returned"
            )
    return None


def _time_context(ctx: ToolContext, question: ParsedQuestion, now: Any) -> str:
    """What the agent needs to use the tools' time bounds: the memory's span and the asker's now."""
    from ..language.timeref import iso

    span = memory_span(ctx.memory)
    if span is None:
        return ""
    clock = resolve_clock(ctx.memory, question.time.stated, now)
    return (
        f"The memory spans {iso(span[0], clock.zone)} to {iso(span[1], clock.zone)}; "
        f"now is {iso(clock.unix, clock.zone)}."
    )


def _records(ctx: ToolContext, memory: MemoryDir, ids: list[str]) -> list[MemoryRecord]:
    """The records of ``ids`` (in order, duplicates once), from what the tools saw or the store."""
    out: list[MemoryRecord] = []
    for i in dict.fromkeys(ids):
        record = ctx.seen.get(i)
        if record is None:
            got = memory.store.get([i])
            record = got[0] if got else None
        if record is not None:
            out.append(record)
    return out


def _position_window(
    memory: MemoryDir, question: ParsedQuestion, now: datetime | float | str | None, window: tuple[float, float] | None
) -> tuple[float, float] | None:
    """The retrieval window of a position question: the time phrases of its asking sentence
    ("Where was the toolbox this morning?", cut out of what the parser read) narrow ``window``;
    phrases in context sentences ("I have a meeting at 3 pm.") do not, nor does a window with no
    time left in it (a future time)."""
    if not question.time.phrases.windowed:
        return window
    narrowed = question_window(question.time, resolve_clock(memory, question.time.stated, now), window)
    return window if narrowed[0] > narrowed[1] else narrowed


def _answer_kind(
    ctx: ToolContext,
    question: ParsedQuestion,
    kind: str,
    now: datetime | float | str | None,
    vlm: VLM | None,
    vlm_before: dict[str, float] | None,
    tools: tuple[str, ...],
) -> Answer:
    """A time, duration, binary (or, without an LLM, text) question, answered by :mod:`.temporal`."""
    trace = Trace(question.text)
    clock = resolve_clock(ctx.memory, question.time.stated, now)
    result = answer_kind(RulePlanner(ctx, trace, tools=tools), question, kind, clock)
    trace.finish("answered" if result.value is not None else "failed", result.reason)
    return _valued_answer(
        ctx, question.text, kind, result.value, result.evidence_ids, result.reasoning, result.reason, trace, vlm,
        vlm_before,
    )


def _valued_answer(
    ctx: ToolContext,
    question: str,
    kind: str,
    value: Any,
    evidence_ids: list[str],
    reasoning: str,
    reason: str,
    trace: Trace,
    vlm: VLM | None,
    vlm_before: dict[str, float] | None,
) -> Answer:
    """A non-position answer (no place, no route) with its evidence and the tools' VLM calls."""
    _record_vlm(trace, vlm, vlm_before)
    records = _records(ctx, ctx.memory, evidence_ids)  # type: ignore[arg-type]
    evidence = [Evidence(r.id, r.caption, r.image_path, r.x, r.y) for r in records]
    return Answer(question, None, evidence, reasoning=reasoning, reason=reason, trace=trace, kind=kind, value=value)


def _record_vlm(trace: Trace, vlm: VLM | None, before: dict[str, float] | None) -> None:
    """Record the VLM calls the tools made since ``before`` (a usage snapshot) in ``trace``."""
    if vlm is None or before is None:
        return
    after = vlm.usage.snapshot()
    trace.record_model_call(
        "vlm",
        int(after["prompt_tokens"] - before["prompt_tokens"]),
        int(after["completion_tokens"] - before["completion_tokens"]),
        float(after["seconds"] - before["seconds"]),
        content=f"{int(after['calls'] - before['calls'])} VLM call(s) made by the tools",
        calls=int(after["calls"] - before["calls"]),
    )


def _yaw_at(records: list[MemoryRecord], position: tuple[float, float]) -> float:
    """The heading of the evidence at ``position`` (0 when none is there)."""
    near = [r for r in records if math.dist(r.position, position) <= 1e-6]
    return float(near[0].yaw) if near else 0.0


def route_start(
    ctx: ToolContext,
    question: str | ParsedQuestion,
    at: tuple[float, float] | None,
    landmarks: dict[str, tuple[float, float]] | None = None,
) -> RouteStart | None:
    """Where the route starts (see the module docs); ``question`` is its text or its parse.
    ``landmarks`` are those a planner located; without them (the LLM agent) a "from A to B" start is
    located here with SSR, as MI would.

    A start farther than the map's join distance from every stored position is moved to the
    nearest one, and the start says so.
    """
    memory = ctx.memory
    parsed = parse_question(question) if isinstance(question, str) else question
    start: RouteStart | None = None
    if at is not None:
        start = RouteStart(float(at[0]), float(at[1]), "at")
    elif parsed.at is not None:
        x, y = check_point(parsed.at[0], parsed.at[1], "the position stated in the question,")
        start = RouteStart(x, y, "question")  # checked: a parse never hands the map an impossible start
    elif parsed.start:
        xy = (landmarks or {}).get("start")
        if xy is None and landmarks is None:
            hits = semantic_retrieval(ctx, target=parsed.start, k=5, check=False).candidates
            best = next((c for c in hits if c.verified), hits[0] if hits else None)
            xy = best.position if best is not None else None
        if xy is not None:
            start = RouteStart(float(xy[0]), float(xy[1]), "landmark", name=parsed.start)
    if start is None:
        last = memory.last_position()
        return None if last is None else RouteStart(float(last[0]), float(last[1]), "last_pose")
    topo = memory.topomap()
    node = topo.positions[topo.nearest_node(start.x, start.y)]
    off = math.dist((float(node[0]), float(node[1])), (start.x, start.y))
    if off > topo.link_radius:
        return RouteStart(
            float(node[0]),
            float(node[1]),
            start.source,
            name=start.name,
            note=f"({start.x:.1f}, {start.y:.1f}) is {off:.0f} m from the nearest mapped place; "
            "the route starts there",
        )
    return start


def _validate(ctx: ToolContext, x: float, y: float) -> str | None:
    """None if (x, y) is a real place: near a retrieved candidate or a stored memory."""
    for r in ctx.seen.values():
        if math.dist((r.x, r.y), (x, y)) <= MAX_OFF_MAP:
            return None
    topo = ctx.memory.topomap()
    node = topo.positions[topo.nearest_node(x, y)]
    d = math.dist((float(node[0]), float(node[1])), (x, y))
    if d <= MAX_OFF_MAP:
        return None
    return (
        f"({x:.1f}, {y:.1f}) is {d:.0f} m from the nearest stored memory; answer with the position of a "
        "retrieved candidate or a point on the map"
    )
