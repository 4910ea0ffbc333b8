"""Does a caption say the target is there? Verification when there is no image to look at.

Real captions describe things in other words than questions do ("yellow police call pole" vs "a
bright yellow emergency call box labeled POLICE HELP"), so requiring every word fails, and a long
caption's one embedding is diluted by everything else it describes. The match therefore looks at
each piece of the caption (sentences, list items) and combines two signals:

- **lexical**: the share of the target's content words (lemmas) the piece names, each weighted by
  its rarity in the memory (IDF) and the head noun twice; a head that appears only as a modifier of
  another noun ("bicycle lane sign" for "bicycle") counts a quarter;
- **semantic**: the cosine of the target's and the piece's embeddings.

A colour contradiction (the caption's only mentions of the thing carry another colour: "a blue
chair" for "red chair") rules a piece out. The thresholds were calibrated on hand-labelled pairs
(``tests/tools/test_caption_match.py``); the decision and its terms are reported.

What depends on a text alone is computed once and remembered, in bounded LRU caches (entries, not
bytes; thread-safe): a caption's pieces and their words (:data:`PARSE_CACHE_SIZE` captions), a
target's words (:data:`TARGET_CACHE_SIZE`), the embeddings of pieces and words
(:class:`_VectorCache`). A caption's text is its key, so a record that is replaced has a new key and
nothing can go stale; the word statistics (IDF) are not cached here, they come with each call.
"""

from __future__ import annotations

import math
import re
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

from ..language.chunk import noun_phrase, noun_phrases
from ..language.words import COLOURS, STOP_WORDS, colour, lemma, lemmas, readings, tokens, wordset

if TYPE_CHECKING:
    import numpy as np

    from ..backends.base import Embedder

#: a piece matches when LEXICAL_WEIGHT * lexical + (1 - LEXICAL_WEIGHT) * semantic' >= THRESHOLD,
#: semantic' = the cosine rescaled from [SEM_FLOOR, SEM_CEIL] to [0, 1]; or on meaning alone when
#: the cosine reaches SEM_ALONE (synonyms: "couch" for "sofa")
LEXICAL_WEIGHT = 0.6
SEM_FLOOR, SEM_CEIL = 0.25, 0.75
THRESHOLD = 0.61
SEM_ALONE = 0.70
#: word weights (times the word's IDF): the head noun, noun modifiers ("police call"), adjectives
HEAD_WEIGHT, NOUN_WEIGHT, ADJ_WEIGHT = 1.5, 1.2, 0.8
MODIFIER_CREDIT = 0.25
#: two words "mean nearly the same" at this cosine of their embeddings ("bike"/"bicycle" 0.92,
#: "seat"/"chair" 0.77; "red"/"blue" 0.73 and "car"/"sedan" 0.69 do not); such a word counts SOFT_CREDIT
WORD_SIM = 0.75
#: a piece that lacks the head noun must still reach this lexical share to match
HEADLESS_MIN_LEXICAL = 0.5
SOFT_CREDIT = 0.8
_GENERIC = frozenset(["place", "spot", "area", "location", "thing", "object", "item", "somewhere"])
#: captions whose parse (pieces, tokens, lemmas, noun phrases) is remembered; longer captions than
#: PARSE_CACHE_MAX_CHARS are parsed every time
PARSE_CACHE_SIZE = 8192
PARSE_CACHE_MAX_CHARS = 8192
#: targets whose words (content lemmas, head, colours) are remembered
TARGET_CACHE_SIZE = 4096


@dataclass(frozen=True)
class CaptionMatch:
    present: bool
    score: float  # the combined score of the best piece, 0..1
    lexical: float
    semantic: float  # raw cosine of the best piece
    piece: str = ""
    contradiction: str = ""  # e.g. "blue chair" when a red one was asked for


