"""The bridge's writer into a running ``metamemory serve``: the drive is cut here, stored there.

:class:`ServedWriter` cuts the :class:`~.live.LiveRecording` into the bins and consolidation a
local bridge (and ``build``) uses, with the served memory's segment length and consolidation
choice, and posts each kept segment's frames and poses to ``POST /v1/segments`` with its
recording, bin and the bins' origin (:mod:`metamemory.serve.live`), so the server stores it as
``<recording>-<bin>``: the id a local bridge gives it. The server captions it with its own VLM.

- **Never twice**: a segment sent again (its reply lost, the server restarted before answering,
  the bridge restarted and fed the same drive) has the same id, and the server skips an id it
  holds; the same upload twice is also one spooled batch.
- **Restarts**: at start the writer asks the server where the recording's bins start
  (``GET /v1/recordings/ID``) and continues them. Until the server answers, frames wait in the
  live recording's bounded backlog (dropped and counted as ``backlog`` beyond it).
- **The server down**: uploads wait in a bounded outbox (:data:`MAX_OUTBOX` segments, oldest
  dropped first, each drop logged and counted) and are retried with backoff; the ROS callbacks
  never wait for the network: they only hand frames to the live recording.
- **Acknowledged** means spooled durably on the server (it captions in the background), so
  ``segments_stored`` counts segments the server has accepted, and ``store_latency`` is a
  segment's last frame to that acknowledgement.

Only the HTTP client (:mod:`metamemory.serve.client`) is used: nothing of the server's own code.
"""

from __future__ import annotations

import io
import logging
import threading
import time
from collections import deque
from typing import TYPE_CHECKING, Any

from ..building.consolidate import Decision, consolidate
from ..errors import UnreadableFrameError
from ..serve.client import RemoteError, UnreachableError

if TYPE_CHECKING:
    from ..serve.client import RemoteMemory
    from .live import LiveRecording

log = logging.getLogger("metamemory.robot")

#: segments waiting for the server (5 minutes of driving at 3 s each) before the oldest is dropped
MAX_OUTBOX = 100
#: seconds between tries while the server is unreachable: doubling from the first to the last
BACKOFF = (0.25, 5.0)
#: seconds one upload may take before it is tried again (a segment is about a megabyte)
UPLOAD_TIMEOUT = 30.0
#: JPEG quality of the frames sent (the server tiles them as a local build does)
JPEG_QUALITY = 90


def _upload(decision: Decision, origin: float) -> dict[str, Any] | None:
    """A kept segment as the server's multipart upload (None when none of its frames decodes)."""
    segment = decision.segment
    frames, poses = [], []
    for frame in segment.frames:
        try:
            image = frame.image().convert("RGB")
        except UnreadableFrameError as exc:
            log.warning("frame %s not sent: %s", frame.source, exc)
            continue
        out = io.BytesIO()
        image.save(out, format="JPEG", quality=JPEG_QUALITY)
        stamp = f"{frame.timestamp:.6f}"
        frames.append((f"{stamp}.jpg", out.getvalue()))
        p = frame.pose
        poses.append({"time": float(stamp), "position": [p.x, p.y, p.z], "yaw": p.yaw})
    if not frames:
        return None
    start = min(decision.start_time, poses[0]["time"])
    return {
        "id": segment.id,
        "poses": poses,
        "frames": frames,
        "segment": {"recording": segment.recording_id, "index": segment.index, "origin": origin, "start_time": start},
    }


