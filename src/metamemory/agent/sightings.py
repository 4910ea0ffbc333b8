"""Verified sightings of a thing inside a time window, and the runs of segments around them.

A sighting is a verified candidate the rule planner gathers (:meth:`RulePlanner.gather`); one a
caption corroborates counts for the latest or earliest one (:func:`corroborated`). A thing stays in
view for several segments, so a sighting widens to its run (:func:`run_of`; see :mod:`.temporal`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..tools.results import Candidate
from .scoring import score
from .timeline import stored_between

if TYPE_CHECKING:
    from ..tools.context import ToolContext
    from ..types import MemoryRecord
    from .planner import RulePlanner

#: stored neighbours further apart than this (seconds, one's start after the other's end) split a run
MAX_GAP_S = 6.0
#: a run goes on across this many segments in a row that do not show the target (a missed check)
BRIDGE = 1
#: a run is followed at most this many segments each way
MAX_RUN = 200
#: neighbours checked at a time
BATCH = 8
#: how many times a later (earlier) sighting is looked for in the rest of the window
ORDER_ROUNDS = 3
#: "the last time" also looks again this close (m) to where the thing was last found
LOOK_AGAIN_RADIUS_M = 10.0
#: a window holding at most this many memories is read whole when retrieval found no corroborated
#: sighting in it (one check each: a caption match, or a VLM call)
READ_WHOLE_MAX = 30


def sightings(planner: RulePlanner, queries: list[str], window: tuple[float, float]) -> list[Candidate]:
    """The verified candidates the planner gathers for ``queries`` inside ``window``, by time; when
    none is corroborated and the window is short, its memories read whole (:func:`read_whole`)."""
    planner.ctx.time_window = window
    pool = planner.gather(queries) if queries else []
    found = [c for c in pool if c.verified]
    if queries and not corroborated(planner, found, queries[0]):
        found += read_whole(planner, queries[0], window, {c.id for c in pool})
    return sorted(found, key=lambda c: c.time)


def extreme(
    planner: RulePlanner, query: str, found: list[Candidate], window: tuple[float, float], order: str
) -> Candidate:
    """The latest (``order`` "last") or earliest of ``found``, after asking up to
    :data:`ORDER_ROUNDS` times for a verified one in the rest of the window: SSR (it returns the
    best matches, not the latest) and SRR around where the thing was last found (a later pass by
    a thing that did not move may have a caption that does not name it)."""
    pick = max if order == "last" else min
    best = pick(corroborated(planner, found, query) or found, key=lambda c: c.time)
    for _ in range(ORDER_ROUNDS):
        rest = (best.time + 1e-3, window[1]) if order == "last" else (window[0], best.time - 1e-3)
        if rest[0] > rest[1]:
            break
        planner.ctx.time_window = rest
        more = [c for c in planner.ssr(query) if c.verified]
        more += [c for c in planner.srr(best.x, best.y, LOOK_AGAIN_RADIUS_M, query) if c.verified]
        more = [c for c in corroborated(planner, [best, *more], query) if c is not best]
        if not more:
            break
        best = pick(more, key=lambda c: c.time)
    return best


def corroborated(planner: RulePlanner, candidates: list[Candidate], target: str) -> list[Candidate]:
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
