"""A noun-phrase chunker: the thing a question names, without the words around it.

"Could you show me the green sofa you passed?" names *green sofa*; "a barrier all together" names
*barrier*. The chunker does not parse sentences: it classifies each token (closed classes from
:mod:`metamemory.language.words`, open words by the parts of speech ``lemminflect`` knows for
them) and takes the first maximal run that can be a noun phrase:

    [modifiers: adjectives, nouns, participles before a noun, numbers in names, quoted labels]
    head noun
    [attachments: "of" + NP, "with" + NP, a label ("labeled 'X'", "that reads 'EXIT'")]

A pronoun, an auxiliary, a verb after the head, an adverb, another preposition, a relative clause
or punctuation ends it. Locative phrases after the head ("in the building") are returned apart,
as context, so a caller can search with them but verify the thing itself.

The results depend on the text alone, so :func:`noun_phrase` and :func:`noun_phrases` remember the
last :data:`PHRASE_CACHE_SIZE` texts they read (each; texts up to :data:`PHRASE_CACHE_MAX_CHARS`
characters): the caption matcher reads the same captions again and again.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from .words import (
    AUXILIARIES,
    COMPLEX_PREPOSITIONS,
    CONJUNCTIONS,
    DETERMINERS,
    NEGATIONS,
    PADDING,
    PREPOSITIONS,
    PRONOUNS,
    QUANTIFIERS,
    SUPERLATIVES,
    WH_WORDS,
    colour,
    inflected_verb,
    readings,
    wordset,
)

_TOKEN = re.compile(
    r"""(?P<quote>"[^"]*"|'[^'\s][^']*')"""  # a quoted label: 'EXIT', "Room 423"
    r"|(?P<number>[-+]?\d+(?:\.\d+)?(?![\w-]))"
    r"|(?P<word>[A-Za-z0-9]+(?:[-'&][A-Za-z0-9]+)*)"
    r"|(?P<punct>[^\sA-Za-z0-9])"
)
#: words after a head that introduce its label or name
_LABEL = frozenset(["labeled", "labelled", "marked", "reading", "reads", "saying", "says", "called", "named"])
#: prepositions whose phrase is where the thing is, not what it is
LOCATIVE = frozenset(
    ["in", "on", "at", "inside", "by", "near", "under", "above", "behind", "beside", "outside", "from"]
)
_RELATIVE = frozenset(["that", "which", "who", "where"])
_ARTICLES = frozenset(["a", "an", "the"])
#: nouns before which "can" is a container, not a verb: "trash can"
_CAN_NOUNS = frozenset(
    ["trash", "garbage", "waste", "rubbish", "soda", "watering", "paint", "tin", "recycling"]
)


@dataclass(frozen=True)
class Token:
    text: str
    kind: str  # "word" | "number" | "quote" | "punct"

    @property
    def low(self) -> str:
        return self.text.lower()


def tokenize(text: str) -> list[Token]:
    return [Token(m.group(0), m.lastgroup or "punct") for m in _TOKEN.finditer(text)]


def _closed(low: str) -> bool:
    return (
        low in DETERMINERS
        or low in PRONOUNS
        or low in AUXILIARIES
        or low in PREPOSITIONS
        or low in CONJUNCTIONS
        or low in WH_WORDS
        or low in PADDING
        or low in NEGATIONS
        or low in _RELATIVE
    )


def _nominal(tok: Token) -> bool:
    """Can this token be part of a noun phrase's body (a noun, an adjective, a name)?"""
    if tok.kind in ("quote", "number"):
        return True
    if tok.kind != "word":
        return False
    low = tok.low
    if _closed(low) or low in SUPERLATIVES or low in QUANTIFIERS:
        return False
    if any(c.isdigit() for c in low) or colour(low):
        return True
    pos = readings(low)
    if not pos or pos & {"NOUN", "PROPN", "ADJ"}:
        return True
    # an adverb ("together") or an inflected verb ("passed", "chatting") ends a phrase; a verb's
    # base form does not, because the lexicon lacks some nouns that are also verbs ("bar stool")
    return not (pos <= {"ADV"} or inflected_verb(low))


