"""Places a question names and the part each plays, read from the sentence's structure: a place is a
name ("Room 121", "the Department of CS", "west walk" in a lower-case question) and its part comes
from the closed-class word that governs it, not from a list of whole phrasings:

- where the asker comes from: "from", "out of", "leaving", "starting at", "after"; or "in / at /
  on" in a clause the asker is the subject of, or in a context clause ("Stuck in Room 232 with
  rubbish. Where's ...", "Currently in Room 143 and ... which bin is closest?");
- where the asker goes: "to", "towards", "into", "reaching", "ending at", an arrow, "for" after a
  leaving verb;
- what the thing is near: "near", "next to", "beside", "close to", "closest to", "relative to",
  "nearest the", a place in the possessive before a superlative ("the Plaza's closest bin");
- what holds the thing: "in / at / inside" in the asking clause ("the sofa in the Library").

:func:`read_places` turns the parts into a route (from A to B), an origin for "nearest", or a
landmark; the parser fills with it what its clause rules left unread (:mod:`.question`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from enum import StrEnum

from ..words import PRONOUNS, STOP_WORDS, WH_WORDS, readings, superlative_of
from .clauses import Spatial
from .target import FIND, Target


class Role(StrEnum):
    """The part a named place plays in a question."""

    ORIGIN = "origin"
    DESTINATION = "destination"
    NEAR = "near"
    CONTAINER = "container"


@dataclass(frozen=True)
class Mention:
    """A place named in a question: its ``text`` as written, its ``span`` in the sentence, its
    ``role`` and the governing ``cue`` words."""

    text: str
    span: tuple[int, int]
    role: Role
    cue: str


@dataclass
class PlaceReading:
    """What the places of a question say: a route's ends, the asker's origin, a landmark."""

    start: str | None = None
    end: str | None = None
    origin: str | None = None
    landmark: str | None = None
    container: str | None = None
    #: a place a superlative measures from ("the shortest walk from Room 143"): asks for the nearest
    measured: bool = False
    mentions: list[Mention] = field(default_factory=list)
    #: every place name of the question and its context, governed by a cue word or not ("Room 621
    #: looks drab"), in order
    names: list[str] = field(default_factory=list)

    @property
    def route(self) -> bool:
        return self.start is not None and self.end is not None

    def sole_place(self, target: str | None) -> str | None:
        """The one place the question names, other than its target: where a nearest question that
        says no origin measures from ("Room 621 looks drab; which plant is closest?"); with several,
        the one the asker is in ("in room 424 ... closest bin"); None otherwise."""
        own = (target or "").lower()
        # a lone acronym ("not GPS") is no place a question is asked from
        named = [x for x in self.names if not (x.isupper() and " " not in x)]
        names = [n for n in dict.fromkeys(x.lower() for x in named) if n != own and n not in own]
        if len(names) == 1:
            return next(x for x in named if x.lower() == names[0])
        inside = [m.text for m in self.mentions if m.role == Role.CONTAINER and m.text.lower() != own]
        return inside[0] if inside else None


#: governing words, longest first, for each part (prepositions and verbs of leaving / arriving)
_CUES: list[tuple[tuple[str, ...], Role]] = sorted(
    [
        *(((w,), Role.ORIGIN) for w in ("from", "after", "leaving", "left", "leave", "exiting", "exited", "exit", "departing")),
        *((tuple(p.split()), Role.ORIGIN) for p in ("out of", "starting at", "start at", "starting from", "set out from",
                                                   "setting out from", "started at", "begin at", "beginning at")),
        *(((w,), Role.DESTINATION) for w in ("to", "towards", "toward", "into", "reaching", "reach", "->", "→", "for")),
        *((tuple(p.split()), Role.DESTINATION) for p in ("ending at", "end at", "ending up at", "arriving at",
                                                        "arrive at", "finishing at", "finish at", "ending in")),
        *(((w,), Role.NEAR) for w in ("near", "beside", "besides", "around", "opposite", "behind", "facing", "outside")),
        *((tuple(p.split()), Role.NEAR) for p in ("next to", "close to", "closest to", "nearest to", "near to",
                                                 "relative to", "in front of", "across from", "adjacent to",
                                                 "nearest the", "closest the", "closer to", "nearer to", "by the")),
        *(((w,), Role.CONTAINER) for w in ("in", "at", "on", "inside", "within", "down", "along", "through", "across")),
    ],
    key=lambda c: -len(c[0]),
)
_MEASURE_NOUNS = frozenset(["walk", "distance", "way", "route", "path", "trip", "steps", "one"])
_TOKEN = re.compile(r"->|→|[A-Za-z][\w'-]*|\d+(?:\.\d+)?|[,;:?!.]|\s[-–—]\s")
_FIRST_PERSON = re.compile(r"\b(?:i|we|i'm|i've|we're)\b", re.IGNORECASE)
_LEAVING = re.compile(r"\b(?:leav(?:e|ing)|left|heading\s+out\s+of|exit(?:ing|ed)?)\b", re.IGNORECASE)
_ASKING = re.compile(r"\b(?:where|which|what|is\s+there|are\s+there|any|find|show|tell|closest|nearest)\b|\?", re.I)


@dataclass(frozen=True)
class _Tok:
    text: str
    start: int
    end: int

    @property
    def low(self) -> str:
        return self.text.lower()

    @property
    def word(self) -> bool:
        return self.text[:1].isalpha()

    @property
    def capital(self) -> bool:
        return self.text[:1].isupper()


def _tokens(s: str) -> list[_Tok]:
    return [_Tok(m.group().strip(), m.start(), m.end()) for m in _TOKEN.finditer(s)]


def _name_word(t: _Tok) -> bool:
    first = t.low.split("'")[0]
    return t.word and t.capital and first not in PRONOUNS and first not in WH_WORDS and first != "i"


def _superlative(word: str) -> bool:
    """"shortest", "closest", "least": an adjective's superlative (not "west", whose lemma is itself)."""
    return word in ("least", "fewest", "most") or bool(superlative_of(word))


