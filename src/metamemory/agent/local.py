"""Local questions: the place where several named things are seen together.

"Which room has a red chair, a locker and a plant?", "I see a sofa, a printer and a blue bin.
Where am I?". Candidate places are the verified SSR hits of every thing, plus the memories whose
captions name several of the things (one SSR over the whole list: a common thing's own top hits may
all lie elsewhere); at each (up to ``MAX_PLACES`` + ``JOINT_PLACES``), SRR looks for the things not
yet surely seen there, so a thing a caption dropped is still found by the check of a neighbouring
memory. A place scores by (how surely each thing is
there, summed — see :func:`strength`; the most of them one memory shows together; distinct things;
semantic match); the answer is the mean position of the best place's support.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..tools.results import Candidate
from .plan_result import PlanResult

if TYPE_CHECKING:
    from ..language.parse import ParsedQuestion
    from ..tools.context import ToolContext
    from ..trace import Trace

#: radius (m) within which co-occurring things count as one place
PLACE_RADIUS = 4.5
#: at most this many candidate places are checked
MAX_PLACES = 8
#: memories SRR checks around a candidate place for each thing not yet seen there
SRR_K = 6
#: memories the one SSR over the whole list retrieves, and how many of those naming two or more of
#: the things become extra candidate places
JOINT_K = 10
JOINT_PLACES = 3

class Searcher(Protocol):
    """What a local question asks of the planner (:class:`.planner.RulePlanner` is one)."""

    ctx: ToolContext
    trace: Trace
    refuse: bool

    def ssr(self, target: str, k: int | None = None) -> list[Candidate]: ...

    def lookup(self, target: str, k: int | None = None) -> list[Candidate]: ...

    def srr(self, x: float, y: float, radius: float, target: str, k: int | None = None) -> list[Candidate]: ...

    def thing_supported(self, thing: str, hits: list[Candidate]) -> bool: ...


Support = dict[int, tuple[Candidate, int, float]]  # thing index -> (memory, support 1..2, semantic)
Evidence = list[tuple[int, Candidate, int, float]]  # (thing, memory, support, semantic)


def strength(evidence: Evidence, thing: int, centre: tuple[float, float]) -> float:
    """How surely ``thing`` is at ``centre``: 2 when a memory within :data:`PLACE_RADIUS` both shows
    it (the VLM said yes) and names it in its caption; 1 when two or more memories show it; 0.5 for
    a single image check nothing else corroborates (a VLM's yes is wrong now and then); 0 if none."""
    near = [s for i, c, s, _ in evidence if i == thing and math.dist(c.position, centre) <= PLACE_RADIUS]
    if not near:
        return 0.0
    if max(near) >= 2:
        return 2.0
    return 1.0 if len(near) >= 2 else 0.5


def answer_local(planner: Searcher, q: ParsedQuestion) -> PlanResult:
    from ..types import NOT_SEEN
    from .scoring import not_seen_text

    things = q.things
    evidence: Evidence = []
    for i, thing in enumerate(things):
        found = planner.ssr(thing)
        if planner.refuse and not planner.thing_supported(thing, found):  # "which room has a harp and ..."
            return PlanResult(None, [c.id for c in found[:1]], not_seen_text(thing, found[0] if found else None), NOT_SEEN)
        hits = [c for c in found if c.verified]
        evidence += _supported(planner, i, thing, hits)
    if not evidence:
        return PlanResult(None, reason=f"none of {things} was found in memory")
    mentions: dict[str, int] = {}  # memory id -> how many of the things its text names

    def together(c: Candidate) -> int:
        if c.id not in mentions:
            mentions[c.id] = sum(planner.ctx.match(t, [c.text])[0].present for t in things)
        return mentions[c.id]

    def near(centre: tuple[float, float]) -> Support:
        support: Support = {}
        for i, c, s, sem in evidence:
            if math.dist(c.position, centre) <= PLACE_RADIUS and (i not in support or s > support[i][1]):
                support[i] = (c, s, sem)
        return support

    def rank(centre: tuple[float, float], support: Support) -> tuple[float, int, int, float]:
        # how surely each thing is there, summed; then the most of them one memory shows together
        # (one view of one place beats things a wall apart); then distinct things; then similarity
        return (
            sum(strength(evidence, i, centre) for i in range(len(things))),
            max((together(c) for c, _, _ in support.values()), default=0),
            len(support),
            sum(sem for _, _, sem in support.values()),
        )

    places: list[Candidate] = []
    for _, c, _, _ in sorted(evidence, key=lambda e: rank(e[1].position, near(e[1].position)), reverse=True):
        if all(math.dist(c.position, p.position) > PLACE_RADIUS / 2 for p in places):
            places.append(c)
    places = places[:MAX_PLACES]
    for c in _joint_places(planner, things, together):
        if all(math.dist(c.position, p.position) > PLACE_RADIUS / 2 for p in places):
            places.append(c)
    best: tuple[tuple[float, int, int, float], Support] = ((-1.0, 0, 0, 0.0), {})
    considered = []
    for place in places:
        centre = place.position
        for i, thing in enumerate(things):
            if strength(evidence, i, centre) < 2.0:  # look around for what is missing or unsure
                found = planner.srr(centre[0], centre[1], PLACE_RADIUS, thing, k=SRR_K)
                known = {(i, c.id) for i, c, _, _ in evidence}
                evidence += [e for e in _supported(planner, i, thing, [c for c in found if c.verified])
                             if (e[0], e[1].id) not in known]
        support = near(centre)
        considered.append(
            {
                "at": [round(centre[0], 2), round(centre[1], 2)],
                "rank": list(rank(centre, support)),
                "things": {things[i]: c.id for i, (c, _, _) in support.items()},
            }
        )
        if rank(centre, support) > best[0]:
            best = (rank(centre, support), support)
    planner.trace.note("note", "places (strength, together, things, semantic): " + json.dumps(considered))
    (_, _, count, _), members = best
    x = float(np.mean([c.x for c, _, _ in members.values()]))
    y = float(np.mean([c.y for c, _, _ in members.values()]))
    ids = list(dict.fromkeys(c.id for c, _, _ in members.values()))
    return PlanResult((x, y), ids, f"{count} of {len(things)} things verified within {PLACE_RADIUS} m")


def _joint_places(planner: Searcher, things: list[str], together: Callable[[Candidate], int]) -> list[Candidate]:
    """Memories whose captions name two or more of ``things``, from one unchecked SSR over the
    whole list (BM25 and the embedding both favour a caption naming more of them), most named first."""
    if len(things) < 2:
        return []
    hits = planner.lookup(", ".join(things), k=JOINT_K)
    named = [(together(c), -n, c) for n, c in enumerate(hits)]
    return [c for count, _, c in sorted(named, key=lambda t: t[:2], reverse=True) if count >= 2][:JOINT_PLACES]


def _supported(
    planner: Searcher, index: int, thing: str, hits: list[Candidate]
) -> list[tuple[int, Candidate, int, float]]:
    """Each verified hit with its support (verified, plus 1 when its text names the thing) and
    semantic match."""
    if not hits:
        return []
    matches = planner.ctx.match(thing, [c.text for c in hits])
    return [(index, c, 1 + int(m.present), m.score) for c, m in zip(hits, matches, strict=True)]
