"""Regex pieces and small text helpers shared by the parser's stages."""

from __future__ import annotations

import re

from ...compass import DIRECTION_WORD
from ..chunk import noun_phrase
from ..words import AUXILIARIES, COLOUR_SHADES, PRONOUNS, TIME_WORDS, WH_WORDS
from ..words import COLOURS as LEXICON_COLOURS
from ..words import singular as singular_word

F = re.IGNORECASE

NUM = r"[-+]?(?:\d+(?:\.\d+)?|\.\d+)"
DIR = DIRECTION_WORD
NEAR = (
    r"right\s+next\s+to|next\s+to|in\s+front\s+of|close\s+to|closest\s+to|nearest\s+to|near(?:\s+to)?|"
    r"beside|besides|behind|opposite(?:\s+to)?|across\s+from|adjacent\s+to|by\s+the\s+side\s+of|"
    r"alongside|outside(?:\s+of)?|around(?!\s+(?:here|with|for|to|of|in|on|at|that|where)\b)|nearby"
)
# where a landmark name ends: punctuation, a new clause, another spatial marker, or "to <verb>"
END = (
    r"(?=\s*(?:[,;:?!\u2013\u2014]|--|\s-\s|\.(?!\d)|$)"
    r"|\s+(?:for(?!\s+(?:the\s+)?(?-i:[A-Z]))|so|because|while|where|which|that(?!\s+(?:reads?|says?|said)\b)|"
    r"who|when|if|then|please|or|but|"
    r"on\s+(?:my|our|the)\s+way|along\s+the\s+way|next\s+to|in\s+front\s+of|close\s+to|near|beside|behind)\b"
    rf"|\s+(?:(?:to|on|in)\s+the\s+)?(?:{DIR})(?:ern)?(?:\s+(?:side|part))?\s+of\b"
    r"|\s+to\s+(?!(?:the|a|an)\b)(?-i:[a-z]))"
)
LM = r"""(?:"[^"]*"|[^,;?!"])+?"""  # a landmark: lazy, cut by END
SELF = re.compile(
    r"^(?:me|us|here|myself|where\s+i\s+am(?:\s+(?:now|standing))?|(?:(?:my|our|the)\s+)?(?:current\s+)?"
    r"(?:position|location)|(?:my|our)\s+(?:place|spot)|this\s+(?:position|point|spot))$",
    F,
)
#: a colour word or shade, as a regex alternation built from the lexicon
COLOURS = "|".join(sorted(LEXICON_COLOURS | COLOUR_SHADES, key=lambda w: (-len(w), w)))
POLITE = re.compile(
    r"^(?:(?:hey|hi|hello|ok|okay|excuse\s+me|sorry|um+|uh+|well|so|oh)\b(?:\s+(?:robot|there))?\s*[,!.]?\s*"
    r"|robot\s*[,:]\s*|please\s*,?\s*|so\s*,?\s+|and\s+|but\s+|now\s*,\s*|also\s*,?\s+)+",
    F,
)
LEAD_DET = re.compile(
    r"^(?:(?:the|a|an|some|any|my|our|your|his|her|their|this|that|these|those|"
    r"nearest|closest|nearby|there)\s+)+",
    F,
)
TRAIL = re.compile(
    r"(?:\s+(?:located(?:\s+at)?|situated|placed|positioned|now|right\s+now|please|exactly|currently|again|"
    r"is|are|was|were|be|at|in|here|there|then|somewhere|anywhere|that\s+is|which\s+is|earlier|before|"
    r"for\s+me|for\s+us|if\s+you\s+(?:can|could|remember|know)|thanks|thank\s+you))+$",
    F,
)


def strip_punct(s: str) -> str:
    """Without surrounding punctuation; quotes go only when unbalanced ("reads 'EXIT'" keeps its)."""
    s = s.strip(" \t,;:.?!")
    for quote in "\"'":
        if len(s) > 1 and s[0] == s[-1] == quote:
            s = s[1:-1]
        if s.count(quote) % 2:
            s = s.strip(quote)
    return s.strip(" \t,;:.?!")


def clean_np(s: str) -> str:
    """A phrase without leading articles/possessives/superlatives or trailing filler words."""
    s = strip_punct(s)
    prev = None
    while prev != s:
        prev = s
        s = strip_punct(TRAIL.sub("", LEAD_DET.sub("", s)))
    return re.sub(r"\s+", " ", s)


def thing(s: str) -> str:
    """The noun phrase a piece of text names ("the green sofa you passed" -> "green sofa")."""
    phrase = noun_phrase(s)
    return phrase.text if phrase is not None else clean_np(s)


