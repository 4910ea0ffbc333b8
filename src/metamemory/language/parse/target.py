"""What a question asks for: an object ("the red chair"), a need ("somewhere to sit") or an event
("where did you leave the building").

A question sentence starts with a *lead* ("where can I find", "could you show me", "where can I")
that says which of the three it is; what follows is reduced to its noun phrase by the chunker
(:func:`metamemory.language.chunk.noun_phrase`), so padding, references to the past and clause
tails ("... you passed earlier, if you remember") never become part of the target.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum

from ..chunk import noun_phrase, noun_phrases
from ..words import (
    ABSTRACT,
    COLOURS,
    ORDINALS,
    PEOPLE,
    PRONOUNS,
    STOP_WORDS,
    TIME_WORDS,
    asks_nearest,
    colour,
    lemma,
    readings,
    tokens,
    wordset,
)
from .common import INSTRUMENT_NEED, POLITE, TRAIL, F, clean_np, list_parts, split_list, strip_punct
from .structure import OF_HEADS, PLACE_WORDS, head_of


class TargetKind(StrEnum):
    """What a question's target is: a thing to find, a need things meet, or an event."""

    FIND = "find"
    NEED = "need"
    EVENT = "event"


FIND, NEED, EVENT = TargetKind.FIND, TargetKind.NEED, TargetKind.EVENT
_I = r"(?:i|we|one|you)"
_OBJ_VERBS = (
    r"find|locate|see|spot|get\s+hold\s+of|look\s+for|search\s+for|get\s+to|go\s+to\s+find|"
    r"come\s+across|track\s+down|pass|walk\s+past|come\s+by"
)
_PLACING = (
    r"put|leave|left|place|placed|park|parked|store|stored|keep|kept|drop|dropped|see|seen|saw|hang|hung|"
    r"set|pass|passed|notice|noticed|spot|spotted|find|found|last\s+see|last\s+saw"
)
_EVENTS = (
    r"leave|left|enter|entered|exit|exited|cross|crossed|turn|turned|stop|stopped|go\s+in|went\s+in|"
    r"go\s+out|went\s+out|come\s+in|came\s+in|make\s+the\s+first\s+turn|made\s+the\s+first\s+turn"
)
_SHOW = (
    r"find|locate|show\s+me|tell\s+me\s+where|point\s+me\s+to|take\s+me(?:\s+back)?\s+to|guide\s+me\s+to|"
    r"bring\s+me\s+to|lead\s+me\s+to|get\s+me\s+to|direct\s+me\s+to|go\s+back\s+to|return\s+to|go\s+to|"
    r"navigate\s+to|drive\s+(?:me\s+)?to|remind\s+me\s+where"
)
_LEADS: list[tuple[TargetKind, re.Pattern[str]]] = [
    (kind, re.compile("^" + p, F))
    for kind, p in (
        (EVENT, rf"where\s+(?:did|have|had)\s+{_I}\s+(?:first\s+|last\s+)?(?P<event>(?:{_EVENTS})\b.*)"),
        # "the position where you made the first turn": an event in a relative clause ("where I left
        # my keys" is where they were put: a placing verb, below)
        (EVENT, rf"where\s+{_I}\s+(?:first\s+|last\s+)?(?P<event>(?!leave|left)(?:{_EVENTS})\b.*)"),
        (FIND, rf"where\s+(?:can|could|would|might|should|shall|do|may|will)\s+{_I}\s+(?:{_OBJ_VERBS})\s+"),
        (FIND, rf"where\s+{_I}\s+(?:can|could|might|may|will)\s+(?:{_OBJ_VERBS})\s+"),  # "where I can find"
        (FIND, rf"where\s+{_I}\s+(?:last\s+|first\s+|just\s+)?(?:{_PLACING})\s+"),  # "where you saw"
        (FIND, rf"where\s+(?:did|have|had)\s+{_I}\s+(?:last\s+|first\s+|just\s+)?(?:{_PLACING})\s+"),
        (
            FIND,
            r"(?:i\s+)?(?:forgot|forget|cannot\s+remember|can\s+not\s+remember|do\s+not\s+remember|"
            r"do\s+not\s+know|lost\s+track\s+of)\s+where\s+(?:i|we)\s+(?:last\s+)?(?:"
            rf"{_PLACING})\s+",
        ),
        (FIND, r"(?:i\s+)?(?:lost|misplaced|cannot\s+find|can\s+not\s+find|could\s+not\s+find)\s+"),
        (
            FIND,
            r"(?:can|could|would|will)\s+you\s+(?:please\s+)?(?:help\s+me\s+)?(?:to\s+)?"
            rf"(?:{_SHOW})\s+(?:where\s+)?(?:(?:is|are)\s+)?",
        ),
        (
            FIND,
            r"(?:do\s+you\s+(?:know|remember|recall)|any\s+idea|(?:can|could)\s+you\s+(?:tell|remind)\s+me"
            r"|would\s+you\s+know)\s+where\s+",
        ),
        (FIND, r"(?:please\s+)?(?:show|tell|remind)\s+me\s+(?:where\s+)?(?:i\s+can\s+find\s+)?"),
        (FIND, r"help\s+me\s+(?:to\s+)?(?:find|locate|get\s+to)\s+"),
        (FIND, r"(?:(?:give\s+me\s+)?directions?|the\s+way|a\s+route)\s+to\s+"),
        (FIND, r"(?:walk|drive|escort|accompany|bring|lead)\s+me\s+(?:back\s+)?(?:over\s+)?to\s+"),
        (
            FIND,
            r"(?:find|locate|search\s+for|look\s+for|point\s+(?:me\s+)?to|take\s+me(?:\s+back)?\s+to|"
            r"guide\s+me\s+to|lead\s+me\s+to|bring\s+me\s+to|navigate\s+to|go\s+to|go\s+back\s+to|"
            r"get\s+me\s+to|direct\s+me\s+to|head\s+to)\s+(?:me\s+)?",
        ),
        (
            FIND,
            r"i\s+am\s+(?:looking|searching)\s+for\s+|i\s+am\s+trying\s+to\s+(?:find|locate|get\s+to)\s+"
            r"|(?:i|we)\s+(?:need|want|would\s+like|wish)\s+to\s+(?:find|locate|see|go\s+to|get\s+to|visit)\s+",
        ),
        (FIND, r"(?:what|where)\s+(?:is|are)\s+(?:the\s+)?(?:location|position|coordinates?)\s+of\s+"),
        (FIND, r"how\s+(?:do|can|could|should|would)\s+(?:i|we)\s+(?:get|go|walk)\s+(?:back\s+)?to\s+"),
        (FIND, r"(?:what\s+is\s+)?the\s+way\s+to\s+"),
        (
            NEED,
            r"(?:is|are)\s+there\s+(?:a\s+|an\s+|any\s+)?(?P<place>(?:[\w-]+\s+){0,2}?(?:place|spot|somewhere|"
            r"anywhere|area|room|space))\s+(?:where\s+.+?\s+(?:can|could|might|may)\s+|to\s+|for\s+)(?P<need>.+)",
        ),
        (
            NEED,
            rf"where\s+(?:can|could|would|might|should|shall|do|may)\s+{_I}\s+(?:go\s+(?:to\s+)?)?(?P<need>.*)",
        ),
        (NEED, rf"where\s+{_I}\s+(?:can|could|might|may)\s+(?P<need>.+)"),  # "where I can call the police"
        (NEED, INSTRUMENT_NEED + r"(?P<need>.+)"),
        (
            NEED,
            r"(?:is\s+there\s+)?(?P<place>somewhere|anywhere|someplace|(?:a|any|some|one)\s+(?:place|spot|area))"
            r"(?:\s+(?!to\b|where\b|i\b|we\b)[a-z-]+)?\s+"  # "somewhere comfy to lie down"
            r"(?:(?:around|near|close\s+to)\s+(?:here|me|us|by)\s+|nearby\s+|close\s+by\s+|here\s+)?(?:where\s+)?"
            r"(?:(?:i|we)\s+(?:can|could|might|may)|to)\s+(?P<need>.+)",
        ),
        (NEED, r"(?:i|we)\s+(?:need|want|would\s+like|have|wish)\s+to\s+(?P<need>.+)"),
        (
            NEED,
            r"(?:(?:i|we)\s+)?(?:am\s+looking\s+for|looking\s+for|find\s+me|show\s+me|need|want|could\s+use)\s+"
            r"(?:a\s+|some\s+)?(?P<place>(?:somewhere|someplace|anywhere|something|anything|(?:a\s+)?(?:place|spot)))\s+"
            r"(?:to|for|where\s+i\s+can)\s+(?P<need>.+)",
        ),
        (FIND, r"where\s*(?:is|are|was|were)\s+(?:there\s+)?"),
        (FIND, r"where\s+(?:could|would|might|may|can|will)\s+"),  # "where could the cat be"
        (FIND, r"(?:is|are)\s+there\s+"),
        (FIND, r"(?:(?:is|are)\s+there\s+)?any\s+(?=\w)"),  # "any water dispenser on the way?"
        (FIND, r"which\s+"),
        (FIND, r"what\s+(?:is|are)\s+(?=(?:the|a|an)\s)"),
        (
            NEED,
            r"(?:can|could|may|might|shall)\s+(?:i|we)\s+(?!(?:find|see|locate|get\s+to|go\s+to)\b)(?P<need>.+)",
        ),
        (
            FIND,
            r"(?:(?:i|we)\s+(?:really\s+|urgently\s+)?)?(?:need|want|would\s+like)\s+(?!to\b)"
            r"|(?:get|bring|show)\s+me\s+|(?:do\s+)?you\s+(?:have|got)\s+",
        ),
        (FIND, r"where\s+"),
    )
]
_VAGUE_NEED = re.compile(
    r"^(?:go|be|look|head|try|do\s+(?:that|it|this|so)|go\s+(?:for\s+)?(?:that|it|this|now|there)|"
    r"find\s+(?:it|one|them)|look\s+for\s+(?:it|one|them)|get\s+(?:it|one|them)|)$",
    F,
)
#: a need that is to know where something is: "know where", "find out where", "check if"
_KNOWING = re.compile(r"^(?:know|find\s+out|learn|check|see|figure\s+out)\s+(?:where|if|whether)\s+(?P<rest>.+)$", F)
_POSSESSIVE = re.compile(r"\b(?:my|our|your)\s+", F)
_DURATION = (
    r"(?:for|until|till|during)\s+(?:a|an|the|some|\d+|one|two|three|few|twenty|thirty|ten|fifteen|half|"
    r"an?\s+hour|ages)?\s*(?:[\w-]+\s+)?(?:bit|while|minutes?|moments?|seconds?|hours?|day|days|week|night|"
    r"morning|afternoon|evening|lunch|break)\b.*"
)
_NEED_TAIL = re.compile(
    rf"(?:\s*,.*|\s+(?:{_DURATION}|please|around\s+here|here|nearby|now|right\s+now|quickly|for\s+me|"
    r"if\s+possible|if\s+there\s+is\s+one|while\s+.*))+$",
    F,
)
_SUBJECT = re.compile(
    r"^(?:my|our|the|a|an)\s+(?P<np>[\w' -]+?)\s+(?:is|are|was|were|has|have|had|got|gets|needs?|broke|keeps?|"
    r"will\s+not|does\s+not|stopped|seems?)\b",
    F,
)
_PRONOUN = re.compile(r"\b(?:it|them|they|one)\b", F)
_ATTRIBUTE = re.compile(
    r"^(?:the|its|their|his|her)\s+(?P<attr>(?:[\w-]+\s+){0,3}?(?:number|plate|colou?r|brand|model|label|name|"
    r"size|logo|sticker|tag|shape|make))\s+(?:is|are|was|reads|says)\s+(?P<val>.+)$",
    F,
)
#: leading words that are a clause's subject: the word after them is its verb
_SUBJECT_LEADS = wordset("who i you we")
_FALLBACK_WORDS = re.compile(
    r"^(?:(?:what|where|which|who|how|is|are|was|were|can|could|do|does|did|would|will|please|tell|me|about|"
    r"show|there|i|you|we)\b\s*)+",
    F,
)


