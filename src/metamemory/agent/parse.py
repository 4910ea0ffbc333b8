"""Rule-based parse of a spatial location question into an intent for the offline planner.

``parse_question`` never calls a model: it works in fixed stages over small tables of ordered regex
rules, each rule cutting the clause it recognises out of the question:

1. normalise (quotes, minus signs, whitespace; an all-capitals question is lower-cased);
2. take the stated position (``I am at [x, y, z]``, ``my position is x, y``) out as ``at``;
3. local questions: ``... Where am I?`` (things seen) and ``Which room has A, B and C?``;
4. pick the question sentence (the others are context: ``I'm going from A to B.``, ``My bicycle is
   broken.``, ``The license plate number is 3D93F.``);
5. cut route, direction, near-landmark and nearest clauses out of it;
6. what is left names the target, either an object (``Where is the red chair`` -> ``red chair``) or
   a need (``Where can I deposit my money`` -> ``place to deposit money``).

Conventions: landmarks and targets lose leading articles and possessives but keep their case and
attributes; list items (``things``) keep their articles. "between the two bus stops" gives
``start == end == "bus stop"``. A coordinate that is not introduced as the speaker's position
("the bench nearest to [3, 4]") is still the query position ``at``; the z of a 3-D position is
dropped. A question with a position and no other spatial clause is a ``nearest`` question.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from typing import Any

from ..errors import MetamemoryError

__all__ = ["ParsedQuestion", "QuestionError", "extract_position", "parse_question", "split_list"]


class QuestionError(MetamemoryError):
    """The question cannot be parsed at all (it is empty or not text)."""


@dataclass
class ParsedQuestion:
    text: str
    category: str  # "basic" | "local" | "global"
    intent: str  # find | nearest | on_route | near_landmark | direction | which_place | where_am_i
    target: str | None
    at: tuple[float, float] | None = None
    start: str | None = None
    end: str | None = None
    landmark: str | None = None
    direction: str | None = None
    things: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["at"] = list(self.at) if self.at is not None else None
        return d


_F = re.IGNORECASE

# ---- shared pieces ----------------------------------------------------------------------------

_NUM = r"[-+]?(?:\d+(?:\.\d+)?|\.\d+)"
_DIR = r"(?:north|south)[- ]?(?:east|west)|north|south|east|west"
_NEAR = (
    r"right\s+next\s+to|next\s+to|in\s+front\s+of|close\s+to|closest\s+to|nearest\s+to|near(?:\s+to)?|"
    r"beside|besides|behind|opposite(?:\s+to)?|across\s+from|adjacent\s+to|by\s+the\s+side\s+of|"
    r"alongside|outside(?:\s+of)?|around|nearby"
)
# where a landmark name ends: punctuation, a new clause, another spatial marker, or "to <verb>"
_END = (
    r"(?=\s*(?:[,;:?!]|\.(?!\d)|$)"
    r"|\s+(?:for|so|because|while|where|which|that(?!\s+(?:reads?|says?|said)\b)|who|when|if|then|please|or|but|"
    r"on\s+(?:my|our|the)\s+way|along\s+the\s+way|next\s+to|in\s+front\s+of|close\s+to|near|beside|behind)\b"
    rf"|\s+(?:(?:to|on|in)\s+the\s+)?(?:{_DIR})(?:ern)?(?:\s+(?:side|part))?\s+of\b"
    r"|\s+to\s+(?!(?:the|a|an)\b)(?-i:[a-z]))"
)
_LM = r"""(?:"[^"]*"|[^,;?!"])+?"""  # a landmark: lazy, cut by _END
_SELF = re.compile(
    r"^(?:me|us|here|myself|where\s+i\s+am(?:\s+(?:now|standing))?|(?:(?:my|our|the)\s+)?(?:current\s+)?"
    r"(?:position|location)|(?:my|our)\s+(?:place|spot)|this\s+(?:position|point|spot))$",
    _F,
)
_COLOURS = (
    r"black|white|red|green|blue|yellow|orange|purple|pink|brown|grey|gray|silver|gold|beige|navy|dark|light"
)

# ---- stated position ----------------------------------------------------------------------------

_COORD = (
    rf"[\[(]\s*(?P<b1>{_NUM})\s*,\s*(?P<b2>{_NUM})(?:\s*,\s*{_NUM})?\s*[\])]"
    rf"|x\s*[=:]\s*(?P<k1>{_NUM})\s*,?\s*y\s*[=:]\s*(?P<k2>{_NUM})(?:\s*,?\s*z\s*[=:]\s*{_NUM})?"
    rf"|(?<![\w.])(?P<u1>{_NUM})\s*,\s*(?P<u2>{_NUM})(?:\s*,\s*{_NUM})?(?![\w])"
)
_POS_LEAD = (
    r"(?:(?:i\s+am|i'm|we\s+are|we're)\s+(?:currently\s+|now\s+|right\s+now\s+)?"
    r"(?:located\s+|standing\s+|positioned\s+|sitting\s+|waiting\s+)?(?:at|in|on)\s+"
    r"|(?:my|our)\s+(?:current\s+)?(?:position|location|coordinates?|pose)\s*(?:is|are|:|=)?\s*(?:at\s+)?"
    r"|(?:current\s+)?(?:position|location)\s*[:=]\s*"
    r"|(?:(?:starting|start)\s+)?(?:from|at)\s+)"
)
_POS_STATED = re.compile(rf"{_POS_LEAD}(?:{_COORD})(?:\s+(?:now|currently|right\s+now))?", _F)
# a bare coordinate must be bracketed or x=/y= keyed; "1, 2" alone is too ambiguous
_POS_BARE = re.compile(
    rf"[\[(]\s*(?P<b1>{_NUM})\s*,\s*(?P<b2>{_NUM})(?:\s*,\s*{_NUM})?\s*[\])]"
    rf"|x\s*[=:]\s*(?P<k1>{_NUM})\s*,?\s*y\s*[=:]\s*(?P<k2>{_NUM})(?:\s*,?\s*z\s*[=:]\s*{_NUM})?",
    _F,
)

# ---- local questions ----------------------------------------------------------------------------

_WHERE_AM_I = re.compile(
    r"\b(?:where\s+am\s+i(?:\s+(?:now|right\s+now|currently|standing|located))?"
    r"|(?:(?:can|could|would|will)\s+you\s+|do\s+you\s+|please\s+)?"
    r"(?:tell\s+me|know|figure\s+out|guess|find\s+out|work\s+out)\s+where\s+i\s+am"
    r"|what\s+(?:place|room|area|location)\s+(?:is\s+this|am\s+i\s+in)"
    r"|which\s+(?:place|room|area|building|floor)\s+am\s+i\s+in)\b",
    _F,
)
_SEEN_RULES = [
    re.compile(p, _F)
    for p in (
        # "I see ...", "I'm standing where I can see ..."
        r"^(?:.*?\b)?(?:i|we)\s+(?:can\s+|could\s+)?(?:see|notice|spot|observe|am\s+seeing)\s+(?P<list>.+)$",
        r"^(?:(?:if|when|since|because)\s+)?there\s*(?:'s|is|are|'re)\s+(?P<list>.+)$",
        r"^(?:(?:if|when|since)\s+)?(?:i'm|i\s+am|we're|we\s+are)\s+(?:standing\s+|sitting\s+)?"
        r"(?:surrounded\s+by|next\s+to|near|beside|in\s+front\s+of|facing|looking\s+at)\s+(?P<list>.+)$",
        r"^(?:around|near|in\s+front\s+of|next\s+to|beside)\s+(?:me|us)\s*,?\s*"
        r"(?:there\s*(?:'s|is|are)|i\s+(?:can\s+)?see)?\s*(?P<list>.+)$",
        r"^[^:]*:\s*(?P<list>.+)$",
        r"^(?P<list>.+?)\s+(?:is|are)\s+(?:all\s+)?"
        r"(?:around|near|next\s+to|in\s+front\s+of|beside|visible|in\s+view)(?:\s+(?:me|us))?$",
    )
]
_AROUND_ME = re.compile(
    r"\s+(?:(?:all\s+)?around|near|next\s+to|in\s+front\s+of|beside|behind)\s+(?:me|us)$"
    r"|\s+(?:here|nearby|around)$",
    _F,
)

_PLACE = (
    r"(?:room|place|area|spot|corner|space|office|zone|location|hall|hallway|corridor|lab|laboratory|"
    r"section|part|region|building|floor|venue|site)s?"
)
_HAS = (
    r"(?:has|have|had|contains?|containing|with|featuring|features|includes?|including|"
    r"(?:is\s+|are\s+)?equipped\s+with|where\s+(?:there\s+)?(?:is|are)|where\s+(?:i|you|we)\s+can\s+(?:see|find))"
)
_PLACE_LEAD = (
    r"where\s+(?:is|are)(?:\s+there)?|where's|where\s+(?:can|could|do|would|might|should)\s+(?:i|we|one)\s+"
    r"(?:find|see|locate)|(?:help\s+me\s+)?find(?:\s+me)?|show\s+me|locate|take\s+me\s+to|is\s+there|are\s+there|"
    r"i(?:'m|\s+am)\s+looking\s+for"
)
_PLACE_NP = rf"(?P<place>(?:[\w-]+\s+){{0,2}}?{_PLACE})"
_WHICH_RULES = [
    re.compile(p, _F)
    for p in (
        rf"^(?:which|what)\s+{_PLACE_NP}\s+(?:(?:that|which)\s+)?{_HAS}\s+(?P<list>.+)$",
        rf"^in\s+(?:which|what)\s+{_PLACE_NP}\s+(?:can\s+(?:i|we|you)\s+(?:find|see)|is\s+there|are\s+there|"
        rf"do\s+(?:i|we|you)\s+see|are|is)\s+(?P<list>.+)$",
        rf"^(?:which|what)\s+{_PLACE_NP}\s+(?:is|are)\s+(?P<list>.+?)\s+in$",
        rf"^(?:{_PLACE_LEAD})\s+(?:(?:a|an|the|any|some)\s+)?{_PLACE_NP}\s+"
        rf"(?:(?:that|which)\s+)?{_HAS}\s+(?P<list>.+)$",
    )
]

# ---- global clauses -----------------------------------------------------------------------------

_MOVE = (
    r"(?:going|walking|heading|moving|travel(?:l)?ing|driving|riding|cycling|coming|"
    r"go|walk|head|move|get|travel|come)"
)
# "that is", "located" before a spatial clause belong to it
_ASIDE = r"(?:(?:that|which)\s+(?:is|are)\s+|located\s+|situated\s+|lying\s+)?"
_ROUTE_RULES = [
    re.compile(p, _F)
    for p in (
        rf"\b(?:on|along|during|in)\s+(?:the|my|our|a|your)\s+(?:route|way|path|walk|trip|journey|road)\s+"
        rf"(?:back\s+)?from\s+(?P<start>{_LM})\s+to\s+(?P<end>{_LM}){_END}",
        rf"\b(?:the\s+)?(?:route|way|path|road)\s+from\s+(?P<start>{_LM})\s+to\s+(?P<end>{_LM}){_END}",
        rf"\b(?:on|along)\s+(?:the|my|our|your)\s+(?:route|way|path|walk|trip|journey)\s+(?:back\s+)?"
        rf"(?:to|towards?)\s+(?P<end>{_LM}){_END}",
        rf"\ben\s+route\s+to\s+(?P<end>{_LM}){_END}",
        rf"\b{_ASIDE}between\s+(?:the\s+)?(?:two|2|both)\s+(?P<pair>{_LM}){_END}",
        rf"\b{_ASIDE}between\s+(?P<start>{_LM})\s+and\s+(?P<end>{_LM}){_END}",
        rf"\b(?:(?:when|while|as|if)\s+)?(?:i|we)(?:'m|'re|\s+am|\s+are)?\s+(?:[\w']+\s+){{0,3}}?{_MOVE}\s+"
        rf"(?:back\s+)?from\s+(?P<start>{_LM})\s+to\s+(?P<end>{_LM}){_END}",
        rf"\b(?:(?:when|while|as)\s+)?(?:i|we)(?:'m|'re|\s+am|\s+are)\s+(?:currently\s+|now\s+)?"
        rf"(?:on\s+my\s+way|heading|walking|going|headed)\s+(?:back\s+)?(?:to|towards?)\s+"
        rf"(?=the\b|room\b|(?-i:[A-Z0-9]))(?P<end>{_LM}){_END}",
        rf"\bfrom\s+(?P<start>{_LM})\s+to\s+(?P<end>{_LM}){_END}",
    )
]
_ON_THE_WAY = re.compile(r"\b(?:on|along)\s+(?:the|my|our)\s+(?:way|route)\b", _F)

_DIR_RULES = [
    re.compile(p, _F)
    for p in (
        rf"\b{_ASIDE}(?:(?:to|on|in|at|towards?)\s+the\s+)?"
        rf"(?P<dir>{_DIR})(?:ern|wards?)?(?:\s+(?:side|part|end|edge|corner|area|direction))?\s+of\s+"
        rf"(?P<landmark>{_LM}){_END}",
        rf"\b(?P<dir>{_DIR})(?:ern)?most\b",
        rf"\b{_ASIDE}(?:to|towards?|on|in|at)\s+(?:the|its|their)\s+(?P<dir>(?-i:{_DIR}))"
        r"(?:ern)?(?:\s+(?:side|part|end|direction))?(?=\s*(?:[,;:?!.]|$))",
        rf"\b(?:heading|going|walking|facing)\s+(?P<dir>(?-i:{_DIR}))(?:wards?)?\b",
    )
]
_NEAR_RULES = [
    # "the nearest restroom to the library": the superlative stays, "to the library" is the landmark
    re.compile(rf"\b(?P<keep>(?:nearest|closest)\s+[^,;?!]+?)\s+(?:to|from)\s+(?P<landmark>{_LM}){_END}", _F),
    re.compile(
        rf"\b{_ASIDE}(?:{_NEAR})\s+(?P<landmark>{_LM}){_END}",
        _F,
    ),
    # "From the library, where is ...": a route clause would have taken "from A to B" already
    re.compile(rf"^(?:starting\s+)?from\s+(?P<landmark>{_LM})\s*,", _F),
    # "I'm in Room 423. Where is ...": only a named place ("the ...", a capital, a number)
    re.compile(
        r"^(?:i'm|i\s+am|we're|we\s+are)\s+(?:currently\s+|now\s+|right\s+now\s+)?(?:standing\s+|sitting\s+)?"
        rf"(?:in|at|inside|by)\s+(?=the\b|(?-i:[A-Z0-9]))(?P<landmark>{_LM}){_END}",
        _F,
    ),
]
_NEAREST = re.compile(
    r"\b(?:(?:that|which)\s+(?:is|are)\s+)?(?:the\s+)?(?:nearest|closest)(?:\s+one)?(?=\s*(?:[,;:?!.]|$))"
    r"|\b(?:nearby|close\s+by|closeby|around\s+here|near\s+here|in\s+the\s+vicinity)\b",
    _F,
)
_NEAREST_WORD = re.compile(r"\b(?:nearest|closest)\b", _F)

# ---- what is sought -------------------------------------------------------------------------------

_POLITE = re.compile(
    r"^(?:(?:hey|hi|hello|ok|okay|excuse\s+me|sorry)(?:\s+robot)?\s*[,!.]?\s*|robot\s*[,:]\s*|please\s*,?\s*"
    r"|so\s*,?\s+|and\s+|but\s+|now\s*,\s*|also\s*,?\s+)+",
    _F,
)
_FIND, _NEED = "find", "need"
_OBJ_VERBS = r"find|locate|see|spot|get\s+hold\s+of|look\s+for|search\s+for|get\s+to|go\s+to\s+find"
_LEADS: list[tuple[str, re.Pattern[str]]] = [
    (kind, re.compile("^" + p, _F))
    for kind, p in (
        (
            _FIND,
            rf"where\s+(?:can|could|would|might|should|shall|do|may)\s+(?:i|we|one|you)\s+(?:{_OBJ_VERBS})\s+",
        ),
        (
            _FIND,
            r"where\s+(?:did|do|have|had)\s+(?:i|we|you)\s+(?:last\s+)?(?:put|leave|left|place|placed|park|parked|"
            r"store|stored|keep|kept|drop|dropped|see|seen|saw|hang|hung|set)\s+",
        ),
        (
            _FIND,
            r"(?:i\s+)?(?:forgot|forget|can't\s+remember|cannot\s+remember|don't\s+remember|do\s+not\s+remember|"
            r"don't\s+know|lost\s+track\s+of)\s+where\s+(?:i|we)\s+(?:last\s+)?(?:put|left|leave|parked|park|"
            r"placed|stored|kept|dropped|saw|hung|set)\s+",
        ),
        (_FIND, r"(?:i\s+)?(?:lost|misplaced|can't\s+find|cannot\s+find|can\s+not\s+find)\s+"),
        (
            _FIND,
            r"(?:can|could|would|will)\s+you\s+(?:please\s+)?(?:help\s+me\s+)?(?:find|locate|show\s+me|"
            r"tell\s+me\s+where|point\s+me\s+to|take\s+me\s+to|guide\s+me\s+to)\s+",
        ),
        (_FIND, r"(?:do\s+you\s+know|any\s+idea|(?:can|could)\s+you\s+tell\s+me)\s+where\s+"),
        (_FIND, r"(?:show|tell)\s+me\s+(?:where\s+)?(?:i\s+can\s+find\s+)?"),
        (_FIND, r"help\s+me\s+(?:to\s+)?(?:find|locate)\s+"),
        (
            _FIND,
            r"(?:find|locate|search\s+for|look\s+for|point\s+(?:me\s+)?to|take\s+me\s+to|guide\s+me\s+to|"
            r"lead\s+me\s+to|bring\s+me\s+to|navigate\s+to|go\s+to|get\s+me\s+to|direct\s+me\s+to)\s+(?:me\s+)?",
        ),
        (
            _FIND,
            r"(?:i'm|i\s+am)\s+(?:looking|searching)\s+for\s+|(?:i'm|i\s+am)\s+trying\s+to\s+(?:find|locate)\s+"
            r"|i\s+(?:need|want|would\s+like|'d\s+like)\s+to\s+(?:find|locate|see)\s+",
        ),
        (_FIND, r"(?:what|where)\s+(?:is|are|'s)\s+(?:the\s+)?(?:location|position|coordinates?)\s+of\s+"),
        (_FIND, r"how\s+(?:do|can|could|should)\s+(?:i|we)\s+(?:get|go)\s+to\s+"),
        (
            _NEED,
            r"(?:is|are)\s+there\s+(?:a\s+|an\s+|any\s+)?(?P<place>(?:[\w-]+\s+){0,2}?(?:place|spot|somewhere|"
            r"anywhere|area|room))\s+(?:where\s+.+?\s+(?:can|could|might|may)\s+|to\s+|for\s+)(?P<need>.+)",
        ),
        (
            _NEED,
            r"where\s+(?:can|could|would|might|should|shall|do|may)\s+(?:i|we|one|you)\s+"
            r"(?:go\s+(?:to\s+)?)?(?P<need>.*)",
        ),
        (_NEED, r"(?:i|we)\s+(?:need|want|would\s+like|'d\s+like|have|wish)\s+to\s+(?P<need>.+)"),
        (_FIND, r"where\s*(?:is|are|was|were|'s|'re)\s+(?:there\s+)?"),
        (_FIND, r"where\s+(?:could|would|might|may|can|will)\s+"),  # "where could the cat be"
        (_FIND, r"(?:is|are)\s+there\s+"),
        (_FIND, r"which\s+"),
        (_FIND, r"(?:i\s+(?:need|want|would\s+like|'d\s+like)|get\s+me|bring\s+me)\s+"),
        (_FIND, r"where\s+"),
    )
]
_VAGUE_NEED = re.compile(
    r"^(?:go|be|do\s+(?:that|it|this|so)|go\s+(?:for\s+)?(?:that|it|this|now|there)|)$", _F
)
_LEAD_DET = re.compile(
    r"^(?:(?:the|a|an|some|any|my|our|your|his|her|their|this|that|these|those|"
    r"nearest|closest|nearby|there)\s+)+",
    _F,
)
_TRAIL = re.compile(
    r"(?:\s+(?:located(?:\s+at)?|situated|placed|positioned|now|right\s+now|please|exactly|currently|again|"
    r"is|are|was|were|be|at|in|here|there|then|somewhere|anywhere|that\s+is|which\s+is))+$",
    _F,
)
_POSSESSIVE = re.compile(r"\b(?:my|our|your)\s+", _F)
_SUBJECT = re.compile(
    r"^(?:my|our|the|a|an)\s+(?P<np>[\w' -]+?)\s+(?:is|are|was|were|has|have|had|got|gets|needs?|broke|keeps?|"
    r"won't|doesn't|does\s+not|stopped|seems?)\b",
    _F,
)
_PRONOUN = re.compile(r"\b(?:it|them|they)\b", _F)
_ATTRIBUTE = re.compile(
    r"^(?:the|its|their|his|her)\s+(?P<attr>(?:[\w-]+\s+){0,3}?(?:number|plate|colou?r|brand|model|label|name|"
    r"size|logo|sticker|tag|shape|make))\s+(?:is|are|was|reads|says)\s+(?P<val>.+)$",
    _F,
)
_FALLBACK_WORDS = re.compile(
    r"^(?:(?:what|where|which|who|how|is|are|was|were|can|could|do|does|did|would|will|please|tell|me|about|"
    r"show|there|i|you|we)\b\s*)+",
    _F,
)


# ---- helpers ----------------------------------------------------------------------------------------


def _normalise(text: str) -> str:
    text = text.translate(
        str.maketrans({"\u2019": "'", "\u2018": "'", "\u201c": '"', "\u201d": '"', "\u2212": "-"})
    )
    text = re.sub(r"[\u2013\u2014](?=\d)", "-", text)
    return re.sub(r"\s+", " ", text).strip()


def _strip_punct(s: str) -> str:
    """Without surrounding punctuation; quotes go only when unbalanced ("reads 'EXIT'" keeps its)."""
    s = s.strip(" \t,;:.?!")
    for quote in "\"'":
        if len(s) > 1 and s[0] == s[-1] == quote:
            s = s[1:-1]
        if s.count(quote) % 2:
            s = s.strip(quote)
    return s.strip(" \t,;:.?!")


def _clean_np(s: str) -> str:
    """A noun phrase without leading articles/possessives/superlatives or trailing filler words."""
    s = _strip_punct(s)
    prev = None
    while prev != s:
        prev = s
        s = _strip_punct(_TRAIL.sub("", _LEAD_DET.sub("", s)))
    return re.sub(r"\s+", " ", s)


def _landmark(s: str | None) -> str | None:
    if s is None:
        return None
    s = _clean_np(s)
    return None if not s or _SELF.match(s) else s


def _singular(s: str) -> str:
    """'bus stops' -> 'bus stop', 'benches' -> 'bench', 'libraries' -> 'library' (the last word only)."""
    head, _, last = s.rpartition(" ")
    low = last.lower()
    if low.endswith("ies") and len(low) > 4:
        last = last[:-3] + "y"
    elif re.search(r"(?:ch|sh|ss|x)es$", low):
        last = last[:-2]
    elif low.endswith("s") and not low.endswith("ss"):
        last = last[:-1]
    return f"{head} {last}" if head else last


def split_list(s: str) -> list[str]:
    """'a red chair, a green chair, and a black sofa' -> three items (articles kept).

    Colour pairs ("black and white cat") are not split.
    """
    s = re.sub(rf"\b({_COLOURS})\s+and\s+({_COLOURS})\b", "\\1\0and\0\\2", s, flags=_F)
    parts = re.split(
        r"\s*,\s*(?:and\s+|as\s+well\s+as\s+|plus\s+|along\s+with\s+)?"
        r"|\s+(?:and|as\s+well\s+as|plus|along\s+with|together\s+with|&)\s+",
        s,
        flags=_F,
    )
    items = []
    for p in parts:
        p = re.sub(r"^(?:both|also|and|either)\s+", "", _strip_punct(p.replace("\0", " ")), flags=_F)
        if p:
            items.append(p)
    return items


def _join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _sentences(text: str) -> list[str]:
    out = []
    for s in re.split(r"(?<=[.?!])\s+", text):
        s = _POLITE.sub("", s.strip(" ,;:"))
        if _strip_punct(s):
            out.append(s)
    return out


def extract_position(text: str) -> tuple[tuple[float, float] | None, str]:
    """The query position and the text without it.

    "I am at [x, y, z]" clauses are cut out; a coordinate that is not introduced as the speaker's
    position becomes "my position", so that "nearest to [3, 4]" still reads as a clause.
    """

    def xy(m: re.Match[str]) -> tuple[float, float]:
        for a, b in (("b1", "b2"), ("k1", "k2"), ("u1", "u2")):
            if m.groupdict().get(a) is not None:
                return float(m.group(a)), float(m.group(b))
        raise AssertionError("coordinate regex matched without numbers")  # pragma: no cover

    m = _POS_STATED.search(text)
    if m:
        return xy(m), (text[: m.start()] + text[m.end() :]).strip()
    m = _POS_BARE.search(text)
    if m:
        return xy(m), (text[: m.start()] + "my position" + text[m.end() :]).strip()
    return None, text


def _cut(pattern: re.Pattern[str], s: str, keep: str = "") -> tuple[re.Match[str] | None, str]:
    m = pattern.search(s)
    if not m:
        return None, s
    return m, re.sub(r"\s+", " ", s[: m.start()] + (" " + keep + " " if keep else " ") + s[m.end() :]).strip()


# ---- stages -----------------------------------------------------------------------------------------


def _where_am_i(text: str) -> list[str] | None:
    """Things seen, when the question is "... where am I?"; None when it is not."""
    if not _WHERE_AM_I.search(text):
        return None
    rest = _WHERE_AM_I.sub(" . ", text)
    seen: list[str] = []  # lists introduced by "I see", "there are", ...
    other: list[str] = []  # pieces without such a phrase, used only when there is no such list
    for piece in re.split(r"(?<=[.?!])\s+|\s*[?!;]\s*|\.\s", rest):
        piece = _POLITE.sub("", _strip_punct(piece))
        piece = re.sub(r"^(?:(?:and|so|if|when|now|but)\b\s*)+", "", piece, flags=_F)
        if not piece:
            continue
        m = next((m for m in (rule.match(piece) for rule in _SEEN_RULES) if m), None)
        (seen if m else other).append(_AROUND_ME.sub("", _strip_punct(m.group("list") if m else piece)))
    return [thing for piece in (seen or other) for thing in split_list(piece)]


def _which_place(sentence: str) -> tuple[str, list[str]] | None:
    s = _strip_punct(sentence)
    for rule in _WHICH_RULES:
        m = rule.match(s)
        if m:
            things = split_list(m.group("list"))
            if things:
                return _clean_np(m.group("place")), things
    return None


def _route(q: str, context: list[str]) -> tuple[bool, str | None, str | None, str]:
    """(found, start, end, question without the route clause); context sentences are searched too."""
    for where in ("question", "context"):
        for s in [q] if where == "question" else context:
            for rule in _ROUTE_RULES:
                m, rest = _cut(rule, s)
                if m is None:
                    continue
                if m.groupdict().get("pair"):
                    start = end = _singular(_clean_np(m.group("pair")))
                else:
                    start, end = _landmark(m.groupdict().get("start")), _landmark(m.group("end"))
                if where == "question":
                    q = rest
                return True, start, end, _cut(_ON_THE_WAY, q)[1]
    return False, None, None, q


def _direction(q: str) -> tuple[str | None, str | None, str]:
    for rule in _DIR_RULES:
        m, rest = _cut(rule, q)
        if m:
            d = m.group("dir").lower().replace(" ", "-")
            if "-" not in d and len(d) > 5:
                d = d[:5] + "-" + d[5:]
            return d, _landmark(m.groupdict().get("landmark")), rest
    return None, None, q


def _near(q: str) -> tuple[str | None, bool, str]:
    """(landmark, the landmark is the speaker, question without the clause)."""
    for rule in _NEAR_RULES:
        m = rule.search(q)
        if not m:
            continue
        raw = _clean_np(m.group("landmark"))
        keep = m.groupdict().get("keep") or ""
        rest = _cut(rule, q, keep)[1]
        if _SELF.match(raw):
            return None, True, rest
        if raw:
            return raw, False, rest
    return None, False, q


@dataclass
class _Spatial:
    direction: str | None = None
    landmark: str | None = None
    nearest: bool = False


def _spatial(s: str, sp: _Spatial) -> str:
    """Cut direction, near-landmark and nearest clauses out of ``s`` into ``sp`` (set fields stay)."""
    direction, landmark, s = _direction(s)
    near_landmark, near_self, s = _near(s)
    sp.direction = sp.direction or direction
    sp.landmark = sp.landmark or landmark or near_landmark
    sp.nearest = sp.nearest or near_self or bool(_NEAREST.search(s) or _NEAREST_WORD.search(s))
    return _cut(_NEAREST, s)[1]


def _target(q: str) -> str | None:
    """The target of a question sentence (None when it names nothing, e.g. "Where should I go?")."""
    s = _strip_punct(_POLITE.sub("", q)) + " "  # leads end in whitespace: "Where is " names nothing
    for kind, rule in _LEADS:
        m = rule.match(s)
        if not m:
            continue
        if kind == _FIND:
            t = _clean_np(s[m.end() :])
            return t or None
        need = _clean_np(_POSSESSIVE.sub("", m.group("need")))
        if _VAGUE_NEED.match(need):
            return None
        place = m.groupdict().get("place")
        place = _clean_np(place) if place and place.lower() not in ("somewhere", "anywhere") else "place"
        return f"{place} to {need}"
    return None


def _object_list(q: str) -> list[str]:
    """The items after a find lead, articles kept ("a chair, a table and a lamp")."""
    s = _strip_punct(_POLITE.sub("", q)) + " "
    for kind, rule in _LEADS:
        m = rule.match(s)
        if m:
            return split_list(_TRAIL.sub("", s[m.end() :].strip())) if kind == _FIND else []
    return []


def _resolve(target: str, context: list[str]) -> str:
    """Replace "it"/"them" by what a context sentence talks about; add stated attributes."""
    for c in context:
        c = _strip_punct(c)
        m = _SUBJECT.match(c)
        ante = _clean_np(m.group("np")) if m else None
        if ante is None:
            t = _target(c)
            ante = t if t and " to " not in t else None
        if ante and _PRONOUN.search(target):
            target = _PRONOUN.sub(ante, target, count=1)
            break
    for c in context:
        m = _ATTRIBUTE.match(_strip_punct(c))
        if m:
            target += f" with {m.group('attr').lower()} {_strip_punct(m.group('val'))}"
    return target


def _fallback(text: str) -> str:
    """The question's noun phrase when no rule named one ("" when there is none)."""
    s = _clean_np(_FALLBACK_WORDS.sub("", _strip_punct(text)))
    return "" if _SELF.match(s) else s


