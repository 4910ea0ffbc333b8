"""A memory of a simulated world, built with the SIMULATED perception (the ``sim`` VLM).

This is the top of :mod:`metamemory.sim`: it drives the build pipeline (recordings, building,
the memory) over a recorded world, for the demo, ``eval --sim`` and the drop-rate sweep.
Nothing else in ``sim/`` imports it, so the world generator stays below the pipeline.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..backends.base import Embedder

log = logging.getLogger(__name__)


def build_sim_memory(
    world_dir: Path,
    memory_dir: Path,
    drop_rate: float,
    embedder: Embedder | str,
    seed: int = 0,
    progress: bool = False,
) -> Path:
    """Build (or resume) a memory of a simulated world with the given caption drop rate.

    ``embedder`` is a loaded embedder (load it once for many memories) or a spec to resolve.
    """
    from ..backends.registry import resolve
    from ..building.pipeline import BuildIncompleteError, build_memory
    from ..memory import Memory
    from ..recordings import open_recording

    recording = open_recording(world_dir)
    if isinstance(embedder, str):
        embedder = resolve("embedder", embedder)
    vlm = resolve("vlm", "sim", recordings={recording.id: world_dir}, drop_rate=drop_rate, seed=seed)
    with Memory.create(memory_dir, embedder.name, embedder.dimension, embedder=embedder) as memory:
        memory.set_info("sim_drop_rate", drop_rate)
        stats = build_memory(recording, memory, vlm, embedder, progress=progress)
    log.info("%s: %d memories added, %d already stored", memory_dir, stats.added, stats.already_stored)
    if not stats.complete and not stats.interrupted:  # an evaluation over a partial memory would mislead
        raise BuildIncompleteError(stats.failure_message(str(world_dir)))
    return memory_dir