_PLACES = "|".join(sorted(PLACE_WORDS))


@dataclass(frozen=True)
class Target:
    """What a question sentence asks for. ``text`` is the target; ``context`` words that say where
    or which it is ("in the building"), kept for retrieval; ``need`` the stated need, if any."""

    text: str
    kind: TargetKind = FIND
    need: str | None = None
    context: str = ""


_EVENT_OBJECT = re.compile(
    r"^(?P<verb>(?:leave|left|enter(?:ed)?|exit(?:ed)?|cross(?:ed)?|get|got|pass(?:ed)?|reach(?:ed)?|go|went|"
    r"walk(?:ed)?)\s+)?(?P<prep>(?:(?:off|out|into|in|onto|on|of|over|through|across|past|from)\s+)*)"
    r"(?:(?:the|a|an|first|second|third|last)\s+)*(?P<object>\w.*)$",
    F,
)


def event_object(phrase: str) -> str | None:
    """The place or thing an event phrase happens at: "cross the brick street" -> "brick street",
    "get off of brick sidewalk" -> "brick sidewalk", "exit the first building" -> "building"; None
    when ``phrase`` opens with no such verb or preposition."""
    m = _EVENT_OBJECT.match(phrase.strip())
    if m is None or not (m.group("verb") or m.group("prep")):
        return None
    return m.group("object").strip()


