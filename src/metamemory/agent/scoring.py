"""Soft scoring: every candidate gets a transparent score, and the best one answers.

A candidate's score has three kinds of terms:

- **check** — was the target confirmed there (by the VLM from the image, or from the caption)?
  Checked candidates rank above unchecked-or-rejected ones: an unverified candidate never beats a
  verified one on distance or any other term alone (the *tier*). A confirmation is *corroborated*
  when the caption also names the thing (semantic match at least :data:`CORROBORATING_MATCH`) or
  a confirmed memory of the same visit within :data:`CORROBORATING_RADIUS` names it in its
  caption (a day-old sighting does not vouch for today's: the thing may have gone); a lone image
  check that no caption supports ranks below corroborated ones (a VLM says yes to what is not there
  now and then: the simulated one 5 % of the time, and two such slips can stand side by side).
- **semantic** — how well the memory's text matches what was asked (the caption matcher's score,
  0..1: for the target itself, or 0.9 times the best of the things that meet a stated need — the
  asker's own words count a little more than our reading of them).
- **spatial** — only the terms the question asked for, each a penalty in 0..1 across the pool
  (the best candidate 0, the worst 1) times a weight scaled by the parse's confidence in it:
  ``distance`` from the start for "nearest", ``detour`` (and a little ``path`` distance and
  ``progress`` along the route, so the first thing passed wins a tie) for "on the way from A to B",
  ``landmark`` distance for "near L", ``direction`` for "west of L". The pool's spread sets the
  scale, but never below :data:`MIN_SPREAD` (a couple of metres is no full penalty). A stated position alone asks
  for none of them.

Candidates of the best tier whose totals are within :data:`TIE` of the best one are a tie
("the floor is tiled" scores alike for "second floor" in every corridor): the caption piece that
fits the asker's words more closely wins (``fit``, its cosine to the question's target and context,
to the hundredth), then the latest sighting (what was seen last is what is there now; not in the
``no-update`` ablation), then the
caption the store found more similar to the query, then the one nearer the asker (``context``). When nothing in the pool could be verified, semantic match leads: the spatial
  weights shrink to a quarter.

An answer needs **support** (:func:`supports`): a stored caption in the pool that matches what was
asked at least :func:`support_threshold` (one whose image a VLM looked at and found no such thing only
when it matches at least :data:`REJECTED_MATCH`), or the VLM's description of an image it found the
thing in, when a second look beside it found it too. A lone image yes that no caption backs is no
support: a VLM slips now and then, and with a dozen candidates checked per question one slip is
likely. Without support the planner answers "not seen" (:data:`metamemory.types.NOT_SEEN`).

``score(...)`` returns :class:`Scored` records (candidate, terms, total) that the planner puts in
the trace as they are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..tools.results import Candidate

#: a confirmation is corroborated by a caption matching at least this well, or by another
#: confirmed memory within this radius (m)
CORROBORATING_MATCH = 0.5
CORROBORATING_RADIUS = 6.0
#: weight of the semantic term; spatial terms' default weights
SEMANTIC_WEIGHT = 1.0
#: when a VLM looked at the image, its yes is strong evidence: the caption's wording matters less
IMAGE_SEMANTIC_WEIGHT = 0.5
SPATIAL_WEIGHTS = {
    "distance": 1.0,
    "detour": 1.5,
    "path": 0.3,
    "progress": 0.3,  # on a route: how far along it (the first thing passed is the one "on the way")
    "landmark": 1.0,
    "direction": 1.5,
}
#: totals this close to the best are a tie: broken by recency, retrieval similarity, nearness
TIE = 0.02
#: a term's penalty is its excess over the best rival divided by the rivals' spread, but never by
#: less than this (metres; degrees for direction): 12 m against 10 m is no full penalty
MIN_SPREAD = {"distance": 25.0, "landmark": 25.0, "progress": 25.0, "detour": 15.0, "path": 10.0, "direction": 60.0}
#: bonus for the candidate a VLM picked when it read the cognitive map
MAP_CHOICE_BONUS = 0.5
#: spatial weights are multiplied by this when no candidate in the pool is verified
UNVERIFIED_SPATIAL_FACTOR = 0.25
#: a caption match this good supports an answer where a VLM looked at the pool's images (calibrated on
#: the robustness suite's dev half, simulated perception: ``benchmarks/refusal.py``)
SUPPORT_MATCH = 0.55
#: where captions are the only evidence (no VLM, caption-only memories) real captions describe things
#: in other words than the question: a lower bar (calibrated on the NaVQA dev sequences 0, 3, 4)
CAPTION_SUPPORT_MATCH = 0.2
#: a caption whose thing an image check did not find supports an answer only when it matches this well
REJECTED_MATCH = 0.8


@dataclass(frozen=True)
class Scored:
    """A candidate with its score terms. ``spatial`` holds raw values (metres, degrees) and
    ``penalties`` their 0..1 pool-normalised form; ``total`` ranks candidates within a tier."""

    candidate: Candidate
    semantic: float
    tier: int  # 2 verified and corroborated, 1 verified alone, 0 not (rejected, or nothing could check it)
    fit: float = 0.0  # cosine of the best caption piece to the asker's words (first tie-break)
    similarity: float = 0.0  # the store's similarity to the query (third tie-break, after recency)
    context: float = math.inf  # distance to the asker, when known (last tie-break)
    spatial: dict[str, float] = field(default_factory=dict)
    penalties: dict[str, float] = field(default_factory=dict)
    weights: dict[str, float] = field(default_factory=dict)
    bonus: float = 0.0
    total: float = 0.0

    @property
    def key(self) -> tuple[int, float]:
        return (self.tier, self.total)

    def tie_key(self, recency: bool = True) -> tuple[float, ...]:
        """What breaks a near-tie, most telling first (see the module docs); the sighting's time
        only with ``recency``."""
        when = (self.candidate.time,) if recency else ()
        return (round(self.fit, 2), *when, self.similarity, -self.context)

    def to_json(self) -> dict[str, Any]:
        c = self.candidate
        return {
            "id": c.id,
            "x": round(c.x, 3),
            "y": round(c.y, 3),
            "verified": c.verified,
            "verified_by": None if c.check is None else c.check.source,
            "tier": self.tier,
            "semantic": round(self.semantic, 4),
            "fit": round(self.fit, 4),
            "similarity": round(self.similarity, 4),
            "context": _round(self.context),
            "spatial": {k: _round(v) for k, v in self.spatial.items()},
            "penalties": {k: round(v, 4) for k, v in self.penalties.items()},
            "weights": {k: round(v, 3) for k, v in self.weights.items()},
            "bonus": round(self.bonus, 3),
            "total": round(self.total, 4),
        }


def tier(c: Candidate, semantic: float, named: Sequence[Candidate]) -> int:
    """2 verified and corroborated, 1 verified alone, 0 not verified (see the module docs).

    ``named`` are the verified candidates whose captions also name the thing; one corroborates a
    neighbour of its own visit only (the thing may have gone by the next one)."""
    if not c.verified:
        return 0
    if semantic >= CORROBORATING_MATCH:
        return 2
    near = any(n.recording == c.recording and math.dist(n.position, c.position) <= CORROBORATING_RADIUS for n in named)
    return 2 if near else 1


def _image(c: Candidate, present: bool) -> bool:
    return c.check is not None and c.check.source == "image" and c.check.present is present


def supports(candidates: Sequence[Candidate], stored: Sequence[float], refined: Sequence[float]) -> list[float]:
    """How much each candidate supports an answer (see the module docs): its stored caption's match
    to what was asked (``stored``); a caption whose thing an image check did not find only when it
    names the thing clearly (:data:`REJECTED_MATCH`: "fire hydrant" for a fire truck was looked at
    and is not one); the VLM's own description of the image (``refined``) only when a second look
    of the same visit, within :data:`CORROBORATING_RADIUS`, also found the thing: one image yes is
    a slip as often as not, two side by side rarely."""
    out = []
    for i, c in enumerate(candidates):
        if _image(c, False):
            out.append(stored[i] if stored[i] >= REJECTED_MATCH else 0.0)
            continue
        value = stored[i]
        if _image(c, True) and any(
            j != i and _image(o, True) and o.recording == c.recording and math.dist(o.position, c.position) <= CORROBORATING_RADIUS
            for j, o in enumerate(candidates)
        ):
            value = max(value, refined[i])
        out.append(value)
    return out


def support_threshold(candidates: Sequence[Candidate]) -> float:
    """:data:`SUPPORT_MATCH` when a VLM looked at an image in the pool, else :data:`CAPTION_SUPPORT_MATCH`."""
    looked = any(c.check is not None and c.check.source == "image" for c in candidates)
    return SUPPORT_MATCH if looked else CAPTION_SUPPORT_MATCH


def supported(candidates: Sequence[Candidate], stored: Sequence[float], refined: Sequence[float]) -> bool:
    """Does the pool support an answer: some candidate's support at least :func:`support_threshold`?"""
    return max(supports(candidates, stored, refined), default=0.0) >= support_threshold(candidates)