def _measured(before: str) -> bool:
    """Does ``before`` end in a superlative, perhaps with its noun ("the shortest walk")? Then "from
    X" / "to X" after it says where the distance is measured from."""
    words = re.findall(r"[a-z]+", before.lower())[-2:]
    if words and words[-1] in _MEASURE_NOUNS:
        words = words[:-1]
    return bool(words) and _superlative(words[-1])


def _participle(word: str) -> bool:
    """A verb's -ing or -ed form ("Walking", "Finished"), which opens a sentence, never a name."""
    return word.endswith(("ing", "ed")) and "VERB" in readings(word)


def _names(toks: list[_Tok], lower: bool) -> list[tuple[int, int]]:
    """Token ranges [i, j) of the place names: runs of capitalised words (numbers after one, "of"
    between two: "Room 121", "Department of CS"); in a lower-case question, the noun phrase a cue
    governs ("from west walk to the cafeteria restroom")."""
    out: list[tuple[int, int]] = []
    i = 0
    while i < len(toks):
        if not _name_word(toks[i]):
            i += 1
            continue
        j = i + 1
        while j < len(toks):
            t = toks[j]
            if _name_word(t) or (t.text[:1].isdigit() and j > i):
                j += 1
            elif t.low in ("of", "&") and j + 1 < len(toks) and _name_word(toks[j + 1]):
                j += 2
            else:
                break
        sentence_start = i == 0 or toks[i - 1].text in ".?!:;"
        while sentence_start and j - i > 1 and (toks[i].low in _CLOSED or _participle(toks[i].low)):
            i += 1  # "After West Walk", "Walking West Walk", "The Central Plaza": the name after it
        single = j - i == 1
        if sentence_start and single and toks[i].low in _CLOSED | _NOT_NAMES:
            i = j
            continue
        if sentence_start and single and not (readings(toks[i].low) & {"NOUN", "PROPN"}):
            i = j  # "Standing in ...", "Currently ...": a sentence's first word, no name
            continue
        lower_next = j < len(toks) and toks[j].word and not toks[j].capital
        leads_on = j < len(toks) and (toks[j].low in ("to", "towards", "toward", "->", "→") or _superlative(toks[j].low))
        if sentence_start and single and lower_next and not leads_on and not _cue_before(toks, i):
            i = j  # a capitalised first word before lower case is a name only where a cue governs it
            continue
        out.append((i, j))
        i = j
    for i in range(len(toks) - 1):  # a lower-case noun and its number: "meeting room 635"
        if toks[i].word and not toks[i].capital and toks[i + 1].text[:1].isdigit() and toks[i].low in _NUMBERED:
            k = i
            while k > 0 and i - k < 2 and toks[k - 1].word and toks[k - 1].low not in STOP_WORDS:
                k -= 1  # its modifiers: "meeting room 635"
            if not any(a <= i < b for a, b in out):
                out.append((k, i + 2))
    if lower:
        for i, t in enumerate(toks):
            if t.word and not t.capital and _cue_before(toks, i) is not None:
                j = i + (1 if t.low == "the" else 0)
                k = j
                while k < len(toks) and toks[k].word and k - j < 5 and (
                    toks[k].low not in STOP_WORDS
                    or (toks[k].low == "of" and k > j and k + 1 < len(toks) and toks[k + 1].low not in STOP_WORDS)
                ):
                    k += 1  # "the department of ee"
                while k < len(toks) and toks[k].text[:1].isdigit() and k - j < 5:
                    k += 1
                if k > j and not any(a <= j < b for a, b in out):
                    out.append((j, k))
    return sorted(out)


