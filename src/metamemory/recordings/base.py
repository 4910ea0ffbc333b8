"""What every recording reader provides.

A reader turns a path into a :class:`Recording`: a stable ``id`` (derived from the recording's
content, so a re-run of a build produces the same segment ids and resumes) and ``frames()``, an
iterator of :class:`~metamemory.types.Frame` in time order with poses at frame times. Readers of
recordings that can grow by appending (a folder a robot keeps recording into, a captions file)
also list ``item_keys()``, which lets a build recognise the grown recording as the one it built
(:mod:`metamemory.building.resume`) although its content id changed.

Caption-only recordings (a captions JSON built elsewhere) have no frames; they override
``segments()`` to yield ready-captioned :class:`~metamemory.types.Segment`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from pathlib import Path

from ..types import Frame, Segment

#: the folder layout (SpaceLocQA's, and the simulated campus'): DIR/camera/<ts>.png + DIR/odometry.txt
CAMERA_DIR = "camera"
ODOMETRY_FILE = "odometry.txt"


class Recording:
    """Base class of all readers. Subclasses implement :meth:`frames` (or :meth:`segments`)."""

    format: str = ""
    #: where its time bins start, when the reader knows it before the first frame (a live stream
    #: resuming after a restart continues the bins of its first run); None: the first frame's time
    origin: float | None = None
    #: a pass sees only what came since the last one (a live stream), not the whole recording: the
    #: recording's stored count is then the earlier count plus what the pass added
    appends: bool = False

    def __init__(self, path: Path, recording_id: str) -> None:
        self.path = Path(path)
        self.id = recording_id
        #: frames that could not be decoded (counted by whoever decodes them)
        self.skipped_frames = 0
        #: why entries were left out when read (values outside what a memory holds, see
        #: :mod:`metamemory.validate`); the build counts and reports them like unreadable frames
        self.rejected: list[str] = []
        #: captions cut to :data:`metamemory.validate.MAX_CAPTION_CHARS` when read
        self.captions_cut = 0

    def frames(self) -> Iterator[Frame]:
        raise NotImplementedError

    def item_keys(self) -> Sequence[str] | None:
        """One short key per item (frame, caption entry) in time order, such that a recording that
        grew by appending lists its old keys first; None where the reader cannot tell (then a
        changed recording is a new one)."""
        return None

    def time_span(self) -> tuple[float, float] | None:
        """First and last timestamp if known without decoding (for progress bars)."""
        return None

    def segment_count(self, seconds: float) -> int | None:
        """How many segments :meth:`segments` will yield, if known without decoding (progress bars)."""
        span = self.time_span()
        return math.floor((span[1] - span[0]) / seconds) + 1 if span else None

    def segments(self, seconds: float = 3.0) -> Iterator[Segment]:
        """Split the frames into ``seconds``-long segments (see :mod:`metamemory.recordings.bins`)."""
        from .bins import segment_frames

        yield from segment_frames(self.frames(), self.id, seconds)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r}, id={self.id!r})"