def _lead(s: str) -> tuple[TargetKind, re.Match[str]] | None:
    for kind, rule in _LEADS:
        m = rule.match(s)
        if m:
            return kind, m
    return None


_WORD_START = re.compile(r"(?<![\w'])\w")


def _leads(s: str) -> list[tuple[TargetKind, str]]:
    """(kind, text from the lead on) for every place a lead starts, the sentence start first.

    Padding before the question is then skipped wherever it stands: "Sorry to bother you, but
    where's the red vending machine, if you remember?" is asked from "where's".
    """
    out = []
    for m in _WORD_START.finditer(s):
        rest = s[m.start() :]
        found = _lead(rest)
        if found is not None:
            out.append((found[0], rest))
    return out


def has_lead(q: str) -> bool:
    """Does the sentence ask anything (a lead anywhere in it)?"""
    return bool(_leads(strip_punct(POLITE.sub("", q)) + " "))


_CLAUSE_END = re.compile(r"\s[-\u2013\u2014]\s|;|:")


def target(q: str) -> Target | None:
    """The target of a question sentence (None when it names nothing, e.g. "Where should I go?").
    A need stated in one clause gives way to a thing a later clause asks for ("I need to throw
    this away - which trash bin is closest?")."""
    s = strip_punct(POLITE.sub("", q)) + " "  # leads end in whitespace: "Where is " names nothing
    first: Target | None = None
    for _, rest in _leads(s):
        found = _target_at(rest)
        if found is None or vague(found):
            continue
        if first is None:
            if found.kind != NEED or not _CLAUSE_END.search(rest):
                return found
            first = found
        elif found.kind == FIND and len(rest) < len(s) and _CLAUSE_END.search(s[: len(s) - len(rest)]):
            return found
    return first