#: nouns that a number names in lower case: "room 635", "gate 3"
_NUMBERED = frozenset(["room", "rm", "hall", "lab", "office", "gate", "building", "bldg", "floor", "suite", "wing", "lot"])

#: closed-class words: a capitalised one opens a sentence, it does not start a name
_CLOSED = STOP_WORDS | frozenset(["after", "before", "until", "once"])

#: capitalised words that open sentences and are no place of their own
_NOT_NAMES = frozenset(["hey", "hi", "hello", "quick", "smoke", "help", "sorry", "thanks", "ok", "okay", "just"])


#: the cues by their length in words, longest first: a dictionary look-up per length
_CUE_LENGTHS = sorted({len(c) for c, _ in _CUES}, reverse=True)
_CUE_ROLES = {c: r for c, r in reversed(_CUES)}
#: "next to it", "near that": a thing near what the context talks about
NEAR_PRONOUN = re.compile(
    r"\b(?:" + "|".join(r"\s+".join(map(re.escape, c)) for c, r in _CUES if r == Role.NEAR) + r")\s+(?:it|that|this|them)(?=\s*[?.!,;:]|\s*$)",
    re.IGNORECASE,
)


def _cue_before(toks: list[_Tok], i: int) -> tuple[tuple[str, ...], Role] | None:
    """The governing words right before token ``i`` ("the" skipped), longest match first."""
    for k in (i, i - 1) if i > 0 and toks[i - 1].low == "the" else (i,):
        for n in _CUE_LENGTHS:
            if k - n >= 0:
                cue = tuple(t.low for t in toks[k - n : k])
                role = _CUE_ROLES.get(cue)
                if role is not None:
                    return cue, role
    return None


def _clause(s: str, at: int) -> str:
    """The clause around offset ``at``: cut at ; : dashes and ", and"."""
    bounds = [0, *(m.end() for m in re.finditer(r"[;:]|\s[-–—]\s|,\s*and\s|\band\s+(?=i\b|we\b)", s)), len(s)]
    for a, b in zip(bounds, bounds[1:], strict=False):
        if a <= at < b:
            return s[a:b]
    return s


