"""The offline planner (``--planner rules``): deterministic rules over the same SSR/SRR/MI tools.

It parses the question (:mod:`metamemory.agent.parse`, recorded in the trace) and then:

- **find** (basic): SSR for the target; if nothing is verified, SRR around the top semantic hits;
  the best verified memory wins, else the most similar one.
- **where_am_i / which_place** (local): SSR for each named thing; places are scored by how many
  of the things are verified within a few metres; the best place is the mean of its support.
- **nearest / on_route / near_landmark / direction** (global): landmarks (start, end, reference)
  are located with SSR; target candidates come from SSR (and SRR around the landmark when SSR
  verifies nothing near it); MI scores them by route features (or the VLM reads the map).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..tools.context import ToolContext
from ..tools.mi import memory_integration
from ..tools.srr import range_retrieval
from ..tools.ssr import semantic_retrieval
from .parse import ParsedQuestion, parse_question
from .trace import Trace

#: radius (m) within which co-occurring things count as one place
PLACE_RADIUS = 6.0
#: radius (m) of the SRR fallback around a semantic hit or a landmark
SRR_RADIUS = 10.0
NEAR_RADIUS = 20.0
#: at most this many candidate places are checked for a local question
MAX_PLACES = 8


@dataclass
class PlanResult:
    position: tuple[float, float] | None
    evidence_ids: list[str] = field(default_factory=list)
    reasoning: str = ""
    reason: str = ""


class RulePlanner:
    """Answers with rules; ``k`` memories per retrieval."""

    def __init__(
        self,
        ctx: ToolContext,
        trace: Trace,
        k: int = 8,
        at: tuple[float, float] | None = None,
        tools: tuple[str, ...] = ("ssr", "srr", "mi"),
    ) -> None:
        self.ctx = ctx
        self.trace = trace
        self.k = k
        self.at = at
        self.tools = tools

    # ---- tool calls, recorded --------------------------------------------------------------

    def _call(self, name: str, fn: Any, **arguments: Any) -> dict[str, Any]:
        t = time.perf_counter()
        result = fn(self.ctx, **arguments)
        self.trace.record_tool(name, arguments, result, time.perf_counter() - t)
        return result

    def ssr(self, target: str, k: int | None = None) -> list[dict[str, Any]]:
        return _confirm(
            self._call("ssr", semantic_retrieval, target=target, k=k or self.k)["candidates"], target
        )

    def srr(
        self, x: float, y: float, radius: float, target: str, k: int | None = None
    ) -> list[dict[str, Any]]:
        if "srr" not in self.tools:  # the no-SRR ablation
            return []
        result = self._call("srr", range_retrieval, x=x, y=y, radius=radius, target=target, k=k or self.k)
        return _confirm(result["candidates"], target)

    def mi(self, question: str, **kw: Any) -> dict[str, Any]:
        return self._call("mi", memory_integration, question=question, **kw)

    # ---- helpers ---------------------------------------------------------------------------

    @staticmethod
    def best(candidates: list[dict[str, Any]]) -> dict[str, Any] | None:
        """The most similar verified candidate, else (no verification possible/none verified) None."""
        confirmed = [c for c in candidates if c["confirmed"]]
        return max(confirmed, key=lambda c: (c["support"], c["similarity"] or 0.0)) if confirmed else None

    def locate(self, name: str) -> dict[str, Any] | None:
        """Position of a named landmark: its best verified memory, else its most similar one."""
        hits = self.ssr(name, k=5)
        return self.best(hits) or (hits[0] if hits else None)

    def find(self, target: str) -> list[dict[str, Any]]:
        """Candidates for the target: verified SSR hits, else verified SRR hits around the top SSR hits."""
        hits = self.ssr(target)
        confirmed = [c for c in hits if c["confirmed"]]
        if confirmed or not hits:
            return confirmed or hits
        for hit in hits[:3]:
            confirmed += [c for c in self.srr(hit["x"], hit["y"], SRR_RADIUS, target) if c["confirmed"]]
        return _unique(confirmed) or hits

    # ---- intents ---------------------------------------------------------------------------

    def run(self, question: str) -> PlanResult:
        parsed = parse_question(question)
        if self.at is not None and parsed.at is None:
            parsed.at = self.at
        self.trace.note("note", f"parsed: {parsed.to_json()}")
        handler = {
            "where_am_i": self.where_am_i,
            "which_place": self.where_am_i,
            "nearest": self.global_question,
            "on_route": self.global_question,
            "near_landmark": self.global_question,
            "direction": self.global_question,
        }.get(parsed.intent, self.find_question)
        return handler(parsed)

    def find_question(self, q: ParsedQuestion) -> PlanResult:
        target = q.target or q.text
        candidates = self.find(target)
        if not candidates:
            return PlanResult(None, reason=f"no memory matches {target!r}")
        best = self.best(candidates) or candidates[0]
        how = {2: "verified and captioned", 1: "verified or captioned", 0: "most similar (unconfirmed)"}[
            best["support"]
        ]
        return PlanResult((best["x"], best["y"]), [best["id"]], f"{target}: {how} memory {best['id']}")

    def where_am_i(self, q: ParsedQuestion) -> PlanResult:
        """Score candidate places by how many of the named things are verified within a few metres.

        Candidate places are the verified SSR hits of every thing; at each (up to
        ``MAX_PLACES``), SRR looks for the things not yet seen there, so a thing the captions
        dropped is still found by the image check of a neighbouring memory.
        """
        things = q.things or ([q.target] if q.target else [])
        if not things:
            return PlanResult(None, reason="no things named to recognise the place by")
        seen: list[tuple[int, dict[str, Any]]] = []  # (thing index, verified or best candidate)
        for i, thing in enumerate(things):
            hits = self.ssr(thing, k=self.k)
            seen += [(i, c) for c in hits if c["confirmed"]]
        if not seen:
            return PlanResult(None, reason=f"none of {things} was found in memory")

        def near(centre: tuple[float, float]) -> dict[int, dict[str, Any]]:
            support: dict[int, dict[str, Any]] = {}
            for i, c in seen:
                if math.dist((c["x"], c["y"]), centre) <= PLACE_RADIUS and (
                    i not in support or c["support"] > support[i]["support"]
                ):
                    support[i] = c
            return support

        wanted = [content_words(t) for t in things]

        def together(c: dict[str, Any]) -> int:
            words = content_words(c.get("refined_caption") or c["caption"])
            return sum(1 for w in wanted if w and w <= words)

        def score(support: dict[int, dict[str, Any]]) -> tuple[int, int, int, float]:
            # distinct things; then the most of them one memory shows together (one view of one
            # place beats things a wall apart); then how well each is supported; then similarity
            return (
                len(support),
                max((together(c) for c in support.values()), default=0),
                sum(c["support"] for c in support.values()),
                sum(c["similarity"] or 0.0 for c in support.values()),
            )

        places: list[dict[str, Any]] = []
        for _, c in sorted(seen, key=lambda ic: score(near((ic[1]["x"], ic[1]["y"]))), reverse=True):
            if all(math.dist((c["x"], c["y"]), (p["x"], p["y"])) > PLACE_RADIUS / 2 for p in places):
                places.append(c)
        best: tuple[tuple[int, int, int, float], list[dict[str, Any]]] = ((-1, 0, 0, 0.0), [])
        for place in places[:MAX_PLACES]:
            centre = (place["x"], place["y"])
            support = near(centre)
            for i, thing in enumerate(things):
                if i not in support:
                    found = [
                        c for c in self.srr(centre[0], centre[1], PLACE_RADIUS, thing, k=3) if c["confirmed"]
                    ]
                    if found:
                        support[i] = max(found, key=lambda c: (c["support"], c["similarity"] or 0.0))
            if score(support) > best[0]:
                best = (score(support), list(support.values()))
        (count, *_), members = best
        x = float(np.mean([c["x"] for c in members]))
        y = float(np.mean([c["y"] for c in members]))
        ids = list(dict.fromkeys(c["id"] for c in members))
        return PlanResult((x, y), ids, f"{count} of {len(things)} things verified within {PLACE_RADIUS} m")

    def global_question(self, q: ParsedQuestion) -> PlanResult:
        target = q.target or q.text
        evidence: list[str] = []

        def place(name: str | None) -> dict[str, Any] | None:
            hit = self.locate(name) if name else None
            if hit is None:
                return None
            evidence.append(hit["id"])
            return {"x": hit["x"], "y": hit["y"], "name": name, "id": hit["id"]}

        here = {"x": q.at[0], "y": q.at[1], "name": "current position"} if q.at is not None else None
        end = None
        if q.intent in ("near_landmark", "direction") and q.landmark:
            start = place(q.landmark) or here
        elif q.intent == "on_route":
            if q.start and q.start == q.end:  # "between the two bus stops": the two best distinct places
                start, end = self._two_places(q.start, evidence)
            else:
                start = (place(q.start) if q.start else None) or here
                end = place(q.end)
        else:
            start = here or place(q.landmark) or place(q.start)
        start = start or self._default_start()

        candidates = self.find(target)
        if start is not None and q.intent in ("near_landmark", "direction"):
            near = [
                c for c in candidates if math.dist((c["x"], c["y"]), (start["x"], start["y"])) <= NEAR_RADIUS
            ]
            if not any(c["confirmed"] for c in near):
                extra = self.srr(start["x"], start["y"], NEAR_RADIUS, target)
                candidates = _unique([c for c in extra if c["confirmed"]] + candidates)
        if not candidates:
            return PlanResult(None, evidence, reason=f"no memory matches {target!r}")
        if start is None:
            best = candidates[0]
            return PlanResult((best["x"], best["y"]), [best["id"]], "no start known; most similar memory")
        mi_kwargs: dict[str, Any] = {"starts": [start], "candidates": [_point(c) for c in candidates]}
        if end is not None:
            mi_kwargs["ends"] = [end]
        if q.intent == "direction" and q.direction:
            mi_kwargs["direction"] = q.direction
        if "mi" not in self.tools:  # the no-MI ablation: straight-line reasoning over coordinates
            return _choose_without_map(start, end, candidates, mi_kwargs.get("direction"), evidence)
        choice = self.mi(q.text, **mi_kwargs)["choice"]
        chosen = [choice["id"]] if choice.get("id") else []
        return PlanResult(
            (choice["x"], choice["y"]),
            chosen + evidence,
            f"MI chose {choice['label']} by {choice['by']} {choice.get('reasoning', '')}".strip(),
        )

    def _two_places(
        self, name: str, evidence: list[str]
    ) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
        hits = self.ssr(name, k=10)
        pool = [c for c in hits if c["confirmed"]] or hits
        if not pool:
            return None, None
        first = pool[0]
        second = next(
            (c for c in pool[1:] if math.dist((c["x"], c["y"]), (first["x"], first["y"])) > PLACE_RADIUS * 2),
            None,
        )
        out = []
        for c in (first, second):
            if c is not None:
                evidence.append(c["id"])
                out.append({"x": c["x"], "y": c["y"], "name": name, "id": c["id"]})
            else:
                out.append(None)
        return out[0], out[1]

    def _default_start(self) -> dict[str, Any] | None:
        """Without a stated position, start where the recording ended (the robot's last pose)."""
        last = self.ctx.memory.last_position()
        return None if last is None else {"x": last[0], "y": last[1], "name": "last recorded position"}


def _choose_without_map(
    start: dict[str, Any],
    end: dict[str, Any] | None,
    candidates: list[dict[str, Any]],
    direction: str | None,
    evidence: list[str],
) -> PlanResult:
    """Without MI: the same rule as the map reading, over straight lines instead of walkable paths."""
    from ..tools.mi import rule_choice
    from ..topomap import bearing_deg

    pool = [c for c in candidates if c["confirmed"]] or candidates
    s = np.array([start["x"], start["y"]])
    feats = []
    for c in pool:
        p = np.array([c["x"], c["y"]])
        f: dict[str, Any] = {"distance_from_start": float(np.linalg.norm(p - s))}
        f["bearing_from_start"] = bearing_deg(*(p - s))
        if end is not None:
            e = np.array([end["x"], end["y"]])
            f["detour"] = float(np.linalg.norm(p - s) + np.linalg.norm(e - p) - np.linalg.norm(e - s))
            f["distance_to_path"] = f["detour"]
        feats.append(f)
    best = pool[rule_choice(feats, end is not None, direction)]
    return PlanResult((best["x"], best["y"]), [best["id"], *evidence], "chosen by straight-line rule (no MI)")


_WORD = re.compile(r"[a-z0-9]+")
_STOP = frozenset(
    [
        "a",
        "an",
        "the",
        "of",
        "to",
        "in",
        "on",
        "at",
        "with",
        "and",
        "or",
        "is",
        "are",
        "for",
        "from",
        "my",
        "me",
        "i",
        "some",
        "any",
        "this",
        "that",
    ]
)


def content_words(text: str) -> set[str]:
    """Lower-case content words, plural 's' dropped: what 'mentions' compares."""
    out = set()
    for w in _WORD.findall(text.lower()):
        if w in _STOP:
            continue
        out.add(w[:-1] if len(w) > 3 and w.endswith("s") and not w.endswith("ss") else w)
    return out


def _confirm(candidates: list[dict[str, Any]], target: str) -> list[dict[str, Any]]:
    """Mark what supports each candidate: the VLM's verification and the (refined) caption naming
    every content word of the target, as an agent reading the tool's output would weigh them.
    ``confirmed`` needs at least one; ``support`` counts both (a VLM's no is not overruled by
    similarity alone, but a refined caption that names the target is evidence)."""
    wanted = content_words(target)
    for c in candidates:
        text = c.get("refined_caption") or c["caption"]
        mentions = bool(wanted) and wanted <= content_words(text)
        c["support"] = int(bool(c["verified"])) + int(mentions)
        c["confirmed"] = c["support"] > 0
    return candidates


def _point(c: dict[str, Any]) -> dict[str, Any]:
    return {"x": c["x"], "y": c["y"], "id": c["id"], "name": (c.get("refined_caption") or c["caption"])[:80]}


def _unique(candidates: list[dict[str, Any]]) -> list[dict[str, Any]]:
    seen: dict[str, dict[str, Any]] = {}
    for c in candidates:
        seen.setdefault(c["id"], c)
    return list(seen.values())