def _verb_only(tok: Token) -> bool:
    return tok.kind == "word" and not _closed(tok.low) and "VERB" in readings(tok.low) and not _nominal(tok)


def _participle(tok: Token) -> bool:
    """A verb form that can modify a noun it precedes: "parked van", "dimly lit corridor"."""
    if tok.kind != "word" or _closed(tok.low):
        return False
    return inflected_verb(tok.low) or (tok.low.endswith(("ed", "ing", "en")) and "VERB" in readings(tok.low))


def _premodifier(tok: Token, nxt: Token | None) -> bool:
    """A word that is not nominal itself but modifies the nominal after it: a participle, an -ly
    adverb ("brightly lit"), "can" in "trash can"."""
    if nxt is None or not (_nominal(nxt) or _participle(nxt)):
        return False
    return _participle(tok) or (
        tok.low.endswith("ly") and readings(tok.low) <= {"ADV"} and bool(readings(tok.low))
    )


@dataclass(frozen=True)
class Phrase:
    """A noun phrase found in a text: the phrase, its head word and the locative context after it."""

    text: str
    head: str
    context: str = ""


def _skip_det(toks: list[Token], i: int) -> int:
    while (
        i < len(toks)
        and toks[i].kind == "word"
        and (toks[i].low in DETERMINERS or toks[i].low in QUANTIFIERS and toks[i].low not in ("one",))
    ):
        i += 1
    return i


def _body(toks: list[Token], i: int) -> int:
    """End (exclusive) of the noun-phrase body starting at ``i`` (``i`` itself when there is none)."""
    j = i
    asked = i > 0 and toks[i - 1].low in ("which", "what")  # "which sofa lies on the way"
    while j < len(toks):
        tok = toks[j]
        nxt = toks[j + 1] if j + 1 < len(toks) else None
        if j > i and nxt is not None and f"{tok.low} {nxt.low}" in COMPLEX_PREPOSITIONS:
            break  # "the vending machine relative to Room 121"
        if asked and j > i and _clause_verb(tok, nxt, at_end=True):
            break
        if j > i and toks[j - 1].low in _SUBJECTS and _after_subject(toks, j):
            break  # "Someone *left* a guitar": the subject's verb
        if j > i and nxt is not None and nxt.low in _OBJECT_DETERMINERS and _clause_verb(tok, nxt):
            break  # "some lab *keeps* a microscope": a verb's -s form before its object
        if j > i and _reduced_relative(tok, nxt):
            break  # "a dog *running* around", "a cat hiding in the cafeteria"
        if j > i and inflected_verb(tok.low) and (nxt is None or nxt.kind == "punct" or nxt.low in _PARTICLES or nxt.low in PREPOSITIONS):
            break  # "where the blue key *ended* up": the clause's verb
        if _nominal(tok) or (tok.low == "can" and j > i and toks[j - 1].low in _CAN_NOUNS):
            j += 1
        elif _premodifier(tok, nxt):
            j += 1  # "parked van", "the hanging boats", "dimly lit corridor"
        elif tok.low in ("and", "&") and j > i and nxt is not None and _pair(toks[j - 1], nxt):
            j += 1  # "black and white rug", "Bill and Melinda Gates Hall"
        elif tok.text == "-" and j > i and nxt is not None and _nominal(nxt):
            j += 1
        else:
            break
    return j


def _reduced_relative(tok: Token, nxt: Token | None) -> bool:
    """A verb's -ing form after a noun and before a preposition or its object's determiner opens a
    clause about the noun ("a dog *running* around", "a room *holding* a first aid kit")."""
    after = nxt is not None and (nxt.low in PREPOSITIONS or nxt.low in ("around", "about", "away") or _opens_object(nxt))
    return tok.low.endswith("ing") and after and "VERB" in readings(tok.low)


