"""Words: normalisation, tokens, lemmas and the closed word classes of English questions.

The closed classes (determiners, pronouns, auxiliaries, prepositions, ...) are small, fixed lists:
everything else is an *open* word (noun, adjective, verb) whose possible parts of speech come from
``lemminflect``'s bundled lexicon (no model, no download). ``content_words`` is the one definition
of "the words that carry meaning" used by the parser, the caption matcher and the baselines.
"""

from __future__ import annotations

import re
from functools import lru_cache


def wordset(text: str) -> frozenset[str]:
    """The words of a whitespace-separated list (for readable vocabulary tables)."""
    return frozenset(text.split())


COLOURS = wordset("""black white red green blue yellow orange purple pink brown grey gray silver gold golden beige
    navy cyan magenta teal maroon violet tan cream turquoise""")
#: colour words written another way, and the spelling every module compares them in
COLOUR_ALIASES = {"gray": "grey", "golden": "gold"}
#: words that shade a colour ("dark blue", "light grey")
COLOUR_SHADES = frozenset(["dark", "light", "bright", "pale"])

DETERMINERS = wordset(
    "a an the this that these those my our your his her their its some any every each another whichever whatever"
)
PRONOUNS = wordset(
    "i me we us you he him she her it they them myself ourselves yourself itself mine yours ours"
)
AUXILIARIES = wordset("""is are was were be been being am do does did done can could would will shall should may might
    must have has had cannot""")
PREPOSITIONS = wordset("""of with in on at near by from to for into onto inside outside behind beside besides between
    under over above below beneath across along around through toward towards against among past
    within without opposite next via out""")
#: a word and the preposition after it that together act as one ("relative to", "close to")
COMPLEX_PREPOSITIONS = frozenset(
    f"{w} {p}"
    for w, p in (
        ("relative", "to"), ("next", "to"), ("close", "to"), ("closer", "to"), ("closest", "to"),
        ("nearest", "to"), ("adjacent", "to"), ("prior", "to"), ("due", "to"), ("according", "to"),
        ("across", "from"), ("away", "from"), ("far", "from"),
    )
)
CONJUNCTIONS = wordset("and or but so because if while when whereas although though than as")
WH_WORDS = wordset("where what which who whom whose how why when")
#: words that pad a request without naming anything: politeness, time, hedges, place adverbs
PADDING = wordset("""please pls kindly thanks thank hey hi hello ok okay sorry excuse just really actually maybe
    perhaps possibly probably exactly again earlier before previously recently already ever still
    today yesterday now currently right then there here somewhere anywhere everywhere around nearby
    also too even quickly again once ago lately""")
QUANTIFIERS = wordset(
    "all both several many few more most much lots plenty one two three four five six seven eight nine ten"
)
NEGATIONS = frozenset(["not", "no", "never", "none", "nothing"])
SUPERLATIVES = frozenset(["nearest", "closest", "nearby", "closeby"])
#: adjectives whose superlative asks for the nearest one: "closest", "quickest", "fastest to reach"
NEAR_ADJECTIVES = wordset("near close short quick fast easy soon")
#: words of how far, which a "least" word before them makes a nearest: "the least *walk*", "least *far*"
DISTANCE_WORDS = wordset("far walk walking distance distant trek trip travel steps journey hike stroll effort away")
LEAST_WORDS = wordset("least fewest minimum smallest shortest lowest")
#: modal verbs of what would happen: "which X would I pass first" asks for the nearest, "which X
#: did I see first" for the order of what happened
HYPOTHETICAL = wordset("would will should could shall")

#: nouns for people and for time: never the thing a question is about ("my friend", "ten minutes")
#: the asker's body: "at my feet", "grazed his knee" name no thing to look for
BODY_WORDS = wordset(
    "foot feet hand hands arm arms leg legs knee knees head back finger fingers toe toes ankle ankles eye eyes"
)
PEOPLE = wordset(
    """friend friends colleague colleagues boss sister brother son daughter mother father mom mum dad wife
    husband girlfriend boyfriend partner kid kids child children someone somebody anyone person people
    teacher student students club team family mechanic guest guests visitor visitors manager neighbour
    neighbor roommate classmate classmates buddy guy guys lady man woman group boy boys girl girls baby toddler"""
)
TIME_WORDS = wordset(
    """second seconds sec secs minute minutes min mins hour hours hr hrs morning afternoon evening night today tonight tomorrow
    yesterday day days week weeks month year time moment while monday tuesday wednesday thursday friday
    saturday sunday mondays tuesdays wednesdays thursdays fridays saturdays sundays weekend lunchtime"""
)

