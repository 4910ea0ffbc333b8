"""A served memory's caption word statistics, kept current by its writes instead of rescanned.

The tools read the statistics (IDF for caption matching, the vocabulary for spelling) with
:func:`metamemory.tools.caption_words.caption_stats`, which keys them by the stored count and computes
them from every caption when the count is new: 2-3 s at 100k memories, paid by the first ask after
every write. :class:`LiveWordStats` keeps the counts behind them (each word's document frequency
and occurrences) and, before a write stores its records, files the statistics of the memory as it
will be under the count it will have, so no ask rescans. They are exactly what a rescan gives
(``tests/serve/test_serve_wordstats.py`` checks it): the same words (``language.words``), the same
IDF formula (``tools.caption_match.idf_table``).

A write that fails withdraws what it filed; a write made around the service (the caption worker's
build pipeline) changes the count unseen, and the next write first counts everything again.
"""

from __future__ import annotations

import math
import threading
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

#: the floor of a word's IDF (as ``tools.caption_match.idf_table``)
IDF_FLOOR = 0.1


def idf_of(df: dict[str, int], n: int) -> dict[str, float]:
    """IDF of each word from its document frequency over ``n`` captions (``idf_table``'s formula)."""
    return {w: max(IDF_FLOOR, math.log((n + 1) / (d + 0.5))) for w, d in df.items()}


class WordCounts:
    """Document frequency of each content lemma and occurrences of each word over ``n`` captions."""

    def __init__(self) -> None:
        self.n = 0
        self.df: dict[str, int] = {}
        self.vocabulary: dict[str, int] = {}

    def add(self, captions: Iterable[str]) -> None:
        """Count ``captions`` in (a caption repeated is split into words once)."""
        from ..language.words import STOP_WORDS, lemma, tokens

        df, vocabulary = self.df, self.vocabulary
        for caption, times in Counter(captions).items():
            self.n += times
            words = tokens(caption)
            for t in words:
                vocabulary[t] = vocabulary.get(t, 0) + times
            for w in {lemma(t) for t in words if t not in STOP_WORDS}:
                df[w] = df.get(w, 0) + times

    def stats(self) -> Any:
        """The :class:`~metamemory.tools.caption_words.CaptionStats` of the counted captions (copies)."""
        from ..tools.caption_words import CaptionStats

        return CaptionStats(idf_of(self.df, self.n), dict(self.vocabulary))


class LiveWordStats:
    """The word statistics of ``memory``'s captions, filed for the tools before each write.

    Call :meth:`before_write` with the captions about to be stored (under the service's write
    lock), then :meth:`after_write` with whether the store took them."""

    def __init__(self, memory: Any) -> None:
        self._memory = memory
        self._counts: WordCounts | None = None
        self._lock = threading.Lock()
        self._filed: tuple[str, int] | None = None

    @property
    def _root(self) -> str:
        return str(self._memory.root)

    def _count_all(self) -> WordCounts:
        from ..tools.caption_words import all_captions

        counts = WordCounts()
        counts.add(all_captions(self._memory.store))
        return counts

    def before_write(self, captions: Sequence[str]) -> None:
        """File the statistics of the memory with ``captions`` added, under its count after the
        write (the count now + len(captions)); the asks until then keep the current ones."""
        from ..tools.caption_words import CAPTION_STATS

        with self._lock:
            count = self._memory.store.count()
            if self._counts is None or self._counts.n != count:
                self._counts = self._count_all()  # first write, or one made around the service
                if self._counts.n != count:  # the store moved meanwhile: leave it to the tools
                    self._counts = None
                    return
            counts = self._counts
            counts.add(captions)
            key = (self._root, counts.n)
            CAPTION_STATS.file(*key, counts.stats())
            self._filed = key

    def after_write(self, ok: bool) -> None:
        """The write ended: keep what was filed (dropping the older statistics of this memory),
        or withdraw it when the write failed or the count is not the one expected."""
        from ..tools.caption_words import CAPTION_STATS

        with self._lock:
            key, self._filed = self._filed, None
            if key is None:
                return
            count = self._memory.store.count() if ok else -1
            if ok and count == key[1]:
                CAPTION_STATS.keep_only(*key)
                return
            CAPTION_STATS.withdraw(*key)
            self._counts = None  # counted again from the store at the next write

    def save(self) -> None:
        """Write the current statistics to the memory's ``caption_words.json`` (a start then reads
        them instead of counting every caption)."""
        from ..tools.caption_words import CAPTION_STATS

        with self._lock:
            counts = self._counts
            if counts is None or counts.n != self._memory.store.count():
                return
            CAPTION_STATS.save(self._root, counts.n)


__all__ = ["LiveWordStats", "WordCounts", "idf_of"]