def pieces(caption: str) -> list[str]:
    """A caption cut into sentences and list items (markdown bullets and headings stripped)."""
    text = re.sub(r"[*#_`]+", " ", caption)
    parts = re.split(r"\n+|(?<=[.!?;])\s+|\s+-\s+|^\s*\d+\.\s+", text, flags=re.MULTILINE)
    out: list[str] = []
    heading = ""
    for p in (re.sub(r"\s+", " ", p).strip(" -:;,.") for p in parts):
        if not tokens(p):
            continue
        if len(tokens(p)) <= 3 and not re.search(r"[.!?]$", p):  # a heading ("Bicycles:") joins what follows
            heading = f"{heading} {p}".strip()
            continue
        out.append(f"{heading}: {p}" if heading else p)
        heading = ""
    if heading:
        out.append(heading)
    return out or [caption.strip()]


@dataclass(frozen=True)
class _Piece:
    """One piece of a caption and what matching reads of it (computed once per caption text)."""

    text: str
    units: tuple[str, ...]  # the piece, then its noun phrases that differ from it
    toks: tuple[str, ...]
    lem: tuple[str, ...]  # lemma of each token
    lemset: frozenset[str]
    forms: frozenset[str]  # every lemma of every token
    colours: frozenset[str]  # colours the piece names
    phrases: tuple[tuple[frozenset[str], frozenset[str]], ...]  # (colours, lemmas) of each noun phrase


@dataclass(frozen=True)
class _Caption:
    pieces: tuple[_Piece, ...]
    words: frozenset[str]  # lemmas of its alphabetic non-stop-word tokens (for _near_words)


def _parse_piece(p: str) -> _Piece:
    toks = tuple(tokens(p))
    lem = tuple(lemma(t) for t in toks)
    forms = frozenset().union(*(lemmas(t) for t in toks)) if toks else frozenset()
    phrases = noun_phrases(p)
    units = (p, *(ph.text for ph in phrases if ph.text != p))
    per_phrase = []
    for ph in phrases:
        ptoks = tokens(ph.text)
        per_phrase.append(
            (frozenset(c for t in ptoks if (c := colour(t))), frozenset(lemma(t) for t in ptoks))
        )
    return _Piece(
        p,
        units,
        toks,
        lem,
        frozenset(lem),
        forms,
        frozenset(c for t in toks if (c := colour(t))),
        tuple(per_phrase),
    )


def _parse_caption_uncached(caption: str) -> _Caption:
    parsed = tuple(_parse_piece(p) for p in pieces(caption))
    words = frozenset(
        lemma(t) for piece in parsed for t in piece.toks if t.isalpha() and t not in STOP_WORDS
    )
    return _Caption(parsed, words)


_parse_caption_cached = lru_cache(maxsize=PARSE_CACHE_SIZE)(_parse_caption_uncached)


def _parse_caption(caption: str) -> _Caption:
    """A caption's pieces and words; immutable, so a remembered one is shared safely."""
    if len(caption) <= PARSE_CACHE_MAX_CHARS:
        return _parse_caption_cached(caption)
    return _parse_caption_uncached(caption)


def clear_caches() -> None:
    """Forget every remembered parse and embedding (tests; nothing here goes stale)."""
    _parse_caption_cached.cache_clear()
    _target_words_cached.cache_clear()
    _CACHE.clear()


class _VectorCache:
    """Embeddings of caption pieces, shared across questions (bounded, thread-safe)."""

    def __init__(self, size: int = 50_000) -> None:
        self.size = size
        self._data: OrderedDict[tuple[str, str], np.ndarray] = OrderedDict()
        self._lock = threading.Lock()

    def vectors(self, embedder: Embedder, texts: Sequence[str]) -> list[np.ndarray]:
        key = embedder.name
        with self._lock:
            missing = [t for t in dict.fromkeys(texts) if (key, t) not in self._data]
        if missing:
            new = embedder.embed(list(missing))
            with self._lock:
                for t, v in zip(missing, new, strict=True):
                    self._data[(key, t)] = v
                while len(self._data) > self.size:
                    self._data.popitem(last=False)
        with self._lock:
            return [self._data[(key, t)] for t in texts]

    def clear(self) -> None:
        with self._lock:
            self._data.clear()

    def __len__(self) -> int:
        return len(self._data)