#: nouns of a relative position, not of things: "on one side of me", "on the other", "right in front"
#: nouns of a place as such: "which *room* has ...", "what *part* of campus is this", "name the *spot*"
PLACE_NOUNS = wordset(
    "room place area spot corner space office zone location hall hallway corridor lab laboratory section part "
    "region building floor venue site campus grounds"
)
RELATIONAL_NOUNS = wordset("side sides other others front back left right middle top bottom rear edge")

#: ordinal words: "which would I hit first" names no thing
ORDINALS = wordset("first second third fourth fifth last next")
#: nouns of talk, not of things: "I need your help", "quick question", "if it's no trouble"
ABSTRACT = wordset("help question favour favor trouble idea way thing things stuff moment bother hand look")

STOP_WORDS = (
    DETERMINERS
    | PRONOUNS
    | AUXILIARIES
    | PREPOSITIONS
    | CONJUNCTIONS
    | WH_WORDS
    | PADDING
    | frozenset(["there", "here", "one", "ones", "thing", "things", "something", "anything", "stuff"])
)

_QUOTES = str.maketrans(
    {
        "\u2019": "'",
        "\u2018": "'",
        "\u201c": '"',
        "\u201d": '"',
        "\u2212": "-",
        "\uff1f": "?",  # full-width punctuation, common in questions typed with a CJK keyboard
        "\uff0c": ",",
        "\uff01": "!",
        "\u3002": ".",
        "\uff1a": ":",
        "\uff1b": ";",
    }
)
_CONTRACTIONS = [
    (re.compile(p, re.IGNORECASE), r)
    for p, r in (
        (r"\b(what|where|who|how|there|here|it|that|which|this|one|everything|nothing)'s\b", r"\1 is"),
        # typed without the apostrophe ("whats", "im", "dont"), where no word is spelt so ("its" is)
        (r"\b(what|where|there|here|that)s\b", r"\1 is"),
        (r"\b(do|does|did|is|are|was|were|have|has|had|could|would|should)nt\b", r"\1 not"),
        (r"\b(what|where|who|how|there|they|we|you)'re\b", r"\1 are"),
        (r"\b([iI])'?m\b", r"\1 am"),  # "i'm", "im": the asker's case kept (no capitals: names neither)
        (r"\b(i|we|you|they)'ve\b", r"\1 have"),
        (r"\b(i|we|you|they|he|she)'d\b", r"\1 would"),
        (r"\b(where|what|who|how|when|why)'d\b", r"\1 did"),
        # "Room 643's nearest extinguisher", "the Library's bench": a name's possessive is the name
        (r"\b((?-i:[A-Z])\w*|\d+)'s\b(?=\s+(?!(?:a|an|the|not|no|very|so|just)\b)\w)", r"\1"),
        (r"\b(i|we|you|they|he|she|it)'ll\b", r"\1 will"),
        (r"\bcan't\b", "cannot"),
        (r"\bwon't\b", "will not"),
        (r"\b(do|does|did|is|are|was|were|have|has|had|could|would|should|must)n't\b", r"\1 not"),
        (r"\blet's\b", "let us"),
    )
]
_WORD = re.compile(r"[a-z0-9]+(?:[-'][a-z0-9]+)*")


_NOUN_S = re.compile(r"\b([a-z]+)'s(?=\s+([a-z]+)\b)")


def _noun_s(m: re.Match[str]) -> str:
    """A noun's "'s" is "is" before a word no possessed thing can be: a closed-class word, a
    superlative, a verb or adverb alone ("which bin's closest", "the mug's still there"); else a
    possessive ("the bin's lid")."""
    after = m.group(2).lower()
    kinds = readings(after)
    if after in STOP_WORDS or after.endswith("est") or (kinds and kinds <= {"VERB", "ADV"}):
        return f"{m.group(1)} is"
    return m.group(0)


def normalise(text: str) -> str:
    """Typographic quotes, minus signs and full-width punctuation made ASCII; contractions expanded
    ("what's" -> "what is", "I'd" -> "I would", "the bin's closest" -> "the bin is closest");
    whitespace collapsed."""
    text = text.translate(_QUOTES)
    text = re.sub(r"[\u2013\u2014](?=\d)", "-", text)
    for pattern, repl in _CONTRACTIONS:
        text = pattern.sub(repl, text)
    text = _NOUN_S.sub(_noun_s, text)
    text = re.sub(r"(?<=[a-z])-(?=[a-z])", " ", text)  # "first-aid kit" is "first aid kit", as captions say
    return re.sub(r"\s+", " ", text).strip()


def tokens(text: str) -> list[str]:
    """Lower-case word tokens (hyphenated words and inner apostrophes kept)."""
    return _WORD.findall(text.lower())


