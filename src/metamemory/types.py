"""Core value types shared by every part of metamemory.

Coordinates are metres in the recording's frame; yaw is radians, counter-clockwise from +x;
times are unix seconds (float).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # PIL is a core dependency, but keep import time low for the CLI
    from PIL.Image import Image

    from .camera import CameraModel
    from .trace import Trace

#: the reason an answer gives, at its start, when it refuses: the memory never saw the thing asked about
NOT_SEEN = "not seen"
#: why a position answer has no route: its place and the start lie on parts of the map nothing joins
NO_ROUTE_REASON = (
    "no route: the answer lies on a part of the map that no walk joins to the start "
    "(posted memories join the nearest walked place within 20 m); record a path between them"
)


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    z: float = 0.0
    yaw: float = 0.0
    #: the full orientation (qx, qy, qz, qw) of the pose frame in the world, where the recording
    #: has one; ``yaw`` stays its heading on the floor plan
    orientation: tuple[float, float, float, float] | None = None


@dataclass
class Frame:
    """One camera frame with its pose.

    The image is decoded lazily by ``loader`` so that readers can stream long recordings and the
    segmenter only decodes the frames it tiles. ``source`` names where the frame came from (a file
    path, a bag topic and index) for error messages.

    Recordings with depth give ``depth``: a loader of the frame's depth map as float32 metres
    along the optical axis, shape (height, width) of ``camera`` (0 or NaN where unknown); and
    ``camera``, the :class:`metamemory.camera.CameraModel` of the frame (also without depth, when
    the recording's intrinsics are known).
    """

    timestamp: float
    pose: Pose
    loader: Callable[[], Image]
    source: str = ""
    depth: Callable[[], Any] | None = None
    camera: CameraModel | None = None

    def image(self) -> Image:
        """Decode the frame. Raises :class:`metamemory.errors.UnreadableFrameError` when it cannot."""
        return self.loader()


@dataclass
class Segment:
    """``t`` seconds of a recording: its frames, time span and mean pose.

    ``caption`` is set for caption-only recordings (a captions file built elsewhere); frame-based
    segments get their caption from the VLM during the build.
    """

    recording_id: str
    index: int
    start_time: float
    end_time: float
    position: tuple[float, float, float]
    yaw: float
    frames: list[Frame] = field(default_factory=list)
    caption: str | None = None
    #: what the id names within the recording instead of ``index``: a captions entry's content key
    #: (see :func:`metamemory.recordings.captions.entry_key`), so an entry keeps its id wherever
    #: the file's other entries move it
    key: str | None = None

    @property
    def id(self) -> str:
        return f"{self.recording_id}-{self.key}" if self.key else segment_id(self.recording_id, self.index)

    @property
    def time(self) -> float:
        return 0.5 * (self.start_time + self.end_time)


def segment_id(recording_id: str, index: int) -> str:
    """Stable id of a segment: a re-run of the same recording produces the same ids (resume)."""
    return f"{recording_id}-{index:06d}"


def recording_of(segment: str) -> str:
    """The recording id a :func:`segment_id` was made from."""
    return str(segment).rsplit("-", 1)[0]


@dataclass
class MemoryRecord:
    """One stored memory: a segment's caption, its embedding, its position and its tiled image.

    ``image_path`` is relative to the memory directory ("" for caption-only memories).
    """

    id: str
    caption: str
    embedding: Any  # numpy float32 vector, L2-normalised
    time: float
    start_time: float
    end_time: float
    x: float
    y: float
    z: float = 0.0
    yaw: float = 0.0
    image_path: str = ""
    recording_id: str = ""
    segment_index: int = 0

    @property
    def position(self) -> tuple[float, float]:
        return (self.x, self.y)


@dataclass
class ScoredRecord:
    """A record returned by a search, with its score.

    ``score`` is the similarity (inner product of unit vectors) for a dense search, the BM25 score
    for a text search, and the fused score for a hybrid search, whose terms are in ``dense`` (the
    inner product) and ``lexical`` (the BM25 score; None when the record was not among the text
    candidates). Dense and text searches leave the terms None.
    """

    record: MemoryRecord
    score: float
    dense: float | None = None
    lexical: float | None = None


@dataclass
class Evidence:
    """A memory an answer rests on."""

    id: str
    caption: str
    image_path: str
    x: float
    y: float


@dataclass(frozen=True)
class RouteStart:
    """Where a route starts and why: ``source`` is "at" (given by the caller), "question" (a
    position stated in it), "landmark" (the start of a "from A to B" question, ``name``) or
    "last_pose" (where the recording ended). ``note`` says when the start was moved onto the map."""

    x: float
    y: float
    source: str
    name: str = ""
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"x": round(self.x, 3), "y": round(self.y, 3), "source": self.source}
        if self.name:
            out["name"] = self.name
        if self.note:
            out["note"] = self.note
        return out


@dataclass
class Answer:
    """The result of a question: a position (or None with a ``reason``), evidence, route and trace.

    ``trace`` is the typed :class:`metamemory.trace.Trace` of what the planner did (steps,
    tool calls with their typed results, model calls, tokens, timings); ``to_json()`` serialises it.
    """

    question: str
    position: tuple[float, float] | None
    evidence: list[Evidence] = field(default_factory=list)
    route: list[tuple[float, float]] = field(default_factory=list)
    route_length: float | None = None
    reasoning: str = ""
    reason: str = ""
    trace: Trace | None = None
    #: where the route starts and why
    route_start: RouteStart | None = None
    #: the last cognitive map MI drew (a ``CognitiveMap`` with ``image`` and ``save``), if any
    cognitive_map: Any = field(default=None, repr=False, compare=False)
    #: the pose (x, y, yaw) the thing was seen from: where the route goes (``position`` is the
    #: thing's own position when it could be localised, see ``localization``)
    seen_from: tuple[float, float, float] | None = None
    #: how ``position`` was found: a :class:`metamemory.localize.estimate.Estimate` (method
    #: "depth", "triangulation" or "segment", uncertainty, frames); None when not localised
    localization: Any = None
    #: the kind of answer asked for: "position" (``position``), or "time", "duration", "binary",
    #: "text" (``value``, None when unanswered)
    kind: str = "position"
    #: when the answer's thing was seen and whether it may have moved since (position answers):
    #: ``{time, unix, status: confirmed | unconfirmed | superseded, may_have_moved, superseded_by}``
    sighting: dict[str, Any] | None = None
    value: TimeValue | DurationValue | BinaryValue | TextValue | None = None

    @property
    def answered(self) -> bool:
        """Whether the question got an answer of its kind."""
        return self.position is not None if self.kind == "position" else self.value is not None

    @property
    def refused(self) -> bool:
        """Whether the answer is "I did not see that" (:data:`NOT_SEEN`): nothing in the memory
        supports an answer. It is an answer, not an error: front ends exit 0 and show ``reasoning``
        (which names the nearest miss)."""
        return not self.answered and self.reason.startswith(NOT_SEEN)

    @property
    def route_reason(self) -> str | None:
        """Why a position answer has no route from its start (None when it has one)."""
        if self.route or self.route_start is None or self.seen_from is None:
            return None
        return NO_ROUTE_REASON

    def answer_json(self) -> dict[str, Any] | None:
        """The answer in the shape of its kind: ``{x, y}`` for a position, the value's JSON otherwise."""
        if self.kind != "position":
            return None if self.value is None else self.value.to_json()
        return None if self.position is None else {"x": self.position[0], "y": self.position[1]}

    def to_json(self) -> dict[str, Any]:
        return {
            "question": self.question,
            "kind": self.kind,
            "answer": self.answer_json(),
            "seen_from": None
            if self.seen_from is None
            else {"x": self.seen_from[0], "y": self.seen_from[1], "yaw": round(self.seen_from[2], 4)},
            "localization": self._localization_json(),
            "sighting": self.sighting,
            "reason": self.reason or None,
            "not_seen": self.refused,
            "reasoning": self.reasoning,
            "evidence": [vars(e) for e in self.evidence],
            "route": {
                "start": None if self.route_start is None else self.route_start.to_json(),
                "waypoints": [list(p) for p in self.route],
                "length": self.route_length,
                "reason": self.route_reason,
            },
            "trace": None if self.trace is None else self.trace.to_json(),
        }

    def _localization_json(self) -> dict[str, Any] | None:
        if self.position is None:
            return None
        if self.localization is None:  # an answer nobody localised is where its memory was
            return {"method": "segment", "uncertainty_m": None, "frames": []}
        return self.localization.to_json()


@dataclass(frozen=True)
class TimeValue:
    """When: ``unix`` seconds, as ``iso`` (zone-aware), ``minutes_ago`` before ``now_iso``."""

    unix: float
    iso: str
    minutes_ago: float
    now_iso: str

    def to_json(self) -> dict[str, Any]:
        return {
            "time": self.iso,
            "unix": round(self.unix, 3),
            "minutes_ago": round(self.minutes_ago, 2),
            "now": self.now_iso,
        }

    def describe(self) -> str:
        return f"{self.iso} ({self.minutes_ago:.1f} minutes ago)"


@dataclass(frozen=True)
class DurationValue:
    """How long: ``minutes`` from ``start`` to ``end`` (unix seconds; ``start_iso``/``end_iso`` zone-aware)."""

    minutes: float
    start: float
    end: float
    start_iso: str
    end_iso: str

    def to_json(self) -> dict[str, Any]:
        return {"minutes": round(self.minutes, 2), "from": self.start_iso, "to": self.end_iso}

    def describe(self) -> str:
        return f"{self.minutes:.1f} minutes (from {self.start_iso} to {self.end_iso})"


@dataclass(frozen=True)
class BinaryValue:
    """Yes or no."""

    value: bool

    def to_json(self) -> dict[str, Any]:
        return {"value": self.value}

    def describe(self) -> str:
        return "yes" if self.value else "no"


@dataclass(frozen=True)
class TextValue:
    """A free-text answer (from an LLM only)."""

    text: str

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text}

    def describe(self) -> str:
        return self.text
