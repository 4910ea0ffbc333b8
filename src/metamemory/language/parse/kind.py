"""What kind of answer a question wants: a position, a time, a duration, yes/no, or free text.

Read from the lead words of the sentence that asks (the last sentence with a lead; a stated clock,
"You started moving at ... The current time is ...", is cut first), at its start or after a
comma, colon or "but" ("Sorry to bother you, but when did ..."). The first lead found decides:

- position: "where", "take me to", "can you find", "how do I get to", "is there" / "are there"
  (in this project's location suites "Is there a bench near the gym?" asks where), "which room",
  and whatever has no lead at all ("nearest bin?");
- time: "when did/was ...", "what time", "since when", "how long ago";
- duration: "how long", "for how long", "how many minutes", "how much time";
- binary: a question opened by an auxiliary, "did I", "have you", "was the sidewalk busy", "do
  you see", "are you in ..."; but "... anywhere/somewhere?" asks where ("Have you seen it
  anywhere?"), and "A or B?" asks which (text);
- text: "what", "who", "why", "how many", "which colour", "describe".

Embedded questions are read inside their frame: "Do you remember when I saw ..." is a time,
"Can you tell me where ..." a position, "I wonder whether ..." binary.
"""

from __future__ import annotations

import re
from enum import StrEnum

from ..timeref import stated_times
from ..words import ABSTRACT, AUXILIARIES, PLACE_NOUNS, STOP_WORDS, normalise, readings, wordset
from .common import INSTRUMENT_NEED, POLITE, F, sentences, strip_punct


class Kind(StrEnum):
    """The kind of answer a question asks for (a ``str``: it compares and serialises as its value)."""

    POSITION = "position"
    TIME = "time"
    DURATION = "duration"
    BINARY = "binary"
    TEXT = "text"


POSITION, TIME, DURATION, BINARY, TEXT = Kind.POSITION, Kind.TIME, Kind.DURATION, Kind.BINARY, Kind.TEXT
KINDS = tuple(Kind)

