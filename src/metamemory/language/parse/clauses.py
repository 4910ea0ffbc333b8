"""Spatial clauses cut out of a question: routes, directions, landmarks, "nearest"."""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..words import asks_nearest
from .common import DIR, END, LM, NEAR, SELF, F, clean_np, cut, landmark, singular

# a named place in a lower-case question: "the library", "room 423", or a capitalised name
_NAMED = r"(?=the\b|(?-i:[A-Z0-9])|[a-z]+\s+\d)"
_MOVE = (
    r"(?:going|walking|heading|moving|travel(?:l)?ing|driving|riding|cycling|coming|"
    r"go|walk|head|move|get|travel|come)"
)
# "that is", "located" before a spatial clause belong to it
_ASIDE = r"(?:(?:that|which)\s+(?:is|are)\s+|located\s+|situated\s+|lying\s+)?"
_ROUTE_RULES = [
    re.compile(p, F)
    for p in (
        rf"\b(?:on|along|during|in)\s+(?:the|my|our|a|your)\s+(?:route|way|path|walk|trip|journey|road)\s+"
        rf"(?:back\s+)?from\s+(?P<start>{LM})\s+to\s+(?P<end>{LM}){END}",
        rf"\b(?:the\s+)?(?:route|way|path|road)\s+from\s+(?P<start>{LM})\s+to\s+(?P<end>{LM}){END}",
        rf"\b(?:on|along)\s+(?:the|my|our|your)\s+(?:route|way|path|walk|trip|journey)\s+(?:back\s+)?"
        rf"(?:to|towards?)\s+(?P<end>{LM}){END}",
        rf"\ben\s+route\s+to\s+(?P<end>{LM}){END}",
        rf"\b{_ASIDE}between\s+(?:the\s+)?(?:two|2|both)\s+(?P<pair>{LM}){END}",
        rf"\b{_ASIDE}between\s+(?P<start>{LM})\s+and\s+(?P<end>{LM}){END}",
        rf"\b(?:(?:when|while|as|if)\s+)?(?:i|we)(?:\s+am|\s+are)?\s+(?:[\w']+\s+){{0,3}}?{_MOVE}\s+"
        rf"(?:back\s+)?from\s+(?P<start>{LM})\s+to\s+(?P<end>{LM}){END}",
        # "I'm heading to the Library from Room 221", "Heading to X from Y - where ..."
        rf"(?:\b(?:i|we)\s+(?:am|are)\s+|^|\band\s+)(?:currently\s+|now\s+|just\s+)?"
        rf"(?:on\s+my\s+way|heading|walking|going|headed|driving|walk|go|head)\s+(?:back\s+)?(?:over\s+)?"
        rf"(?:to|towards?)\s+{_NAMED}(?P<end>{LM})\s+from\s+(?P<start>{LM}){END}",
        rf"(?:\b(?:(?:when|while|as)\s+)?(?:i|we)(?:\s+am|\s+are)\s+|^|\band\s+)(?:currently\s+|now\s+|just\s+)?"
        rf"(?:on\s+my\s+way|heading|walking|going|headed)\s+(?:back\s+)?(?:over\s+)?(?:to|towards?)\s+"
        rf"{_NAMED}(?P<end>{LM}){END}",
        rf"\bfrom\s+(?P<start>{LM})\s+to\s+(?P<end>{LM}){END}",
        # "I'm leaving the CS Pantry for the Library"
        rf"\b(?:leaving|left|leave|heading\s+out\s+of)\s+{_NAMED}(?P<start>{LM})\s+for\s+{_NAMED}(?P<end>{LM}){END}",
        # "on the way over to Room 243 from the West Walk": after a word of going, "to B from A"
        rf"\b(?:way|route|path|walk|trip|journey|heading|going|walking|headed)\b(?!\s+(?:me|us)\b)[^,;?!]*?"
        rf"\bto\s+(?!(?:the\s+)?(?:nearest|closest)\b){_NAMED}"
        rf"(?P<end>{LM})\s+from\s+(?P<start>{LM}){END}",
    )
]
_ON_THE_WAY = re.compile(r"\b(?:(?:on|along)\s+(?:the|my|our)\s+(?:way|route)|en\s+route)\b", F)