def _pick_question(sentences: list[str]) -> int:
    for i in range(len(sentences) - 1, -1, -1):
        if any(rule.match(_strip_punct(sentences[i])) for _, rule in _LEADS):
            return i
    for i in range(len(sentences) - 1, -1, -1):
        if sentences[i].endswith("?"):
            return i
    return len(sentences) - 1


def parse_question(text: str) -> ParsedQuestion:
    """Parse a location question into intent, target, landmarks, position, direction and things."""
    if not isinstance(text, str):
        raise QuestionError(
            f"question must be text, got {type(text).__name__}; pass the question as a string"
        )
    norm = _normalise(text)
    if not _strip_punct(norm):
        raise QuestionError("question is empty; ask e.g. 'Where is the nearest vending machine?'")
    letters = [c for c in norm if c.isalpha()]
    work = norm.lower() if len(letters) > 3 and all(c.isupper() for c in letters) else norm
    at, work = extract_position(work)

    def result(category: str, intent: str, target: str | None, **kw: Any) -> ParsedQuestion:
        return ParsedQuestion(text=text, category=category, intent=intent, target=target, at=at, **kw)

    things = _where_am_i(work)
    if things is not None:
        target = "place with " + _join(things) if things else "current place"
        return result("local", "where_am_i", target, things=things)
    sentences = _sentences(work) or [work]
    for s in reversed(sentences):
        place = _which_place(s)
        if place:
            return result("local", "which_place", f"{place[0]} with {_join(place[1])}", things=place[1])

    qi = _pick_question(sentences)
    q, context = sentences[qi], sentences[:qi] + sentences[qi + 1 :]
    on_route, start, end, q = _route(q, context)
    sp = _Spatial()
    if not on_route:  # "on the way" with no route named: nearest from where the asker is
        way, q = _cut(_ON_THE_WAY, q)
        sp.nearest = way is not None
    q = _spatial(q, sp)
    target = _target(q)
    for i, c in enumerate(context):
        c = _spatial(c, sp)  # the question's own clauses came first and win
        if target is None:  # "I need to print a poster. Where should I go?"
            target = _target(c)
        context[i] = c
    if target:
        target = _resolve(target, context)
    else:  # nothing matched: the bare noun phrase, else the question itself (never empty)
        target = _fallback(q) or _fallback(work) or _strip_punct(norm) or norm
    if not (on_route or sp.direction or sp.landmark or sp.nearest or at) and "," in target:
        things = _object_list(q)  # "Where can I find a chair, a table and a lamp?": one place shows all
        if len(things) > 2:
            return result("local", "which_place", "place with " + _join(things), things=things)
    direction, landmark = sp.direction, sp.landmark

    if on_route:
        intent = "on_route"
    elif direction:
        intent = "direction"
    elif landmark:
        intent = "near_landmark"
    elif sp.nearest or at is not None:
        intent = "nearest"
    else:
        intent = "find"
    category = "basic" if intent == "find" else "global"
    return result(category, intent, target, start=start, end=end, landmark=landmark, direction=direction)