_CACHE = _VectorCache()


def _head_share(content: list[str], head: str | None, idf: Mapping[str, float]) -> float:
    """The lexical score a piece gets from naming the head alone."""
    total = sum(idf.get(w, 1.0) * _weight(w, head) for w in content)
    return idf.get(head or "", 1.0) * HEAD_WEIGHT / total if total and head in content else 1.0


def _weight(word: str, head: str | None) -> float:
    if word == head:
        return HEAD_WEIGHT
    pos = readings(word)
    return NOUN_WEIGHT if "NOUN" in pos or not pos else ADJ_WEIGHT


def _target_words(target: str) -> tuple[list[str], str | None, set[str]]:
    """(content lemmas, head lemma, colours) of a target phrase (fresh containers: callers may
    change them)."""
    content, head, colours = _target_words_cached(target)
    return list(content), head, set(colours)


@lru_cache(maxsize=TARGET_CACHE_SIZE)
def _target_words_cached(target: str) -> tuple[tuple[str, ...], str | None, frozenset[str]]:
    content, head, colours = _parse_target(target)
    return tuple(content), head, frozenset(colours)


def _parse_target(target: str) -> tuple[list[str], str | None, set[str]]:
    words = [w for w in tokens(target) if w not in STOP_WORDS]
    colours = {c for w in words if (c := colour(w))}
    content = [lemma(w) for w in words if w not in COLOURS and lemma(w) not in _GENERIC] or [
        lemma(w) for w in words if w not in COLOURS
    ]
    phrase = noun_phrase(target)
    head = lemma(phrase.head) if phrase is not None else (content[-1] if content else None)
    if head in _GENERIC and content:
        head = content[-1]
    return content, head, colours


def _lexical(
    content: list[str],
    head: str | None,
    colours: set[str],
    piece: _Piece,
    idf: Mapping[str, float],
    near: Mapping[str, set[str]],
) -> tuple[float, str, bool]:
    """(weighted share of the target's words the piece names, contradiction text or "", whether
    the head noun or a word meaning nearly the same is there).

    A word counts fully when the piece has it (any of its lemmas), :data:`SOFT_CREDIT` when the
    piece has a word of nearly the same meaning (``near``: "bicycle" for "bike")."""
    toks, lem, forms = piece.toks, piece.lem, piece.forms
    weights = {w: idf.get(w, 1.0) * _weight(w, head) for w in content}
    total = sum(weights.values()) + (1.0 if colours else 0.0)
    if total <= 0:
        return 0.0, "", False
    head_found = False
    related = set(content).union(*(near.get(w, set()) for w in content))
    got = 0.0
    for w, weight in weights.items():
        exact = w in forms or bool(lemmas(w) & forms)
        soft = not exact and bool(near.get(w, set()) & piece.lemset)
        if not (exact or soft):
            continue
        accepted = {w} | (near.get(w, set()) if soft else set())
        credit = _head_credit(toks, lem, accepted, related) if w == head else 1.0
        head_found = head_found or w == head
        got += weight * credit * (1.0 if exact else SOFT_CREDIT)
    contradiction = ""
    if colours:  # the colour counts as one more word
        said = _colours_of(toks, lem, {head or (content[-1] if content else "")} | near.get(head or "", set()))
        in_piece = piece.colours
        if said and not said & colours:
            contradiction = f"{'/'.join(sorted(said))} {head}"
        elif said & colours or _colour_with_match(piece, colours, related):
            got += 1.0
        elif colours & in_piece:
            got += 0.5
        elif in_piece:  # only other colours: "a white sedan" when a black car was asked for
            contradiction = f"{'/'.join(sorted(in_piece))}, not {'/'.join(sorted(colours))}"
    return got / total, contradiction, head_found or head not in weights


#: nouns that make a compound with the noun before them: a "bicycle lane" is no bicycle
_COMPOUND_HEADS = wordset("rack station sign lane path shop store lot route area zone room")


