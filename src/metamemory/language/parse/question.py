"""``parse_question``: a location question as features for the offline planner.

It never calls a model. Fixed stages, each cutting the clause it recognises out of the question:

1. normalise (quotes, full-width punctuation, contractions, whitespace; all capitals lower-cased);
2. take the stated position (``I am at [x, y, z]``) out as ``at`` (z dropped);
3. local questions: ``... Where am I?`` (things seen) and ``Which room has A, B and C?``;
4. pick the question sentence (the others are context: ``I'm going from A to B.``);
5. cut route, direction, near-landmark and nearest clauses out of it;
6. what is left names the target: an object's noun phrase, a need, or an event.

The result holds *features*, each with how sure the parse is of it (``confidence``): a stated
position is context (where the asker is, where a route starts), and only a question that says
"nearest", "closest", "nearby" or "on the way" asks for the nearest thing (``nearest``). ``intent``
summarises the features for reports and the baselines; the planner scores with the features.
"""

from __future__ import annotations

import re
from typing import Any

from ..chunk import noun_phrase
from ..needs import things_for
from ..words import (
    COLOURS,
    DISTANCE_WORDS,
    NEAR_ADJECTIVES,
    PLACE_NOUNS,
    colour,
    normalise,
    superlative_of,
    tokens,
)
from .clauses import Spatial, on_the_way, place_in, place_of, route, spatial
from .common import NUM, join, sentences, singular, strip_punct
from .kind import (
    POSITION,
    asks_for_place,
    with_relation,
)
from .local import TOGETHER, listed_before, listed_things, where_am_i, which_place
from .mentions import coordinated, mentions
from .places import NEAR_PRONOUN, indefinite, read_places, with_places
from .position import extract_position
from .structure import PLACE_WORDS, head_of, loose_colour, names_place, structural_targets
from .target import (
    FIND,
    NEED,
    Target,
    TargetKind,
    antecedents,
    demonstrated,
    fallback,
    has_lead,
    object_list,
    pick_question,
    resolve,
    target,
    vague,
)
from .value import Category, Intent, ParsedQuestion, Question, QuestionError, Span
from .when import time_and_body

__all__ = ["Category", "Intent", "ParsedQuestion", "Question", "QuestionError", "parse_question"]

#: words asking where a thing used to be, in a memory of several visits
_BEFORE = re.compile(r"\b(?:before|previously|used\s+to\s+be|originally|at\s+first|formerly)\b", re.IGNORECASE)


_NAMED_PLACE = re.compile(
    r"\b(?:in|at|inside|out\s+of|from)\s+(?:the\s+)?(?P<name>(?-i:[A-Z])[\w-]*(?:\s+(?:(?-i:[A-Z])[\w-]*|\d+))*)", re.IGNORECASE
)


#: "does X have Y", "is there a Y that X has": X holds Y
_HOLDS = re.compile(
    r"^(?:does|do|did|will|would)\s+(?P<place>(?:(?:the|this|that|your|our|a|an|any)\s+)?[\w' -]+?)\s+"
    r"(?:have|has|had|contain|hold|include|keep)\s+(?P<thing>.+)$",
    re.IGNORECASE,
)


def _context_place(context: list[str]) -> str | None:
    """The named place a context sentence says the asker is at, in or came out of (a capitalised
    name: "in Room 243", "out of the Gym"), for a nearest question that states no origin."""
    for c in reversed(context):
        m = _NAMED_PLACE.search(c)
        if m is not None:
            return m.group("name")
    return None


def _serving(text: str) -> list[str]:
    """Things that serve what a thing's head noun names, when it names a need rather than a thing
    a memory shows ("a plaster" -> first aid kit, "some cash" -> ATM); [] for a thing itself."""
    head = text.split(" ")[-1].lower()
    served = things_for(head)
    if any(head in t.lower().split() for t in served):
        return []
    tint = [w for w in text.split(" ") if colour(w.lower())]  # "a silver fridge": a silver refrigerator
    return [" ".join([*tint, t]) for t in served]


def _needed(found: Target, need: str | None, context: list[str]) -> list[str]:
    """The things that meet the question's need, the one it names first ("grab a snack from a
    vending machine"); for a thing asked for by name, the things its head noun stands for."""
    if not need:
        return _serving(found.text)
    served = things_for(need) or things_for(" ".join([need, *context]))
    named = [] if found.text.endswith(f" to {need}") else [found.text]
    return list(dict.fromkeys([*named, *served]))


