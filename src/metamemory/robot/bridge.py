"""The bridge between a robot and its memory, with no middleware in it.

A :class:`Bridge` owns one opened :class:`~metamemory.memory.Memory` while the robot drives (or,
built with ``server=``, a :class:`~metamemory.serve.client.RemoteMemory`: a running ``metamemory
serve`` stores, captions and answers, see :mod:`.served`):

- **remembering**: images and poses go in (:meth:`on_image`, :meth:`on_pose`,
  :meth:`on_transform`, :meth:`on_depth`, :meth:`on_camera_info`: plain values, see
  :mod:`.messages`); one writer thread runs the build pipeline over a :class:`~.live.LiveRecording`
  of them, so live segments get the ids, tiles, captions, consolidation and durability a
  ``metamemory build`` gives (each segment is in the store, and counted in memory.json, before the
  next is captioned; a node killed and started again resumes the same recording, see :mod:`.live`).
- **answering**: a question (:meth:`ask`) is answered by the memory's planner from where the
  robot is now (its latest pose is the route's start), in a
  :class:`~metamemory.serve.service.MemoryService` (thread-safe beside the writer: the map and the
  word statistics follow the store as it grows), and becomes :class:`~.actions.Actions` handed to
  ``publish``: the adapter's publishers.

The adapters (:mod:`.ros1`, :mod:`.ros2`) only convert messages and call these methods.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

from ..errors import MetamemoryError
from ..recordings.poses import slug
from .actions import Actions, actions_of
from .live import LiveRecording
from .messages import CameraInfoMsg, ImageMsg, PoseMsg, TransformMsg
from .poses import PoseBuffer, TransformTree
from .settings import BridgeSettings

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..backends.base import LLM, VLM
    from ..building.pipeline import BuildStats
    from ..memory import Memory
    from ..serve.client import RemoteMemory
    from .served import ServedWriter

log = logging.getLogger("metamemory.robot")

#: seconds :meth:`Bridge.close` waits for the segment in progress to be captioned and stored
CLOSE_TIMEOUT = 120.0


def recording_name(pattern: str, now: float | None = None) -> str:
    """The recording id of ``pattern`` ("{date}" -> the UTC date, e.g. robot-{date} -> robot-2026-12-22)."""
    day = datetime.fromtimestamp(time.time() if now is None else now, UTC).strftime("%Y-%m-%d")
    return slug(pattern.replace("{date}", day))


class Bridge:
    """See the module docstring. ``publish`` gets each answer's :class:`Actions` (from a worker
    thread); start the writer with :meth:`start`, stop with :meth:`close` (or ``with``)."""

    def __init__(
        self,
        memory: Memory | None,
        vlm: VLM | None,
        *,
        llm: LLM | None = None,
        settings: BridgeSettings | None = None,
        publish: Callable[[Actions], None] | None = None,
        server: RemoteMemory | None = None,
    ) -> None:
        if server is not None and (memory is not None or vlm is not None or llm is not None):
            raise MetamemoryError(
                "a bridge to a server stores and answers there (the server captions with its own "
                "--vlm and plans with its own --llm): leave --memory, --vlm and --llm out with --server"
            )
        if server is None and (memory is None or vlm is None):
            raise MetamemoryError(
                "the robot bridge captions what the camera sees and needs a VLM: pass --vlm "
                "(e.g. openai:gpt-4o, ollama:qwen2.5vl:7b), or store into a server with --server URL"
            )
        self.settings = s = settings or BridgeSettings()
        self.memory, self.vlm = memory, vlm
        self.publish = publish
        self.poses = PoseBuffer(
            s.max_position_std or None, math.radians(s.max_yaw_std) or None, s.max_pose_gap
        )
        self.tf = TransformTree(s.map_frame, s.base_frame)
        rid = recording_name(s.recording)
        origin = None if memory is None else memory.recordings().get(rid, {}).get("origin")
        self.live = LiveRecording(rid, self.poses, origin=origin, frame_rate=s.frame_rate, quiet=s.quiet)
        self.served: ServedWriter | None = None
        self.service: Any
        if server is not None:  # questions go to the server too: one served memory for the robot
            from .served import ServedWriter

            self.served = ServedWriter(server, self.live)
            self.service = server
        else:
            from ..serve.service import MemoryService

            self.service = MemoryService(memory, vlm=vlm, llm=llm, workers=1, caption_worker=False)  # type: ignore[arg-type]
        self._asks = ThreadPoolExecutor(max_workers=1, thread_name_prefix="metamemory-robot-ask")
        self._writer = threading.Thread(target=self._write, name="metamemory-robot-write", daemon=True)
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self.build_stats: BuildStats | None = None
        self._store_latency: list[float] = []
        #: seconds from a question arriving to its actions being published
        self.answer_latency: list[float] = []
        self._segments_stored = 0
        self.poor_poses = 0

    @property
    def error(self) -> BaseException | None:
        """Why the writer stopped (the node then stops), None while it runs."""
        return self.served.error if self.served is not None else self._error

    @property
    def segments_stored(self) -> int:
        """Segments in the store (with a server: acknowledged by it, spooled there)."""
        return self.served.segments_stored if self.served is not None else self._segments_stored

    @property
    def store_latency(self) -> list[float]:
        """Seconds from a segment's last frame arriving to the segment being stored (acknowledged)."""
        return self.served.store_latency if self.served is not None else self._store_latency

    # ---- lifetime --------------------------------------------------------------------------

    def start(self) -> Bridge:
        if self.served is not None:
            self.served.start()
            return self
        assert self.memory is not None
        self._segments_stored = self.memory.store.count()
        self._writer.start()
        return self

    def _write(self) -> None:
        from ..building.pipeline import build_memory

        try:
            self.build_stats = stats = build_memory(
                self.live, self.memory, self.vlm, self.memory.embedder,
                concurrency=1, batch_size=1, progress=self._stored,
            )  # fmt: skip
            if not self.live.closed:  # it stopped early: the VLM failed segment after segment
                raise MetamemoryError(stats.failure_message(self.live.id) or "the build stopped")
        except BaseException as exc:  # the node reports it and stops (a respawn resumes the recording)
            self._error = exc
            log.error("storing the drive failed, the node stops: %s", exc)

    def _stored(self, n: int | None) -> None:
        # the pipeline's progress callback, after each batch of one segment: the segment just stored
        # is the latest completed one, but for an idle run's last, decided one segment later
        seen = self.live.last_segment
        if n is None or seen is None:
            return
        assert self.memory is not None
        with self._lock:
            count = self.memory.store.count()
            if count > self._segments_stored:
                self._store_latency.append(time.monotonic() - seen[1])
            self._segments_stored = count

    def close(self, timeout: float = CLOSE_TIMEOUT) -> None:
        """Complete the segment in progress, store it, finish the recording, stop answering."""
        self.live.close()
        if self.served is not None:
            self.served.close(timeout)
        elif self._writer.is_alive():
            self._writer.join(timeout)
            if self._writer.is_alive():
                log.warning("the last segment was not stored within %.0f s; it is lost", timeout)
        self._asks.shutdown(wait=True, cancel_futures=True)
        if self.served is None:
            self.service.close()

    def __enter__(self) -> Bridge:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- input -----------------------------------------------------------------------------

    def on_image(self, msg: ImageMsg) -> None:
        self.live.add_image(msg)

    def on_depth(self, msg: ImageMsg) -> None:
        self.live.add_depth(msg)

    def on_camera_info(self, msg: CameraInfoMsg) -> None:
        self.live.add_camera_info(msg)

    def on_pose(self, msg: PoseMsg) -> None:
        if self.poses.add(msg):
            self.poor_poses += 1
        self.live.resolve()

    def on_transform(self, msg: TransformMsg) -> None:
        pose = self.tf.add(msg)
        if pose is not None:
            self.on_pose(pose)

    def position(self) -> tuple[float, float] | None:
        """Where the robot is now (its latest pose), the start of every answer's route."""
        latest = self.poses.latest
        return None if latest is None else (latest.xyz[0], latest.xyz[1])

    # ---- answering -------------------------------------------------------------------------

    def ask(self, question: str) -> Future[Actions]:
        """Answer ``question`` from where the robot is; the future's actions are also published."""
        received = time.monotonic()
        return self._asks.submit(self._answer, question, received)

    def _answer(self, question: str, received: float) -> Actions:
        from ..replies import failure_json

        try:
            result = self.service.ask(question, self.position())
        except MetamemoryError as exc:
            result = getattr(exc, "result", None) or failure_json(question, str(exc))
            log.warning("question %r failed: %s", question[:80], exc)
        actions = actions_of(result, self.settings.goal_at)
        if actions.goal is None:
            log.info("no goal for %r: %s", question[:80], actions.no_goal)
        if self.publish is not None:
            self.publish(actions)
        self.answer_latency.append(time.monotonic() - received)
        return actions

    def status(self) -> dict[str, Any]:
        """What the node has done: frames, segments stored, latencies, the writer's error."""

        def mean(xs: list[float]) -> float | None:
            return round(sum(xs) / len(xs), 4) if xs else None

        return {
            "recording": self.live.id,
            **self.live.status(),
            "segments_stored": self.segments_stored,
            "poor_poses": self.poor_poses,
            "store_latency_s": mean(self.store_latency),
            "store_latency_max_s": round(max(self.store_latency), 4) if self.store_latency else None,
            "answer_latency_s": mean(self.answer_latency),
            "error": None if self.error is None else str(self.error),
            **({} if self.served is None else self.served.status()),
        }


__all__ = ["CLOSE_TIMEOUT", "Bridge", "recording_name"]