def _head_credit(toks: Sequence[str], lem: Sequence[str], heads: set[str], target_words: set[str]) -> float:
    """How fully the caption names the head noun: 1 as a head ("a bicycle is ..."), 0.6 after another
    noun the target does not have ("office chair" for "chair"), 0.25 only as a modifier of another
    noun ("bicycle lane")."""
    best = 0.0
    for i, w in enumerate(lem):
        if w not in heads and not heads & lemmas(toks[i]):
            continue
        nxt = toks[i + 1] if i + 1 < len(toks) else ""
        plural = toks[i] != w
        modifier = (
            not plural
            and nxt.isalpha()
            and nxt not in STOP_WORDS
            and not colour(nxt)
            and (lemma(nxt) in _COMPOUND_HEADS or (readings(nxt) and "VERB" not in readings(nxt)))
        )
        prev = toks[i - 1] if i > 0 else ""
        specialised = (
            prev.isalpha()
            and prev not in STOP_WORDS
            and lemma(prev) not in target_words
            and not colour(prev)
            and "NOUN" in readings(prev)
            and "ADJ" not in readings(prev)
        )
        best = max(best, MODIFIER_CREDIT if modifier else 0.6 if specialised else 1.0)
    return best


def _colour_with_match(piece: _Piece, colours: set[str], words: set[str]) -> bool:
    """Is a wanted colour said in the same noun phrase as one of the target's words?"""
    return any(colours & said and words & named for said, named in piece.phrases)


def _colours_of(toks: Sequence[str], lem: Sequence[str], heads: set[str]) -> set[str]:
    """Colours written right before the head's mentions ("a red plastic chair")."""
    out: set[str] = set()
    for i, w in enumerate(lem):
        if w not in heads:
            continue
        for j in range(i - 1, max(-1, i - 4), -1):
            if toks[j] in ("and", "or", "with", "a", "an", "the", ",") or toks[j] in STOP_WORDS:
                break
            c = colour(toks[j])
            if c:
                out.add(c)
    return out


def match_captions(
    target: str,
    captions: Sequence[str],
    embedder: Embedder,
    idf: Mapping[str, float] | None = None,
) -> list[CaptionMatch]:
    """Match ``target`` against each caption (see the module docs)."""
    import numpy as np

    if not captions:
        return []
    idf = idf or {}
    content, head, colours = _target_words(target)
    parsed = [_parse_caption(c) for c in captions]
    # each piece is compared whole and by its noun phrases: a short target against a long
    # sentence scores low even when the sentence names it
    flat = [u for cap in parsed for p in cap.pieces for u in p.units]
    vectors = _CACHE.vectors(embedder, [target, *flat])
    sims = np.asarray(vectors[1:]) @ vectors[0] if flat else np.zeros(0)
    near = _near_words(content, parsed, embedder)
    out: list[CaptionMatch] = []
    at = 0
    for cap in parsed:
        best: CaptionMatch | None = None
        contradicted = ""
        for piece in cap.pieces:
            p = piece.text
            n = len(piece.units)
            cos = float(sims[at : at + n].max())
            at += n
            lex, contradiction, head_found = _lexical(content, head, colours, piece, idf, near)
            contradicted = contradicted or contradiction
            sem = min(1.0, max(0.0, (cos - SEM_FLOOR) / (SEM_CEIL - SEM_FLOOR)))
            score = 0.0 if contradiction else LEXICAL_WEIGHT * lex + (1 - LEXICAL_WEIGHT) * sem
            # meaning alone decides only for synonyms (no shared word: "couch" for "sofa"); shared
            # words inflate the cosine ("fire alarm" vs "fire extinguisher")
            alone = cos >= SEM_ALONE and (lex == 0.0 or lex >= _head_share(content, head, idf))
            # without its head noun a piece must name most of the rest ("yellow police call" box for
            # "yellow police call pole"; not "emergency" exit for "emergency phone")
            named = head_found or lex >= HEADLESS_MIN_LEXICAL
            present = not contradiction and ((score >= THRESHOLD and named) or alone)
            cand = CaptionMatch(present, round(score, 4), round(lex, 4), round(cos, 4), p, contradiction)
            if best is None or (cand.present, cand.score) > (best.present, best.score):
                best = cand
        assert best is not None
        if not best.present and contradicted and not best.contradiction:
            best = CaptionMatch(False, best.score, best.lexical, best.semantic, best.piece, contradicted)
        out.append(best)
    return out


