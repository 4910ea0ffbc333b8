"""A memory that stays true as things move: negative evidence from later visits.

A sighting of X (memory ``m`` verified to show X) is **superseded** for X when a later *visit* (a
recording other than ``m``'s, recorded after ``m`` ended) looked at the same place — a memory
within :data:`OVERLAP_RADIUS_M` of ``m`` facing within :data:`OVERLAP_YAW_DEG` of its heading —
and the check the planner uses (the VLM on its image, else the caption matcher) says X is not
there. It is **confirmed** when such a later look shows X again (an image check's yes only when a
caption or the checker's description also names X: a lone yes is a slip as often as not), and
**unconfirmed** when no later visit looked (the last of the four must stay standing: nothing says
it moved).

Supersession is judged per question and thing, recorded in the answer and its trace, and never
deletes anything: the superseded memory still answers "where was X yesterday?". Within one
recording the world is taken as static (the paper's assumption): a robot passing a place twice in
one run does not supersede its own sightings, so single-visit memories answer as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..tools.context import ToolContext
    from ..tools.results import Check
    from ..trace import Trace
    from ..types import MemoryRecord
    from .scoring import Scored

#: a later memory this close (m) to a sighting looked at the same place ...
OVERLAP_RADIUS_M = 3.0
#: ... when it also faced within this many degrees of the sighting's heading
OVERLAP_YAW_DEG = 45.0
#: the latest looks checked per sighting (each is one check: a VLM call or a caption match)
MAX_LATER_LOOKS = 3
STATUSES = ("confirmed", "unconfirmed", "superseded")


@dataclass
class Standing:
    """Whether the sighting ``record_id`` of ``target`` still stands, and which later looks say so."""

    record_id: str
    target: str
    status: str
    confirmed_by: list[str] = field(default_factory=list)
    superseded_by: list[str] = field(default_factory=list)

    @property
    def stands(self) -> bool:
        return self.status != "superseded"

    def to_json(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "confirmed_by": self.confirmed_by,
            "superseded_by": self.superseded_by,
        }


def later_looks(ctx: ToolContext, record: MemoryRecord) -> list[MemoryRecord]:
    """Memories of later visits that looked at ``record``'s place, latest first."""
    nearby = ctx.memory.store.within(record.x, record.y, OVERLAP_RADIUS_M, time_min=record.end_time)
    out = [
        r for r in nearby
        if r.recording_id != record.recording_id and r.start_time >= record.end_time and _facing(r, record)
    ]
    out.sort(key=lambda r: r.time, reverse=True)
    return out


def standing(ctx: ToolContext, record: MemoryRecord, target: str) -> Standing:
    """Judge ``record``'s sighting of ``target`` by the latest later looks at its place: confirmed
    if any shows it, superseded if they were checked and none does, unconfirmed if none looked."""
    looks = later_looks(ctx, record)[:MAX_LATER_LOOKS]
    if not looks:
        return Standing(record.id, target, "unconfirmed")
    checks = ctx.check_all(looks, target)
    ctx.remember(looks)
    seen = [r.id for r, c in zip(looks, checks, strict=True) if c.present and _named(ctx, r, c, target)]
    if seen:
        return Standing(record.id, target, "confirmed", confirmed_by=seen)
    return Standing(record.id, target, "superseded", superseded_by=[r.id for r in looks])


def _named(ctx: ToolContext, look: MemoryRecord, check: Check, target: str) -> bool:
    """Whether a later look's yes is backed by its words: a caption check is its own words; an image
    check counts when the stored caption or the checker's own description names the thing. A lone
    image yes no description supports is a slip as often as not (the scoring's tier 1): with
    several looks per sighting, counting those would confirm most removed things."""
    if check.source == "caption":
        return True
    texts = [look.caption, *([check.refined_caption] if check.refined_caption else [])]
    return any(m.present for m in ctx.match(target, texts))


def _facing(a: MemoryRecord, b: MemoryRecord) -> bool:
    diff = math.degrees(abs(math.atan2(math.sin(a.yaw - b.yaw), math.cos(a.yaw - b.yaw))))
    return diff <= OVERLAP_YAW_DEG



#: the best-ranked verified candidates whose standing is judged (one check per later look each)
MAX_STANDING_CHECKS = 4
#: words that ask where a thing was before, not where it is
def choose_standing(
    ctx: ToolContext, ranked: list[Scored], target: str, *, find: bool, before: bool, trace: Trace | None = None
) -> tuple[Scored, Standing | None]:
    """The candidate to answer with in a memory of several visits.

    Now (the default): the best-ranked verified candidates whose sighting still stands; for a
    plain "where is X" (``find``) the one from the latest visit, since any instance will do and
    the latest sighting is the best evidence of where things are. ``before``: the best one from
    a visit before the latest sighting's. A memory of one visit, or candidates none of which is
    verified, answer with the ranking as it is.
    """
    best = ranked[0]
    top = [s for s in ranked if s.tier == best.tier and s.tier > 0][:MAX_STANDING_CHECKS]
    records = [ctx.seen[s.candidate.id] for s in top if s.candidate.id in ctx.seen]
    if len(records) != len(top) or not top or visits_in_memory(ctx) < 2:
        return best, None
    by_id = {r.id: r for r in records}
    if before:
        latest = max(records, key=lambda r: r.time).recording_id
        earlier = [s for s in top if by_id[s.candidate.id].recording_id != latest]
        return (earlier[0] if earlier else best), None
    order = sorted(top, key=lambda s: -by_id[s.candidate.id].time) if find else top
    judged: list[tuple[Scored, Standing]] = []
    for s in order:
        st = standing(ctx, by_id[s.candidate.id], target)
        judged.append((s, st))
        if st.stands:
            if trace is not None and s is not best:
                trace.note("note", f"answering with {s.candidate.id}: {_why(judged, find)}")
            return s, st
    if trace is not None:
        trace.note("note", f"every sighting of {target!r} was superseded by a later visit: {_why(judged, find)}")
    return judged[0][0], judged[0][1]


def visits_in_memory(ctx: ToolContext) -> int:
    recordings = getattr(ctx.memory, "recordings", None)
    return len(recordings()) if callable(recordings) else 1


def _why(judged: list[tuple[Scored, Standing]], find: bool) -> str:
    parts = [f"{s.candidate.id} {st.status}" for s, st in judged]
    return ("latest standing sighting; " if find else "") + ", ".join(parts)