def colour(word: str) -> str | None:
    """The canonical colour a word names ("gray" -> "grey"), or None."""
    w = word.lower()
    return COLOUR_ALIASES.get(w, w) if w in COLOURS else None


@lru_cache(maxsize=65536)
def readings(word: str) -> frozenset[str]:
    """The parts of speech ``word`` can have (``{"NOUN", "VERB"}`` for "sign"); empty if unknown."""
    from lemminflect import getAllLemmas

    return frozenset(getAllLemmas(word.lower()))


@lru_cache(maxsize=65536)
def inflected_verb(word: str) -> bool:
    """Is ``word`` only ever an inflected verb ("passed", "chatting", "made"), never a noun or adjective?

    Base forms are not trusted: the lexicon lacks some nouns that are also verbs ("bar").
    """
    from lemminflect import getAllLemmas

    found = getAllLemmas(word.lower())
    verb = found.get("VERB")
    return bool(verb) and not ({"NOUN", "PROPN", "ADJ"} & set(found)) and word.lower() not in verb


@lru_cache(maxsize=65536)
def lemma(word: str) -> str:
    """The singular / base form of a content word: "benches" -> "bench", "shelves" -> "shelf".

    Nouns first (the things questions ask about), then verbs; unknown words by suffix rules.
    """
    w = word.lower()
    if len(w) <= 3 or not w.isalpha():
        return w
    from lemminflect import getAllLemmas, getAllLemmasOOV

    found = getAllLemmas(w)
    for pos in ("NOUN", "VERB", "ADJ", "PROPN"):
        if pos in found:
            return found[pos][0].lower()
    if found:
        return w
    if w.endswith("s") and not w.endswith(("ss", "us", "is")):
        oov = getAllLemmasOOV(w, upos="NOUN")
        if oov.get("NOUN"):
            return oov["NOUN"][0].lower()
    return w


@lru_cache(maxsize=65536)
def singular(word: str) -> str:
    """The singular of a noun, by ``lemminflect`` ("benches" -> "bench", "buses" -> "bus",
    "shelves" -> "shelf"); a word that is no plural noun is returned as it is (lower-cased). The one
    singulariser: the parser, the caption matcher and the simulator's vocabulary all use it."""
    w = word.lower()
    if len(w) <= 3 or not w.isalpha() or w.endswith(("ss", "us", "is")):
        return w
    from lemminflect import getAllLemmas, getAllLemmasOOV

    found = getAllLemmas(w)
    if "NOUN" in found:
        return found["NOUN"][0].lower()
    if not found and w.endswith("s"):
        oov = getAllLemmasOOV(w, upos="NOUN")
        if oov.get("NOUN"):
            return oov["NOUN"][0].lower()
    return w


@lru_cache(maxsize=65536)
def lemmas(word: str) -> frozenset[str]:
    """Every base form ``word`` may have ("hanging" -> {"hanging", "hang"}; "left" -> {"left", "leave"})."""
    w = word.lower()
    if len(w) <= 3 or not w.isalpha():
        return frozenset([w])
    from lemminflect import getAllLemmas

    found = {v.lower() for forms in getAllLemmas(w).values() for v in forms}
    return frozenset(found | {lemma(w)})


def content_words(text: str) -> list[str]:
    """The lemmas of the words that carry meaning, in order (stop words and padding dropped)."""
    return [lemma(t) for t in tokens(text) if t not in STOP_WORDS and t not in NEGATIONS]


@lru_cache(maxsize=65536)
def superlative_of(word: str) -> frozenset[str]:
    """The adjectives or adverbs ``word`` is the superlative of, by lemminflect's lexicon
    ("closest" -> {"close"}, "soonest" -> {"soon"}); empty for any other word ("west", whose lemma
    is itself)."""
    from lemminflect import getAllLemmas

    if not word.endswith("est"):
        return frozenset()
    lemmas = getAllLemmas(word)
    bases = (*lemmas.get("ADJ", ()), *lemmas.get("ADV", ()))
    return frozenset() if word in bases else frozenset(bases)


def asks_nearest(text: str) -> bool:
    """Does ``text`` ask for the nearest one, by a superlative of nearness: "nearest", "closest",
    "quickest", "reach fastest" (the superlative of an adjective of :data:`NEAR_ADJECTIVES`), or a
    word of :data:`LEAST_WORDS` before a word of how far ("the least walk", "least far from
    there", "the minimum distance")?"""
    words = tokens(text)
    if words and words[-1] == "first" and HYPOTHETICAL & set(words):
        return True  # "which bench would I reach first": the first one met is the nearest
    for i, word in enumerate(words):
        if superlative_of(word) & NEAR_ADJECTIVES:
            return True
        if word in LEAST_WORDS and DISTANCE_WORDS & set(words[i + 1 : i + 3]):
            return True
    return False
