"""Answers that are not positions, offline: when (time), how long (duration), yes/no (binary).

Each rests on *verified sightings*: the memories the rule planner gathers for the target (SSR with
its check, SRR around the best hits, :meth:`RulePlanner.gather`), restricted to the question's time
window: what its phrases say ("this morning", "in the last 10 minutes"), never after ``now`` and
never before a stated "You started moving at ...". Retrieval ranks whole captions, so a long
caption that names the thing in one sentence of ten can fall below the shortlist: a short window
(:data:`.sightings.READ_WHOLE_MAX` memories) without a corroborated sighting is read whole. A thing stays in
view for several segments of about 3 s, so a sighting is widened to its *run*: the neighbouring
segments of the same recording that show it too (checked the same way), across at most
:data:`.sightings.BRIDGE` missed segment and gaps of at most :data:`.sightings.MAX_GAP_S` (more in a memory that keeps its
segments sparser: :func:`.sightings.max_gap_s`).

- time: the latest sighting (the earliest for "first"), found by asking again for a later (earlier)
  one in the rest of the window; "leave/exit X" is the end of X's run, "enter/arrive at X" and
  "since when" its start, anything else the last (first) moment X was in view.
- duration: the length of the run around the best sighting (the last one for "have I been", the
  first or last one when the question says so), in minutes.
- binary: whether a corroborated verified sighting lies in the window; "on the way to X" ends the window
  where the robot first reached X ("from A to B" starts it where it last left A).
- binary about the robot's own motion ("did you stop in front of the building?"): its poses
  (:mod:`.motion`).
- text needs a model: it is never answered here.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import TYPE_CHECKING

from ..language.parse import ParsedQuestion, Question
from ..language.parse.kind import BINARY, DURATION, TEXT, TIME
from ..language.parse.target import event_object
from ..language.parse.when import TimeAsk
from ..language.timeref import Stated, fit_zone, parse_now
from ..types import NOT_SEEN, BinaryValue, MemoryRecord
from .motion import answer_stop
from .planner import MAX_ALTERNATIVES, RulePlanner
from .scoring import score
from .sightings import corroborated, extreme, median_step, run_of, sightings
from .timeline import Clock, KindResult, memory_span, window_text

if TYPE_CHECKING:
    from ..tools.context import MemoryView, ToolContext

#: "are you in X", "... right now": the last this many seconds before now
PRESENT_S = 30.0
NEEDS_LLM = "a free-text answer needs an LLM: pass --llm"


def resolve_clock(memory: MemoryView, stated: Stated, now: datetime | float | str | None = None) -> Clock:
    """``now``: the one given (``--now``), else the current time the question states (``stated``,
    from its parse: ``Question.time.stated``), else the end of the memory's last segment. Clock
    times stated without a zone are read in the UTC offset that puts them inside the memory
    (:func:`.timeref.fit_zone`)."""
    anchor = stated.current or stated.started
    span = memory_span(memory) if now is None or anchor is not None else None
    zone = fit_zone(anchor, span, at_end=stated.current is not None) if anchor is not None else UTC

    def aware(t: datetime) -> datetime:
        return t if t.tzinfo is not None else t.replace(tzinfo=zone)

    started = aware(stated.started).timestamp() if stated.started is not None else None
    if now is not None:
        return Clock(parse_now(now), "given", started)
    if stated.current is not None:
        return Clock(aware(stated.current), "question", started)
    if span is not None:
        return Clock(datetime.fromtimestamp(span[1], UTC), "memory", started)
    return Clock(datetime.now(UTC), "system", started)


def question_window(
    time: TimeAsk, clock: Clock, extra: tuple[float, float] | None = None
) -> tuple[float, float]:
    """The window a question's answer must lie in: its time phrases' (``time``, from its parse)
    placed on ``clock``, never after now nor before a stated start, inside ``extra`` if given."""
    lo, hi = time.phrases.resolve(clock.now).window or (-math.inf, math.inf)
    hi = min(hi, clock.unix)
    if clock.started is not None:
        lo = max(lo, clock.started)
    if time.present:
        lo = max(lo, clock.unix - PRESENT_S)
    if extra is not None:
        lo, hi = max(lo, extra[0]), min(hi, extra[1])
    return lo, hi


def answer_kind(planner: RulePlanner, question: Question, kind: str, clock: Clock) -> KindResult:
    """Answer a time, duration or binary question from verified sightings (see the module docs);
    ``planner.ctx.time_window``, if set, bounds the window too. ``question`` is the ask's one parse:
    its target read from the question in "where ..." form, its time features (:class:`.when.TimeAsk`)."""
    if kind == TEXT:
        return KindResult(None, reason=NEEDS_LLM)
    ctx = planner.ctx
    outer = ctx.time_window
    window = question_window(question.time, clock, outer)
    time = question.time
    try:
        if window[0] > window[1]:
            return KindResult(None, reason=f"no time is left to look in: {window_text(window, clock)}")
        parsed = planner._correct(question)
        planner.trace.note("note", f"{kind} question read as {question.target!r}; window {window_text(window, clock)}")
        if time.event is not None:  # the parse's target is the event's thing
            target = time.event.thing
            queries = [target]
        else:
            target = parsed.target or parsed.text
            queries = list(
                dict.fromkeys([parsed.query or target, target, *parsed.alternatives[:MAX_ALTERNATIVES]])
            )
            place = event_object(target)  # "cross the brick street": where it happened is what was seen
            if place is not None:
                target, queries = place, list(dict.fromkeys([place, *queries]))
        if kind == TIME:
            return _when(planner, queries, target, window, time.order or "last", time.boundary, clock)
        if kind == DURATION:
            order = time.order or ("last" if time.perfect else None)
            return _how_long(planner, queries, target, window, order, clock)
        if kind == BINARY:
            if time.stop is not None:  # the robot's own motion: its poses answer, not its captions
                return answer_stop(planner, time.stop.place, window, parsed.at, clock)
            return _whether(planner, parsed, queries, target, window, clock)
        raise ValueError(f"not a kind answered here: {kind!r}")
    finally:
        ctx.time_window = outer


# ---- the three kinds ---------------------------------------------------------------------------


def _when(
    planner: RulePlanner,
    queries: list[str],
    target: str,
    window: tuple[float, float],
    order: str,
    boundary: str | None,
    clock: Clock,
) -> KindResult:
    found = sightings(planner, queries, window)
    if not found:
        return KindResult(None, reason=f"no memory in {window_text(window, clock)} shows {target!r}")
    seed = extreme(planner, queries[0], found, window, order)
    run = run_of(planner.ctx, seed.id, target, window)
    if not run:
        return KindResult(None, [seed.id], reason=f"memory {seed.id} is no longer stored")
    if boundary == "end":
        t, how = run[-1].end_time, "left it"
    elif boundary == "start":
        t, how = run[0].start_time, "came to it"
    elif order == "first":
        t, how = run[0].time, "first saw it"
    else:
        t, how = run[-1].time, "last saw it"
    t = min(float(t), clock.unix)
    value = clock.time_value(t)
    ids = _evidence(run, seed.id)
    why = (
        f"{target}: {order} run of {len(run)} verified segment(s) ({window_text((run[0].start_time, run[-1].end_time), clock)}); "
        f"{how} at {value.iso}, {value.minutes_ago:.1f} min before now ({clock.source})"
    )
    return KindResult(value, ids, why)


def _how_long(
    planner: RulePlanner,
    queries: list[str],
    target: str,
    window: tuple[float, float],
    order: str | None,
    clock: Clock,
) -> KindResult:
    found = sightings(planner, queries, window)
    if not found:
        return KindResult(None, reason=f"no memory in {window_text(window, clock)} shows {target!r}")
    if order is not None:
        seed = extreme(planner, queries[0], found, window, order)
    else:  # the best match: relevance to the asker's own words
        seed = score(found, planner.relevance(found, [target]))[0].candidate
    run = run_of(planner.ctx, seed.id, target, window)
    if not run:
        return KindResult(None, [seed.id], reason=f"memory {seed.id} is no longer stored")
    # segments stored without a length (a captions file of instants) stand for the spacing around them
    pad = 0.0 if run[0].end_time > run[0].start_time else 0.5 * _spacing(planner.ctx)
    start, end = float(run[0].start_time) - pad, min(float(run[-1].end_time) + pad, clock.unix)
    value = clock.duration_value(start, end)
    why = f"{target}: in view for {len(run)} consecutive segment(s), {value.minutes:.1f} min ({value.start_iso} to {value.end_iso})"
    return KindResult(value, _evidence(run, seed.id), why)


def _whether(
    planner: RulePlanner,
    parsed: ParsedQuestion,
    queries: list[str],
    target: str,
    window: tuple[float, float],
    clock: Clock,
) -> KindResult:
    end, start = parsed.end, parsed.start
    lo, hi = window
    ids: list[str] = []
    if end and end.lower() != target.lower():  # "on the way to X": before the robot first reached X
        arrivals = sightings(planner, [end], window)
        if not arrivals:
            return KindResult(
                None, reason=f"no memory in {window_text(window, clock)} shows {end!r}, so the way there is unknown"
            )
        first = extreme(planner, end, arrivals, window, "first")
        reached = run_of(planner.ctx, first.id, end, window) or [first]
        hi, ids = float(reached[0].start_time), [reached[0].id]
        if start:  # "from A to B": after the robot last left A before that
            left = sightings(planner, [start], (lo, hi))
            if left:
                last = max(left, key=lambda c: c.time)
                stay = run_of(planner.ctx, last.id, start, (lo, hi))
                lo = max(lo, float(stay[-1].end_time) if stay else last.time)
                ids.append(last.id)
        if lo > hi:
            return KindResult(None, ids, reason=f"no time lies between {start!r} and {end!r}")
    found = sightings(planner, queries, (lo, hi))
    where = window_text((lo, hi), clock)
    if not found:
        why = f"{NOT_SEEN}: {target}: no verified sighting in {where}"
        return KindResult(BinaryValue(False), ids, why, reason=NOT_SEEN)  # "no": the memory never saw one
    backed = corroborated(planner, found, target)  # a question that checks many memories collects slips
    if not backed:
        return KindResult(
            BinaryValue(False), ids,
            f"{NOT_SEEN}: {target}: {len(found)} lone confirmation(s) in {where} that no caption supports",
            reason=NOT_SEEN,
        )
    why = f"{target}: {len(backed)} corroborated sighting(s) in {where}, the best memory {backed[0].id}"
    return KindResult(BinaryValue(True), [c.id for c in backed[:5]] + ids, why)


def _evidence(run: list[MemoryRecord], seed_id: str) -> list[str]:
    """The memories a run answer rests on: its seed, its first and its last segment."""
    return list(dict.fromkeys([seed_id, run[0].id, run[-1].id]))


def _spacing(ctx: ToolContext) -> float:
    return median_step(ctx.memory.store.positions()[2])
