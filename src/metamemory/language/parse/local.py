"""Local questions: "I see A, B and C. Where am I?" and "Which room has A, B and C?"."""

from __future__ import annotations

import re

from ..chunk import noun_phrases
from ..words import (
    ABSTRACT,
    PLACE_NOUNS,
    PRONOUNS,
    RELATIONAL_NOUNS,
    TIME_WORDS,
    WH_WORDS,
    colour,
    inflected_verb,
    readings,
)
from .common import POLITE, F, clean_np, list_parts, split_list, strip_punct

_WHERE_AM_I = re.compile(
    # "where am I", "where on campus am I", "where exactly are we now"
    r"\b(?:where(?:\s+(?!is\b|are\b|was\b|can\b|could\b|do\b|did\b|i\b|we\b|you\b)[\w-]+){0,3}?\s+(?:am\s+i|are\s+we)\b"
    r"(?:\s+(?:now|right\s+now|currently|standing|located))?"
    r"|where\s+(?:could|might|would|can|may)\s+(?:i|we)\s+(?:possibly\s+)?be(?=\s*(?:[?.!,;]|$|now\b|right\s+now\b))"
    r"|where\s+(?:are\s+we|is\s+this(?:\s+place)?)"
    r"|(?:(?:can|could|would|will)\s+you\s+|do\s+you\s+|please\s+)?"
    r"(?:tell\s+me|know|figure\s+out|guess|find\s+out|work\s+out)\s+where\s+(?:i\s+am|we\s+are)"
    r"|(?:what|which)\s+(?:place|room|area|location|spot|building)\s+(?:is\s+this|am\s+i|are\s+we)"
    r"|which\s+(?:place|room|area|building|floor|spot)\s+(?:am\s+i|are\s+we)\s+(?:in|at))\b",
    F,
)
_SEEN_RULES = [
    re.compile(p, F)
    for p in (
        # "I see ...", "I'm standing where I can see ..."
        r"^(?:.*?\b)?(?:i|we)\s+(?:can\s+|could\s+)?(?:see|notice|spot|observe|am\s+seeing|am\s+looking\s+at)"
        r"\s+(?P<list>.+)$",
        r"^(?:(?:if|when|since|because)\s+)?there\s+(?:is|are)\s+(?P<list>.+)$",
        r"^(?:(?:if|when|since)\s+)?(?:i\s+am|we\s+are)\s+(?:standing\s+|sitting\s+)?"
        r"(?:surrounded\s+by|next\s+to|near|beside|in\s+front\s+of|facing|looking\s+at)\s+(?P<list>.+)$",
        r"^(?:(?:right|just|directly|straight)\s+)?(?:around|near|in\s+front\s+of|next\s+to|beside)\s+(?:me|us)\s*,?\s*"
        r"(?:there\s+(?:is|are)|i\s+(?:can\s+)?see)?\s*(?P<list>.+)$",
        r"^[^:]*:\s*(?P<list>.+)$",
        r"^(?P<list>.+?)\s+(?:is|are)\s+(?:all\s+)?"
        r"(?:around|near|next\s+to|in\s+front\s+of|beside|visible|in\s+view)(?:\s+(?:me|us))?$",
    )
]
_AROUND_ME = re.compile(
    r"\s+(?:(?:all\s+)?around|near|next\s+to|in\s+front\s+of|beside|behind)\s+(?:me|us)$"
    r"|\s+(?:here|nearby|around)$",
    F,
)

#: words for a place a question may ask for ("which room", "the spot where ...")
_PLACE = rf"(?:{'|'.join(sorted(PLACE_NOUNS))})s?"
_HAS = (
    r"(?:(?:is\s+|has\s+)?got|has|have|had|contains?|containing|with|featuring|features|includes?|including|holds?|"
    r"(?:is\s+|are\s+)?equipped\s+with|where\s+(?:there\s+)?(?:is|are)|where\s+(?:i|you|we)\s+can\s+(?:see|find))"
)
_PLACE_NP = rf"(?P<place>(?:[\w-]+\s+){{0,2}}?{_PLACE})"
_WHICH_RULES = [
    re.compile(p, F)
    for p in (
        rf"^(?:which|what)\s+{_PLACE_NP}\s+(?:(?:that|which)\s+)?{_HAS}\s+(?P<list>.+)$",
        rf"^in\s+(?:which|what)\s+{_PLACE_NP}\s+(?:(?:can|could|would|will|might|do|did)\s+(?:i|we|you)\s+"
        rf"(?:find|see|spot)|is\s+there|are\s+there|are|is)\s+(?P<list>.+)$",
        rf"^(?:which|what)\s+{_PLACE_NP}\s+(?:is|are)\s+(?P<list>.+?)\s+in$",
    )
]
#: "in what room would A, B and C all be found": a place asked for by "which / what", then any verb
_WHICH_ANY = re.compile(rf"^(?:(?:in|at|inside)\s+)?(?:which|what)\s+{_PLACE_NP}(?:'s)?\s+(?P<list>.+)$", F)
#: anywhere in an asking sentence: a place, a verb of having, and two or more things ("find me the
#: spot with a red chair, a blue bin and a bookshelf", "tell me which room features A, B and C")
_PLACE_HAS = re.compile(
    rf"\b(?:(?P<det>a|an|the|any|some|which|what|one)\s+)?(?P<place>(?:[\w-]+\s+)?{_PLACE})\s+"
    rf"(?:(?:that|which|where)\s+)?{_HAS}\s+(?P<list>.+)$",
    F,
)
#: words saying the listed things are in one place: "a bench, a lamp and a bin all together"
TOGETHER = re.compile(
    r"\b(?:all\s+)?together\b|\bat\s+(?:the\s+)?same\s+(?:time|place|spot)\b|\bin\s+one\s+(?:place|room|spot|area)\b"
    r"|\bside\s+by\s+side\b|\ball\s+(?:in\s+one\s+place|at\s+once)\b",
    F,
)