_DIR_RULES = [
    re.compile(p, F)
    for p in (
        rf"\b{_ASIDE}(?:(?:to|on|in|at|towards?)\s+the\s+)?"
        rf"(?P<dir>{DIR})(?:ern|wards?)?(?:\s+(?:side|part|end|edge|corner|area|direction))?\s+of\s+"
        rf"(?P<landmark>{LM}){END}",
        rf"\b(?P<dir>{DIR})(?:ern)?most\b",
        rf"\b{_ASIDE}(?:to|towards?|on|in|at)\s+(?:the|its|their)\s+(?P<dir>(?-i:{DIR}))"
        r"(?:ern)?(?:\s+(?:side|part|end|direction))?(?=\s*(?:[,;:?!.]|$))",
        rf"\b(?:heading|going|walking|facing)\s+(?P<dir>(?-i:{DIR}))(?:wards?)?\b",
    )
]
#: (role, rule): "landmark" clauses say where the thing is, "start" clauses where the asker is
_NEAR_RULES: list[tuple[str, re.Pattern[str]]] = [
    # "the nearest restroom to the library": the superlative stays, "to the library" is the landmark
    # (not "the closest place to sit": a landmark is a name, the speaker, or starts with an article)
    (
        "landmark",
        re.compile(
            rf"\b(?P<keep>(?:nearest|closest)\s+[^,;?!]+?)\s+to\s+"
            rf"(?=the\b|an?\b|my\b|me\b|us\b|here\b|where\b|(?-i:[A-Z0-9\[(])|[a-z]+\s+\d)(?P<landmark>{LM}){END}",
            F,
        ),
    ),
    # "the nearest bench from the Student Center": where the asker starts
    (
        "start",
        re.compile(
            rf"\b(?P<keep>(?:nearest|closest)\s+[^,;?!]+?)\s+from\s+"
            rf"(?=the\b|an?\b|my\b|me\b|us\b|here\b|where\b|(?-i:[A-Z0-9\[(])|[a-z]+\s+\d)(?P<landmark>{LM}){END}",
            F,
        ),
    ),
    # "the table nearest the chess table"
    ("landmark", re.compile(rf"\b(?P<keep>nearest|closest)\s+(?=the\s|(?-i:[A-Z][a-z]*\s+\d))(?P<landmark>{LM}){END}", F)),
    # "by" names a landmark only before a name ("by Room 121", "by the Library sign"), not "by the window"
    (
        "landmark",
        re.compile(
            rf"\b{_ASIDE}(?:{NEAR}|by(?=\s+(?:(?:the\s+)?(?-i:[A-Z0-9])|[a-z]+\s+\d|the\s+sign\b)))\s+(?P<landmark>{LM}){END}",
            F,
        ),
    ),
    # "which bench is right by the hydrant": "by" after a copula is locative
    (
        "landmark",
        re.compile(
            rf"\b(?:is|are|was|were)\s+(?:right\s+|just\s+|somewhere\s+|over\s+)?by\s+"
            rf"(?P<landmark>{LM}){END}",
            F,
        ),
    ),
    # "From the library, where is ...": a route clause would have taken "from A to B" already
    ("start", re.compile(rf"^(?:starting\s+)?from\s+(?P<landmark>{LM})\s*,", F)),
    # "I'm in Room 423. Where is ...": only a named place ("the ...", a capital, a number)
    (
        "start",
        re.compile(
            r"^(?:i\s+am|we\s+are)\s+(?:currently\s+|now\s+|right\s+now\s+|just\s+)?(?:standing\s+|sitting\s+|"
            r"waiting\s+(?:for\s+[\w\s]+?\s+)?|working\s+|stuck\s+)?"
            rf"(?:in|at|inside|by)\s+{_NAMED}(?P<landmark>{LM}){END}",
            F,
        ),
    ),
    # "I just left the Library.", "I'm coming out of the Gym": a place the asker is at (or just was)
    (
        "start",
        re.compile(
            r"^(?:i|we)\s+(?:am\s+|are\s+)?(?:just\s+)?(?:left|leaving|came\s+out\s+of|coming\s+out\s+of|"
            rf"walked\s+out\s+of|exited|got\s+out\s+of)\s+{_NAMED}(?P<landmark>{LM}){END}",
            F,
        ),
    ),
]
NEAREST = re.compile(
    r"\b(?:(?:that|which)\s+(?:is|are)\s+)?(?:the\s+)?(?:nearest|closest)(?:\s+one)?(?=\s*(?:[,;:?!.]|$))"
    r"|\b(?:nearby|close\s+by|closeby|near\s+here|in\s+the\s+vicinity)\b",
    F,
)
_NEAREST_WORD = re.compile(r"\b(?:nearest|closest)\b", F)


