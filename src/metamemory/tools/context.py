"""What the tools share while answering one question: the memory, the models, what was seen.

The tools need only a small view of a memory (:class:`MemoryView`): its store, its embedder, its
topological map and the folder its images live in. ``metamemory.memory.Memory`` is one; tests may
pass anything with those four.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from ..types import MemoryRecord
from .caption_match import CaptionMatch, idf_table, match_captions
from .results import Check

if TYPE_CHECKING:
    from PIL.Image import Image

    from ..backends.base import LLM, VLM, Embedder
    from ..store.base import MemoryStore
    from ..topomap import TopoMap


class MemoryView(Protocol):
    """What the tools read of a memory."""

    root: Path

    @property
    def store(self) -> MemoryStore: ...

    @property
    def embedder(self) -> Embedder: ...

    def topomap(self) -> TopoMap: ...

    def last_position(self) -> tuple[float, float] | None: ...


@dataclass
class CaptionStats:
    """Word statistics of a memory's captions: rarity (IDF) for matching, vocabulary for spelling."""

    idf: dict[str, float]
    vocabulary: dict[str, int]


_STATS: dict[tuple[str, int], CaptionStats] = {}
_STATS_LOCK = threading.Lock()


#: where a memory directory keeps its caption statistics (rebuilt when the memory's size changes)
STATS_FILE = "caption_words.json"


def caption_stats(memory: MemoryView) -> CaptionStats:
    """Statistics of all captions of ``memory``: computed once per memory size, kept in the
    process and in ``MEMDIR/caption_words.json`` (a scan of 100k captions takes seconds; a cold
    ``ask`` should not pay it)."""
    store = memory.store
    count = store.count()
    key = (str(memory.root), count)
    with _STATS_LOCK:
        if key in _STATS:
            return _STATS[key]
    path = Path(memory.root) / STATS_FILE
    stats = _load_stats(path, count)
    if stats is None:
        stats = _compute_stats(_all_captions(store))
        _save_stats(path, count, stats)
    with _STATS_LOCK:
        _STATS[key] = stats
    return stats


def _compute_stats(captions: list[str]) -> CaptionStats:
    from ..language.words import tokens

    vocabulary: dict[str, int] = {}
    for c in captions:
        for t in tokens(c):
            vocabulary[t] = vocabulary.get(t, 0) + 1
    return CaptionStats(idf_table(captions), vocabulary)


def _load_stats(path: Path, count: int) -> CaptionStats | None:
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


def _save_stats(path: Path, count: int, stats: CaptionStats) -> None:
    import contextlib

    from ..atomic import write_json

    with contextlib.suppress(OSError):  # a read-only memory: the statistics live in this process only
        write_json(path, {"count": count, "idf": stats.idf, "vocabulary": stats.vocabulary}, prefix=".caption_words.")


def _all_captions(store: MemoryStore) -> list[str]:
    if hasattr(store, "captions"):
        return list(store.captions()[1])
    ids, _, _ = store.positions()
    out: list[str] = []
    for i in range(0, len(ids), 1000):
        out.extend(r.caption for r in store.get(ids[i : i + 1000]))
    return out


@dataclass
class ToolContext:
    """The memory being questioned and the models the tools may call.

    ``vlm`` None means no image check is possible: candidates are checked against their captions
    (``verified_by: caption``). ``use_images`` False is the no-raw-images ablation: the VLM judges
    from captions only. ``time_window`` restricts every retrieval to memories recorded inside it.
    """

    memory: MemoryView
    vlm: VLM | None = None
    llm: LLM | None = None
    use_images: bool = True
    #: who reads MI's cognitive map: "auto" (the VLM if there is one), "vlm" or "rules"
    map_reader: str = "auto"
    concurrency: int = 4
    time_window: tuple[float, float] | None = None
    #: records seen by any tool, by id (the agent's answer must rest on these)
    seen: dict[str, MemoryRecord] = field(default_factory=dict)
    #: cognitive maps MI drew, in order (the CLI's --map writes the last one)
    maps: list[Any] = field(default_factory=list)

    def load_image(self, record: MemoryRecord) -> Image | None:
        if not self.use_images or not record.image_path:
            return None
        from PIL import Image as PILImage

        path = self.memory.root / record.image_path
        try:
            with PILImage.open(path) as im:
                return im.convert("RGB")
        except OSError:
            return None  # a missing/corrupt tile degrades to caption-only verification

    def match(self, target: str, texts: list[str]) -> list[CaptionMatch]:
        """Caption matches of ``target`` against ``texts`` with this memory's word statistics."""
        return match_captions(target, texts, self.memory.embedder, caption_stats(self.memory).idf)

    def check_all(self, records: list[MemoryRecord], target: str) -> list[Check]:
        """Is ``target`` in each record? The VLM when there is one (image, or caption in the
        no-images ablation), ``concurrency`` at a time; else the caption matcher."""
        if not records:
            return []
        if self.vlm is None:
            return [
                Check(m.present, "caption", "caption-match", score=m.score, evidence=m.piece)
                for m in self.match(target, [r.caption for r in records])
            ]
        vlm = self.vlm

        def one(record: MemoryRecord) -> Check:
            image = self.load_image(record)
            v = vlm.verify(image, record, target)
            return Check(
                v.present, "image" if image is not None else "caption", "vlm", refined_caption=v.caption
            )

        if len(records) == 1 or self.concurrency <= 1:
            return [one(r) for r in records]
        with ThreadPoolExecutor(max_workers=self.concurrency) as pool:
            return list(pool.map(one, records))

    def remember(self, records: list[MemoryRecord]) -> None:
        for r in records:
            self.seen[r.id] = r