_AUX = r"(?:did|do|does|have|has|had|was|were|is|are|am|will|would|can|could|should|shall|may|might)"
_SUBJ = r"(?:i|you|we|they|he|she|it|there|the|a|an|any|my|your|our|this|that|these|those|someone|anyone)"
# a frame around an embedded question: "do you remember", "can you tell me", "I wonder"
_FRAME = re.compile(
    r"^(?:(?:do|did|would|can|could)\s+you\s+(?:happen\s+to\s+)?(?:know|remember|recall|see)|"
    r"(?:can|could|would|will)\s+you\s+(?:please\s+|kindly\s+)?(?:tell|remind|show)\s+(?:me|us)|"
    r"(?:please\s+)?(?:tell|remind|show)\s+(?:me|us)|(?:i|we)\s+(?:wonder|want\s+to\s+know|would\s+like\s+to\s+know|"
    r"need\s+to\s+know|forgot|cannot\s+remember|do\s+not\s+remember)|any\s+idea|(?:do\s+you\s+)?have\s+any\s+idea|"
    r"would\s+you\s+be\s+so\s+kind\s+as\s+to\s+tell\s+me)\s+(?=(?:where|when|what|which|who|how|whether|if)\b)",
    F,
)
#: nouns of a property, not of a thing: "which colour", "what brand" ask for a word, not a place
_PROPERTIES = (
    r"colou?rs?|directions?|sides?|brands?|kinds?|types?|sorts?|numbers?|words?|letters?|hand|floors?|"
    r"shapes?|sizes?|makes?|models?|names?|materials?|days?|dates?|years?|months?"
)
_LEADS: list[tuple[Kind, re.Pattern[str]]] = [
    (kind, re.compile("^(?:" + p + r")(?![\w'])", F))
    for kind, p in (
        (TIME, r"how\s+long\s+ago|since\s+when|(?:at\s+)?what\s+time|when"),
        (
            DURATION,
            r"(?:for\s+)?how\s+long|how\s+much\s+time|how\s+many\s+(?:minutes|mins|hours|seconds|secs)",
        ),
        (
            POSITION,
            r"where|how\s+(?:do|can|could|should|would)\s+(?:i|we)\s+(?:get|go|walk)|how\s+to\s+get|how\s+far",
        ),
        (
            POSITION,
            r"what\s+(?:is|are|was|were)\s+(?:the\s+)?(?:location|position|coordinates?|way|route|closest|nearest)"
            r"|what\s+about|what\s+(?:room|place|area)",
        ),
        (TEXT, rf"(?:which|what)\s+(?:{_PROPERTIES}|way\s+(?:did|do|does|was|were))"),
        (POSITION, r"(?:in\s+|at\s+|on\s+)?which"),
        (TEXT, r"what|who|whom|whose|why|how|describe|tell\s+me\s+about|name|list|count"),
        (
            POSITION,
            r"(?:can|could|would|will)\s+you\s+(?:please\s+|kindly\s+|possibly\s+)?(?:help\s+me\s+)?"
            r"(?:find|locate|show|take|guide|lead|bring|point|direct|navigate|go|get|walk|drive|return)"
            r"|find|locate|take|guide|lead|bring|show|point|navigate|direct|walk|drive|escort|help"
            r"|(?:is|are)\s+there|any(?=\s+\w)",
        ),
        (BINARY, rf"{_AUX}\s+{_SUBJ}|{_AUX}\s+\w+"),
    )
]
#: a place asked for inside a yes/no question: "Have you seen it anywhere?"
_SOMEWHERE = re.compile(r"\b(?:anywhere|somewhere|someplace)\b", F)
#: "have you seen / come across / spotted X": whether the memory holds one is where it is
_COME_ACROSS = re.compile(
    r"(?:have|has)\s+(?:you|anyone)\s+(?:ever\s+|already\s+|by\s+any\s+chance\s+)?"
    r"(?:seen|spotted|noticed|found|come\s+across|run\s+into|passed)\b",
    F,
)
#: verbs of holding a thing for others: "do they *have* ...", "who *keeps* ..." asks where it is
_HOLDS = re.compile(r"(?:has|have|got|keeps?|sells?|stocks?|carry|carries|stores?)\b", F)
#: "A or B?" (not "or not"): the answer names one of them
_ALTERNATIVE = re.compile(r"\s(?:or|or\s+else)\s+(?!not\b)\w", F)
#: "can I <verb> here / on this road": asks about the place the asker is at, not where to go
#: "can I <do something> on / in / at the <place>": whether the place allows it (not a need for a
#: thing, which "get", "find", "buy" ... ask, nor a route: "on the way")
_ACTIVITY_THERE = re.compile(
    r"(?:can|could|may|might)\s+(?:i|we)\s+(?:ride|drive|park|walk|cycle|bike|skate|skateboard|run|jog|"
    r"sit|cross|swim|smoke|stand|wait|sleep|play)\b(?:(?!\bway\b).)*?\b(?:on|in|at|along|across|inside|"
    r"through)\s+(?:the|this|that)\s+(?!way\b)\w",
    F,
)
_DEICTIC = re.compile(r"\b(?:here|this\s+(?:road|street|path|place|spot|way|sidewalk|area|room|floor))\b", F)
_CLAUSE = re.compile(r"(?:^|[,;:]\s*|\s+-\s+|\s*[\u2013\u2014]\s*|\bbut\s+|\band\s+(?=(?:when|where|how|did|do|have)\b))", F)


def _clause_starts(s: str) -> list[int]:
    """Where clauses of ``s`` start: the sentence start, then after ``,;:``, "but", " - " or a dash."""
    return sorted({m.end() for m in _CLAUSE.finditer(s) if s[m.end() :].strip()})


def _clauses(s: str) -> list[str]:
    """``s`` from each clause start on."""
    return [POLITE.sub("", s[i:].strip()) for i in _clause_starts(s)]


def _lead(s: str, embedded: bool = False) -> str | None:
    """The kind the clause ``s`` opens with, following frames ("do you remember when ..."). Outside
    a frame a "when" clause asks only with an auxiliary: "When you left, what did you see?" asks what."""
    m = _FRAME.match(s)
    if m:
        rest = s[m.end() :]
        if re.match(r"(?:whether|if)\b", rest, F):
            return BINARY
        return _lead(rest, embedded=True) or POSITION
    for kind, rule in _LEADS:
        m = rule.match(s)
        if not m:
            continue
        if kind == TIME and not embedded and not _ASKING_WHEN.match(s):
            return None
        if kind == BINARY:
            return _binary(s)
        if kind == TEXT and re.match(INSTRUMENT_NEED, s, F):
            return POSITION  # "What do I use to put out a fire?": the thing that meets the need
        if kind == TEXT and m.group().lower() == "what" and _names_a_thing(s[m.end() :]):
            return POSITION  # "What sofa is the shortest walk from Room 143?": which one, where
        if kind == TEXT and m.group().lower() in ("what", "name", "whose") and _names_a_place(s[m.end() :]):
            return POSITION  # "What part of campus is this?", "Name the spot where ...", "whose office": a place
        if kind == TEXT and m.group().lower() == "who" and _HOLDS.match(s[m.end() :].strip()):
            return POSITION  # "Who keeps plasters on this campus?": where they are kept
        return kind
    return None