def route(q: str, context: list[str]) -> tuple[bool, str | None, str | None, str]:
    """(found, start, end, question without the route clause); context sentences are searched too."""
    for where in ("question", "context"):
        for s in [q] if where == "question" else context:
            for rule in _ROUTE_RULES:
                m, rest = cut(rule, s)
                if m is None:
                    continue
                if m.groupdict().get("pair"):
                    start = end = singular(clean_np(m.group("pair")))
                else:
                    start, end = landmark(m.groupdict().get("start")), landmark(m.group("end"))
                if where == "question":
                    q = rest
                return True, start, end, cut(_ON_THE_WAY, q)[1]
    return False, None, None, q


def _direction(q: str) -> tuple[str | None, str | None, str]:
    for rule in _DIR_RULES:
        m, rest = cut(rule, q)
        if m:
            d = m.group("dir").lower().replace(" ", "-")
            if "-" not in d and len(d) > 5:
                d = d[:5] + "-" + d[5:]
            return d, landmark(m.groupdict().get("landmark")), rest
    return None, None, q


def _near(q: str) -> tuple[str | None, str, bool, str]:
    """(place, its role "landmark" or "start", the place is the speaker, question without the clause)."""
    for role, rule in _NEAR_RULES:
        m = rule.search(q)
        if not m:
            continue
        raw = clean_np(m.group("landmark"))
        keep = m.groupdict().get("keep") or ""
        rest = cut(rule, q, keep)[1]
        if SELF.match(raw):
            return None, role, True, rest
        named = landmark(raw)
        if named:
            return named, role, False, rest
    return None, "landmark", False, q


#: places too generic to locate a thing by ("the stairs in the building")
_GENERIC_PLACES = re.compile(
    r"^(?:building|room|area|place|spot|floor|hallway|corridor|campus|street|road|way|side|inside|outside|"
    r"middle|center|centre|corner|here|there)s?$",
    F,
)


def place_in(sentence: str) -> str | None:
    """The named place a sentence mentions with "in"/"at"/"inside" ("... in the Gym"), if any."""
    for m in re.finditer(rf"\b(?:in|at|inside)\s+(?=(?:the\s+)?(?-i:[A-Z0-9])|[a-z]+\s+\d)(?P<place>{LM}){END}", sentence, F):
        name = place_of(f"in {m.group('place')}")
        if name:
            return name
    return None


def place_of(context: str) -> str | None:
    """The named place a target's context puts it in: "in the Cafeteria", "at Room 146", "from
    the Gym"; None for a generic place ("in the building") or any other context."""
    m = re.match(r"^(?:in|at|inside|from|within)\s+(?P<place>.+)$", context.strip(), F)
    if not m:
        return None
    name = landmark(m.group("place"))
    if not name or _GENERIC_PLACES.match(name.split(" ")[-1]) and not re.search(r"\d|(?-i:[A-Z])", name):
        return None
    return name


#: places that say nowhere in particular: another clause may name the place
_VAGUE_PLACES = frozenset(["somewhere", "anywhere", "everywhere", "someplace", "here", "there"])
#: a clause's subject, never the start of a place's name
_SUBJECTS = frozenset(["i", "we", "you", "he", "she", "they", "it"])


@dataclass
class Spatial:
    """What the spatial clauses of a question say; set fields are kept (the question's own win)."""

    direction: str | None = None
    landmark: str | None = None
    start: str | None = None  # where the asker says they are ("I'm in Room 423")
    nearest: float = 0.0  # confidence that the question asks for the nearest one


def spatial(s: str, sp: Spatial) -> str:
    """Cut direction, near-landmark and nearest clauses out of ``s`` into ``sp``."""
    direction, direction_landmark, s = _direction(s)
    before = s
    place, role, near_self, s = _near(s)
    if place and place.lower() in _VAGUE_PLACES:  # "lying around somewhere close to Room 143": the next one
        place, role, near_self, s = _near(s)
    if place and place.split(" ")[0].lower() in _SUBJECTS:  # "a microwave nearby I could pop out to"
        place, role = None, None
    sp.direction = sp.direction or direction
    near_landmark = place if role == "landmark" else None
    sp.landmark = sp.landmark or direction_landmark or near_landmark
    if role == "start" and place:
        sp.start = sp.start or place
    superlative = near_landmark is not None and bool(_NEAREST_WORD.search(before))  # "closest to the ATM"
    if _NEAREST_WORD.search(s) or near_self or superlative or asks_nearest(s):
        sp.nearest = max(sp.nearest, 1.0)
    elif NEAREST.search(s):
        sp.nearest = max(sp.nearest, 0.8)  # "nearby", "close by": near, said loosely
    return cut(NEAREST, s)[1]


def on_the_way(q: str) -> tuple[bool, str]:
    """ "on the way" with no route named: the nearest from where the asker is."""
    way, rest = cut(_ON_THE_WAY, q)
    return way is not None, rest
