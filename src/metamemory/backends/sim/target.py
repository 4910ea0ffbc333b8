"""The simulated verifier's reading of a target: "the red plastic chair near the sink" -> colour
red, kind "plastic chair"; and whether a kind, a caption, a sign or a place name matches it."""

from __future__ import annotations

import re
from dataclasses import dataclass

from ...sim.vocabulary import (
    ADJECTIVES,
    BREAKS,
    COLOURS,
    COUNT_WORDS,
    PUNCTUATION,
    STOP,
    kind_phrases,
    norm_colour,
    tokens,
)


@dataclass(frozen=True)
class Target:
    """What a verification asks for: a colour (or None) and the noun phrase naming the kind."""

    colour: str | None
    core: tuple[str, ...]

    @classmethod
    def parse(cls, text: str) -> Target:
        words: list[str] = []
        for w in tokens(text):
            if w in BREAKS and words:  # "red cup near the sink" -> "red cup"
                break
            if w not in STOP and w not in COUNT_WORDS:
                words.append(w)
        colour = next((w for w in words if w in COLOURS), None)
        return cls(colour, tuple(w for w in words if w not in COLOURS))

    def names_kind(self, kind: str) -> bool:
        """True when the target's noun phrase names ``kind`` (synonyms; generic or specific)."""
        if not self.core:
            return False
        # "chair" names an office chair and "plastic chair" a chair, but "chess table" no table
        for p in kind_phrases(kind):
            if p[-len(self.core) :] == self.core:
                return True
            if self.core[-len(p) :] == p and set(self.core[: -len(p)]) <= ADJECTIVES:
                return True
        return False

    def matches(self, kind: str, colour: str | None) -> bool:
        if not self.names_kind(kind):
            return False
        return self.colour is None or (colour is not None and norm_colour(colour) == self.colour)

    def in_text(self, text: str) -> bool:
        """Does ``text`` mention the target: its kind (or a synonym), with its colour if it names one?

        When the target's modifiers are mere adjectives its head noun also counts, if nothing but
        colours or articles precede it in the text ("a red chair" mentions a "plastic chair"; "a
        vending machine" is no "coffee machine").
        """
        if not self.core:
            return False
        words = tokens(text, punctuation=True)
        full = kind_phrases(" ".join(self.core))
        plain = len(self.core) > 1 and set(self.core[:-1]) <= ADJECTIVES
        heads = kind_phrases(self.core[-1]) - full if plain else set()
        for phrases, loose in ((full, False), (heads, True)):
            for p in phrases:
                for i in range(len(words) - len(p) + 1):
                    if tuple(words[i : i + len(p)]) != p:
                        continue
                    before = words[i - 1] if i > 0 else ""
                    if loose and before and before not in STOP | COLOURS | PUNCTUATION | COUNT_WORDS:
                        continue
                    if self.colour is None or self._coloured(words, i):
                        return True
        return False

    def _coloured(self, words: list[str], i: int) -> bool:
        """Is the word at ``i`` directly modified by the target's colour ("a red plastic chair")?"""
        for j in range(i - 1, max(-1, i - 4), -1):
            w = words[j]
            if w == self.colour:
                return True
            if w in PUNCTUATION or w in {"and", "or", "with", "a", "an", "the"}:
                return False
        return False


#: words that may stand around a name in a request for it ("the sign that reads Room 423")
_NAME_FRAME = frozenset(
    ["sign", "signs", "signpost", "reads", "reading", "read", "says", "saying", "said", "labeled", "labelled", "label", "marked", "written", "text", "plate", "placard", "board", "door", "entrance", "called", "named", "room", "area", "place", "hall", "building"]
)


def names_in(target: str, texts: list[str], whole: bool = False) -> bool:
    """Does ``target`` ask for a named sign or place ("the Library", "the sign that reads Room 423")?

    Only name-like targets count (a capitalised word, a digit or a quote), so "blue chair" never
    matches by words alone. With ``whole`` each text is one name (a sign's text, a room name) whose
    words must all be in the target; otherwise (a caption) all the target's content words must be in it.
    """
    if not (re.search(r"[0-9'\"]", target) or any(w[:1].isupper() for w in target.split())):
        return False
    wanted = {w for w in tokens(target) if w not in STOP and len(w) > 1}
    if not wanted:
        return False
    if whole:  # the name, and nothing but words that frame a name: "a piano in the Library" is no Library
        return any((name := set(tokens(t))) and name <= wanted and wanted - name <= _NAME_FRAME for t in texts if t)
    return any(wanted <= set(tokens(t)) for t in texts)
