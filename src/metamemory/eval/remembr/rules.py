"""ReMEmbR's LLM decisions made by fixed rules (the offline variant), over the same three retrievals."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

from ...language.parse import ParsedQuestion, parse_question
from ...trace import Trace
from ...types import MemoryRecord
from ..common import coverage, direction_vector, segment_distance
from .tools import RULE_K, Hit, RemembrTools

__all__ = ["DISTINCT_LANDMARK_M", "RemembrRules", "RuleChoice"]

#: two memories of the same landmark ("between the two bus stops") must be this far apart (m)
DISTINCT_LANDMARK_M = 10.0


@dataclass
class RuleChoice:
    record: MemoryRecord | None
    reasoning: str
    support: list[MemoryRecord]


class RemembrRules:
    """ReMEmbR's LLM decisions made by rules, over the same three tools (recorded in the trace).

    - the question is parsed with :func:`metamemory.language.parse.parse_question`;
    - **find**: text retrieval for the target (k=8); the memory whose caption mentions the most of
      the target's words wins, ties (and no mention at all) by similarity rank;
    - **nearest / near_landmark / direction**: the reference point is the stated position
      (``case.at`` or "I am at") or the landmark's best text match; candidates are the target's
      text hits plus a position retrieval around the reference; among candidates mentioning the
      target words best, the one closest to the reference (in the stated direction, if any has one);
    - **on_route**: start and end landmarks by text (the stated position when the start is "me";
      two distinct matches when start == end, "between the two bus stops"); position retrieval
      around the midpoint; the best-mentioning candidate closest to the straight start-end segment;
    - **which_place / where_am_i**: text retrieval for each thing; the memory whose caption
      mentions the most things (a thing counts by the fraction of its words present) wins, ties by
      summed similarity.
    """

    def __init__(self, tools: RemembrTools, trace: Trace, k: int = RULE_K) -> None:
        self.tools = tools
        self.trace = trace
        self.k = k

    # recorded calls
    def _record(self, name: str, arguments: dict[str, Any], hits: list[Hit], score: str, t: float) -> None:
        result = {"memories": self.tools.to_json(hits, score)}
        self.trace.record_tool(name, arguments, result, seconds=time.perf_counter() - t)

    def text(self, query: str) -> list[Hit]:
        t = time.perf_counter()
        hits = self.tools.text(query, self.k)
        self._record("retrieve_from_text", {"query": query, "k": self.k}, hits, "similarity", t)
        return hits

    def position(self, x: float, y: float) -> list[Hit]:
        t = time.perf_counter()
        hits = self.tools.position(x, y, self.k)
        self._record("retrieve_from_position", {"x": x, "y": y, "k": self.k}, hits, "distance_m", t)
        return hits

    # rules
    @staticmethod
    def best_match(hits: list[Hit], query: str) -> Hit | None:
        """The hit mentioning most of ``query``'s words; ties by retrieval rank."""
        if not hits:
            return None
        return max(enumerate(hits), key=lambda ih: (coverage(query, ih[1].record.caption), -ih[0]))[1]

    def locate(self, landmark: str) -> list[Hit]:
        """Text hits for a landmark, best match first."""
        hits = self.text(landmark)
        best = self.best_match(hits, landmark)
        return ([best] + [h for h in hits if h is not best]) if best else []

    def run(self, question: str, at: tuple[float, float] | None) -> RuleChoice:
        pq = parse_question(question)
        at = at if at is not None else pq.at
        self.trace.note("note", f"parsed: {pq.to_json()}; reference position: {at}")
        if pq.intent in {"which_place", "where_am_i"} and pq.things:
            return self.which_place(pq)
        target = pq.target or question
        if pq.intent == "on_route" and (pq.start or pq.end):
            return self.on_route(pq, target, at)
        if pq.intent in {"near_landmark", "direction"} and pq.landmark:
            return self.near(pq, target, at)
        if at is not None:
            return self.near(pq, target, at)
        hits = self.text(target)
        best = self.best_match(hits, target)
        if best is None:
            return RuleChoice(None, "no memory retrieved", [])
        why = f"the retrieved caption that mentions '{target}' best"
        return RuleChoice(best.record, why, [best.record])

    def _candidates(self, target: str, around: tuple[float, float]) -> list[MemoryRecord]:
        records: dict[str, MemoryRecord] = {}
        for h in self.text(target) + self.position(*around):
            records.setdefault(h.record.id, h.record)
        cands = list(records.values())
        top = max((coverage(target, r.caption) for r in cands), default=0.0)
        return [r for r in cands if coverage(target, r.caption) == top and top > 0]

    def near(self, pq: ParsedQuestion, target: str, at: tuple[float, float] | None) -> RuleChoice:
        support: list[MemoryRecord] = []
        ref = at
        if pq.landmark:
            found = self.locate(pq.landmark)
            if found:
                support.append(found[0].record)
                ref = found[0].record.position
        if ref is None:
            return self.run_find(target)
        taken = {r.id for r in support}
        cands = self._candidates(target, ref)
        vector = direction_vector(pq.direction) if pq.direction else None
        if vector is not None:
            ahead = [
                r
                for r in cands
                if (r.x - ref[0]) * vector[0] + (r.y - ref[1]) * vector[1] > 0 and r.id not in taken
            ]
            cands = ahead or cands
        cands = [r for r in cands if r.id not in taken] or cands
        if not cands:
            return self.run_find(target, support)
        best = min(cands, key=lambda r: math.dist(r.position, ref))
        what = f"the landmark '{pq.landmark}'" if pq.landmark and support else f"({ref[0]:.1f}, {ref[1]:.1f})"
        where = f" {pq.direction} of it" if vector is not None else ""
        why = f"of the memories mentioning '{target}', the one closest to {what}{where}"
        return RuleChoice(best, why, [best, *support])

    def run_find(self, target: str, support: list[MemoryRecord] | None = None) -> RuleChoice:
        hits = self.text(target)
        best = self.best_match(hits, target)
        if best is None:
            return RuleChoice(None, "no memory retrieved", [])
        return RuleChoice(
            best.record, f"the caption that mentions '{target}' best", [best.record, *(support or [])]
        )

    def on_route(self, pq: ParsedQuestion, target: str, at: tuple[float, float] | None) -> RuleChoice:
        support: list[MemoryRecord] = []
        ends: list[tuple[float, float]] = []
        if pq.start and pq.end and pq.start == pq.end:
            hits = self.locate(pq.start)
            if hits:
                first = hits[0].record
                second = next(
                    (
                        h.record
                        for h in hits[1:]
                        if math.dist(h.record.position, first.position) > DISTINCT_LANDMARK_M
                    ),
                    None,
                )
                support += [first] + ([second] if second else [])
        else:
            for name in (pq.start, pq.end):
                if name:
                    hits = self.locate(name)
                    if hits:
                        support.append(hits[0].record)
        ends = [r.position for r in support]
        if at is not None and (not pq.start or len(ends) < 2):
            ends.insert(0, at)
        if not ends:
            return self.run_find(target)
        a, b = ends[0], ends[-1]
        mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        taken = {r.id for r in support}
        found = self._candidates(target, mid)
        cands = [r for r in found if r.id not in taken] or found
        if not cands:
            return self.run_find(target, support)
        best = min(cands, key=lambda r: segment_distance(r.position, a, b))
        why = (
            f"of the memories mentioning '{target}', the one closest to the straight way from "
            f"({a[0]:.1f}, {a[1]:.1f}) to ({b[0]:.1f}, {b[1]:.1f})"
        )
        return RuleChoice(best, why, [best, *support])

    def which_place(self, pq: ParsedQuestion) -> RuleChoice:
        pool: dict[str, MemoryRecord] = {}
        similarity: dict[str, float] = {}
        for thing in pq.things:
            for h in self.text(thing):
                pool.setdefault(h.record.id, h.record)
                similarity[h.record.id] = similarity.get(h.record.id, 0.0) + h.score
        if not pool:
            return RuleChoice(None, "no memory retrieved", [])

        def mentions(r: MemoryRecord) -> float:
            return sum(coverage(thing, r.caption) for thing in pq.things)

        best = max(pool.values(), key=lambda r: (mentions(r), similarity[r.id]))
        why = f"its caption mentions {mentions(best):.1f} of the {len(pq.things)} things ({', '.join(pq.things)})"
        return RuleChoice(best, why, [best])
