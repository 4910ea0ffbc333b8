"""What the tools share while answering one question: the memory, the models, what was seen.

The tools need only a small view of a memory (:class:`MemoryView`): its store, its embedder, its
topological map and the folder its images live in. ``metamemory.memory.Memory`` is one; tests may
pass anything with those four.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from ..types import MemoryRecord
from .caption_match import CaptionMatch, match_captions
from .caption_words import STATS_FILE, CaptionStats, caption_stats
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


# the caption statistics live in .caption_words; their names stay importable from here
__all__ = ["STATS_FILE", "CaptionStats", "MemoryView", "ToolContext", "caption_stats"]
