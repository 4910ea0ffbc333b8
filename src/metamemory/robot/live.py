"""A recording that is still being made: frames arrive from the robot and leave as segments.

:class:`LiveRecording` is a :class:`~metamemory.recordings.base.Recording` like a bag or a folder,
so the build pipeline (:func:`~metamemory.building.pipeline.build_memory`) stores it the way it
stores those: the same segment ids (``<recording>-<time bin>``), tiles, captions, consolidation of
idle stretches and per-segment durability. What differs is only where the frames come from and
when a segment is known to be complete:

- **Rate**: a camera sends 30 frames a second; a segment's tile shows four. A frame less than
  ``1 / frame_rate`` seconds after the last one kept is dropped at once (nothing is decoded), so
  the bridge keeps up with any camera.
- **Poses**: a frame waits (at most ``MAX_POSE_WAIT`` seconds) for the poses around its stamp, then gets the
  interpolated pose or is dropped with the reason (:class:`~.poses.PoseBuffer`).
- **Bins**: segment ``i`` holds the frames in ``[origin + i t, origin + (i + 1) t)``, with
  ``origin`` the first frame of the recording's first run, recorded in memory.json. A restarted
  node continues the same bins (``Recording.origin``), so a segment seen again (a bag played
  again, frames re-sent) has the id it was stored under and is not stored twice.
- **Completion**: a bin is complete when a frame of a later bin arrives, or after ``quiet``
  seconds without frames (the robot stopped sending), or at :meth:`close`. A frame for a bin
  already complete is dropped (``late``).
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections import Counter, deque
from collections.abc import Iterator
from contextlib import suppress
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..recordings.base import Recording
from ..recordings.bins import make_segment, time_bin
from ..types import Frame, Segment
from .messages import CameraInfoMsg, ImageMsg
from .poses import PoseBuffer

if TYPE_CHECKING:
    from ..camera import CameraModel

log = logging.getLogger("metamemory.robot")

#: the largest stamp difference (s) between a colour frame and its depth frame (as for bags)
DEPTH_MATCH_S = 0.02
#: how long (in stamps) a frame waits for the poses around it before it is dropped ("no pose")
MAX_POSE_WAIT = 5.0
#: frames kept but not yet segmented and stored (150 s at 4 frames/s) before new ones are dropped
#: ("backlog"): a VLM slower than one caption per segment falls behind, and memory stays bounded
MAX_BACKLOG = 600
_END = object()


class LiveRecording(Recording):
    """Frames fed by :meth:`add_image` (any thread), segments taken by the build (one thread)."""

    format = "live"
    appends = True

    def __init__(
        self,
        recording_id: str,
        poses: PoseBuffer,
        *,
        origin: float | None = None,
        frame_rate: float = 4.0,
        quiet: float = 5.0,
    ) -> None:
        super().__init__(Path("/live") / recording_id, recording_id)
        self.origin = origin
        self.poses = poses
        self.frame_rate = frame_rate
        self.quiet = quiet
        self.camera: CameraModel | None = None
        self._depth_encoding: str | None = None
        self._depth: deque[ImageMsg] = deque(maxlen=64)
        self._waiting: deque[ImageMsg] = deque()
        self._frames: queue.Queue[Any] = queue.Queue(maxsize=MAX_BACKLOG)
        self._lock = threading.Lock()
        self._last_kept = -math.inf
        self._last_stamp = -math.inf
        #: frames received, kept (passed on to the segmenter) and dropped, by reason
        self.counts: Counter[str] = Counter()
        self._poor = ""
        self.closed = False
        #: the latest segment completed: its index and when its last frame arrived (monotonic)
        self.last_segment: tuple[int, float] | None = None

    # ---- input (adapter threads) ---------------------------------------------------------------

    def add_camera_info(self, msg: CameraInfoMsg) -> None:
        if self.camera is None:
            self.camera = msg.camera(self._depth_encoding)

    def add_depth(self, msg: ImageMsg) -> None:
        self._depth_encoding = self._depth_encoding or msg.encoding
        self._depth.append(msg)

    def add_image(self, msg: ImageMsg) -> None:
        """Take a camera image: dropped at once when it comes too soon after the last one kept."""
        with self._lock:
            self.counts["received"] += 1
            if msg.stamp <= self._last_stamp:
                self.counts["out of order"] += 1
                return
            self._last_stamp = msg.stamp
            if msg.stamp < self._last_kept + 1.0 / self.frame_rate:
                self.counts["rate"] += 1
                return
            self._last_kept = msg.stamp
            self._waiting.append(msg)
        self.resolve()

    def resolve(self) -> None:
        """Give the waiting frames their poses (call after each pose too)."""
        with self._lock:
            while self._waiting:
                msg = self._waiting[0]
                status, pose = self.poses.at(msg.stamp)
                if status == "wait":  # its pose may still come, unless newer frames came long since
                    if self._last_stamp - msg.stamp <= MAX_POSE_WAIT:
                        return
                    status = "no pose"
                self._waiting.popleft()
                self._note_pose(status)
                if status != "ok" or pose is None:
                    self.counts[status.split(":")[0]] += 1
                    continue
                try:
                    self._frames.put_nowait((self._frame(msg, pose), time.monotonic()))
                except queue.Full:  # captioning fell behind: bounded memory beats an unbounded backlog
                    self.counts["backlog"] += 1
                    if self.counts["backlog"] == 1 or self.counts["backlog"] % 100 == 0:
                        log.warning("captioning is behind by %d frames: %d frame(s) dropped so far",
                                    self._frames.qsize(), self.counts["backlog"])  # fmt: skip
                    continue
                self.counts["kept"] += 1

    def _note_pose(self, status: str) -> None:
        poor = status.split(": ", 1)[1] if status.startswith("poor localisation") else ""
        if poor and not self._poor:
            log.warning("localisation is poor (%s): frames are not stored until it recovers", poor)
        elif self._poor and status == "ok":
            log.info(
                "localisation recovered: storing frames again (%d dropped)", self.counts["poor localisation"]
            )
        self._poor = poor or (self._poor if status != "ok" else "")

    def _frame(self, msg: ImageMsg, pose: Any) -> Frame:
        source = f"{self.id}@{msg.stamp:.3f}"
        depth = None
        camera = self.camera
        match = min(self._depth, key=lambda d: abs(d.stamp - msg.stamp), default=None)
        if camera is not None and match is not None and abs(match.stamp - msg.stamp) <= DEPTH_MATCH_S:
            depth = lambda m=match: m.decode_depth(camera, source + " depth")  # noqa: E731
        return Frame(msg.stamp, pose, lambda: msg.decode(source), source, depth, camera)

    def close(self) -> None:
        """No more frames: the segment in progress is completed and :meth:`segments` ends."""
        self.closed = True
        while True:
            try:
                self._frames.put(_END, timeout=1.0)
                return
            except queue.Full:  # the writer is gone (or far behind): an old frame makes room
                with suppress(queue.Empty):
                    self._frames.get_nowait()
                    self.counts["backlog"] += 1

    # ---- output (the build's thread) --------------------------------------------------------------

    def segments(self, seconds: float = 3.0) -> Iterator[Segment]:
        current: list[Frame] = []
        index = closed = -1
        arrived = 0.0
        while True:
            try:
                item = self._frames.get(timeout=self.quiet if current else None)
            except queue.Empty:  # nothing came for a while: what we have is the whole bin
                item = None
            if item is _END or item is None:
                if current:
                    self.last_segment = (index, arrived)
                    yield make_segment(current, self.id, index)
                    closed, current = index, []
                if item is _END:
                    return
                continue
            frame, when = item
            if self.origin is None:
                self.origin = frame.timestamp
            i = time_bin(frame.timestamp, self.origin, seconds)
            if i <= closed:
                self.counts["late"] += 1
                continue
            if current and i != index:
                self.last_segment = (index, arrived)
                yield make_segment(current, self.id, index)
                closed, current = index, []
            index, arrived = i, when
            current.append(frame)

    def time_span(self) -> None:
        return None

    def segment_count(self, seconds: float) -> None:
        return None

    def status(self) -> dict[str, Any]:
        """Frame counts (received, kept, dropped by reason) and whether localisation is poor now."""
        with self._lock:
            return {
                "frames": dict(self.counts),
                "waiting": len(self._waiting),
                "poor_localisation": self._poor or None,
            }


def wait_until(condition: Any, timeout: float, step: float = 0.05) -> bool:
    """Poll ``condition()`` until true or ``timeout`` seconds passed (tests and shutdown)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(step)
    return True


__all__ = ["DEPTH_MATCH_S", "LiveRecording", "wait_until"]
