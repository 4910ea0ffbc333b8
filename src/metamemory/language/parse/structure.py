"""A question sentence read by its structure alone: the things it names (noun phrases that are
things, not verbs, people, times or words of talk), a colour it gives a thing apart from its noun,
and a phrase's head noun. The target stage (:mod:`.target`) takes its first reading from the
request leads and lets these override it; the planner grounds the candidates in the memory.
"""

from __future__ import annotations

from ..chunk import LOCATIVE, noun_phrase, noun_phrases, tokenize
from ..words import (
    ABSTRACT,
    BODY_WORDS,
    PEOPLE,
    PLACE_NOUNS,
    PRONOUNS,
    STOP_WORDS,
    TIME_WORDS,
    WH_WORDS,
    colour,
    lemma,
    readings,
    tokens,
)
from .common import POLITE, strip_punct

#: bare place words: no thing of their own ("somewhere", "a place"), a name with them is a place
PLACE_WORDS = frozenset(["place", "spot", "somewhere", "anywhere", "area", "room", "space", "someplace", "point"])

OF_HEADS = frozenset(["location", "position", "whereabouts", "coordinates", "place", "spot", "way", "direction"])


def names_place(text: str) -> bool:
    """Does ``text`` name a place ("Room 546", "the Gym", "campus"), not a thing in one?"""
    words = text.split(" ")  # a capital names ("the Gym"), a colour's does not ("Yellow ball at ...")
    named = any((w[:1].isupper() and not colour(w.lower())) or any(c.isdigit() for c in w) for w in words)
    return named or head_of(text) in PLACE_WORDS | PLACE_NOUNS


def _named_thing(text: str, head: str) -> tuple[str, str] | None:
    """(text, head) of the thing a noun phrase names, or None when it names none: a person, a
    time, a pronoun, a word of talk ("help", "clue"), a bare place word or colour; "location of X"
    names X."""
    if head in OF_HEADS and " of " in text:
        text = text.split(" of ", 1)[1]
        head = text.split(" ")[-1].lower()
    low = head.lower()
    if low in OF_HEADS and low not in PLACE_WORDS:  # "my position", "the location": where, not what
        return None
    if low in PLACE_WORDS and text.lower() != low:  # "Room 224", "the Gym Storage room": a named place
        return text, low
    if low in PEOPLE or low in BODY_WORDS or low in TIME_WORDS or low in PRONOUNS or low in ABSTRACT or low in PLACE_WORDS:
        return None
    if (low in STOP_WORDS and text.lower() == low) or colour(low) or not any(c.isalpha() for c in low):
        return None  # ("trash can": a compound whose head is also a closed word is a thing)
    return text, low


#: a subject and copula after which a noun phrase is a predicate: "this is a weird ask"
_PREDICATE_OPENERS = (["this", "is"], ["that", "is"], ["it", "is"])


def structural_targets(q: str, located_too: bool = False) -> list[str]:
    """The things a question sentence names, from its structure alone, in order: its noun phrases
    (verbs before their objects, words after a subject and its auxiliary are not nouns: "could you
    *spot* the sofa", "do you *recall* a bin"), less those that name no thing (:func:`_named_thing`).
    These are the candidate targets the memory then grounds (:mod:`metamemory.agent.grounding`).
    ``located_too``: also the things a locative after the first one names ("by the white car")."""
    text = strip_punct(POLITE.sub("", q))
    low = text.lower()
    out: list[str] = []
    at = 0
    for phrase in noun_phrases(text):
        i = low.find(phrase.text.lower(), at)
        before = tokens(low[:i])[-3:] if i >= 0 else []
        at = i + len(phrase.text) if i >= 0 else at
        # after a first thing, a phrase in a locative ("a harp anywhere in the library") says where
        located = bool(out) and any(w in LOCATIVE for w in before[-2:]) and not set(before[-2:]) & WH_WORDS
        named = _named_thing(phrase.text, phrase.head)
        if before[-3:-1] in _PREDICATE_OPENERS or before[-2:] in _PREDICATE_OPENERS:
            named = None  # "this is a weird ask", "it is no trouble": a predicate, no thing asked for
        if before[-1:] == ["no"]:
            named = None  # "no rush", "no worries": nothing asked for
        after = tokens(low[at:])[:2] if i >= 0 else []
        if after[:1] == ["of"] and after[1:] and after[1] in WH_WORDS:
            named = None  # "lost track of where the key went", "an idea of where": no thing
        if named is not None and named[0] not in out and (located_too or not located):
            out.append(named[0])
    return out


def loose_colour(q: str, target_text: str) -> str | None:
    """A colour the sentence gives its thing apart from the noun phrase, when the target has none:
    after it ("the sofa, the grey one", "a chair that is red", "the bin in blue"). A colour counts
    when no noun of its own follows it (it modifies no other thing); None if there is none or more
    than one."""
    if any(colour(w) for w in tokens(target_text)):
        return None
    toks = tokenize(strip_punct(q))
    found = []
    for i, tok in enumerate(toks):
        name = colour(tok.low) if tok.kind == "word" else None
        if name is None:
            continue
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        if nxt is None or nxt.kind == "punct" or nxt.low in STOP_WORDS or not readings(nxt.low) & {"NOUN", "PROPN"}:
            found.append(name)
    return found[0] if len(set(found)) == 1 else None


def head_of(text: str) -> str:
    """The head noun of a target's text ("green locker with a sticker" -> "locker")."""
    phrase = noun_phrase(text)
    return lemma(phrase.head if phrase is not None else text.split(" ")[-1])
