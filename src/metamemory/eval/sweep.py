"""The caption drop-rate sweep: rebuild each simulated world's memory with the ``sim`` captioner
dropping more and more of what it sees, and measure how every method's success depends on it.

Meta-Memory keeps raw images, so its verifier still sees what captions dropped; caption-only
methods cannot. The sweep makes that difference measurable.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from .datasets import load_dataset
from .runner import Suite, run_eval

log = logging.getLogger(__name__)


def is_simulated(world_dir: Path) -> bool:
    return (world_dir / "world.json").exists() and (world_dir / "visibility.jsonl").exists()


def build_sim_memory(
    world_dir: Path, memory_dir: Path, drop_rate: float, embedder_spec: str, seed: int = 0
) -> Path:
    """Build (or resume) a memory of a simulated world with the given caption drop rate."""
    from ..backends.registry import resolve
    from ..building.pipeline import build_memory
    from ..memory import Memory
    from ..recordings import open_recording

    recording = open_recording(world_dir)
    embedder = resolve("embedder", embedder_spec)
    vlm = resolve("vlm", "sim", recordings={recording.id: world_dir}, drop_rate=drop_rate, seed=seed)
    with Memory.create(memory_dir, embedder.name, embedder.dimension, embedder=embedder) as memory:
        memory.meta["sim_drop_rate"] = drop_rate
        build_memory(recording, memory, vlm, embedder, progress=False)
    return memory_dir


def run_sweep(
    world_dirs: list[Path],
    drop_rates: list[float],
    methods: list[str],
    seeds: list[int],
    out_dir: Path,
    *,
    embedder_spec: str,
    models: Any,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Rows of every (drop rate, method, seed, question), each with its ``drop_rate``."""
    rows: list[dict[str, Any]] = []
    for drop in drop_rates:
        suites = []
        for world in world_dirs:
            memdir = out_dir / "sweep-memories" / f"{world.name}-drop{drop:g}"
            log.info("sweep: building %s with caption drop rate %g", memdir, drop)
            build_sim_memory(world, memdir, drop, embedder_spec)
            dataset = load_dataset(world, format="sim")
            suites.append(Suite(world.name, dataset.cases, memdir))
        part = run_eval(
            suites,
            methods,
            seeds,
            out_dir,
            models,
            progress=progress,
            results_file=f"sweep-drop{drop:g}.jsonl",
        )
        rows += [{**r, "drop_rate": drop} for r in part]
    return rows
