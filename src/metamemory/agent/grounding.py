"""The question grounded in what the memory saw, for the offline planner: misspelt words corrected
towards the captions' words, the target chosen among the things the sentence names by what the
captions speak about, and whether the memory supports a thing at all (:mod:`.scoring`).

:class:`Grounding` is a part of :class:`metamemory.agent.planner.RulePlanner` (it uses the
planner's retrieval and matching: ``ctx``, ``trace``, ``ssr``, ``lookup``, ``fit``).
"""

from __future__ import annotations

import re
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from ..language.chunk import noun_phrases
from ..language.needs import PURPOSES, purpose_texts
from ..language.parse import ParsedQuestion
from ..language.parse.structure import head_of, names_place
from ..language.parse.target import TargetKind
from ..language.spelling import correct
from ..language.words import colour, readings
from ..tools.caption_match import near_words, nearest_name, similarities
from ..tools.context import caption_stats
from .scoring import SUPPORT_MATCH, supported

if TYPE_CHECKING:
    from ..tools.context import ToolContext
    from ..tools.results import Candidate
    from ..trace import Trace


#: a need the needs table's cue words miss is the table's need nearest in meaning from this cosine on
#: (all-MiniLM-L6-v2, "somewhere to <need>" against "somewhere to <cue>: <things>": "plug in my
#: laptop" / charge 0.52, "use the loo" / restroom 0.47; "get a bite" / exercise 0.47 is a miss)
NEED_SIM = 0.45
#: an unsupported target falls back to at most this many other things the question names
MAX_FALLBACKS = 4


