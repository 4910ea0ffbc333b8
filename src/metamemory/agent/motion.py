"""Yes/no questions about the robot's own motion, answered from its poses, not its captions.

"Did you stop in front of the building?", "Are you stopped in a loading zone?", "Did we pause at
the crosswalk?": a caption rarely says the camera stood still, but the stored positions do. A
*stop* is a stretch of consecutive memories of one recording the robot covered slower than
:data:`STOP_SPEED` for at least :data:`MIN_STOP_S` (a consolidated idle stretch, first and last
kept, is one). The asker's stated position at the stated time ("The current time is ... and you are
located at [x, y]") counts as one more pose: the robot may have stopped after its last memory.

With a place ("in front of the building") a stop counts when it lies within :data:`STOP_NEAR_M`
of a corroborated sighting of the place in the window; without one any stop does.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..types import BinaryValue, recording_of
from .sightings import corroborated, sightings
from .timeline import Clock, KindResult, stored_between, window_text

if TYPE_CHECKING:
    from .planner import RulePlanner

#: slower than this (m/s) between two memories is standing still (walking is about 1 m/s; a
#: position estimate drifts a few centimetres a second)
STOP_SPEED = 0.25
#: a stop lasts at least this long (s): one segment's length
MIN_STOP_S = 2.5
#: a stop "at X" lies this close (m) to where X was seen from
STOP_NEAR_M = 15.0


def stops(
    planner: RulePlanner, window: tuple[float, float], here: tuple[float, float] | None, now: float
) -> list[tuple[float, float, float, float, list[str]]]:
    """The stops in ``window``: (start, end, x, y, ids) each, from the stored poses (and ``here``
    at ``now``, the asker's stated pose)."""
    ids, xyz, times = stored_between(planner.ctx.memory, window)
    poses = [
        (float(t), float(p[0]), float(p[1]), i, recording_of(i)) for i, p, t in zip(ids, xyz, times, strict=True)
    ]
    if here is not None and poses and now > poses[-1][0]:
        poses.append((now, float(here[0]), float(here[1]), "", poses[-1][4]))
    out: list[tuple[float, float, float, float, list[str]]] = []
    run: list[tuple[float, float, float, str, str]] = []
    for a, b in zip(poses, poses[1:], strict=False):
        dt = b[0] - a[0]
        still = b[4] == a[4] and dt > 0 and math.dist(a[1:3], b[1:3]) / dt < STOP_SPEED
        if still:
            run = run or [a]
            run.append(b)
            continue
        _close(run, out)
        run = []
    _close(run, out)
    return out


def _close(run: list[tuple[float, float, float, str, str]], out: list) -> None:
    if run and run[-1][0] - run[0][0] >= MIN_STOP_S:
        x = sum(p[1] for p in run) / len(run)
        y = sum(p[2] for p in run) / len(run)
        out.append((run[0][0], run[-1][0], x, y, [p[3] for p in run if p[3]]))


def answer_stop(
    planner: RulePlanner,
    place: str | None,
    window: tuple[float, float],
    here: tuple[float, float] | None,
    clock: Clock,
) -> KindResult:
    """Whether the robot stopped in ``window`` (near ``place``, the one the question names, if any:
    ``Question.time.stop``)."""
    found = stops(planner, window, here, clock.unix)
    where = window_text(window, clock)
    if not found:
        return KindResult(BinaryValue(False), [], f"the poses show no stop (slower than {STOP_SPEED} m/s) in {where}")
    if place is None:
        start, end, _, _, ids = found[-1]
        return KindResult(BinaryValue(True), ids[:3], f"stopped for {end - start:.0f} s in {where} ({len(found)} stop(s))")
    seen = corroborated(planner, sightings(planner, [place], window), place)
    near = [s for s in found if any(math.dist((s[2], s[3]), c.position) <= STOP_NEAR_M for c in seen)]
    if near:
        start, end, _, _, ids = near[-1]
        return KindResult(
            BinaryValue(True), ids[:3] + [seen[0].id],
            f"stopped for {end - start:.0f} s within {STOP_NEAR_M:.0f} m of where {place!r} was seen, in {where}",
        )
    why = f"no memory in {where} shows {place!r}" if not seen else f"none of the {len(found)} stop(s) in {where} was near {place!r}"
    return KindResult(BinaryValue(False), [c.id for c in seen[:2]], why)