def _names_a_thing(rest: str) -> bool:
    """Does "what" determine a noun of a thing here ("what *sofa* is ...")? Not a property (those
    took their rule above), a closed word, a word of talk or a verb ("what happened")."""
    words = re.findall(r"[a-z]+", rest.lower())[:2]
    if not words or words[0] in STOP_WORDS or words[0] in ABSTRACT or "NOUN" not in readings(words[0]):
        return False
    return "VERB" not in readings(words[0]) or (len(words) > 1 and words[1] in AUXILIARIES)


#: words between "what" / "name" and the noun it asks for: "what *is this* place called"
_BEFORE_NOUN = wordset("is are was were the this that these those a an exactly precisely")


def _names_a_place(rest: str) -> bool:
    """Does "what" / "name" ask for a place ("what *part* of campus is this", "what is this *place*
    called", "name the *spot* where ...")? Its first word past a copula and determiners is a place noun."""
    words = [w for w in re.findall(r"[a-z]+", rest.lower())[:4] if w not in _BEFORE_NOUN]
    return bool(words) and words[0].removesuffix("s") in PLACE_NOUNS


def asks_for_place(sentence: str) -> bool:
    """Does a clause of ``sentence`` ask "what" / "which" / "name" of a place ("what part of campus
    is this", "which spot am I at")?"""
    for clause in _clauses(strip_punct(sentence)):
        m = re.match(r"(?:what|which|name)\b", clause, F)
        if m and _names_a_place(clause[m.end() :]):
            return True
    return False


_ASKING_WHEN = re.compile(rf"^(?:when|(?:at\s+)?what\s+time|since\s+when)\s+{_AUX}\b|^how\s+long\s+ago\b", F)


def _binary(s: str) -> str:
    """A question opened by an auxiliary: yes/no, unless it asks where or which."""
    if _SOMEWHERE.search(s) or _COME_ACROSS.match(s):
        return POSITION
    if _ALTERNATIVE.search(s):
        return TEXT
    if _ACTIVITY_THERE.match(s):
        return BINARY  # "Can I ride a bike on the yellow road you saw?": may one do it at that place
    if re.match(r"(?:can|could|may|might|shall)\s+(?:i|we)\b", s, F) and not _DEICTIC.search(s):
        return POSITION  # "Can I get water on the way?": a need, answered with a place
    if re.match(r"(?:can|could|would|will|might|may|shall)\s+you\b", s, F):
        return POSITION  # "Could you do me a favour and find ...", "might you know its whereabouts": a request
    if re.match(r"(?:do|does)\s+(?:you|we|they|anyone|anybody|someone|somebody|people)\s+" + _HOLDS.pattern, s, F):
        return POSITION  # "Do you have a charger?", "Do they have any snack machines ...?": where one is
    return BINARY


def question_sentence(text: str) -> tuple[Kind, str]:
    """(kind, the sentence that asks), the stated clock cut out first (anything but text: a
    position, for the parser to refuse)."""
    if not isinstance(text, str):
        return POSITION, ""
    norm = normalise(stated_times(text).text)
    parts = sentences(norm) or [norm]
    # a sentence that ends in a question mark asks before one that does not ("Where's the fridge?
    # Have a great day.": the farewell is no yes/no question)
    asking = [s for s in parts if s.rstrip().endswith("?")]
    for s in [*reversed(asking), *(s for s in reversed(parts) if s not in asking)]:
        kinds = [k for clause in _clauses(strip_punct(s)) if (k := _lead(clause)) is not None]
        if kinds:
            # "is the sofa still there, where exactly?": a clause asking where makes it a where question
            if kinds[0] == BINARY and POSITION in kinds[1:]:
                return POSITION, s
            return kinds[0], s
    return POSITION, parts[-1] if parts else norm


