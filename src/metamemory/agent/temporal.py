"""Answers that are not positions, offline: when (time), how long (duration), yes/no (binary).

Each rests on *verified sightings*: the memories the rule planner gathers for the target (SSR with
its check, SRR around the best hits, :meth:`RulePlanner.gather`), restricted to the question's time
window: what its phrases say ("this morning", "in the last 10 minutes"), never after ``now`` and
never before a stated "You started moving at ...". Retrieval ranks whole captions, so a long
caption that names the thing in one sentence of ten can fall below the shortlist: a short window
(:data:`READ_WHOLE_MAX` memories) without a corroborated sighting is read whole. A thing stays in
view for several segments of about 3 s, so a sighting is widened to its *run*: the neighbouring
segments of the same recording that show it too (checked the same way), across at most
:data:`BRIDGE` missed segment and gaps of at most :data:`MAX_GAP_S` (more in a memory that keeps its
segments sparser: :func:`max_gap_s`).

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
from dataclasses import dataclass, field
from datetime import UTC, datetime, tzinfo
from typing import TYPE_CHECKING, Any

import numpy as np

from ..language.parse import ParsedQuestion, Question
from ..language.parse.kind import BINARY, DURATION, TEXT, TIME
from ..language.parse.target import event_object
from ..language.parse.when import TimeAsk
from ..language.timeref import Stated, fit_zone, iso, parse_now
from ..tools.results import Candidate
from ..types import NOT_SEEN, BinaryValue, DurationValue, MemoryRecord, TimeValue
from .motion import answer_stop
from .planner import MAX_ALTERNATIVES, RulePlanner
from .scoring import score

if TYPE_CHECKING:
    from ..tools.context import MemoryView, ToolContext

#: stored neighbours further apart than this (seconds, one's start after the other's end) split a run
MAX_GAP_S = 6.0
#: a run goes on across this many segments in a row that do not show the target (a missed check)
BRIDGE = 1
#: a run is followed at most this many segments each way
MAX_RUN = 200
#: neighbours checked at a time
BATCH = 8
#: "are you in X", "... right now": the last this many seconds before now
PRESENT_S = 30.0
#: how many times a later (earlier) sighting is looked for in the rest of the window
ORDER_ROUNDS = 3
#: "the last time" also looks again this close (m) to where the thing was last found
LOOK_AGAIN_RADIUS_M = 10.0
#: a window holding at most this many memories is read whole when retrieval found no corroborated
#: sighting in it (one check each: a caption match, or a VLM call)
READ_WHOLE_MAX = 30
NEEDS_LLM = "a free-text answer needs an LLM: pass --llm"

@dataclass(frozen=True)
class Clock:
    """The asker's ``now`` (zone-aware; its zone writes the answer's times), where it came from
    ("given", "question", "memory" or "system"), and a stated start of the trip (unix), if any."""

    now: datetime
    source: str
    started: float | None = None

    @property
    def zone(self) -> tzinfo:
        return self.now.tzinfo or UTC

    @property
    def unix(self) -> float:
        return self.now.timestamp()

    def time_value(self, t: float) -> TimeValue:
        """Unix time ``t`` as an answer: written in the asker's zone, counted back from now."""
        return TimeValue(t, iso(t, self.zone), (self.unix - t) / 60.0, iso(self.unix, self.zone))

    def duration_value(self, start: float, end: float) -> DurationValue:
        """The stretch ``start`` .. ``end`` (unix) as an answer in minutes, its ends in the asker's zone."""
        return DurationValue((end - start) / 60.0, start, end, iso(start, self.zone), iso(end, self.zone))


def memory_span(memory: MemoryView) -> tuple[float, float] | None:
    """(first start_time, last end_time) of the stored segments (unix), None for an empty memory."""
    store = memory.store
    ids, _, _ = store.positions()
    if not len(ids):
        return None
    first, last = store.get([ids[0]]), store.get([ids[-1]])
    if not first or not last:
        return None
    return float(first[0].start_time), float(last[0].end_time)