def support_terms(candidates: Sequence[Candidate], stored: Sequence[float], refined: Sequence[float]) -> dict[str, float]:
    """What :func:`supported` decides on, for the trace and for calibrating :data:`SUPPORT_MATCH`: the
    best stored-caption match, and the best support."""
    return {
        "caption_match": round(max(stored, default=0.0), 4),
        "support": round(max(supports(candidates, stored, refined), default=0.0), 4),
        "threshold": support_threshold(candidates),
    }


def _round(v: float) -> float | None:
    return round(v, 3) if math.isfinite(v) else None


def _normalise(values: Sequence[float], rivals: Sequence[int], min_spread: float = 0.0) -> list[float]:
    """Values mapped to 0..1 over the ``rivals``: the excess over their best (smallest) value divided
    by their spread (at least ``min_spread``), clipped to 0..1; unknown (inf) values get 1."""
    finite = [values[i] for i in rivals if math.isfinite(values[i])]
    if not finite:
        return [0.0 if math.isfinite(v) else 1.0 for v in values]
    lo, hi = min(finite), max(finite)
    span = max(hi - lo, min_spread)
    return [
        1.0 if not math.isfinite(v) else (0.0 if span <= 1e-9 else min(1.0, max(0.0, (v - lo) / span)))
        for v in values
    ]