def _target_at(s: str) -> Target | None:
    """The target asked for by the lead at the start of ``s`` (None when it names nothing)."""
    found = _lead(s)
    if found is None:
        return None
    kind, m = found
    if kind == EVENT:
        event = clean_np(m.group("event"))
        return Target(event, EVENT) if event else None
    if kind == FIND:
        rest = TRAIL.sub("", s[m.end() :].strip())
        phrase = noun_phrase(rest)
        if phrase is None:
            return None
        infinitive = re.match(
            rf"^(?:(?:a|an|the|some|any)\s+)?(?:[\w-]+\s+)?(?:{_PLACES})\s+"
            rf"(?:to|where\s+(?:i|we|one|you)\s+(?:can|could|might|may)|for\s+(?:me|us)\s+to)\s+(?P<need>.+)",
            rest,
            F,
        )
        if infinitive and phrase.text.split(" ")[-1].lower() in PLACE_WORDS:  # "a good place to sit"
            need = _NEED_TAIL.sub("", clean_np(_POSSESSIVE.sub("", infinitive.group("need"))))
            return Target(f"place to {need}", NEED, need=need) if need else None
        items, parts = split_list(rest), list_parts(rest)
        if (
            len(items) == 2
            and phrase.text == items[0]
            and clean_np(parts[0]).lower() == phrase.text.lower()  # not "the couch sitting by a bin and a table"
            and re.search(r"\s(?:and|or|&)\s", rest)
        ):
            return Target(" and ".join(items), FIND)  # "the chairs and tables": both
        return Target(phrase.text, FIND, context=phrase.context)
    need = _NEED_TAIL.sub("", clean_np(_NEED_TAIL.sub("", _POSSESSIVE.sub("", m.group("need").strip()))))
    if _VAGUE_NEED.match(need):
        return None
    known = _KNOWING.match(need)
    if known:  # "I want to know where the hydrant is": the thing of the embedded question
        phrase = noun_phrase(known.group("rest"))
        return Target(phrase.text, FIND, context=phrase.context) if phrase is not None else None
    # "grab a snack from a vending machine", "refill my bottle at a water dispenser": the thing the
    # need is met at (or with) is named
    named = re.search(
        r"\b(?:(?:get|grab|buy|pick|fetch|collect|withdraw|borrow)\b.*?\bfrom|at|using)\s+"  # not "shelter from"
        r"(?:a|an|the|some|one\s+of\s+the)\s+(?P<thing>.+)$",
        need,
        F,
    )
    thing = noun_phrase(named.group("thing")) if named else None
    if thing is not None and (thing.head in PEOPLE or thing.head in TIME_WORDS):
        thing = None  # "somewhere to meet at the weekend"
    if thing is not None:  # "grab a snack from a vending machine": the thing is named
        return Target(thing.text, NEED, need=need)
    place = m.groupdict().get("place")
    place = clean_np(place) if place else ""
    if not place or place.lower() in ("somewhere", "anywhere", "someplace", "place", "something", "anything"):
        place = "place"
    return Target(f"{place} to {need}", NEED, need=need)


