"""Spelling correction against a memory's own words: "vendng machine" -> "vending machine".

A word of the question that no caption uses and that is no English word the lexicon knows, but is
one edit (insert, delete, substitute, swap) from a word the captions do use, is taken to be that
word; words of eight letters or more may be two edits away, words of three or four letters only
become one with the same first letter. The most frequent such word wins.

A word that already means something is never touched, so a correct question is left as it is:
a word the captions contain (also as its plural, singular or lemma: "shelf" when they say
"shelves"), a number, a code or acronym ("ATM", "EXIT", "3D93F", "B2", "iPhone": capitals, digits
or mixed case), and a proper name (a capitalised word that does not begin a sentence: "the Mensa") shorter
than :data:`NAME_MIN_LENGTH`; a longer name only by one edit (a typo in a name the captions show).
Edit distances come from ``rapidfuzz`` (optimal string alignment).
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from .words import STOP_WORDS, lemma, lemmas, readings

#: a token: letters and digits together, so that a code ("3D93F") stays one token and is kept
_WORD = re.compile(r"[A-Za-z0-9]+")
#: what may come between a sentence's end and its first word
_SENTENCE_START = re.compile(r"(?:^|[.?!])[\s\"'(\[]*$")
MIN_LENGTH = 3
#: a capitalised word inside a sentence (a name) is corrected only from this length, by one edit
NAME_MIN_LENGTH = 5
#: words this short are corrected only to a word with the same first letter ("bal" -> "ball")
SHORT = 4


def correct_word(word: str, vocabulary: Mapping[str, int], *, max_edits: int | None = None) -> str | None:
    """The vocabulary word ``word`` is a misspelling of, or None (already known, or no close word);
    ``max_edits`` caps the edit distance below its length's default."""
    from rapidfuzz.distance import OSA
    from rapidfuzz.process import extract

    low = word.lower()
    if len(low) < MIN_LENGTH or low in STOP_WORDS or _coded(word) or _known(low, vocabulary):
        return None
    if readings(low):  # a real word the captions happen not to use ("kettle"): not a typo
        return None
    limit = 2 if len(low) >= 8 else 1
    if max_edits is not None:
        limit = min(limit, max_edits)
    hits = extract(
        low, list(vocabulary), scorer=OSA.distance, score_cutoff=limit, limit=20
    )  # (choice, distance, index), best distance first
    if len(low) <= SHORT:
        hits = [h for h in hits if h[0][:1] == low[:1]]
    if not hits:
        return None
    best = min(hits, key=lambda h: (h[1], -vocabulary[h[0]], h[0]))
    return best[0] if abs(len(best[0]) - len(low)) <= limit else None


def _coded(word: str) -> bool:
    """A number, code or acronym ("42", "3D93F", "B2", "ATM", "iPhone"): its letters are no typo.

    Capitals after the first letter or any digit mark a name someone wrote on purpose; a lower-case
    word or one with only its first letter capitalised ("Libary") is ordinary text.
    """
    return not word.isalpha() or any(c.isupper() for c in word[1:])


def _known(low: str, vocabulary: Mapping[str, int]) -> bool:
    """Does the memory use ``low`` in some form: itself, its plural or singular, or its lemma?"""
    if low in vocabulary or _plural_known(low, vocabulary):
        return True
    from lemminflect import getAllInflections

    bases = lemmas(low) | {lemma(low)}
    forms = {f.lower() for b in bases for fs in getAllInflections(b).values() for f in fs}
    return any(f in vocabulary for f in bases | forms)


def _plural_known(low: str, vocabulary: Mapping[str, int]) -> bool:
    """A plural or singular form the captions use ("benches" when they say "bench")."""
    for form in (
        low + "s",
        low + "es",
        low[:-1] if low.endswith("s") else "",
        low[:-2] if low.endswith("es") else "",
    ):
        if form and form in vocabulary:
            return True
    return False


def _proper_name(word: str, before: str) -> bool:
    """A capitalised word that does not begin a sentence is a name ("near the Mensa"), not a typo."""
    return word[:1].isupper() and _SENTENCE_START.search(before) is None


def correct(text: str, vocabulary: Mapping[str, int]) -> tuple[str, dict[str, str]]:
    """``text`` with misspelt words replaced (case kept for a capitalised word) and what changed.

    The changes ({written: corrected}) are returned so that the caller can show them (the planner
    puts them in its trace): a correction is a guess and must be visible.
    """
    if not vocabulary:
        return text, {}
    changes: dict[str, str] = {}

    def fix(m: re.Match[str]) -> str:
        w = m.group(0)
        name = _proper_name(w, text[: m.start()])
        if name and len(w) < NAME_MIN_LENGTH:
            return w
        # a name is corrected only by one edit towards a word the memory uses ("the Pantyr" ->
        # "Pantry"): a typo in a name the captions show, never a name made into another word
        better = correct_word(w, vocabulary, max_edits=1 if name else None)
        if better is None:
            return w
        out = better.capitalize() if w[:1].isupper() else better
        changes[w] = out
        return out

    return _WORD.sub(fix, text), changes