def landmark(s: str | None) -> str | None:
    """A landmark's name, or None when it is the speaker ("near me") or empty."""
    if s is None:
        return None
    s = clean_np(s)
    if not s or SELF.match(s):
        return None
    named = thing(s)
    if not named or SELF.match(named) or named.split(" ")[-1].lower() in TIME_WORDS:
        return None  # the speaker, or a time ("around for an hour")
    # "the EE Lounge with my study group": a named place ends where its name does
    name, sep, _ = named.partition(" with ")
    if sep and name[:1].isupper() and all(w[:1].isupper() or w.isdigit() for w in name.split()):
        return name
    return named


def singular(s: str) -> str:
    """'bus stops' -> 'bus stop' (the last word only; case kept)."""
    head, _, last = s.rpartition(" ")
    base = singular_word(last)
    if base != last.lower():
        last = last[: len(base)] if last.lower().startswith(base) else base
    return f"{head} {last}" if head else last


#: "what do I use to put out a fire", "what should we grab to ...": asks for the thing that meets a
#: need (whatever the verb), so where one is
INSTRUMENT_NEED = r"what\s+(?:do|can|could|should|would|might|shall)\s+(?:i|we)\s+[\w-]+(?:\s+(?:for|with))?\s+to\s+"


def split_list(s: str) -> list[str]:
    """'a red chair, a green chair, and a black sofa' -> ['red chair', 'green chair', 'black sofa'].

    Each item is reduced to its noun phrase ("a barrier all together" -> "barrier"); colour pairs
    ("black and white cat") are not split.
    """
    return [named for named in map(_item, list_parts(s)) if named]


def list_parts(s: str) -> list[str]:
    """The pieces of a list, split at its commas and conjunctions (colour pairs kept whole)."""
    s = re.sub(rf"\b({COLOURS})\s+and\s+({COLOURS})\b", "\\1\0and\0\\2", s, flags=F)
    parts = re.split(
        r"\s*,\s*(?:and\s+|as\s+well\s+as\s+|plus\s+|along\s+with\s+)?"
        r"|\s+(?:and|as\s+well\s+as|plus|along\s+with|together\s+with|&|\+)\s+|\s*\+\s*",
        s,
        flags=F,
    )
    pieces = (re.sub(r"^(?:both|also|and|either)\s+", "", strip_punct(p.replace("\0", " ")), flags=F) for p in parts)
    return [p for p in pieces if p]


def _item(p: str) -> str:
    """A listed thing: its noun phrase, keeping a count ("two sofas", "more than eight chairs")."""
    count = re.match(
        r"^(?:(?:more|fewer|less)\s+than\s+|at\s+least\s+|over\s+)?(?:\d+|two|three|four|"
        r"five|six|seven|eight|nine|ten|several|many)\b",
        p,
        F,
    )
    named = thing(p)
    if count and named and not named.lower().startswith(count.group(0).lower()):
        return f"{count.group(0)} {named}"
    return named


def join(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


#: a clause of only these words names nothing: it stays with the clause before it
_CLOSED_CLAUSE = WH_WORDS | PRONOUNS | AUXILIARIES | frozenset(["exactly", "please", "now", "then", "one", "there"])


def sentences(text: str) -> list[str]:
    """The sentences of ``text``; a dash or a semicolon between two clauses ends one too ("My legs
    are jelly after spin class \u2014 nearest bench please?"), unless what follows names nothing
    ("Gym's nearest fire hydrant \u2014 where?")."""
    out: list[str] = []
    for sentence in re.split(r"(?<=[.?!])\s+", text):
        clauses = re.split(r"(\s+[\u2013\u2014]\s+|;\s+)", sentence)
        merged = [clauses[0]]
        for mark, clause in zip(clauses[1::2], clauses[2::2], strict=True):
            if set(strip_punct(clause).lower().split()) <= _CLOSED_CLAUSE:  # "where?", "where is it?"
                merged[-1] += mark + clause
            else:
                merged.append(clause)
        for s in merged:
            s = POLITE.sub("", s.strip(" ,;:"))
            if strip_punct(s):
                out.append(s)
    return out


def cut(pattern: re.Pattern[str], s: str, keep: str = "") -> tuple[re.Match[str] | None, str]:
    m = pattern.search(s)
    if not m:
        return None, s
    return m, re.sub(r"\s+", " ", s[: m.start()] + (" " + keep + " " if keep else " ") + s[m.end() :]).strip()