def _clause_verb(tok: Token, nxt: Token | None, at_end: bool = False) -> bool:
    """After "which <noun>", a word that can be a verb in its -s form, before a preposition or an
    adverb, is the clause's verb: "which sofa *lies* on the way", "what bin *sits* nearest"."""
    low = tok.low
    if not low.endswith("s") or "VERB" not in readings(low):
        return False
    if nxt is None or nxt.kind == "punct":
        return at_end
    return nxt.low in PREPOSITIONS or nxt.low in SUPERLATIVES or nxt.low.endswith("ly") or nxt.low in _OBJECT_DETERMINERS


def _pair(before: Token, after: Token) -> bool:
    """Two colours, or two capitalised names, joined by "and" inside one name."""
    if colour(before.low) and colour(after.low):
        return True
    return before.text[:1].isupper() and after.text[:1].isupper() and _nominal(after)


def _starts(toks: list[Token], i: int) -> bool:
    """Can a noun phrase start at ``i``? A nominal word, or a participle before one ("parked van")."""
    if _nominal(toks[i]):
        return True
    # "really need your help": an adverb before a verb, not a modifier of a noun
    return _premodifier(toks[i], toks[i + 1] if i + 1 < len(toks) else None) and not _verb_at(toks, i + 1)


_SUBJECTS = wordset("i you we they he she it there someone somebody anyone anybody everyone who")
#: words that may stand between a subject and its verb
_SUBJECT_FILLERS = frozenset(["last", "first", "just", "ever", "recently", "already", "once", "also", "have", "had"])


def _after_subject(toks: list[Token], i: int) -> bool:
    """A word that can be a verb right after a subject pronoun (and an auxiliary) is one: "you saw
    the bin", "I am meeting a friend"."""
    if i == 0 or "VERB" not in readings(toks[i].low):
        return False
    j = i - 1
    while j > 0 and toks[j].low in _SUBJECT_FILLERS:  # "you last saw", "I have just left"
        j -= 1
    prev = toks[j].low
    return prev in _SUBJECTS or (prev in AUXILIARIES and j > 0 and toks[j - 1].low in _SUBJECTS)


def _attachment(toks: list[Token], j: int) -> int:
    """End of an "of"/"with"/label attachment starting at ``j`` (``j`` when there is none)."""
    if j >= len(toks):
        return j
    low = toks[j].low
    if low in ("of", "with"):
        k = _skip_det(toks, j + 1)
        end = _body(toks, k)
        return end if end > k else j
    if low == "for":  # "the sign for the Gym Storage": a name, capitalised
        k = _skip_det(toks, j + 1)
        end = _body(toks, k)
        return end if end > k and toks[k].text[:1].isupper() else j
    if low in _LABEL or (low in ("that", "which") and j + 1 < len(toks) and toks[j + 1].low in _LABEL):
        k = j + (2 if low in ("that", "which") else 1)
        if k < len(toks) and toks[k].kind == "quote":
            return k + 1
        end = _body(toks, k)
        return end if end > k else j
    return j


def _join(toks: list[Token]) -> str:
    out = ""
    for t in toks:
        glue = t.text == "-" or (out.endswith("-") and t.kind != "punct")
        out += t.text if not out or glue else " " + t.text
    return out


#: words that may stand between a verb and its object: "point out the bin", "pick up a cup"
_PARTICLES = frozenset(["out", "up", "down", "over", "back", "off"])
#: object pronouns a verb may take before its object: "fetch me the cup", "show us the exit"
_OBJECT_PRONOUNS = frozenset(["me", "us", "you", "him", "her", "them"])
#: determiners that open a verb's object ("that"/"which" also open relative clauses: "sign that says")
_OBJECT_DETERMINERS = DETERMINERS - frozenset(["this", "that", "these", "those"])


