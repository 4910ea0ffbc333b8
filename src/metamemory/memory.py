"""The façade: a memory you can build and ask.

:class:`Memory` is a :class:`~metamemory.memory_dir.MemoryDir` (the stored memory) that also
answers questions (:meth:`Memory.ask`, the LLM agent or the offline planner with SSR, SRR and MI)
and builds itself from a recording (:meth:`Memory.build`). Everything below it — the tools, the
agent, the build pipeline — works on the storage class, so the arrows point down. A memory served
by ``metamemory serve`` is asked from another process with
:func:`metamemory.serve.client.connect`, on the client side: this module imports nothing of
``serve``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from .memory_dir import DEFAULT_STORE_FILE, FORMAT_VERSION, IMAGES_DIR, META_FILE, TOPOMAP_FILE, MemoryDir

if TYPE_CHECKING:
    from datetime import datetime

    from .backends.base import LLM, VLM, Embedder
    from .building.pipeline import BuildStats
    from .types import Answer

__all__ = ["DEFAULT_STORE_FILE", "FORMAT_VERSION", "IMAGES_DIR", "META_FILE", "TOPOMAP_FILE", "Memory"]


class Memory(MemoryDir):
    """A memory directory that answers questions and builds itself."""

    def ask(
        self,
        question: str,
        *,
        llm: LLM | None = None,
        vlm: VLM | None = None,
        at: tuple[float, float] | None = None,
        planner: str = "auto",
        now: datetime | float | str | None = None,
        **options: Any,
    ) -> Answer:
        """Answer a question: a position, or a time, duration or yes/no (``answer.kind``, ``answer.value``)
        when it asks when, how long or whether. ``now`` is the asker's time (ISO 8601, unix seconds or
        a datetime; default: the memory's last recorded time). See
        :func:`metamemory.agent.ask.answer_question`: ``options`` are its ``use_images``, ``tools``,
        ``time_window``, ``max_steps``, ``map_reader``. ``vlm`` None is this memory's default, as
        the command line picks it (:func:`metamemory.models.default_vlm_spec`: the simulated
        perception for a simulated memory, else no VLM)."""
        from .agent.ask import answer_question

        if vlm is None:
            vlm = self.default_vlm()
        return answer_question(self, question, llm=llm, vlm=vlm, at=at, planner=planner, now=now, **options)

    def default_vlm(self) -> VLM | None:
        """The VLM ``ask``, ``serve`` and ``mcp`` give this memory when none is named (resolved once)."""
        if not hasattr(self, "_default_vlm"):
            from .config import Settings
            from .models import open_models

            self._default_vlm = open_models(self, Settings())[0]
        return self._default_vlm

    @classmethod
    def build(
        cls,
        recording: str | os.PathLike[str],
        root: str | os.PathLike[str],
        *,
        vlm: VLM | str | None = None,
        embedder: Embedder | str | None = None,
        segment_seconds: float | None = None,
        progress: bool = False,
        rebuild: bool = False,
        **reader_options: Any,
    ) -> tuple[Memory, BuildStats]:
        """Build (or resume) the memory at ``root`` from ``recording`` and return it opened, with
        what the build did (``stats.complete`` is False when some segments failed; a re-run retries
        them). ``vlm`` / ``embedder`` are backends or ``provider:model`` names (the embedder
        defaults to the bundled MiniLM); a captions file needs no VLM. ``segment_seconds`` defaults
        to the memory's own (3 for a new one); ``rebuild`` deletes the stored segments first."""
        from .backends.registry import resolve
        from .building.pipeline import build_memory
        from .config import DEFAULT_EMBEDDER
        from .recordings import open_recording

        rec = open_recording(recording, **reader_options)
        emb = resolve("embedder", embedder or DEFAULT_EMBEDDER) if not hasattr(embedder, "embed") else embedder
        model = resolve("vlm", vlm) if isinstance(vlm, str) else vlm
        memory = cls.create(root, emb.name, emb.dimension, embedder=emb)
        try:
            stats = build_memory(
                rec, memory, model, emb, seconds=segment_seconds, progress=progress, rebuild=rebuild
            )
        except BaseException:
            memory.close()
            raise
        return memory, stats