def score(
    candidates: Sequence[Candidate],
    semantic: Sequence[float],
    spatial: dict[str, Sequence[float]] | None = None,
    confidence: dict[str, float] | None = None,
    map_choice: str | None = None,
    context: Sequence[float] | None = None,
    fit: Sequence[float] | None = None,
    *,
    recency: bool = True,
) -> list[Scored]:
    """Score each candidate; ``spatial`` maps a term name to one raw value per candidate (smaller
    is better; ``inf`` unknown), ``confidence`` scales each term's weight, ``map_choice`` is the id
    a VLM picked on the cognitive map; ``context`` (distance to the asker) and ``fit`` (cosine of
    the best caption piece to the question) break ties, and without ``recency`` the sighting's time
    does not. Best first."""
    spatial = spatial or {}
    confidence = confidence or {}
    any_verified = any(c.verified for c in candidates)
    factor = 1.0 if any_verified else UNVERIFIED_SPATIAL_FACTOR
    weights = {name: SPATIAL_WEIGHTS.get(name, 1.0) * confidence.get(name, 1.0) * factor for name in spatial}
    # spatial terms are relative to the competitors: the verified candidates when there are any
    rivals = [i for i, c in enumerate(candidates) if c.verified] if any_verified else list(range(len(candidates)))
    penalties = {name: _normalise(values, rivals, MIN_SPREAD.get(name, 0.0)) for name, values in spatial.items()}
    named = [c for c, sem in zip(candidates, semantic, strict=True) if c.verified and sem >= CORROBORATING_MATCH]
    # one semantic weight for the pool: lower when a VLM looked at the images
    by_image = any(c.check is not None and c.check.source == "image" for c in candidates)
    sem_weight = IMAGE_SEMANTIC_WEIGHT if by_image else SEMANTIC_WEIGHT
    out = []
    for i, (c, sem) in enumerate(zip(candidates, semantic, strict=True)):
        terms = {name: penalties[name][i] for name in spatial}
        bonus = MAP_CHOICE_BONUS if map_choice is not None and c.id == map_choice else 0.0
        total = sem_weight * sem - sum(weights[n] * terms[n] for n in terms) + bonus
        out.append(
            Scored(
                candidate=c,
                semantic=float(sem),
                tier=tier(c, float(sem), named),
                similarity=float(c.similarity if c.similarity is not None else (c.retrieval or 0.0)),
                context=float(context[i]) if context is not None else math.inf,
                fit=float(fit[i]) if fit is not None else 0.0,
                spatial={name: float(spatial[name][i]) for name in spatial},
                penalties=terms,
                weights={"semantic": sem_weight, **weights},
                bonus=bonus,
                total=total,
            )
        )
    ranked = sorted(out, key=lambda s: s.key, reverse=True)
    if not ranked:
        return ranked
    top = ranked[0]
    tied = [s for s in ranked if s.tier == top.tier and s.total >= top.total - TIE]
    rest = [s for s in ranked if not (s.tier == top.tier and s.total >= top.total - TIE)]
    return sorted(tied, key=lambda s: s.tie_key(recency), reverse=True) + rest


def not_seen_text(target: str, nearest: Candidate | None, match: float = 0.0) -> str:
    """What a refusal says: the thing was not seen, and the nearest miss (what the memory holds that
    came closest, and where)."""
    if nearest is None:
        return f"I saw no {target}: no memory matches it"
    caption = " ".join(nearest.caption.split())
    caption = caption if len(caption) <= 80 else caption[:77] + "..."
    return (
        f"I saw no {target}; the closest thing I saw was {caption!r} at ({nearest.x:.1f}, {nearest.y:.1f}) "
        f"(memory {nearest.id}, caption match {match:.2f})"
    )