class ServedWriter:
    """See the module docstring. :meth:`start`, then :meth:`close` (after the live recording is
    closed) sends what is left, for at most its timeout."""

    def __init__(self, client: RemoteMemory, live: LiveRecording, *, outbox: int = MAX_OUTBOX) -> None:
        self.client, self.live = client.with_timeout(min(client.timeout, UPLOAD_TIMEOUT)), live
        self.limit = outbox
        self._outbox: deque[tuple[dict[str, Any], float]] = deque()
        self._cond = threading.Condition()
        self._cut_done = False
        self._deadline: float | None = None  # set by close(): give up retrying after it
        self._in_flight: dict[str, Any] | None = None
        self.error: BaseException | None = None
        #: segments the server acknowledged (spooled); merged by consolidation; dropped, by reason
        self.segments_stored = 0
        self.consolidated = 0
        self.dropped: dict[str, int] = {}
        self.store_latency: list[float] = []
        self.reachable: bool | None = None
        self._cutter = threading.Thread(target=self._guard, args=(self._cut,), name="metamemory-robot-cut", daemon=True)
        self._sender = threading.Thread(target=self._guard, args=(self._send,), name="metamemory-robot-send", daemon=True)

    def start(self) -> ServedWriter:
        self._cutter.start()
        self._sender.start()
        return self

    def _guard(self, work: Any) -> None:
        try:
            work()
        except BaseException as exc:  # the node reports it and stops (a respawn resumes the recording)
            self.error = exc
            log.error("sending the drive to %s failed, the node stops: %s", self.client.url, exc)
        finally:
            with self._cond:
                self._cut_done = self._cut_done or threading.current_thread() is self._cutter
                self._cond.notify_all()

    # ---- cutting ---------------------------------------------------------------------------

    def _cut(self) -> None:
        state = self._until_reached(lambda: self.client.recording(self.live.id))
        if state is None:  # closed before the server was ever reached
            log.warning("%s was never reached: the drive was not stored", self.client.url)
            return
        if self.live.origin is None:
            self.live.origin = state.get("origin")
        seconds, merge = float(state["segment_seconds"]), bool(state["consolidate"])
        if state.get("origin") is not None:
            log.info("continuing recording %s on %s (%d segments stored)", self.live.id, self.client.url,
                     state.get("segments_stored", 0))  # fmt: skip
        for decision in consolidate(self.live.segments(seconds), merge):
            if not decision.keep:
                self.consolidated += 1
                continue
            seen = self.live.last_segment
            arrived = seen[1] if seen is not None and seen[0] == decision.segment.index else time.monotonic()
            assert self.live.origin is not None  # set by the first frame at the latest
            upload = _upload(decision, self.live.origin)
            if upload is None:
                self._drop("unreadable", decision.segment.id)
                continue
            with self._cond:
                if len(self._outbox) >= self.limit:  # the oldest not being sent right now
                    k = 1 if self._outbox[0][0] is self._in_flight and len(self._outbox) > 1 else 0
                    old, _ = self._outbox[k]
                    del self._outbox[k]
                    self._drop("outbox full", old["id"])
                self._outbox.append((upload, arrived))
                self._cond.notify_all()

    def _drop(self, reason: str, segment_id: str) -> None:
        self.dropped[reason] = n = self.dropped.get(reason, 0) + 1
        if n == 1 or n % 10 == 0:
            log.warning("segment %s not stored (%s): %d segment(s) dropped so far for this", segment_id, reason, n)

    # ---- sending ---------------------------------------------------------------------------

    def _send(self) -> None:
        while True:
            with self._cond:
                while not self._outbox and not self._cut_done:
                    self._cond.wait()
                if not self._outbox:
                    return
                upload, arrived = self._outbox[0]
                self._in_flight = upload
            try:
                sent = self._until_reached(
                    lambda u=upload: self.client.add_frames(u["poses"], u["frames"], u["segment"])
                )
            except RemoteError as exc:
                if exc.status in (401, 403):
                    raise  # the token: nothing will get through
                sent = exc
                self._drop(f"refused: {exc.code or exc.status}", upload["id"])
                log.warning("the server refused segment %s: %s", upload["id"], exc)
            with self._cond:
                if sent is None:  # closing, and the server is still away
                    left = len(self._outbox)
                    self._outbox.clear()
                    log.warning("%s did not take the last %d segment(s) before the node stopped; they are lost",
                                self.client.url, left)  # fmt: skip
                    return
                if self._outbox and self._outbox[0][0] is upload:
                    self._outbox.popleft()
            if not isinstance(sent, RemoteError):
                self.segments_stored += 1
                self.store_latency.append(time.monotonic() - arrived)

    def _until_reached(self, request: Any) -> Any:
        """``request()``, tried again with backoff while the server is unreachable or busy (503);
        None when the writer is closing and its deadline passed. Other refusals raise."""
        wait = BACKOFF[0]
        while True:
            try:
                reply = request()
            except UnreachableError as exc:
                why: Any = exc
            except RemoteError as exc:
                if exc.status < 500:
                    raise
                why = exc
            else:
                if self.reachable is False:
                    log.info("%s is reachable again: sending the %d waiting segment(s)", self.client.url,
                             len(self._outbox))  # fmt: skip
                self.reachable = True
                return reply
            if self.reachable is not False:
                log.warning("%s: %s; retrying, segments wait (at most %d)", self.client.url, why, self.limit)
            self.reachable = False
            with self._cond:
                if self._deadline is not None and time.monotonic() >= self._deadline:
                    return None
                self._cond.wait(wait if self._deadline is None else min(wait, self._deadline - time.monotonic()))
            wait = min(BACKOFF[1], wait * 2)

    def close(self, timeout: float) -> None:
        """Wait (at most ``timeout`` s) until the segment in progress and the outbox are sent."""
        with self._cond:
            self._deadline = time.monotonic() + timeout
            self._cond.notify_all()
        for thread in (self._cutter, self._sender):
            if thread.is_alive():
                thread.join(max(0.0, self._deadline - time.monotonic()) + 1.0)

    def status(self) -> dict[str, Any]:
        return {
            "server": self.client.url,
            "server_reachable": self.reachable,
            "outbox": len(self._outbox),
            "segments_consolidated": self.consolidated,
            "segments_dropped": dict(self.dropped),
        }


__all__ = ["BACKOFF", "MAX_OUTBOX", "ServedWriter"]
