"""The offline planner (``--planner rules``): deterministic steps over the same SSR/SRR/MI tools.

1. Parse the question into features (:mod:`metamemory.language.parse`); correct misspelt words
   against the memory's own vocabulary.
2. Locate the landmarks it names (start, end, reference) with SSR.
3. Gather candidates for the target: SSR for the target and for the things that meet a stated
   need; SRR around the landmark (or the best hits) when nothing is verified.
4. When the question asks for a spatial relation, MI computes walking distances, detours and
   bearings on the topological map (straight lines in the no-MI ablation).
5. Score every candidate (:mod:`metamemory.agent.scoring`) and answer with the best.

Local questions ("which room has A, B and C?") are answered by :mod:`metamemory.agent.local`.
Every step, the parse, the corrections and the scored candidates are in the trace.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from ..compass import unit_vector
from ..language.chunk import noun_phrase
from ..language.parse import ParsedQuestion, parse_question
from ..tools.caption_match import names_unquoted
from ..tools.context import ToolContext
from ..tools.mi import memory_integration
from ..tools.results import Candidate, MiResult
from ..tools.srr import range_retrieval
from ..tools.ssr import semantic_retrieval
from ..topomap import bearing_deg
from ..trace import Trace
from ..types import NOT_SEEN
from .change import choose_standing
from .grounding import Grounding
from .plan_result import PlanResult
from .relations import Place, angle_outside, relation_of, runners_up_of, straight, walk
from .scoring import CORROBORATING_MATCH, Scored, not_seen_text, score, support_terms, supported, tier

#: the radius (m) within which SRR looks for a nearer one than the best found: the nearest verified
#: candidate's distance, kept between these bounds
NEARER_RADIUS = (10.0, 60.0)
#: a landmark is the centre of its verified memories within this distance (m) of the best one
PLACE_SPREAD = 20.0
#: radius (m) of the SRR fallback around a semantic hit or a landmark
SRR_RADIUS = 10.0
NEAR_RADIUS = 20.0
#: at most this many things that meet a need are searched
MAX_ALTERNATIVES = 4
#: at most this many candidates go on the cognitive map
MAX_MAP_CANDIDATES = 50
#: a match of a thing that meets the need counts this much of a match of the asker's own words
EXPANSION_CREDIT = 0.9
#: scored candidates shown in the trace
TRACE_SCORED = 10
#: runners-up whose things localisation may weigh against the best's
MAX_RUNNERS_UP = 2
#: a landmark the VLM localised more than this far (m) from the memories that show it is not moved
MAX_LANDMARK_SHIFT_M = 15.0


class RulePlanner(Grounding):
    """Answers with rules; ``k`` memories per retrieval."""

    def __init__(
        self,
        ctx: ToolContext,
        trace: Trace,
        k: int = 8,
        at: tuple[float, float] | None = None,
        tools: tuple[str, ...] = ("ssr", "srr", "mi"),
        track_change: bool = True,
        recency: bool = True,
        place_finder: Callable[[str, tuple[str, ...]], tuple[float, float] | None] | None = None,
        refuse: bool = True,
    ) -> None:
        self.ctx = ctx
        #: answer "not seen" when nothing in the pool supports an answer (:func:`.scoring.supported`)
        self.refuse = refuse
        self.trace = trace
        #: where a named landmark itself is, from the memories that show it (the thing localised in
        #: their frames: :func:`.localizing.landmark_finder`); None keeps the memories' centre
        self.place_finder = place_finder
        #: answer from sightings later visits did not supersede (:mod:`.change`)
        self.track_change = track_change
        #: break ties towards the latest sighting (off in the ``no-update`` ablation: a memory
        #: that ignores change has no reason to think a later sighting truer)
        self.recency = recency
        self.k = k
        self.at = at
        self.tools = tools

    # ---- tool calls, recorded as returned ----------------------------------------------------

    def _call(self, name: str, fn: Any, **arguments: Any) -> Any:
        t = time.perf_counter()
        result = fn(self.ctx, **arguments)
        self.trace.record_tool(name, arguments, result, time.perf_counter() - t)
        return result

    def ssr(self, target: str, k: int | None = None) -> list[Candidate]:
        return list(self._call("ssr", semantic_retrieval, target=target, k=k or self.k).candidates)

    def lookup(self, target: str, k: int | None = None) -> list[Candidate]:
        """SSR without checking the hits: candidate places to look around, not answers."""
        return list(self._call("ssr", semantic_retrieval, target=target, k=k or self.k, check=False).candidates)

    def srr(self, x: float, y: float, radius: float, target: str, k: int | None = None) -> list[Candidate]:
        if "srr" not in self.tools:  # the no-SRR ablation
            return []
        result = self._call("srr", range_retrieval, x=x, y=y, radius=radius, target=target, k=k or self.k)
        return list(result.candidates)

    def relevance(
        self, candidates: list[Candidate], queries: list[str], expansions: list[str] | None = None
    ) -> list[float]:
        """How well each candidate's text matches the best of ``queries`` (caption matcher, 0..1);
        ``expansions`` (the things that meet a need) count :data:`EXPANSION_CREDIT` of their match."""
        return self.fit(candidates, queries, expansions)[0]

    def fit(
        self,
        candidates: list[Candidate],
        queries: list[str],
        expansions: list[str] | None = None,
        *,
        stored: bool = False,
    ) -> tuple[list[float], list[float]]:
        """(:meth:`relevance`, and the raw cosine of each candidate's best-matching caption piece to
        the best of ``queries``: it orders candidates the capped relevance scores alike). With
        ``stored`` the stored captions are read, not a verifier's rewrite of them."""
        best = [0.0] * len(candidates)
        cosine = [0.0] * len(candidates)
        texts = [c.caption if stored else c.text for c in candidates]
        weighted = [(q, 1.0) for q in queries] + [(q, EXPANSION_CREDIT) for q in expansions or []]
        for query, credit in weighted:
            for i, m in enumerate(self.ctx.match(query, texts)):
                best[i] = max(best[i], credit * m.score)
                if credit == 1.0:
                    cosine[i] = max(cosine[i], m.semantic)
        return best, cosine

    # ---- steps --------------------------------------------------------------------------------

    def locate(self, name: str) -> Place | None:
        """Where a named landmark is: the centre of its verified memories within
        :data:`PLACE_SPREAD` of the best one (a room is seen from many places; one memory may stand
        in a corner; a room only a sign names, from the views around it), else its most similar memory."""
        hits = self.ssr(name, k=8)
        if not hits:
            return None
        ranked = [s.candidate for s in score(hits, self.relevance(hits, [name]))]
        ranked = [c for c in ranked if names_unquoted(c.caption, name)] or ranked  # there, not its sign
        best = ranked[0]
        if best.verified and not names_unquoted(best.caption, name):  # only its sign names it: the
            seen = {c.id for c in ranked}  # views around the sign that the VLM places in it say where
            ranked += [c for c in self.srr(best.x, best.y, PLACE_SPREAD / 2, name) if c.id not in seen]
        group = [c for c in ranked if c.verified and math.dist(c.position, best.position) <= PLACE_SPREAD]
        group = group if best.verified and group else [best]
        x = sum(c.x for c in group) / len(group)
        y = sum(c.y for c in group) / len(group)
        return Place(name, x, y, tuple(c.id for c in group))

    def _refined(self, place: Place) -> Place:
        """``place`` moved to where the landmark itself was localised, when it could be (a thing
        seen from the corridor stands metres from the camera; "south of the ATM" is about the ATM).
        Only for directions, a relation of the things themselves: walking distances ("nearest to
        the sofa") start from a place on the robot's map, where the robot stood, and a thing's own
        position may be off the map (behind a wall, in a room the tour looked into)."""
        if self.place_finder is None:
            return place
        xy = self.place_finder(place.name, place.ids)
        if xy is None or math.dist(xy, place.position) > MAX_LANDMARK_SHIFT_M:
            return place
        self.trace.note(
            "note",
            f"landmark {place.name!r} localised at ({xy[0]:.1f}, {xy[1]:.1f}), "
            f"{math.dist(xy, place.position):.1f} m from where it was seen from",
        )
        return Place(place.name, float(xy[0]), float(xy[1]), place.ids)

    def gather(
        self, queries: list[str], around: tuple[float, float] | None = None, probe: str | None = None
    ) -> list[Candidate]:
        """Candidates for the target: SSR for each query; then, unless a verified candidate (near
        ``around``, a landmark, if given) is corroborated, SRR for ``probe`` (default: the first
        query) around ``around`` or around the best hits for the target and for its head noun alone
        ("key" for "yellow key": where keys are, the yellow one may be, though captions drop it)."""
        found: dict[str, Candidate] = {}

        def keep(candidates: list[Candidate]) -> None:
            for c in candidates:
                if c.id not in found or (c.verified and not found[c.id].verified):
                    found[c.id] = c

        for query in queries:
            keep(self.ssr(query))
        probe = probe or queries[0]
        near = [c for c in found.values() if around is None or math.dist(c.position, around) <= NEAR_RADIUS]
        support = self.relevance(near, [probe])
        named = [c for c, s in zip(near, support, strict=True) if c.verified and s >= CORROBORATING_MATCH]
        if any(tier(c, s, named) == 2 for c, s in zip(near, support, strict=True)):
            return list(found.values())
        if around is not None:
            centres, radius = [around], NEAR_RADIUS
        else:
            hits = list(found.values())[:3]
            head = noun_phrase(probe)
            if head is not None and head.head.lower() != probe.lower():
                hits += [c for c in self.ssr(head.head, k=5) if c.id not in {h.id for h in hits}][:2]
            centres, radius = [c.position for c in hits], SRR_RADIUS
        for centre in centres:
            keep(self.srr(centre[0], centre[1], radius, probe))
        return list(found.values())

    # ---- answering ----------------------------------------------------------------------------

    def run(self, question: str | ParsedQuestion) -> PlanResult:
        """Answer a question: its text, or its parse (the caller's one parse of it)."""
        q = parse_question(question) if isinstance(question, str) else question
        self.trace.note("note", f"parsed: {q.to_json()}")
        q = self.name_things(self.meet_need(self.ground(self._correct(q))))
        if q.things:
            from .local import answer_local

            result = answer_local(self, q)
        else:
            result = self.answer(q)
        result.parsed = result.parsed or q  # a fallback's parse, when the answer fell back to another thing
        return result

    def answer(self, q: ParsedQuestion) -> PlanResult:
        target = q.target or q.text
        located: dict[str, Place] = {}
        for role in ("landmark", "start", "end"):
            name = getattr(q, role)
            if name and not (role == "end" and name == q.start):
                hit = self.locate(name)
                if hit is not None:
                    located[role] = self._refined(hit) if role == "landmark" and q.direction else hit
        if q.start and q.start == q.end:  # "between the two bus stops": the two best distinct places
            self._two_places(q.start, located)
        here = self.at or q.at
        start = located.get("start") or located.get("landmark")
        origin = start.position if start is not None else here
        if origin is None and (q.nearest or q.direction or "end" in located):
            origin = self.ctx.memory.last_position()  # where the robot is now
        around = located["landmark"].position if "landmark" in located else None
        queries = list(dict.fromkeys([q.query or target, target, *q.alternatives[:MAX_ALTERNATIVES]]))
        # what SRR looks for: the thing itself; for a need, the first thing that meets it (an image
        # check can say whether a trash bin is there, not whether one can "throw away a cup")
        probe = q.alternatives[0] if q.need and q.alternatives else queries[0]
        pool = self.gather(queries, around, probe)
        if "end" in located and origin is not None:  # what lies along the route, not only the best hits
            pool = self._along_route(origin, located["end"].position, probe, pool)
        elif origin is not None and (q.nearest or q.direction or "landmark" in located):
            pool = self._nearer(origin, probe, pool, q.direction)  # the nearest may not be among the best hits
        evidence = [c.id for c in located.values()]
        landmarks = {role: c.position for role, c in located.items()}
        if located:
            self.trace.note("note", "located: " + _dumps({role: p.to_json() for role, p in located.items()}))
        if not pool:
            return PlanResult(None, evidence, not_seen_text(target, None), NOT_SEEN, landmarks=landmarks)
        asked = list(dict.fromkeys([target, q.query or target]))
        semantic, cosine = self.fit(pool, asked, q.alternatives[:MAX_ALTERNATIVES])
        spatial, confidence, map_choice = self._spatial(q, pool, semantic, origin, located)
        context = [math.dist(c.position, here) for c in pool] if here is not None else None
        ranked = score(pool, semantic, spatial, confidence, map_choice, context, cosine, recency=self.recency)
        self.trace.note("note", "scored: " + _dumps([s.to_json() for s in ranked[:TRACE_SCORED]]))
        # support is read from the stored captions: a verifier's rewrite may repeat its own slip
        # support is the thing's own (or what meets the need): "treadmill in the Gym" is not supported
        # by captions of the Gym
        wanted = [target], q.alternatives[:MAX_ALTERNATIVES]
        stored, refined = self.fit(pool, *wanted, stored=True)[0], self.fit(pool, *wanted)[0]
        judged = self._judged(q, stored)
        self.trace.note("note", "support: " + _dumps({**support_terms(pool, stored, refined), "judged": judged}))
        if self.refuse and judged and not supported(pool, stored, refined):
            other = self._supported_phrase(q)
            if other is not None:  # another thing the sentence names is one the memory saw
                self.trace.note("note", f"grounded: nothing supports {target!r}; {other!r} is supported")
                fallback = replace(q, target=other, query=other, phrases=[], mentions=[])
                result = self.answer(fallback)  # with no phrases or mentions left, it falls back no further
                result.parsed = fallback
                return result
            miss = ranked[0]  # the nearest miss is shown as the evidence of the refusal
            return PlanResult(
                None, [miss.candidate.id, *evidence], not_seen_text(target, miss.candidate, miss.semantic), NOT_SEEN, landmarks=landmarks
            )
        best, standing = ranked[0], None
        if self.track_change:
            best, standing = choose_standing(
                self.ctx, ranked, target, find=q.intent == "find" and not (q.nearest or located),
                before=q.before, trace=self.trace,
            )
        relation = relation_of(q, origin, located)
        runners_up = runners_up_of(ranked, best, relation, MAX_RUNNERS_UP)
        return PlanResult(
            best.candidate.position,
            [best.candidate.id, *evidence],
            _explain(best, target),
            landmarks=landmarks,
            runners_up=runners_up,
            relation=relation,
            standing=standing,
        )

    def _spatial(
        self,
        q: ParsedQuestion,
        pool: list[Candidate],
        semantic: list[float],
        origin: tuple[float, float] | None,
        located: dict[str, Place],
    ) -> tuple[dict[str, list[float]], dict[str, float], str | None]:
        """The spatial terms the question asked for, one raw value per candidate (MI's walking
        features, or straight lines without MI), their confidences and the map reader's pick."""
        end = located.get("end")
        wants: list[str] = []
        if end is not None and origin is not None:
            wants = ["detour", "path", "progress"]
        elif q.direction and origin is not None:
            wants = ["direction", "distance"]
        elif "landmark" in located:
            wants = ["landmark"]
        elif q.nearest and origin is not None:
            wants = ["distance"]
        if not wants or origin is None:
            return {}, {}, None
        confidence = {
            w: q.confidence.get("nearest", 1.0) if w == "distance" and not q.direction else 1.0 for w in wants
        }
        features, map_choice = self._features(q, pool, semantic, origin, end)
        values: dict[str, list[float]] = {}
        for w in wants:
            if w == "detour":
                values[w] = [f.get("detour", math.inf) for f in features]
            elif w == "path":
                values[w] = [f.get("distance_to_path", math.inf) for f in features]
            elif w == "progress" or w in ("distance", "landmark"):
                values[w] = [walk(f) for f in features]
            elif w == "direction":
                values[w] = [angle_outside(f.get("bearing_from_start"), q.direction or "") for f in features]
        return values, confidence, map_choice

    def _features(
        self,
        q: ParsedQuestion,
        pool: list[Candidate],
        semantic: list[float],
        origin: tuple[float, float],
        end: Candidate | None,
    ) -> tuple[list[dict[str, float]], str | None]:
        """Route features per candidate: from MI for the plausible part of the pool (verified first,
        best semantic), straight lines for the rest and in the no-MI ablation."""
        features = [straight(c.position, origin, end.position if end else None) for c in pool]
        if "mi" not in self.tools:
            return features, None
        order = sorted(range(len(pool)), key=lambda i: (bool(pool[i].verified), semantic[i]), reverse=True)
        shown = order[:MAX_MAP_CANDIDATES]
        args: dict[str, Any] = {
            "question": q.text,
            "starts": [{"x": origin[0], "y": origin[1], "name": q.start or q.landmark or "start"}],
            "candidates": [_point(pool[i]) for i in shown],
        }
        if end is not None:
            args["ends"] = [{"x": end.x, "y": end.y, "name": q.end or "end", "id": end.id}]
        if q.direction:
            args["direction"] = q.direction
        result: MiResult = self._call("mi", memory_integration, **args)
        for i, c in zip(shown, result.candidates, strict=True):
            features[i] = {k: v for k, v in c.features.items() if isinstance(v, int | float)}
        return features, (result.choice.id if result.choice.by == "vlm" else None)

    def _along_route(
        self, start: tuple[float, float], end: tuple[float, float], query: str, pool: list[Candidate]
    ) -> list[Candidate]:
        """The pool plus what SRR finds in a circle around the route's middle (radius: half its
        straight length, at least :data:`SRR_RADIUS`)."""
        mid = ((start[0] + end[0]) / 2, (start[1] + end[1]) / 2)
        radius = max(SRR_RADIUS, math.dist(start, end) / 2 + SRR_RADIUS / 2)
        found = {c.id: c for c in pool}
        for c in self.srr(mid[0], mid[1], radius, query):
            if c.id not in found or (c.verified and not found[c.id].verified):
                found[c.id] = c
        return list(found.values())

    def _nearer(
        self, origin: tuple[float, float], probe: str, pool: list[Candidate], direction: str | None = None
    ) -> list[Candidate]:
        """The pool plus what SRR finds around ``origin`` within the distance of the nearest verified
        candidate so far (in the ``direction``'s cone, when asked: "south of the ATM" is not answered
        by a table east of it; clamped to :data:`NEARER_RADIUS`): is there one nearer than the best known?"""
        known = [
            math.dist(c.position, origin)
            for c in pool
            if c.verified
            and (direction is None or angle_outside(bearing_deg(c.x - origin[0], c.y - origin[1]), direction) == 0.0)
        ]
        lo, hi = NEARER_RADIUS
        radius = min(hi, max(lo, min(known))) if known else hi
        found = {c.id: c for c in pool}
        areas = [(origin, radius)]
        u = unit_vector(direction) if direction else None
        if u is not None:  # and the half of that circle the direction points to: SRR keeps k per call
            areas.append(((origin[0] + u[0] * radius / 2, origin[1] + u[1] * radius / 2), radius / 2))
        for (x, y), r in areas:
            for c in self.srr(x, y, r, probe):
                if c.id not in found or (c.verified and not found[c.id].verified):
                    found[c.id] = c
        return list(found.values())

    def _two_places(self, name: str, located: dict[str, Place]) -> None:
        hits = self.ssr(name, k=10)
        ranked = [s.candidate for s in score(hits, self.relevance(hits, [name]))]
        if not ranked:
            return
        first = ranked[0]
        second = next((c for c in ranked[1:] if math.dist(c.position, first.position) > 12.0), None)
        located["start"] = Place(name, first.x, first.y, (first.id,))
        if second is not None:
            located["end"] = Place(name, second.x, second.y, (second.id,))


def _point(c: Candidate) -> dict[str, Any]:
    return {"x": c.x, "y": c.y, "id": c.id, "name": c.text[:80]}


def _explain(best: Scored, target: str) -> str:
    c = best.candidate
    how = f"verified by {c.check.source}" if c.verified and c.check else "not verified"
    terms = ", ".join(f"{k} {v:.2f}" for k, v in best.penalties.items())
    return f"{target}: memory {c.id} ({how}, semantic {best.semantic:.2f}{', ' + terms if terms else ''})"


def _dumps(value: Any) -> str:
    from ..trace import dumps

    return dumps(value)