#: heads that stand for the thing of their "of" phrase: "the location of the green locker"
_DEMONSTRATIVE = re.compile(r"\b(?:that|this|the\s+same|those|these)\s+(?P<head>[\w-]+)", F)


def demonstrated(q: str, found: Target, context: list[str]) -> Target:
    """"Where's *that* ball?" after "... by the purple ball.": the thing the context named, with its
    attributes, when the question points back to it with a demonstrative."""
    m = _DEMONSTRATIVE.search(q)
    if m is None or found.kind != FIND or lemma(m.group("head")) != head_of(found.text):
        return found
    for c in reversed(context):
        for phrase in noun_phrases(c):
            if head_of(phrase.text) == head_of(found.text) and len(phrase.text) > len(found.text):
                return Target(phrase.text, FIND, context=found.context)
    return found


def object_list(q: str) -> str:
    """What follows a find lead, where a list of things stands ("a chair, a table and a lamp");
    "" when the question has no find lead."""
    s = strip_punct(POLITE.sub("", q)) + " "
    for kind, rest in _leads(s):  # the lead the target comes from
        if _target_at(rest) is None:
            continue
        found = _lead(rest)
        return TRAIL.sub("", rest[found[1].end() :].strip()) if kind == FIND and found else ""
    return ""


def resolve(found: Target, context: list[str]) -> Target:
    """Replace "it"/"them" in a need by what a context sentence talks about ("My bicycle is broken.
    Where can I get it repaired?"); add attributes stated in context ("The plate number is 3D93F.")."""
    text = found.text
    if found.kind != FIND and _PRONOUN.search(text):
        for c in context:
            c = strip_punct(c)
            m = _SUBJECT.match(c)
            ante = clean_np(m.group("np")) if m else None
            if ante is None:
                t = target(c)
                ante = t.text if t and t.kind == FIND else None
            if ante:
                text = _PRONOUN.sub(ante, text, count=1)
                break
    for c in context:
        m = _ATTRIBUTE.match(strip_punct(c))
        if m:
            text += f" with {m.group('attr').lower()} {strip_punct(m.group('val'))}"
    return Target(text, found.kind, found.need, found.context)