def mentions(sentence: str, *, asking: bool, lower: bool) -> list[Mention]:
    """The places ``sentence`` names with their parts (see the module docs). ``asking``: the
    sentence is the question (not context); ``lower``: the question has no capitals to go by."""
    toks = _tokens(sentence)
    out: list[Mention] = []
    names = _names(toks, lower)
    for n, (i, j) in enumerate(names):
        text, span = _name_at(toks, i, j)
        found = _cue_before(toks, i)
        before = sentence[: toks[i].start]
        if found is None:
            nxt = _cue_before(toks, names[n + 1][0]) if n + 1 < len(names) else None
            if nxt is not None and nxt[1] == Role.DESTINATION:
                out.append(Mention(text, span, Role.ORIGIN, ""))  # "Central Plaza to Student Center"
            elif toks[j - 1].text.endswith("'s") or (j < len(toks) and (toks[j].text == ":" or _superlative(toks[j].low))):
                out.append(Mention(text, span, Role.NEAR, "'s"))  # "the Plaza's closest bin", "Room 121: where's"
            continue
        cue, role = found
        words = " ".join(cue)
        if words in ("nearest to", "closest to", "nearest the", "closest the"):
            words = "superlative " + words
        if role == Role.ORIGIN and cue == ("from",) and _measured(before[: before.lower().rfind("from")]):
            role, words = Role.NEAR, "superlative from"  # "the shortest walk from Room 143"
        if role == Role.DESTINATION and cue == ("to",) and _measured(before[: before.lower().rfind("to")]):
            role, words = Role.NEAR, "superlative to"
        if role == Role.CONTAINER:
            clause = _clause(sentence, toks[i].start)
            subject = _FIRST_PERSON.search(clause[: clause.find(toks[i].text)] if toks[i].text in clause else clause)
            if not asking or subject or not _ASKING.search(clause):
                role = Role.ORIGIN  # where the asker is
        out.append(Mention(text, span, role, words))
    # "between A and B": A starts, B ends
    for m in re.finditer(r"\bbetween\s+(?:the\s+)?", sentence, re.I):
        after = _between(sentence, m.end(), names, toks)
        if len(after) == 2:
            out = [x for x in out if x.span not in (after[0].span, after[1].span)]
            out += [Mention(after[0].text, after[0].span, Role.ORIGIN, "between"),
                    Mention(after[1].text, after[1].span, Role.DESTINATION, "between")]
    # "for" says where the asker goes only after a leaving verb ("leaving the Gym for the Library")
    out = [x for x in out if x.cue != "for" or _LEAVING.search(sentence[: x.span[0]])]
    return sorted(out, key=lambda x: x.span)


def _name_at(toks: list[_Tok], i: int, j: int) -> tuple[str, tuple[int, int]]:
    """The text (without a possessive 's) and the span of the name in tokens [i, j)."""
    return re.sub(r"'s$", "", " ".join(t.text for t in toks[i:j])), (toks[i].start, toks[j - 1].end)


def _between(sentence: str, at: int, names: list[tuple[int, int]], toks: list[_Tok]) -> list[Mention]:
    found = []
    for i, j in names:
        if toks[i].start >= at and len(found) < 2:
            found.append(Mention(*_name_at(toks, i, j), Role.ORIGIN, "between"))
    if len(found) == 2 and not re.search(r"\band\b|&", sentence[found[0].span[1] : found[1].span[0]], re.I):
        return []
    return found


def read_places(question: str, context: list[str]) -> PlaceReading:
    """The places of the asking sentence and its context sentences, and what they say together:
    an origin and a destination make a route; an origin alone is where "nearest" measures from."""
    lower = not any(c.isupper() for c in question + "".join(context))
    found = [*mentions(question, asking=True, lower=lower)]
    ctx = [m for c in context for m in mentions(c, asking=False, lower=lower)]
    names = [_name_at(toks, i, j)[0] for s in (*context, question) for toks in [_tokens(s)] for i, j in _names(toks, lower)]
    reading = PlaceReading(mentions=found + ctx, names=names)
    by_role = {role: [m.text for m in found + ctx if m.role == role] for role in Role}
    origins, ends = by_role[Role.ORIGIN], by_role[Role.DESTINATION]
    if origins and ends and origins[0] != ends[-1]:
        reading.start, reading.end = origins[0], ends[-1]
    reading.origin = origins[0] if origins else None
    near = [m.text for m in found if m.role == Role.NEAR]
    reading.landmark = near[0] if near else None
    reading.measured = any(m.role == Role.NEAR and m.cue.startswith("superlative") for m in found)
    inside = [m.text for m in found if m.role == Role.CONTAINER]
    reading.container = inside[0] if inside else None
    return reading