_PROPERTY = re.compile(rf"\b(?:{_PROPERTIES})\b|\bhow\s+(?:many|much)\b|\bwho\b|\bwhy\b|\bdescribe\b", F)
#: "what" that asks which thing: "what is the <thing>", "what <thing>" (not "what happened")
_WHAT_THING = re.compile(r"\bwhat\s+(?:is|are|was|were)\s+(?:the|a|an|that|this)\s|\bwhat\s+(?=[a-z]+\s+(?:is|are|was|were)\b)", F)
_PAST = re.compile(r"^(?:.*?\b)?(?:did|have|has|had|was|were)\s+(?:i|we|you)\b", F)


def with_relation(kind: Kind, text: str, *, on_route: bool, related: bool) -> Kind:
    """The kind once the parse knows the question's relation: "What's the bench just west of the
    Library?" asks which bench, so where (no property is asked: not "what colour is the sofa near
    the door"); "Will I walk past a fire hydrant?" on a route ahead asks where one is on the way
    (not "did I pass a bin", a question about what the memory holds)."""
    if kind == TEXT and related and not _PROPERTY.search(text) and _WHAT_THING.search(normalise(text)):
        return POSITION
    if kind == BINARY and on_route and not _PAST.match(normalise(text)):
        return POSITION
    return kind


def question_kind(text: str) -> Kind:
    """The kind of answer ``text`` asks for: one of :data:`KINDS` (see the module docs)."""
    return question_sentence(text)[0]


_TO_WHERE: list[re.Pattern[str]] = [
    # "how long have you been outside" -> "where were you outside"
    re.compile(r"^(?:for\s+)?how\s+long\s+(?:have|has)\s+(?P<aux>(?:i|you|we)\s+)been\s+", re.I),
    re.compile(rf"^(?:how\s+long\s+ago|since\s+when|(?:at\s+)?what\s+time|when)\s+(?P<aux>{_AUX})\s+", F),
    re.compile(rf"^(?:for\s+)?(?:how\s+long|how\s+much\s+time|how\s+many\s+\w+)\s+(?P<aux>{_AUX})\s+", F),
    re.compile(
        r"^(?:how\s+long\s+ago|since\s+when|(?:at\s+)?what\s+time|when|(?:for\s+)?how\s+long|whether|if)\s+",
        F,
    ),
    re.compile(rf"^(?P<aux>{_AUX})\s+", F),
]
_LAST_TIME = re.compile(
    r"\b(?:was|is)\s+(?:it\s+)?the\s+(?P<o>last|first)\s+time\s+(?:that\s+)?(?P<who>i|you|we)\s+(?P<rest>.+)",
    F,
)


def _where(body: str) -> str | None:
    """A clause that asks when / how long / whether, asked as "where ..." (None if it is no such clause)."""
    m = _LAST_TIME.search(body)
    if m:  # "when was the last time you saw X" -> "where you last saw X"
        return f"where {m.group('who')} {m.group('o')} {m.group('rest')}"
    for rule in _TO_WHERE:
        m = rule.match(body)
        if m:
            aux = m.groupdict().get("aux")
            if aux is not None and aux.strip().lower() in ("i", "you", "we"):  # "have you been"
                who = aux.strip()
                return f"where {'was' if who.lower() == 'i' else 'were'} {who} {body[m.end() :]}"
            return "where " + (aux.lower() + " " if aux else "") + body[m.end() :]
    return None


def position_form(text: str) -> str:
    """The question asked as "where ...?", for the target parser: "When did I last see the red
    toolbox?" -> "where did I last see the red toolbox?", "How long was I in the Library?" ->
    "where was I in the Library?", "Did I pass a vending machine on the way to the Gym?" -> "where
    did I pass ...". What comes before the clause ("On my way to the Gym, did I ...") and the
    other sentences stay; the stated clock goes. A position question is returned as it is."""
    norm = normalise(stated_times(text).text)
    kind, sentence = question_sentence(text)
    if kind == POSITION:
        return norm
    s = strip_punct(sentence)
    for start in _clause_starts(s):
        clause = POLITE.sub("", s[start:].strip())
        if _lead(clause) != kind:
            continue
        frame = _FRAME.match(clause)
        asked = _where(clause[frame.end() :] if frame else clause)
        if asked is not None:
            rewritten = re.sub(r"\s+", " ", s[:start] + " " + asked).strip() + "?"
            return norm.replace(sentence, rewritten) if sentence in norm else rewritten
    return norm
