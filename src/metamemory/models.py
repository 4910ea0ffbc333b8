"""The models a command works with over one memory, and the one rule for the default backends.

:func:`default_vlm_spec` is the rule: a memory (or a recording) that is only simulated gets the
simulated perception (``sim``) when no VLM is named, because it is the only VLM that can see a
simulated world; anything else gets no VLM unless one is named (and the bundled MiniLM embedder,
:data:`metamemory.config.DEFAULT_EMBEDDER`). ``build``, ``ask``, ``eval``, ``serve``, ``mcp``,
the demo and :meth:`metamemory.Memory.ask` all go through it, so the same memory gets the same
models whichever front end asks.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .backends.base import LLM, VLM
    from .config import Settings
    from .memory_dir import MemoryDir

log = logging.getLogger("metamemory")


def default_vlm_spec(recordings: Mapping[str, str | Path], named: str | None = None) -> str | None:
    """The VLM to use over ``recordings`` (id -> the path each was recorded from): ``named`` when
    given, else ``"sim"`` when every recording is simulated, else None (no VLM)."""
    from .sim.files import is_simulated

    if named:
        return named
    if recordings and all(is_simulated(Path(p)) for p in recordings.values()):
        log.info("simulated recording: using the simulated perception (--vlm sim)")
        return "sim"
    return None


def open_models(
    memory: MemoryDir, settings: Settings, seed: int | None = None
) -> tuple[VLM | None, LLM | None]:
    """The VLM and LLM named in ``settings`` (either may be None), the VLM by :func:`default_vlm_spec`."""
    from .backends.registry import resolve

    options: dict[str, Any] = settings.backend_options()
    if seed is not None:
        options["seed"] = seed
    recordings = memory.recording_paths()
    spec = default_vlm_spec(recordings, settings.vlm)
    vlm = resolve("vlm", spec, recordings=recordings, **options) if spec else None
    llm = resolve("llm", settings.llm, **options) if settings.llm else None
    return vlm, llm