def thing_item(item: str) -> bool:
    """Does a listed item name a thing: not a bare colour ("the black one"), a question ("where is
    it"), a time or a word of talk ("a sec")?"""
    words = item.lower().split()
    if not words or words[0] in WH_WORDS or any(w in WH_WORDS for w in words[:2]):
        return False
    head = words[-1].removesuffix("'s")
    if colour(head) or head in TIME_WORDS or head in ABSTRACT or head in _TALK or head in PRONOUNS:
        return False
    if head in RELATIONAL_NOUNS or head.removesuffix("s") in PLACE_NOUNS:  # "one side of me", "the spot"
        return False
    known = readings(head)
    return not inflected_verb(head) and not (known and not known & {"NOUN", "PROPN"})  # "all be found"


#: nouns of talk a chatty list may hold ("a quick q"; its times are TIME_WORDS: "a sec")
_TALK = frozenset(["question", "q", "one", "ones"])


def listed_things(text: str) -> list[str]:
    """The things a list names, one per item: the item's noun phrase, or when that is no thing the
    first one in the item that is ("on one side of me there's a blue sofa" -> "blue sofa")."""
    things = []
    for part in list_parts(text):
        named = split_list(part)
        if named and thing_item(named[0]):
            things.append(named[0])
            continue
        phrase = next((p.text for p in noun_phrases(part) if thing_item(p.text)), None)
        if phrase is not None:
            things.append(phrase)
    return things


def where_am_i(text: str) -> list[str] | None:
    """Things seen, when the question is "... where am I?"; None when it is not."""
    if not _WHERE_AM_I.search(text):
        return None
    rest = _WHERE_AM_I.sub(" . ", text)
    seen: list[str] = []  # lists introduced by "I see", "there are", ...
    other: list[str] = []  # pieces without such a phrase, used only when there is no such list
    for piece in re.split(r"(?<=[.?!])\s+|\s*[?!;]\s*|\.\s", rest):
        piece = POLITE.sub("", strip_punct(piece))
        piece = re.sub(r"^(?:(?:and|so|if|when|now|but)\b\s*)+", "", piece, flags=F)
        if not piece:
            continue
        m = next((m for m in (rule.match(piece) for rule in _SEEN_RULES) if m), None)
        (seen if m else other).append(_AROUND_ME.sub("", strip_punct(m.group("list") if m else piece)))
    return [thing for piece in (seen or other) for thing in listed_things(TOGETHER.sub("", piece))]


def which_place(sentence: str, asking: bool = True) -> tuple[str, list[str]] | None:
    """(place word, things) for "which room has A, B and C?"; None when it is not such a question.

    A sentence that opens with "which room" may name one thing; elsewhere in an ``asking``
    sentence (the one that asks, not context) a place with two or more things counts."""
    s = strip_punct(sentence)
    for rule in _WHICH_RULES:
        m = rule.match(s)
        if m:
            things = listed_things(TOGETHER.sub("", m.group("list")))
            if things:
                return clean_np(m.group("place")), things
    m = _WHICH_ANY.match(s)
    if m:  # the things are the noun phrases after the place, whatever the verb
        things = [p.text for p in noun_phrases(TOGETHER.sub("", m.group("list"))) if thing_item(p.text)]
        if len(things) >= 2:
            return clean_np(m.group("place")), things
    m = _PLACE_HAS.search(s) if asking else None
    if m:
        things = listed_things(TOGETHER.sub("", m.group("list")))
        # "an area with more than eight chairs" asks for some such place; "the room with the
        # printer" names one room by one thing in it
        indefinite = (m.group("det") or "").lower() in ("a", "an", "any", "some")
        if len(things) >= 2 or (things and indefinite):
            return clean_np(m.group("place")), things
    return None


#: a question that asks which place it is, the things having been named before it: "Which office is
#: it?", "what room was that", "where's that" (the last only with words saying they are together)
_WHICH_IS_IT = re.compile(
    rf"^(?:so\s+|and\s+)?(?:(?:which|what)\s+(?:[\w-]+\s+)?{_PLACE}\s+(?:is|was|would\s+be)"
    r"|(?P<where>where(?:'s|\s+is|\s+was|\s+would)))\s+(?:it|that|this|they|those|these)\b",
    F,
)


def listed_before(parts: list[str], asked_at: int) -> list[str] | None:
    """Things named before a question that asks which place they are in ("Some office has a grey
    key and a keycard on a desk. Which office is it?", "a black sofa by a brown table, what room
    is that"; "that green key, which office is it in": one thing, asked where it is); None when
    the question is no such question or nothing is named. Named places are not things."""
    question = strip_punct(parts[asked_at])
    before = [*parts[:asked_at]]
    clause = re.match(r"^(?P<pre>.+),\s*(?P<ask>(?:so\s+|and\s+)?(?:which|what|where)\b.*)$", question, F)
    if clause is not None:
        before, question = [*before, clause.group("pre")], clause.group("ask")
    m = _WHICH_IS_IT.match(question)
    if m is None or not before or (m.group("where") and not any(TOGETHER.search(b) for b in before)):
        return None
    things = [
        part
        for b in before
        for p in noun_phrases(TOGETHER.sub("", b))
        for part in p.text.split(" with ")  # "a brown table with a plant": two things
        if thing_item(part)
        and not all(w[:1].isupper() or w.isdigit() for w in part.split(" "))  # a named place
    ]
    return things or None

