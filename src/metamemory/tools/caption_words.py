"""A memory's caption word statistics (rarity for matching, vocabulary for spelling) and their owner.

:class:`CaptionStatsCache` keeps them in the process by (memory root, caption count), under a lock
of its own, and beside the memory in ``MEMDIR/caption_words.json``: a scan of 100k captions takes
seconds, and a cold ``ask`` should not pay it. The tools read them with :func:`caption_stats`; a
writer that knows the statistics a write will give (``serve.wordstats.LiveWordStats``) files them
with :meth:`CaptionStatsCache.file` and keeps or withdraws them when the write ends.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from .caption_match import idf_table

if TYPE_CHECKING:
    from ..store.base import MemoryStore

#: where a memory directory keeps its caption statistics (rebuilt when the memory's size changes)
STATS_FILE = "caption_words.json"


@dataclass
class CaptionStats:
    """Word statistics of a memory's captions: rarity (IDF) for matching, vocabulary for spelling."""

    idf: dict[str, float]
    vocabulary: dict[str, int]


class CaptionedMemory(Protocol):
    """What the statistics read of a memory: where it lives and its store."""

    root: Path

    @property
    def store(self) -> MemoryStore: ...


def compute_stats(captions: list[str]) -> CaptionStats:
    """The statistics of ``captions`` (every one scanned)."""
    from ..language.words import tokens

    vocabulary: dict[str, int] = {}
    for c in captions:
        for t in tokens(c):
            vocabulary[t] = vocabulary.get(t, 0) + 1
    return CaptionStats(idf_table(captions), vocabulary)


def all_captions(store: MemoryStore) -> list[str]:
    """Every caption ``store`` holds."""
    if hasattr(store, "captions"):
        return list(store.captions()[1])
    ids, _, _ = store.positions()
    out: list[str] = []
    for i in range(0, len(ids), 1000):
        out.extend(r.caption for r in store.get(ids[i : i + 1000]))
    return out


def load_stats(path: Path, count: int) -> CaptionStats | None:
    """The saved statistics when they are of ``count`` captions and sound; None otherwise (absent,
    stale, or damaged: then they are computed again, a damaged file with a warning)."""
    import json
    import logging
    import math

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        logging.getLogger(__name__).warning("%s is unreadable (%s); computing it again", path, exc)
        return None
    if not isinstance(data, dict) or data.get("count") != count:
        return None
    idf, vocabulary = data.get("idf"), data.get("vocabulary")
    sound = (
        isinstance(idf, dict)
        and isinstance(vocabulary, dict)
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
            for v in idf.values()
        )
        and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in vocabulary.values())
    )
    if not sound:
        logging.getLogger(__name__).warning(
            "%s holds values that are not word statistics; computing it again", path
        )
        return None
    return CaptionStats({str(k): float(v) for k, v in idf.items()}, dict(vocabulary))


def save_stats(path: Path, count: int, stats: CaptionStats) -> None:
    """Write ``stats`` of ``count`` captions to ``path`` (nothing, on a read-only memory)."""
    import contextlib

    from ..atomic import write_json

    with contextlib.suppress(OSError):  # a read-only memory: the statistics live in this process only
        write_json(path, {"count": count, "idf": stats.idf, "vocabulary": stats.vocabulary}, prefix=".caption_words.")


class CaptionStatsCache:
    """The caption statistics of the memories this process reads, by (memory root, caption count).

    Thread-safe: every read and change of the table holds the cache's own lock (a scan of the
    captions does not)."""

    def __init__(self) -> None:
        self._stats: dict[tuple[str, int], CaptionStats] = {}
        self._lock = threading.Lock()

    def of(self, memory: CaptionedMemory) -> CaptionStats:
        """The statistics of ``memory`` at its current size: kept, else read from its folder, else
        computed from every caption (and saved there)."""
        store = memory.store
        count = store.count()
        found = self.get(str(memory.root), count)
        if found is not None:
            return found
        path = Path(memory.root) / STATS_FILE
        stats = load_stats(path, count)
        if stats is None:
            stats = compute_stats(all_captions(store))
            save_stats(path, count, stats)
        self.file(str(memory.root), count, stats)
        return stats

    def get(self, root: str, count: int) -> CaptionStats | None:
        """The statistics kept for the memory at ``root`` holding ``count`` captions, if any."""
        with self._lock:
            return self._stats.get((root, count))

    def counts(self, root: str) -> list[int]:
        """The caption counts the statistics of the memory at ``root`` are kept for."""
        with self._lock:
            return sorted(n for r, n in self._stats if r == root)

    def file(self, root: str, count: int, stats: CaptionStats) -> None:
        """Keep ``stats`` as those of the memory at ``root`` when it holds ``count`` captions."""
        with self._lock:
            self._stats[(root, count)] = stats

    def keep_only(self, root: str, count: int) -> None:
        """Drop the statistics of the memory at ``root`` at any other count than ``count``."""
        with self._lock:
            for old in [k for k in self._stats if k[0] == root and k[1] != count]:
                del self._stats[old]

    def withdraw(self, root: str, count: int) -> None:
        """Drop what was kept for the memory at ``root`` at ``count`` (a write that failed)."""
        with self._lock:
            self._stats.pop((root, count), None)

    def save(self, root: str, count: int) -> None:
        """Write the kept statistics of ``root`` at ``count`` to its ``caption_words.json``."""
        stats = self.get(root, count)
        if stats is not None:
            save_stats(Path(root) / STATS_FILE, count, stats)

    def clear(self) -> None:
        """Forget every memory's statistics (as a new process would start)."""
        with self._lock:
            self._stats.clear()


#: the process's one cache of caption statistics
CAPTION_STATS = CaptionStatsCache()


def caption_stats(memory: CaptionedMemory) -> CaptionStats:
    """Statistics of all captions of ``memory`` (:meth:`CaptionStatsCache.of` of the process's cache)."""
    return CAPTION_STATS.of(memory)


__all__ = [
    "CAPTION_STATS",
    "STATS_FILE",
    "CaptionStats",
    "CaptionStatsCache",
    "CaptionedMemory",
    "all_captions",
    "caption_stats",
    "compute_stats",
    "load_stats",
    "save_stats",
]