def _place_need(found: Target) -> str | None:
    """The need a bare place word's modifiers name ("charging spot" -> "charging", "a place for
    coffee"), when some known thing meets it; None otherwise."""
    words = found.text.split(" ")
    if found.kind != FIND or len(words) < 2 or words[-1].lower() not in PLACE_WORDS:
        return None
    modifier = " ".join(w for w in words[:-1] if w.lower() not in ("for", "to"))
    return modifier if things_for(modifier) else None


def _number_span(norm: str, at: tuple[float, float] | None) -> Span | None:
    """Where the stated position's numbers stand: from its x to its y, as written."""
    if at is None:
        return None
    numbers = [(m.start(), m.end(), float(m.group())) for m in re.finditer(NUM, norm)]
    for (s0, _, x), (_, e1, y) in zip(numbers, numbers[1:], strict=False):
        if x == at[0] and y == at[1]:
            return (s0, e1)
    return None


def _spans(norm: str, features: dict[str, Any], at_span: Span | None) -> dict[str, Span]:
    """Where each text feature's words stand in the normalised question (case-insensitive)."""
    low = norm.lower()
    out: dict[str, Span] = {}
    if at_span is not None:
        out["at"] = at_span
    for name, value in features.items():
        if isinstance(value, str) and value:
            i = low.find(value.lower())
            if i >= 0:
                out[name] = (i, i + len(value))
    return out


def _specific(phrase: str) -> bool:
    return bool(COLOURS & set(tokens(phrase))) or " with " in phrase or any(ch.isdigit() for ch in phrase)


def _intent(on_route: bool, sp: Spatial) -> Intent:
    if on_route:
        return Intent.ON_ROUTE
    if sp.direction:
        return Intent.DIRECTION
    if sp.landmark:
        return Intent.NEAR_LANDMARK
    return Intent.NEAREST if sp.nearest else Intent.FIND


#: "where did/does the X stand (sit, lie, stay ...)": a verb of position after the thing
_STANDS = re.compile(
    r"\bwhere\s+(?:did|does|do)\s+((?:the|a|an|my|your|our|this|that)\s+[^?.!,;]+?)\s+"
    r"(?:stand|sit|lie|stay|rest|end\s+up|get\s+put|go)\b",
    re.IGNORECASE,
)