def stored_between(memory: MemoryView, window: tuple[float, float]) -> tuple[list[str], Any, Any]:
    """The ids, (n, 3) positions and times of the stored segments whose time lies in ``window``
    (inclusive): ``positions()`` is sorted by time, so a binary search cuts the window out."""
    ids, xyz, times = memory.store.positions()
    lo = int(np.searchsorted(times, window[0], side="left"))
    hi = int(np.searchsorted(times, window[1], side="right"))
    return [str(i) for i in ids[lo:hi]], xyz[lo:hi], times[lo:hi]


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


@dataclass
class KindResult:
    """What :func:`answer_kind` found: a value (None when unanswered, with ``reason``) and the
    memories it rests on."""

    value: TimeValue | DurationValue | BinaryValue | None
    evidence_ids: list[str] = field(default_factory=list)
    reasoning: str = ""
    reason: str = ""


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
            return KindResult(None, reason=f"no time is left to look in: {_span(window, clock)}")
        parsed = planner._correct(question)
        planner.trace.note("note", f"{kind} question read as {question.target!r}; window {_span(window, clock)}")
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


# ---- sightings and runs ------------------------------------------------------------------------


def sightings(planner: RulePlanner, queries: list[str], window: tuple[float, float]) -> list[Candidate]:
    """The verified candidates the planner gathers for ``queries`` inside ``window``, by time; when
    none is corroborated and the window is short, its memories read whole (:func:`read_whole`)."""
    planner.ctx.time_window = window
    pool = planner.gather(queries) if queries else []
    found = [c for c in pool if c.verified]
    if queries and not _corroborated(planner, found, queries[0]):
        found += read_whole(planner, queries[0], window, {c.id for c in pool})
    return sorted(found, key=lambda c: c.time)


def _extreme(
    planner: RulePlanner, query: str, found: list[Candidate], window: tuple[float, float], order: str
) -> Candidate:
    """The latest (``order`` "last") or earliest of ``found``, after asking up to
    :data:`ORDER_ROUNDS` times for a verified one in the rest of the window: SSR (it returns the
    best matches, not the latest) and SRR around where the thing was last found (a later pass by
    a thing that did not move may have a caption that does not name it)."""
    pick = max if order == "last" else min
    best = pick(_corroborated(planner, found, query) or found, key=lambda c: c.time)
    for _ in range(ORDER_ROUNDS):
        rest = (best.time + 1e-3, window[1]) if order == "last" else (window[0], best.time - 1e-3)
        if rest[0] > rest[1]:
            break
        planner.ctx.time_window = rest
        more = [c for c in planner.ssr(query) if c.verified]
        more += [c for c in planner.srr(best.x, best.y, LOOK_AGAIN_RADIUS_M, query) if c.verified]
        more = [c for c in _corroborated(planner, [best, *more], query) if c is not best]
        if not more:
            break
        best = pick(more, key=lambda c: c.time)
    return best


def _corroborated(planner: RulePlanner, candidates: list[Candidate], target: str) -> list[Candidate]:
    """The verified ``candidates`` a caption corroborates (their own, or a confirmed neighbour's:
    the scoring's tier 2): a lone yes no caption supports is a VLM's slip as often as not, and a
    search for the latest sighting would collect those slips."""
    if not candidates:
        return []
    scored = score(candidates, planner.relevance(candidates, [target]))
    return [s.candidate for s in scored if s.tier >= 2]


def median_step(times: Any) -> float:
    """The usual time (s) from one stored segment to the next (0 with fewer than two)."""
    steps = np.diff(np.asarray(times, dtype=float))
    steps = steps[steps > 0]
    return float(np.median(steps)) if len(steps) else 0.0


def max_gap_s(times: Any) -> float:
    """The largest gap (s) between neighbours of one run: :data:`MAX_GAP_S`, or 1.5 times the
    memory's usual spacing of segments when it keeps them sparser (a subsampled recording's
    stored neighbours are consecutive in its own sampling)."""
    return max(MAX_GAP_S, 1.5 * median_step(times))


def _spacing(ctx: ToolContext) -> float:
    return median_step(ctx.memory.store.positions()[2])