def _near_words(content: list[str], parsed: list[_Caption], embedder: Embedder) -> dict[str, set[str]]:
    """For each target word, the captions' words of nearly the same meaning (cosine >= WORD_SIM)."""
    import numpy as np

    words = sorted(frozenset().union(*(cap.words for cap in parsed)) - set(content) - COLOURS)
    wanted = [w for w in content if w not in COLOURS]
    if not words or not wanted:
        return {}
    vectors = np.asarray(_CACHE.vectors(embedder, [*wanted, *words]))
    sims = vectors[: len(wanted)] @ vectors[len(wanted) :].T
    return {w: {words[j] for j in np.flatnonzero(sims[i] >= WORD_SIM)} for i, w in enumerate(wanted)}


#: a thing's name and a caption's name for it mean the same thing from this cosine on (all-MiniLM-L6-v2,
#: dev pairs: "couch"/"sofa" 0.86, "trash can"/"trash bin" 0.72, "bookcase"/"bookshelf" 0.71 do;
#: "fire truck"/"fire extinguisher" 0.66, "motorcycle"/"car" 0.58 do not)
SYNONYM_SIM = 0.70


def nearest_name(name: str, names: Sequence[str], embedder: Embedder) -> tuple[str, float] | None:
    """The one of ``names`` closest in meaning to ``name`` and its cosine, when that reaches
    :data:`SYNONYM_SIM` ("bookcase" -> "bookshelf"); None otherwise."""
    options = [n for n in dict.fromkeys(names) if n and n != name]
    if not options:
        return None
    best, sim = max(zip(options, similarities(name, options, embedder), strict=True), key=lambda o: o[1])
    return (best, sim) if sim >= SYNONYM_SIM else None


def similarities(text: str, options: Sequence[str], embedder: Embedder) -> list[float]:
    """The embedder's cosine of ``text`` to each of ``options`` (embeddings cached across calls)."""
    import numpy as np

    vectors = np.asarray(_CACHE.vectors(embedder, [text, *options]), dtype=float)
    vectors /= np.maximum(np.linalg.norm(vectors, axis=1, keepdims=True), 1e-12)
    return [float(s) for s in vectors[1:] @ vectors[0]]


def names_unquoted(caption: str, name: str) -> bool:
    """Does ``caption`` name ``name`` outside quotation marks? One that quotes it reads a sign of it
    ("a sign saying 'Admin Pantry'"); one that names it in its own words says the camera is there."""
    bare = re.sub(r"'[^']*'|\"[^\"]*\"", " ", caption).lower()
    return f" {name.lower()} " in f" {re.sub(r'[^a-z0-9 ]', ' ', bare)} "


def near_words(word: str, captions: Sequence[str], embedder: Embedder) -> set[str]:
    """The words of ``captions`` (lemmas) that are ``word`` or nearly mean it (cosine >=
    :data:`WORD_SIM`: "couch" for "sofa"); empty when none of them names it."""
    parsed = [_parse_caption(c) for c in captions]
    own = lemma(word)
    found = {own} if any(own in cap.words for cap in parsed) else set()
    return found | _near_words([own], parsed, embedder).get(own, set())


def idf_table(captions: Sequence[str]) -> dict[str, float]:
    """Inverse document frequency of each content lemma over ``captions`` (smoothed, >= 0.1)."""
    n = len(captions)
    df: dict[str, int] = {}
    for c in captions:
        for w in {lemma(t) for t in tokens(c) if t not in STOP_WORDS}:
            df[w] = df.get(w, 0) + 1
    return {w: max(0.1, math.log((n + 1) / (d + 0.5))) for w, d in df.items()}
