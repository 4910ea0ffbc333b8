"""The words the simulated perception understands: colours, kind synonyms, modifiers, stop words.

Captions written by the ``sim`` VLM and the questions generated from a world use the same
spellings (:func:`display_kind`, :func:`article`, :func:`plural`), and the VLM's target reader
tokenises both with :func:`tokens`, so a question, a caption and a verification agree on what
"a trash can" is. Pure Python: nothing here loads the world generator.
"""

from __future__ import annotations

import re
from functools import lru_cache

from ..language.words import COLOUR_ALIASES, singular
from ..language.words import COLOURS as LEXICON_COLOURS
from .catalog import COLORS

#: colour words a caption or a question may use: the colours objects are painted in, and the
#: lexicon's (:mod:`metamemory.language.words`), in their canonical spelling
COLOURS = frozenset(COLORS) | frozenset(COLOUR_ALIASES.get(c, c) for c in LEXICON_COLOURS)

# each group is one concept; any phrase of a group names every kind in it
SYNONYM_GROUPS = (
    (
        "trash bin",
        "trash can",
        "bin",
        "garbage can",
        "garbage bin",
        "garbage",
        "trash",
        "waste bin",
        "wastebasket",
        "waste basket",
        "rubbish bin",
        "dustbin",
        "litter bin",
        "recycling bin",
    ),
    ("sofa", "couch", "settee"),
    ("cup", "mug"),
    ("cabinet", "cupboard"),
    ("shelf", "bookshelf", "bookcase"),
    ("box", "carton", "cardboard box"),
    ("plant", "potted plant", "houseplant", "pot plant"),
    ("bicycle", "bike"),
    ("car", "automobile"),
    ("television", "tv"),
    ("fridge", "refrigerator"),
    ("vending machine", "snack machine", "drinks machine"),
    ("water dispenser", "water cooler", "water fountain", "drinking fountain"),
    ("fire extinguisher", "extinguisher"),
    ("cone", "traffic cone"),
    ("soccer ball", "football"),
    ("atm", "cash machine", "cashpoint", "cash dispenser", "bank machine"),
    ("microwave", "microwave oven"),
    ("bus stop", "bus shelter"),
    ("first aid kit", "medkit", "medical kit"),
    ("keycard", "key card", "access card"),
    ("chess table", "chessboard", "chess board"),
    ("rubber duck", "duckie", "rubber duckie"),
)
# modifiers that do not change what a thing is: a "plastic chair" is a chair, a "chess table" is not
ADJECTIVES = frozenset(
    [
        "plastic",
        "wooden",
        "wood",
        "metal",
        "metallic",
        "steel",
        "small",
        "big",
        "large",
        "tall",
        "short",
        "little",
        "old",
        "new",
        "round",
        "square",
        "leather",
        "ceramic",
        "soft",
        "comfortable",
        "empty",
        "full",
        "dark",
        "light",
        "bright",
        "open",
        "closed",
        "tiny",
        "huge",
        "long",
        "low",
        "high",
        "paper",
        "shiny",
        "clean",
        "dirty",
    ]
)
STOP = frozenset(["a", "an", "the", "some", "any", "this", "that", "my", "our", "your", "its", "one"])
BREAKS = frozenset(
    [
        "near",
        "on",
        "in",
        "at",
        "by",
        "next",
        "beside",
        "behind",
        "under",
        "over",
        "from",
        "to",
        "with",
        "of",
        "that",
        "which",
        "where",
        "around",
        "close",
        "inside",
        "outside",
        "between",
    ]
)

#: number words a count may be written with ("two red chairs")
COUNT_WORDS = frozenset(["two", "three", "four", "five", "six", "seven", "eight", "nine", "several", "many"])
NUMBERS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight", 9: "nine"}
PUNCTUATION = frozenset(",.;:!?")
_ACRONYMS = {"atm": "ATM", "tv": "TV"}


def tokens(text: str, punctuation: bool = False) -> list[str]:
    """Lower-case singular word tokens (``"Trash-cans!"`` -> ``["trash", "can"]``)."""
    pattern = r"[a-z0-9]+|[,.;:!?]" if punctuation else r"[a-z0-9]+"
    return [singular(COLOUR_ALIASES.get(w, w)) for w in re.findall(pattern, text.lower())]


def _phrase(kind: str) -> tuple[str, ...]:
    return tuple(tokens(kind.replace("_", " ")))


@lru_cache(maxsize=1)
def _group_of() -> dict[tuple[str, ...], int]:
    """Synonym group of each phrase; built on first use (tokens singularise through lemminflect,
    which reading a simulated folder need not load)."""
    out: dict[tuple[str, ...], int] = {}
    for i, group in enumerate(SYNONYM_GROUPS):
        for p in group:
            out.setdefault(_phrase(p), i)
    return out


def kind_phrases(kind: str) -> set[tuple[str, ...]]:
    """The kind and its synonyms, as token tuples (``"trash can"`` -> bin, trash bin, garbage...)."""
    own = _phrase(kind)
    group = _group_of().get(own)
    if group is None:
        return {own} if own else set()
    return {own} | {_phrase(p) for p in SYNONYM_GROUPS[group]}


def norm_colour(colour: str) -> str | None:
    """The colour word of a colour name (``"Dark Gray"`` -> ``"grey"``), None if it names none."""
    words = [w for w in tokens(colour) if w in COLOURS]
    return words[-1] if words else None


def display_kind(kind: str) -> str:
    """How captions and questions name a kind: ``"trash_bin"`` -> ``"trash bin"``, ``"atm"`` -> ``"ATM"``."""
    kind = kind.replace("_", " ").strip()
    return _ACRONYMS.get(kind.lower(), kind)


def article(phrase: str) -> str:
    """``"an ATM"``, ``"a red chair"``."""
    return ("an " if phrase[:1].lower() in "aeiou" else "a ") + phrase


def plural(noun: str) -> str:
    """``"trash bins"``, ``"benches"``, ``"bookshelves"`` (the last word of ``noun`` inflected)."""
    head, _, last = noun.rpartition(" ")
    if last.endswith(("s", "x", "ch", "sh", "z")):
        last += "es"
    elif last.endswith("y") and last[-2:-1] not in set("aeiou"):
        last = last[:-1] + "ies"
    elif last.endswith(("shelf", "leaf", "half")):
        last = last[:-1] + "ves"
    else:
        last += "s"
    return f"{head} {last}" if head else last