def _verb_before_object(toks: list[Token], i: int) -> bool:
    """A word that can be a verb, right before its object, is one: "spot the sofa", "point out the
    bin", "fetch me a cup". A noun is not followed by a determiner in English (bar relative clauses
    without "that", which follow a determiner-led phrase: "the sofa the robot passed"), so a verb
    reading not preceded by a determiner or a modifier and followed by one is the verb."""
    tok = toks[i]
    if tok.kind != "word" or "VERB" not in readings(tok.low):
        return False
    if i == 0 and tok.low.endswith("ing") and len(toks) > 1 and (toks[1].low in PREPOSITIONS or toks[1].kind == "punct"):
        return True  # "Heading from the Gym to ...", "Going - will I pass ...": a participle opening the sentence
    if i > 0 and toks[i - 1].kind in ("word", "number", "quote") and (
        toks[i - 1].low in DETERMINERS or _nominal(toks[i - 1])
    ):
        return False
    nxt = toks[i + 1] if i + 1 < len(toks) else None
    if i > 0 and toks[i - 1].low == "to" and nxt is not None and nxt.kind == "word" and (
        nxt.low in PREPOSITIONS or nxt.low in _PARTICLES or nxt.low in _OBJECT_PRONOUNS or _opens_object(nxt)
    ):
        return True  # "going to *crash* on a couch", "want to *grab* a snack": an infinitive with its argument
    j = i + 1
    while j < len(toks) and toks[j].low in _PARTICLES:
        j += 1
    if j > i + 1 and j < len(toks) and toks[j].low in PREPOSITIONS:  # "go back to", "look over at"
        return True
    if j < len(toks) and toks[j].low in _OBJECT_PRONOUNS:
        # "guide me to the exit", "show us where": after its object pronoun, a verb goes on
        j += 1
        return j < len(toks) and toks[j].kind == "word" and (toks[j].low in PREPOSITIONS or _opens_object(toks[j]))
    return j < len(toks) and toks[j].kind == "word" and _opens_object(toks[j])


def _opens_object(tok: Token) -> bool:
    """Can ``tok`` open a verb's object: a determiner ("spot *the* sofa") or a wh-clause ("know *where*")?"""
    return tok.low in _OBJECT_DETERMINERS or tok.low in WH_WORDS


def _verb_at(toks: list[Token], i: int) -> bool:
    """Is token ``i`` a verb before its object, or the particle of a verb ("point *out* the bin",
    "wash *up*", "warm them *up*")?"""
    if _verb_before_object(toks, i):
        return True
    if toks[i].low not in _PARTICLES or i == 0:
        return False
    prev = toks[i - 1]
    if prev.low in _OBJECT_PRONOUNS or prev.low in ("it", "them"):
        prev = toks[i - 2] if i > 1 else prev
    return _verb_before_object(toks, i - 1) or (
        prev.kind == "word" and "VERB" in readings(prev.low) and (i + 1 >= len(toks) or toks[i + 1].kind == "punct")
    )


def _no_start(toks: list[Token], i: int) -> bool:
    """A word that opens no phrase though it could be a noun: the first word of a complex
    preposition ("*relative* to"), a clause's verb right after its subject phrase ("which sofa *lies*
    on the way", "a room *holding* a kit")."""
    nxt = toks[i + 1] if i + 1 < len(toks) else None
    if nxt is not None and f"{toks[i].low} {nxt.low}" in COMPLEX_PREPOSITIONS:
        return True
    return i > 0 and _nominal(toks[i - 1]) and (_clause_verb(toks[i], nxt) or _reduced_relative(toks[i], nxt))


