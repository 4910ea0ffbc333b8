"""The other things a question names, beside its target: candidates to fall back to when the
memory supports no target (:attr:`.question.Question.mentions`), and the things a sentence lists.
"""

from __future__ import annotations

import re
from typing import Any

from ..words import colour
from .structure import names_place, structural_targets

#: a quotation inside a sentence ("texted 'meet at the red sofa'"): read as a sentence of its own
_QUOTED = re.compile(r"(?<![\w'])['\"](?P<said>[^'\"]{3,}?)['\"](?![\w'])")


def mentions(
    asked: str, context: list[str], candidates: list[str], target: str, roles: list[str | None], places: Any
) -> list[str]:
    """The other things the question names, for grounding to fall back to: those its asking
    sentence places ("meet my tutor by *the white car*"), then those its other sentences name
    (quotations read on their own), less its candidates and target, and the places it names or
    its ``roles`` (start, landmark) hold unless a colour makes them things ("the blue sofa")."""
    # a place named is no thing to fall back to; a coloured one is a thing ("in the black fridge")
    taken = {x.lower() for x in [*candidates, target]}
    taken |= {x.lower() for x in roles if x and not _coloured(x)}
    taken |= {m.text.lower() for m in places.mentions if not _coloured(m.text)}
    out: list[str] = []
    for sentence in [asked, *context]:
        pieces = [m.group("said") for m in _QUOTED.finditer(sentence)] + [_QUOTED.sub(",", sentence)]
        for piece in pieces:
            found = structural_targets(piece, located_too=True)
            out += [t for t in found if t.lower() not in taken and not names_place(t) and t not in out]
    return out


def coordinated(sentence: str) -> list[str]:
    """The things a sentence lists ("a red ball, a bench and a bin"): its things, when it names two
    or more joined by a comma or "and" (one thing seen "at some point" is no list)."""
    things = [t for t in structural_targets(sentence, located_too=True) if not names_place(t)]
    joined = re.search(r",|\band\b|&", sentence) is not None
    return things if len(things) >= 2 and joined else []


def _coloured(text: str) -> bool:
    return any(colour(w.lower()) for w in text.split(" "))
