"""Where the thing is, not where the robot stood: localise an answer's target from the frames of the
memory the answer rests on.

Any planner's answer is a position at (or near) a stored memory. Here the VLM grounds the
question's target in that memory's four frames and in those tied with it (the segments just
before and after it in the same pass, and evidence next to it), at most :data:`MAX_GROUNDED`
memories; for a question that ranks by a spatial relation also in the planner's runners-up
(:data:`RUNNER_UP_GROUNDED` memories each), whose things may meet the relation better. At 4
model calls per memory that bounds the cost at 28 calls per question; then
:func:`metamemory.localize.fuse.localize` turns boxes into a position: depth where the memory
kept depth maps, else bearings across frames and segments, else the memory's own position.

``seen_from`` is the pose of the frame the thing was best seen from (where a route should go).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..backends.base import FrameView, GroundingRequest
from ..errors import MetamemoryError
from ..language.parse import parse_question
from ..localize.estimate import Estimate
from ..localize.fuse import localize
from ..localize.observe import FrameObservation
from ..tile_views import read_views
from ..types import segment_id

if TYPE_CHECKING:
    from ..backends.base import VLM
    from ..trace import Trace
    from ..types import MemoryRecord

#: memories grounded for the best answer: the chosen one and at most two tied with it
MAX_GROUNDED = 3
#: memories grounded per runner-up (it and its nearest neighbour in the pass)
RUNNER_UP_GROUNDED = 2
#: memories a landmark is grounded in (the best that shows it and the next)
LANDMARK_GROUNDED = 2
#: a runner-up's thing must meet the question's relation by this much more (m) to answer instead
SWITCH_MARGIN_M = 2.0
#: a tied memory lies this close to the chosen one (m)
TIED_RADIUS_M = 8.0
#: an answer this close to a memory rests on it (an LLM may round the position it was given)
ON_RECORD_M = 1.0
#: the uncertainty of a segment's position as the thing's position: things are seen from a few
#: metres away (the median camera-to-object range of the simulated benchmark is about 6 m)
SEGMENT_UNCERTAINTY_M = 6.0


@dataclass
class Localization:
    """The thing's position estimate and the pose it was seen from (``x, y, yaw``)."""

    estimate: Estimate
    seen_from: tuple[float, float, float]
    grounded: list[str]
    calls: int = 0
    #: the memory the thing was localised from (a runner-up's when it met the relation better)
    record_id: str = ""

    def to_json(self) -> dict[str, Any]:
        return self.estimate.to_json()


def localize_answer(
    memory: Any,
    vlm: VLM | None,
    question: str,
    position: tuple[float, float],
    evidence: list[MemoryRecord],
    *,
    use_depth: bool = True,
    trace: Trace | None = None,
    runners_up: list[MemoryRecord] | None = None,
    relation: Any = None,
    parsed: Any = None,
) -> Localization:
    """Localise the target of ``question`` answered at ``position`` with ``evidence`` (records).

    With a spatial ``relation`` (the planner's: nearest to, near a landmark, on a route) the
    things its ``runners_up`` saw are localised too, and a runner-up's thing that meets the
    relation clearly better (by :data:`SWITCH_MARGIN_M`) than the best's answers instead: the
    planner ranked where the robot stood, the relation is about where the things are.
    """
    chosen = min(evidence, key=lambda r: math.dist(r.position, position), default=None)
    if chosen is None or math.dist(chosen.position, position) > ON_RECORD_M:
        return _segment(position, 0.0, [])
    fallback = _segment(chosen.position, chosen.yaw, [])
    target = _thing(question, chosen, parsed)
    if vlm is None or not target or not chosen.image_path:
        return fallback
    started = time.perf_counter()
    grounder = _Grounder(memory, vlm, target, use_depth, trace)
    best = _localize_record(grounder, chosen, _tied(memory, chosen, evidence))
    if best is None:
        return fallback  # this VLM cannot ground: answers stay segment positions
    if relation is not None and runners_up:
        mine = relation.value((best.estimate.x, best.estimate.y))
        for record in runners_up:
            if not record.image_path:
                continue
            other = _localize_record(grounder, record, _tied(memory, record, [], limit=RUNNER_UP_GROUNDED))
            if other is None:
                break
            if other.estimate.method == "segment":
                continue  # its thing was not found: nothing to weigh
            theirs = relation.value((other.estimate.x, other.estimate.y))
            if theirs + SWITCH_MARGIN_M < mine:
                if trace is not None:
                    trace.note(
                        "note",
                        f"{record.id}'s {target!r} meets the {relation.kind} relation by {theirs:.1f} m, "
                        f"{chosen.id}'s by {mine:.1f} m: answering with {record.id}'s",
                    )
                best, mine = other, theirs
    best.calls = grounder.calls
    if trace is not None:
        est = best.estimate
        trace.note(
            "note",
            f"localised {target!r} by {est.method} ({est.uncertainty_m:.1f} m) from "
            f"{len(best.grounded)} memories, {grounder.calls} grounding calls in {time.perf_counter() - started:.3f} s",
        )
    return best