class Grounding:
    """Grounding steps of the rule planner (see the module docs); the planner provides ``ssr``,
    ``lookup`` and ``fit``."""

    ctx: ToolContext
    trace: Trace

    def _correct(self, q: ParsedQuestion) -> ParsedQuestion:
        """The parse with misspelt words of its names corrected against the memory's vocabulary."""
        vocabulary = caption_stats(self.ctx.memory).vocabulary
        changes: dict[str, str] = {}

        def fix(text: str | None) -> str | None:
            if not text:
                return text
            fixed, changed = correct(text, vocabulary)
            changes.update(changed)
            return fixed

        fixed = replace(
            q,
            target=fix(q.target),
            query=fix(q.query) or "",
            start=fix(q.start),
            end=fix(q.end),
            landmark=fix(q.landmark),
            things=[fix(t) or t for t in q.things],
            phrases=[fix(t) or t for t in q.phrases],
            mentions=[fix(t) or t for t in q.mentions],
        )
        if changes:
            self.trace.note("note", f"spelling: {changes}")
        return fixed

    def ground(self, q: ParsedQuestion) -> ParsedQuestion:
        """The target grounded in what the memory saw: when no caption uses the target's head noun,
        nor a word of nearly its meaning (by the embedder, among the captions it retrieves), but
        another thing the question sentence names is one the captions speak about, that thing is
        the target ("could you spot the sofa": "spot" is no thing the memory holds, "sofa" is)."""
        if q.target_kind != TargetKind.FIND or not q.target:
            return q
        vocabulary = caption_stats(self.ctx.memory).vocabulary
        if _grounded(q.target, vocabulary):
            return q
        # another thing the question sentence names (the other sentences' things wait for a
        # refusal: "sitting on a sofa ... where's the water fountain" asks for no sofa), else the
        # target as the captions name it
        other = next(
            (p for p in q.phrases if p != q.target and not names_place(p) and _grounded(p, vocabulary)), None
        )
        if other is None:
            return self._captions_name(q, vocabulary)
        # a word the captions never use may still mean one they do ("couch" where they say "sofa")
        seen = [c.caption for c in self.lookup(q.target, k=5)]
        if near_words(head_of(q.target), seen, self.ctx.memory.embedder):
            return q
        self.trace.note("note", f"grounded: {q.target!r} is no word of the memory's captions; {other!r} is")
        return replace(q, target=other, query=other)

    def meet_need(self, q: ParsedQuestion) -> ParsedQuestion:
        """A need no cue word of the needs table names ("somewhere to plug in my laptop") met by
        the things of the table's need nearest in meaning (by the embedder), when near enough."""
        if q.target_kind != TargetKind.NEED or not q.need or q.alternatives:
            return q
        sims = similarities(f"somewhere to {q.need}", purpose_texts(), self.ctx.memory.embedder)
        best = max(range(len(sims)), key=sims.__getitem__)
        if sims[best] < NEED_SIM:
            return q
        cue, things = PURPOSES[best]
        self.trace.note("note", f"need: {q.need!r} reads as {cue!r} (cosine {sims[best]:.2f}): {', '.join(things)}")
        return replace(q, alternatives=list(things))

    def _captions_name(self, q: ParsedQuestion, vocabulary: Any) -> ParsedQuestion:
        """The target named as the captions name it (:meth:`_as_captions_say`); unchanged when it
        is their word already or nothing of theirs means it."""
        target = q.target or ""
        renamed = self._as_captions_say(target, vocabulary)
        if renamed == target:
            return q
        return replace(q, target=renamed, query=renamed)

    def _as_captions_say(self, text: str, vocabulary: Any) -> str:
        """``text`` with its thing named as the captions name it, when its head noun is no word of
        theirs: the last part of a closed compound that is ("houseplant" -> "plant", "dustbin" ->
        "bin"), else the thing of nearly the same meaning that the captions of the memories most
        like it name ("bookcase" where they say "bookshelf", by the embedder); its colour is kept."""
        words = text.split(" ")
        tint = [w for w in words if colour(w.lower())]
        name = " ".join(w for w in words if not colour(w.lower()))
        if not name or " with " in name or _grounded(name, vocabulary):
            return text
        head = name.split(" ")[-1].lower()
        part = next(
            (head[k:] for k in range(2, len(head) - 2) if head[k:] in vocabulary and readings(head[:k])), None
        )
        if part is not None:
            self.trace.note("note", f"grounded: {head!r} is a kind of {part!r}, a word of the captions")
            return " ".join([*tint, part])
        names = []
        for c in self.lookup(name, k=8):
            for phrase in noun_phrases(c.caption):
                if any(w[:1].isupper() for w in phrase.text.split(" ")):
                    continue  # a name ("Student Center") is a place, no other word for a thing
                kept = " ".join(w for w in phrase.text.split(" ") if not colour(w.lower())).lower()
                if kept and _grounded(kept, vocabulary):
                    names.append(kept)
        found = nearest_name(name.lower(), names, self.ctx.memory.embedder)
        if found is None:
            return text
        self.trace.note("note", f"grounded: the captions call {name!r} {found[0]!r} (cosine {found[1]:.2f})")
        return " ".join([*tint, found[0]])

    def name_things(self, q: ParsedQuestion) -> ParsedQuestion:
        """The listed things of a local question named as the captions name them; when at least
        two of them are things the captions speak of, the others are words the list took in that
        name nothing the memory saw ("a bench, a ball and a barrier side by side from your video":
        "side", "video"; "a microwave, a vending machine on my left": "left") and are left out, and
        a thing's trailing words no caption uses are cut ("grey road barrier side")."""
        if not q.things:
            return q
        vocabulary = caption_stats(self.ctx.memory).vocabulary
        things = [self._as_captions_say(t, vocabulary) for t in q.things]
        parts = {t: _grounded_part(t, vocabulary) for t in things}
        # a thing said with an article ("a piano") is one the asker says is there: kept, for the
        # memory's support to refuse; words the list took in have none ("in the clip you took")
        grounded = list(dict.fromkeys(p or t for t, p in parts.items() if p or _with_article(q.text, t)))
        if sum(p is not None for p in parts.values()) >= 2 and grounded != things:
            self.trace.note("note", f"grounded: the listed things the captions speak of are {grounded} (of {things})")
            things = grounded
        return q if things == q.things else replace(q, things=things)

    def thing_supported(self, thing: str, hits: list[Candidate]) -> bool:
        """Does anything among ``hits`` support ``thing`` (:func:`.scoring.supported`)?"""
        stored = self.fit(hits, [thing], stored=True)[0]
        return supported(hits, stored, self.fit(hits, [thing])[0])

    def _supported_phrase(self, q: ParsedQuestion) -> str | None:
        """The first other thing the question names that the memory supports, if any: those of the
        question sentence first, then those of its other sentences (at most :data:`MAX_FALLBACKS`
        checked: "My buddy texted 'meet at the red sofa'. Any idea where she means?")."""
        own = head_of(q.target or "")
        vocabulary = caption_stats(self.ctx.memory).vocabulary
        # another thing, not the same one with fewer words ("sofa" for "purple sofa")
        others = [p for p in dict.fromkeys([*q.phrases, *q.mentions]) if head_of(p) != own and not names_place(p)]
        for phrase in others[:MAX_FALLBACKS]:
            named = self._as_captions_say(phrase, vocabulary)  # "black fridge": "black refrigerator"
            if self.thing_supported(named, self.ssr(named)):
                return named
        return None

    @staticmethod
    def _judged(q: ParsedQuestion, stored: list[float]) -> bool:
        """Can support decide this question: a thing asked for by name, or a need some known things
        meet when no stored caption names one of them ("somewhere to print" and no printer
        anywhere is not seen; a restroom the captions name is no thing an image check finds)? An
        event is no thing to see; a need no known thing meets is answered with the best the
        captions say."""
        if q.target_kind == TargetKind.NEED:
            return bool(q.alternatives) and max(stored, default=0.0) < SUPPORT_MATCH
        return q.target_kind == TargetKind.FIND


def _with_article(question: str, item: str) -> bool:
    """Is ``item`` said with an article or a number of its own ("a piano", "two pianos"), not as
    the tail of another phrase ("a barrier side by side") or a possession ("your video")?"""
    pattern = rf"\b(?:a|an|some|any|another|one|two|three|four|\d+)\s+{re.escape(item)}\b"
    return re.search(pattern, question, re.IGNORECASE) is not None


def _grounded_part(text: str, vocabulary: Any) -> str | None:
    """The longest start of ``text`` whose head noun some caption uses ("grey road barrier side"
    -> "grey road barrier"); None when no start of it is a thing the captions name."""
    words = text.split(" ")
    for k in range(len(words), 0, -1):
        part = " ".join(words[:k])
        if not colour(words[k - 1].lower()) and _grounded(part, vocabulary):
            return part
    return None


def _grounded(text: str, vocabulary: Any) -> bool:
    """Does some caption use the head noun of ``text`` (as itself, its singular or plural)?"""
    head = head_of(text)
    return any(form in vocabulary for form in (head, head + "s", head + "es"))