def run_of(ctx: ToolContext, seed_id: str, target: str, window: tuple[float, float]) -> list[MemoryRecord]:
    """The run of consecutive segments around ``seed_id`` that show ``target`` (module docs), in
    time order, inside ``window``."""
    store = ctx.memory.store
    ids, _, times = store.positions()
    ids = list(ids)
    max_gap = max_gap_s(times)
    try:
        index = ids.index(seed_id)
    except ValueError:
        return []
    got = store.get([seed_id])
    if not got:
        return []
    seed = got[0]
    run = [seed]
    for step in (-1, 1):
        prev, misses, i, walked = seed, 0, index, 0
        done = False
        while not done and walked < MAX_RUN:
            batch = [ids[j] for j in range(i + step, i + step * (BATCH + 1), step) if 0 <= j < len(ids)]
            if not batch:
                break
            i += step * len(batch)
            records = store.get(batch)
            ctx.remember(records)
            usable = []
            for r in records:
                gap = (r.start_time - prev.end_time) if step > 0 else (prev.start_time - r.end_time)
                if (
                    r.recording_id != seed.recording_id
                    or gap > max_gap
                    or not window[0] <= r.time <= window[1]
                ):
                    done = True
                    break
                usable.append(r)
                prev = r
            for r, check in zip(usable, ctx.check_all(usable, target), strict=True):
                walked += 1
                if check.present:
                    run.append(r)
                    misses = 0
                else:
                    misses += 1
                    if misses > BRIDGE:
                        done = True
                        break
    return sorted(run, key=lambda r: r.time)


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
        return KindResult(None, reason=f"no memory in {_span(window, clock)} shows {target!r}")
    seed = _extreme(planner, queries[0], found, window, order)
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
        f"{target}: {order} run of {len(run)} verified segment(s) ({_span((run[0].start_time, run[-1].end_time), clock)}); "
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
        return KindResult(None, reason=f"no memory in {_span(window, clock)} shows {target!r}")
    if order is not None:
        seed = _extreme(planner, queries[0], found, window, order)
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
                None, reason=f"no memory in {_span(window, clock)} shows {end!r}, so the way there is unknown"
            )
        first = _extreme(planner, end, arrivals, window, "first")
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
    where = _span((lo, hi), clock)
    if not found:
        why = f"{NOT_SEEN}: {target}: no verified sighting in {where}"
        return KindResult(BinaryValue(False), ids, why, reason=NOT_SEEN)  # "no": the memory never saw one
    backed = _corroborated(planner, found, target)  # a question that checks many memories collects slips
    if not backed:
        return KindResult(
            BinaryValue(False), ids,
            f"{NOT_SEEN}: {target}: {len(found)} lone confirmation(s) in {where} that no caption supports",
            reason=NOT_SEEN,
        )
    why = f"{target}: {len(backed)} corroborated sighting(s) in {where}, the best memory {backed[0].id}"
    return KindResult(BinaryValue(True), [c.id for c in backed[:5]] + ids, why)


def read_whole(
    planner: RulePlanner, target: str, window: tuple[float, float], skip: set[str]
) -> list[Candidate]:
    """The memories of ``window`` (but ``skip``) checked for ``target`` one by one, the verified
    ones; none when the window holds more than :data:`READ_WHOLE_MAX` memories."""
    ctx = planner.ctx
    inside = stored_between(ctx.memory, window)[0]
    if not inside or len(inside) > READ_WHOLE_MAX:
        return []
    records = list(ctx.memory.store.get([i for i in inside if i not in skip]))
    checks = ctx.check_all(records, target)
    ctx.remember(records)
    found = [Candidate.of(r, check=c) for r, c in zip(records, checks, strict=True) if c.present]
    planner.trace.note(
        "note", f"read the window's {len(inside)} memories whole for {target!r}: {len(found)} more sighting(s)"
    )
    return found


def _evidence(run: list[MemoryRecord], seed_id: str) -> list[str]:
    """The memories a run answer rests on: its seed, its first and its last segment."""
    return list(dict.fromkeys([seed_id, run[0].id, run[-1].id]))


def _span(window: tuple[float, float], clock: Clock) -> str:
    lo, hi = window
    a = "the start" if not math.isfinite(lo) else iso(lo, clock.zone)
    b = "now" if not math.isfinite(hi) else iso(hi, clock.zone)
    return f"{a} .. {b}"
