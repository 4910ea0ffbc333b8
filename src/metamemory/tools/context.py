"""What the tools share while answering one question: the memory, the models, the trace."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..types import MemoryRecord

if TYPE_CHECKING:
    from PIL.Image import Image

    from ..backends.base import LLM, VLM, Verification
    from ..memory import Memory


@dataclass
class ToolContext:
    """The memory being questioned and the models the tools may call.

    ``vlm`` None means no image check is possible (candidates come back unverified);
    ``use_images`` False is the no-raw-images ablation: the VLM judges from captions only.
    ``time_window`` restricts every retrieval to memories recorded inside it (NaVQA-style).
    """

    memory: Memory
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

    def verify_all(self, records: list[MemoryRecord], target: str) -> list[Verification | None]:
        """VLM verification of each record, ``concurrency`` at a time (None without a VLM)."""
        if self.vlm is None or not records:
            return [None] * len(records)
        vlm = self.vlm

        def one(record: MemoryRecord) -> Verification:
            return vlm.verify(self.load_image(record), record, target)

        if len(records) == 1 or self.concurrency <= 1:
            return [one(r) for r in records]
        with ThreadPoolExecutor(max_workers=self.concurrency) as pool:
            return list(pool.map(one, records))

    def remember(self, records: list[MemoryRecord]) -> None:
        for r in records:
            self.seen[r.id] = r

    def candidate_json(
        self, record: MemoryRecord, similarity: float | None, verification: Verification | None
    ) -> dict[str, Any]:
        """A retrieved memory as the tools report it to the planner/LLM."""
        return {
            "id": record.id,
            "x": round(record.x, 3),
            "y": round(record.y, 3),
            "time": round(record.time, 3),
            "similarity": None if similarity is None else round(float(similarity), 4),
            "verified": None if verification is None else verification.present,
            "caption": record.caption,
            "refined_caption": None if verification is None else verification.caption,
            "image_path": record.image_path,
        }