def landmark_finder(
    memory: Any, vlm: VLM, *, use_depth: bool = True, trace: Trace | None = None
) -> Callable[[str, tuple[str, ...]], tuple[float, float] | None]:
    """Where a named landmark itself is: ``find(name, ids)`` grounds ``name`` in the frames of the
    first :data:`LANDMARK_GROUNDED` memories of ``ids`` (the planner's, best first) and returns the
    localised position, or None when it could not be (a room or a street is no box in a frame; a
    VLM without grounding)."""

    def find(name: str, ids: tuple[str, ...]) -> tuple[float, float] | None:
        wanted = list(ids[:LANDMARK_GROUNDED])
        by_id = {r.id: r for r in memory.store.get(wanted)}
        records = [by_id[i] for i in wanted if i in by_id and by_id[i].image_path]
        if not records:
            return None
        found = _localize_record(_Grounder(memory, vlm, name, use_depth, trace), records[0], records)
        if found is None or found.estimate.method == "segment":
            return None
        return (found.estimate.x, found.estimate.y)

    return find


class _Grounder:
    """Grounds one question's target in memories' frames, each memory once: the best memory's
    group and a runner-up's may share memories (a neighbour in the same pass)."""

    def __init__(self, memory: Any, vlm: VLM, target: str, use_depth: bool, trace: Trace | None) -> None:
        self.memory, self.vlm, self.target, self.use_depth, self.trace = memory, vlm, target, use_depth, trace
        #: frame observations per memory id; None where the memory could not be grounded
        self.done: dict[str, list[FrameObservation] | None] = {}
        self.calls = 0
        #: the VLM has no grounding task at all
        self.unsupported = False

    def observations(self, record: MemoryRecord) -> list[FrameObservation] | None:
        if record.id not in self.done:
            self.done[record.id] = self._ground(record)
        return self.done[record.id]

    def _ground(self, record: MemoryRecord) -> list[FrameObservation] | None:
        trace = self.trace
        try:
            views = read_views(self.memory.root, record.image_path, with_depth=self.use_depth)
        except MetamemoryError as err:
            if trace is not None:
                trace.note("note", f"localisation skipped {record.id}: {err}")
            return None
        if views is None or views.camera is None:
            return None
        try:
            from PIL import Image

            with Image.open(self.memory.root / record.image_path) as tile:
                cells = views.cells(tile.convert("RGB"))
        except OSError:
            return None
        request = GroundingRequest(
            target=self.target,
            images=list(cells),
            record=record,
            frames=[FrameView(t, p) for t, p in zip(views.times, views.poses, strict=True)],
            camera=views.camera,
        )
        try:
            boxes = self.vlm.ground(request)
        except NotImplementedError:
            self.unsupported = True
            return None
        except MetamemoryError as err:  # the model failed: localise from what the others gave
            if trace is not None:
                trace.note("note", f"grounding {self.target!r} in {record.id} failed: {err}")
            return None
        finally:
            self.calls += len(cells)
        depth = views.depth if self.use_depth else None
        camera = views.depth_camera if depth is not None and views.depth_camera is not None else views.camera
        return [
            FrameObservation(
                record.id, i, pose, camera, list(boxes[i]) if i < len(boxes) else [],
                depth[i] if depth is not None and i < len(depth) else None,
            )
            for i, pose in enumerate(views.poses)
        ]