def parse_question(text: str) -> Question:
    """Parse a location question into its features (see the module docs)."""
    if not isinstance(text, str):
        raise QuestionError(
            f"question must be text, got {type(text).__name__}; pass the question as a string"
        )
    norm = normalise(text)
    if not strip_punct(norm):
        raise QuestionError("question is empty; ask e.g. 'Where is the nearest vending machine?'")
    asked_kind, body, time = time_and_body(text)
    letters = [c for c in body if c.isalpha()]
    work = body.lower() if len(letters) > 3 and all(c.isupper() for c in letters) else body
    at, work, stated = extract_position(work)
    confidence: dict[str, float] = {}
    if at is not None:
        confidence["at"] = 1.0 if stated else 0.7

    def result(category: str, intent: str, target_text: str | None, **kw: Any) -> Question:
        asked = with_relation(
            asked_kind,
            text,
            on_route=intent == Intent.ON_ROUTE,
            related=intent in (Intent.DIRECTION, Intent.NEAR_LANDMARK, Intent.NEAREST, Intent.ON_ROUTE),
        )
        if asked != POSITION and time.event is not None:  # "when did I leave the Library": the Library
            target_text, kw["query"] = time.event.thing, time.event.thing
        kw.setdefault("query", target_text or "")
        named = {"target": target_text, **{k: kw.get(k) for k in ("start", "end", "landmark", "direction", "need")}}
        return Question(
            text=text,
            category=Category(category),
            intent=Intent(intent),
            target=target_text,
            at=at,
            confidence=confidence,
            kind=asked,
            normalised=norm,
            before=bool(_BEFORE.search(norm)),
            spans=_spans(norm, named, _number_span(norm, at)),
            time=time,
            **kw,
        )

    seen = where_am_i(work)
    if seen is not None:
        confidence["things"] = 1.0 if seen else 0.0
        return result(
            "local", "where_am_i", "place with " + join(seen) if seen else "current place", things=seen
        )
    parts = sentences(work) or [work]
    asked_at = pick_question(parts)
    # "Looking for the room that's got A, B and C. Which one is that?": the question names nothing
    vague_question = vague(target(parts[asked_at]))
    for i, s in reversed(list(enumerate(parts))):
        place = which_place(s, asking=i == asked_at or vague_question)
        if place:
            confidence["things"] = 1.0
            return result("local", "which_place", f"{place[0]} with {join(place[1])}", things=place[1])

    listed = listed_before(parts, asked_at) or []
    if len(listed) >= 2:  # "A bench, a lamp and a bin all in one spot. Where's that?"
        confidence["things"] = 0.8
        return result("local", "which_place", "place with " + join(listed), things=listed)
    if asks_for_place(parts[asked_at]):  # "Looking at a red ball and a bench, what part of campus is this?"
        named = [t for p in parts for t in coordinated(p)]
        named = [t for t in dict.fromkeys(named) if head_of(t) not in PLACE_NOUNS and not vague(Target(t))]
        if len(named) >= 2:
            confidence["things"] = 0.7
            return result("local", "which_place", "place with " + join(named), things=named)
    qi = asked_at
    q, context = parts[qi], parts[:qi] + parts[qi + 1 :]
    named_places = read_places(q, context)  # the places named, by the words that govern them
    q = _STANDS.sub(r"where was \1", q)  # "where did the ball stand?": the verb is not the thing
    on_route, start, end, q = route(q, context)
    sp = Spatial()
    if not on_route:
        way, q = on_the_way(q)
        if way:
            sp.nearest = 0.6
    q = spatial(q, sp)
    found = target(q)
    if listed and found is not None and head_of(found.text) in PLACE_NOUNS:  # "that key, which office is it in"
        found = Target(listed[0])
    for i, c in enumerate(context):
        context[i] = spatial(c, sp)  # the question's own clauses came first and win
        if vague(found):  # "I need to print a poster. Where should I go?"
            found = target(context[i]) or found
    others: list[str] = []
    # "Of the water dispensers, which is ...": one of several, named in the singular
    one_of = re.search(r"\b(?:which|one)\b", parts[qi], re.I) is not None
    candidates = structural_targets(q)  # the things the sentence names, by its structure
    if found is None and not has_lead(q):  # a fragment without a lead ("closest tree"): its phrase
        own = fallback(q)
        named = {head_of(c) for c in candidates}
        if own and not vague(Target(own)) and head_of(own) in named:  # a thing, not "have you come across it"
            found = Target(singular(own) if one_of else own)
    referred = False
    if vague(found):  # "My charger is on the red sofa. Where is it?": what the context talks about
        places = [m.text.lower() for m in named_places.mentions]  # where the asker is is no thing
        named = [a for a in antecedents([*context, q]) if not any(a.lower().startswith(p) for p in places)]
        if named:
            # a specific first reading ("the grey ball") stands alone; otherwise the memory decides
            first = singular(named[0]) if one_of else named[0]
            found, others, referred = Target(first), [] if _specific(named[0]) else named[1:3], True
    held = _HOLDS.match(strip_punct(q))
    if held and found is not None and found.kind == FIND and head_of(found.text) == head_of(held.group("place")):
        # "Does this campus have a piano anywhere?": the subject holds, the object is asked for
        thing = noun_phrase(held.group("thing"))
        if thing is not None:
            found = Target(thing.text, FIND, context=found.context)
            sp.landmark = sp.landmark or place_of("in " + held.group("place"))  # a named place holds it
    if not candidates:  # the clauses took every thing named: those the whole sentence names but as places
        places = {x.lower() for x in (start, end, sp.landmark, sp.start) if x}
        candidates = [c for c in structural_targets(parts[qi]) if c.lower() not in places]
    if found is not None and found.kind == FIND and candidates and head_of(found.text) not in map(head_of, candidates):
        # the lead's reading named a word the sentence's structure does not take for a thing (a
        # verb of asking, a word of talk): the first thing the structure names is asked for
        found = Target(candidates[0], FIND, context=found.context)
    if found is not None and found.kind == FIND:
        whole = candidates + structural_targets(parts[qi])
        cut_short = next(
            (
                c
                for c in whole
                if found.text.lower().startswith(c.lower() + " ")
                and found.text[len(c) + 1 :].split(" ")[0].lower() not in ("and", "or", "&", "with", "of", "for")
            ),
            None,
        )
        if cut_short is not None:  # "which sofa lies on the way": the structure ends the phrase sooner
            found = Target(cut_short, FIND, context=found.context)
        tint = loose_colour(q, found.text)
        if tint is not None:  # "the sofa, the grey one": the colour is the sofa's
            found = Target(f"{tint} {found.text}", FIND, context=found.context)
    if found is not None:
        found = demonstrated(q, found, context)
        found = resolve(found, context)
        words = found.text.split(" ")
        near = [bool(superlative_of(w.lower()) & NEAR_ADJECTIVES) for w in words]
        # the superlative and a word of how far after it ("the shortest walk") say the relation
        kept = [w for i, w in enumerate(words) if not near[i] and not (i and near[i - 1] and w.lower() in DISTANCE_WORDS)]
        if found.kind == FIND and kept and len(kept) < len(words) and "with" not in words:  # "... with the least distance": below
            found = Target(" ".join(kept), FIND, context=found.context)  # "the quickest fridge": a relation
        confidence["target"] = 1.0 if not others else 0.7
        place = place_of(found.context)
        if place and not sp.landmark:  # "the red vending machine in the Cafeteria"
            sp.landmark = place
        if not sp.landmark and (referred or re.search(r"\bthere\s*[?.!]*$", q, re.I)):
            # "My son kicked the ball somewhere in the Gym. Can you find it?": the context's place
            sp.landmark = next((p for c in context if (p := place_in(c))), None)
        if (not sp.landmark or vague(Target(sp.landmark))) and context and NEAR_PRONOUN.search(parts[qi]):
            # "I'm at the blue bus stop. Is there a bench right next to it?": what the context names
            # the thing it refers to: the last one the context names before it
            own, told = head_of(found.text), " ".join(context).lower()
            named = [a for a in antecedents(context) if head_of(a) != own and not names_place(a)]
            sp.landmark = max(named, key=lambda a: told.rfind(a.lower()), default=None)
    else:  # nothing matched: the bare noun phrase, else the question itself (never empty)
        found = Target(fallback(q) or fallback(work) or strip_punct(norm) or norm)
        confidence["target"] = 0.4
    found, on_route, start, end = with_places(named_places, found, candidates, on_route, start, end, sp)
    if at is not None and sp.landmark and vague(Target(sp.landmark)):
        sp.landmark = None  # "I'm at (5, -8). Which ball is closest to that spot?": the stated position
    listed = listed_things(object_list(q)) if not (on_route or sp.direction or sp.landmark or sp.nearest) else []
    if len(listed) > 2 or (len(listed) == 2 and TOGETHER.search(q)):
        # "Where can I find a chair, a table and a lamp?": one place shows them all
        confidence["things"] = 0.8
        return result("local", "which_place", "place with " + join(listed), things=listed)
    if sp.nearest:
        confidence["nearest"] = sp.nearest
    start = start or sp.start
    if (
        not (sp.nearest or on_route or sp.landmark or sp.direction)
        and at is None
        and (named_places.origin or start or sp.start)
        and found.kind == FIND
        and indefinite(q, found.text)
    ):  # "Smoke in the EE Pantry! Where's an extinguisher?": any one, so the one nearest the asker
        sp.nearest = 0.7
    if (sp.nearest or sp.direction) and not (start or sp.landmark) and at is None:
        # "Stuck in Room 232 with rubbish. Which bin is closest?", "Heading east out of Room 643":
        # where the asker is
        start = named_places.origin or _context_place(context) or named_places.sole_place(found.text if found else None)
    for name, value in (
        ("start", start),
        ("end", end),
        ("landmark", sp.landmark),
        ("direction", sp.direction),
    ):
        if value:
            confidence[name] = 1.0
    intent = _intent(on_route, sp)
    need = found.need if found.kind == NEED else None
    modifier = _place_need(found)
    if need is None and modifier is not None:  # "a charging spot": a place named by what it is for
        found, need = Target(found.text, NEED, need=modifier, context=found.context), modifier
    query = f"{found.text} {found.context}".strip()
    return result(
        "basic" if intent == "find" else "global",
        intent,
        found.text,
        start=start,
        end=end,
        landmark=sp.landmark,
        direction=sp.direction,
        nearest=bool(sp.nearest),
        need=need,
        # "I'm in the mood for a game of chess. Anywhere I could play?": the context says what for
        alternatives=_needed(found, need, context) + others,
        query=query,
        target_kind=TargetKind(found.kind),
        phrases=candidates,
        mentions=mentions(
            parts[qi], [p for i, p in enumerate(parts) if i != qi], candidates, found.text, [start, sp.landmark],
            named_places,
        ),
    )