def _phrase_at(toks: list[Token], i: int) -> tuple[Phrase, int] | None:
    """The first noun phrase at or after token ``i`` and the index just past it."""
    while i < len(toks) and (not _starts(toks, i) or _after_subject(toks, i) or _verb_at(toks, i) or _no_start(toks, i)):
        i += 1
    if i >= len(toks):
        return None
    j = _body(toks, i)
    head_index = j - 1
    while j < len(toks):  # attachments may follow one another: "box of tissues with a lid"
        k = _attachment(toks, j)
        if k == j:
            break
        j = k
    heads = [t for t in toks[i : head_index + 1] if t.kind == "word"]
    head = heads[-1].low if heads else toks[head_index].low
    # articles inside the phrase add nothing to what it names: "car with plate 8W85P"
    kept = [t for t in toks[i:j] if t.low not in _ARTICLES or t.kind != "word"]
    return Phrase(_join(kept), head, _context(toks, j)), max(j, i + 1)


#: texts whose phrases are remembered, per function (an LRU: thread-safe, bounded in entries)
PHRASE_CACHE_SIZE = 16384
#: longer texts are parsed every time (a bound on what one entry may hold)
PHRASE_CACHE_MAX_CHARS = 2048


def noun_phrase(text: str) -> Phrase | None:
    """The first noun phrase of ``text`` (leading determiners, quantities, superlatives dropped)."""
    if len(text) <= PHRASE_CACHE_MAX_CHARS:
        return _first_phrase_cached(text)
    return _first_phrase(text)


def noun_phrases(text: str) -> list[Phrase]:
    """Every noun phrase of ``text``, in order ("a red chair, a blue bin and a sofa" -> three)."""
    if len(text) <= PHRASE_CACHE_MAX_CHARS:
        return list(_all_phrases_cached(text))
    return list(_all_phrases(text))


def _first_phrase(text: str) -> Phrase | None:
    found = _phrase_at(tokenize(text), 0)
    return found[0] if found else None


def _all_phrases(text: str) -> tuple[Phrase, ...]:
    toks = tokenize(text)
    out: list[Phrase] = []
    i = 0
    while (found := _phrase_at(toks, i)) is not None:
        out.append(found[0])
        i = found[1]
    return tuple(out)


# Phrases are frozen and the tuples immutable: a cached result cannot be changed by a caller
_first_phrase_cached = lru_cache(maxsize=PHRASE_CACHE_SIZE)(_first_phrase)
_all_phrases_cached = lru_cache(maxsize=PHRASE_CACHE_SIZE)(_all_phrases)


def clear_phrase_cache() -> None:
    """Forget the remembered phrases (tests; the results never go stale)."""
    _first_phrase_cached.cache_clear()
    _all_phrases_cached.cache_clear()


#: verbs that refer to the asker's past sighting, not to the thing: "the sofa (that) you passed"
_REFERENCE_VERBS = frozenset(
    [
        "see",
        "saw",
        "seen",
        "pass",
        "passed",
        "notice",
        "noticed",
        "spot",
        "spotted",
        "find",
        "found",
        "visit",
        "visited",
        "mention",
        "mentioned",
        "remember",
        "show",
        "tell",
        "walk",
        "walked",
        "go",
        "went",
        "come",
        "came",
        "look",
        "looked",
    ]
)


def _context(toks: list[Token], j: int) -> str:
    """What follows the phrase and says where or which it is: a locative phrase ("in the building")
    or a relative clause with content ("where you enter the building"); "" otherwise."""
    if j >= len(toks):
        return ""
    if toks[j].low in LOCATIVE:
        k = _skip_det(toks, j + 1)
        end = _body(toks, k)
        return _join(toks[j:end]) if end > k else ""
    if toks[j].low in _RELATIVE:
        end = j + 1
        while end < len(toks) and toks[end].kind != "punct":
            end += 1
        words = [t.low for t in toks[j + 1 : end] if t.kind == "word"]
        meaning = [w for w in words if not _closed(w) and w not in _REFERENCE_VERBS]
        return _join(toks[j:end]) if meaning else ""
    return ""


def leading_verb(text: str) -> bool:
    """Does ``text`` start (after padding) with a verb that cannot be a noun ("sit", "see")?"""
    toks = [t for t in tokenize(text) if t.kind == "word" and t.low not in PADDING]
    return bool(toks) and _verb_only(toks[0])
