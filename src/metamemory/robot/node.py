"""What both ROS adapters do around the bridge: open the memory and the models, merge the
parameters, keep the node alive until it is stopped, close it cleanly.

A node stopped by Ctrl-C or SIGTERM completes and stores the segment in progress and finishes the
recording; one killed outright loses only that segment (the next start resumes, see :mod:`.live`).
"""

from __future__ import annotations

import json
import logging
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from .settings import BridgeSettings

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..config import Settings
    from .bridge import Bridge

log = logging.getLogger("metamemory.robot")

#: seconds between two status messages
STATUS_SECONDS = 1.0


def open_bridge(
    memory_dir: str,
    settings: BridgeSettings,
    models: Settings,
    embedder_named: bool,
    sim_recording: str | None = None,
) -> Bridge:
    """The bridge over the memory at ``memory_dir`` (created when new) with the models ``models``
    names; an existing memory keeps its own embedder unless one was named (``embedder_named``).
    ``sim_recording``: the simulated campus recording being played, for ``--vlm sim``."""
    from pathlib import Path

    from ..backends.registry import resolve
    from ..memory import META_FILE, Memory
    from ..models import open_models
    from .bridge import Bridge

    spec = models.embedder
    if not embedder_named and (Path(memory_dir) / META_FILE).exists():
        spec = Memory.open(memory_dir).embedder_name
    embedder = resolve("embedder", spec, **models.backend_options())
    memory = Memory.create(memory_dir, embedder.name, embedder.dimension, embedder=embedder)
    try:
        with _stop_signals_ignored():
            memory.store  # noqa: B018 - opened now, so a Lite store's server process inherits the mask
        vlm, llm = open_models(memory, models)
        if sim_recording is not None:  # the live recording's frames are the played campus tour's
            vlm = resolve("vlm", models.vlm or "sim", recordings=[sim_recording], **models.backend_options())
        bridge = Bridge(memory, vlm, llm=llm, settings=settings)  # type: ignore[arg-type]
        bridge.service.warm_up()
    except BaseException:
        memory.close()
        raise
    return bridge


def open_served_bridge(url: str, token: str | None, settings: BridgeSettings) -> Bridge:
    """The bridge into the memory a running ``metamemory serve`` at ``url`` serves: segments are
    cut here and stored, captioned and asked there (:mod:`.served`); nothing else is opened."""
    from ..serve.client import RemoteMemory
    from .bridge import Bridge

    return Bridge(None, None, settings=settings, server=RemoteMemory(url, token))


@contextmanager
def _stop_signals_ignored() -> Iterator[None]:
    """SIGINT and SIGTERM ignored meanwhile: a child process started now (Milvus Lite's server)
    keeps ignoring them. A Ctrl-C or roslaunch signals the node's whole process group; the node
    then closes its store itself, instead of finding its server killed under it (its flush would
    retry for minutes). The server still ends with the node."""
    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def merged_settings(flags: dict[str, Any], params: dict[str, Any], middleware: str) -> BridgeSettings:
    """The node's parameters over the defaults, the command's flags over both."""
    return BridgeSettings.from_mapping(
        {**params, **{k: v for k, v in flags.items() if v is not None}}, middleware
    )


def spin(bridge: Bridge, running: Callable[[], bool], status: Callable[[str], None]) -> int:
    """Run until ``running()`` turns false, SIGINT/SIGTERM, or the writer fails; publish the status
    each second; then close the bridge (storing the segment in progress). Returns the exit code."""
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        bridge.start()
        while not stop.wait(STATUS_SECONDS) and running() and bridge.error is None:
            status(json.dumps(bridge.status()))
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        log.info("stopping: storing the segment in progress")
        bridge.close()
        status(json.dumps(bridge.status()))
        if bridge.memory is not None:
            bridge.memory.close()
    return 1 if bridge.error is not None else 0


__all__ = ["STATUS_SECONDS", "merged_settings", "open_bridge", "open_served_bridge", "spin"]