def vague(found: Target | None) -> bool:
    """Does ``found`` name nothing a memory could show ("it", "one", "position")?"""
    if found is None:
        return True
    words = [w for w in tokens(found.text) if w not in STOP_WORDS]
    return found.kind == FIND and (
        not words or all(w in PRONOUNS or w in PLACE_WORDS or w in ABSTRACT or w in OF_HEADS or w in ORDINALS for w in words)
    )


def antecedents(context: list[str]) -> list[str]:
    """The things context sentences talk about, most specific first: "My phone is dead and my
    charger is on the red sofa." -> red sofa, phone, charger. People, times and bare place words
    ("a friend", "ten minutes", "another room") are left out; a phrase with a colour, a label or an
    attachment ("the car with plate 7H53T") ranks first, then order of appearance."""
    found: list[tuple[int, int, str]] = []
    for c in context:
        for phrase in noun_phrases(c):
            if re.search(rf"\b(?:is|are|was|were)\s+(?:\w+ly\s+|so\s+|very\s+)?{re.escape(phrase.text)}\b", c, F):
                continue  # a predicate ("my phone is almost dead"), not a thing
            words = tokens(phrase.text)
            head = phrase.head.lower()
            if not words or head in PEOPLE or head in TIME_WORDS or head in PLACE_WORDS or head in PRONOUNS:
                continue
            if colour(head):  # "the yellow one": a colour of a thing named beside it, no thing itself
                continue
            if all(w in STOP_WORDS or not w.isalpha() for w in words):
                continue  # no word that names a thing ("2023-01-16 10", "the one")
            specific = bool(COLOURS & set(words)) or " with " in phrase.text or any(ch.isdigit() for ch in phrase.text)
            # after "the" or a preposition a phrase names a thing; at the start it is often a subject
            placed = re.search(rf"\b(?:the|at|on|in|by|near|to|from)\s+(?:\w+\s+)?{re.escape(words[0])}\b", c, F)
            found.append((0 if specific else 1 if placed else 2, len(found), phrase.text))
    return list(dict.fromkeys(text for _, _, text in sorted(found)))


def fallback(text: str) -> str:
    """The question's noun phrase when no rule named one ("" when there is none)."""
    bare = strip_punct(text)
    clauses = [c.strip() for c in re.split(r"[,;]", bare) if c.strip()]
    nearest = [c for c in clauses if asks_nearest(c)]
    if len(clauses) > 1 and nearest:  # "walking down the east walk, closest ball to me": that clause asks
        bare = nearest[-1]
    lead = _FALLBACK_WORDS.match(bare)
    s = bare[lead.end() :] if lead else bare
    words = s.split(" ", 1)
    if lead and lead.group().split()[-1].lower() in _SUBJECT_LEADS and len(words) > 1 and "VERB" in readings(words[0].lower()):
        s = words[1]  # "who *keeps* plasters": the subject's verb, not a thing
    s = clean_np(s)
    phrase = noun_phrase(s)
    return phrase.text if phrase is not None else s


def pick_question(sentences: list[str]) -> int:
    """Index of the sentence that asks: the last with a lead and a '?', else the last '?' that asks
    for the nearest ("I'd like the least walking. Closest dispenser?"), else the last with a lead,
    else the last with a '?' ("Where's the printer? I have to print my pass." asks where)."""
    for asking in (True, False):
        for i in range(len(sentences) - 1, -1, -1):
            if (not asking or sentences[i].endswith("?")) and _leads(strip_punct(sentences[i]) + " "):
                return i
        if asking:
            for i in range(len(sentences) - 1, -1, -1):
                if sentences[i].endswith("?") and asks_nearest(sentences[i]):
                    return i
    for i in range(len(sentences) - 1, -1, -1):
        if sentences[i].endswith("?"):
            return i
    return len(sentences) - 1