def _fuller(value: str | None, places: PlaceReading) -> str | None:
    """A clause rule's place replaced by the whole name the sentence gives it ("Department" ->
    "Department of CS", "reaching Room 121" -> "Room 121")."""
    if not value:
        return value
    low = value.lower()
    for m in places.mentions:
        name = m.text.lower()
        if name == low:
            return value
        if f" {low} " in f" {name} ":  # cut short
            return m.text
        extra = low[: -len(name)].split() if low.endswith(" " + name) else []
        if not extra and low.startswith(name + " "):
            extra = low[len(name) :].split()  # "Cafeteria heading": a word of the clause after it
        if extra and all(_cue_word(w) for w in extra):  # a governing word taken in
            return m.text
    return value


def _cue_word(word: str) -> bool:
    return word in STOP_WORDS or word.endswith(("ing", "ed"))


def indefinite(q: str, target_text: str) -> bool:
    """Is the target asked for with an indefinite determiner ("an extinguisher", "any bin")?"""
    head = re.escape(target_text.split(" ")[-1])
    return re.search(rf"\b(?:a|an|any|some)\s+(?:[\w-]+\s+){{0,3}}?{head}\b", q, re.IGNORECASE) is not None


def with_places(
    places: PlaceReading,
    found: Target | None,
    candidates: list[str],
    on_route: bool,
    start: str | None,
    end: str | None,
    sp: Spatial,
) -> tuple[Target | None, bool, str | None, str | None]:
    """What the clause rules read, completed by the places the sentence names (:mod:`.places`):
    a place the asker goes to or comes from is no target; an origin and a destination around some
    other thing make a route; a superlative measured from a place asks for the nearest to it."""
    named = {m.text.lower() for m in places.mentions}
    candidates = [re.sub(r"'s$", "", c) for c in candidates]
    own = re.sub(r"'s$", "", found.text).lower() if found is not None else ""
    origins = {m.text.lower() for m in places.mentions if m.role in (Role.ORIGIN, Role.NEAR)}
    if found is not None and found.kind == FIND and (own in origins or (places.route and own in named)):
        other = next((c for c in candidates if not any(c.lower() in n or n in c.lower() for n in named)), None)
        if other is not None:  # "Making my way to Room 243 ...; grab a fire extinguisher on the way"
            found = Target(other, FIND, context=found.context)
    asks_place = found is not None and found.text.lower() in named
    if not on_route and places.route and not asks_place:
        on_route, start, end = True, places.start, places.end
        sp.landmark = None if sp.landmark in (start, end) else sp.landmark
    elif on_route and not start and places.start and places.end and end and _fuller(end, places) == places.end:
        start = places.start  # "After West Walk I'm going to the Student Center Restroom"
    elif on_route and places.route and end and (_fuller(end, places) or "").lower() not in named:
        # the clause rule's end is no place the question names ("on the way to stash my yoghurt"):
        # the route is the one the named places make ("in the Cafeteria and then heading to Room 624")
        start, end = places.start, places.end
    start, end = _fuller(start, places), _fuller(end, places)
    sp.landmark, sp.start = _fuller(sp.landmark, places), _fuller(sp.start, places)
    if not on_route and places.measured and not asks_place:
        sp.nearest = 1.0  # "What sofa is the shortest walk from Room 143?"
        if found is not None and " with " in found.text:  # "the locker with the least distance from X"
            found = Target(found.text.split(" with ")[0], found.kind, found.need, found.context)
    if not on_route and not (sp.landmark or sp.start or start) and places.landmark and not asks_place:
        sp.landmark = places.landmark
    return found, on_route, start, end