def _localize_record(grounder: _Grounder, chosen: MemoryRecord, group: list[MemoryRecord]) -> Localization | None:
    """Ground the target in the frames of ``group`` (``chosen`` first) and localise it; None when
    the VLM cannot ground at all."""
    observations: list[FrameObservation] = []
    grounded: list[str] = []
    for record in group:
        found = grounder.observations(record)
        if grounder.unsupported:
            return None
        if found is not None:
            grounded.append(record.id)
            observations.extend(found)
    estimate = localize(observations, chosen.position, fallback_uncertainty=SEGMENT_UNCERTAINTY_M)
    return Localization(estimate, _seen_from(estimate, observations, chosen), grounded, grounder.calls, chosen.id)


#: questions whose answer is a place the robot was, not a thing to walk up to
PLACE_INTENTS = ("where_am_i", "which_place")


def _thing(question: str, chosen: MemoryRecord, parsed: Any = None) -> str | None:
    """The thing to ground: the question's target (``parsed``: the planner's parse, its spelling
    corrected against the memory's words; else parsed here); for a need ("somewhere to sit") the
    first thing that meets it which the chosen memory's caption names; None for a place question."""
    parsed = parsed if parsed is not None else parse_question(question)
    if parsed.intent in PLACE_INTENTS:
        return None
    if parsed.need and parsed.alternatives:
        caption = chosen.caption.lower()
        return next((a for a in parsed.alternatives if a.lower() in caption), None)
    return parsed.target


def _segment(xy: tuple[float, float], yaw: float, frames: list[dict[str, Any]]) -> Localization:
    estimate = Estimate(float(xy[0]), float(xy[1]), "segment", SEGMENT_UNCERTAINTY_M, frames=frames)
    return Localization(estimate, (float(xy[0]), float(xy[1]), float(yaw)), [])


def _tied(
    memory: Any, chosen: MemoryRecord, evidence: list[MemoryRecord], limit: int = MAX_GROUNDED
) -> list[MemoryRecord]:
    """The chosen memory, then its neighbours in the same pass, then nearby evidence."""
    out = [chosen]
    ids = [segment_id(chosen.recording_id, chosen.segment_index + d) for d in (1, -1)] if chosen.recording_id else []
    neighbours = memory.store.get(ids) if ids else []
    pool = [*sorted(neighbours, key=lambda r: abs(r.segment_index - chosen.segment_index)), *evidence]
    for record in pool:
        if len(out) >= limit:
            break
        if record.id in {r.id for r in out} or not record.image_path:
            continue
        if math.dist(record.position, chosen.position) <= TIED_RADIUS_M:
            out.append(record)
    return out


def _seen_from(estimate: Estimate, observations: list[FrameObservation], chosen: MemoryRecord) -> tuple[float, float, float]:
    """The pose of the used frame nearest the thing (the chosen memory's pose for a segment answer)."""
    used = {(f.get("record"), f.get("frame")) for f in estimate.frames}
    poses = [o.pose for o in observations if (o.record_id, o.frame) in used]
    if not poses:
        return (chosen.x, chosen.y, chosen.yaw)
    best = min(poses, key=lambda p: math.dist((p.x, p.y), (estimate.x, estimate.y)))
    return (float(best.x), float(best.y), float(best.yaw))
