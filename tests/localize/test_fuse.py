"""localize(): depth over triangulation over the segment fallback, the choice of one box per
frame, the max_offset rejection, and the benchmark script running."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
from pathlib import Path

import numpy as np
import pytest
from test_backproject import FLOOR, Aabb, box_of, make_camera, render

from metamemory.backends.boxes import Box
from metamemory.localize.fuse import localize
from metamemory.localize.observe import FrameObservation
from metamemory.types import Pose

THING = np.array([8.0, 3.0])
THING_BOX: Aabb = ((7.9, 2.9, 0.0), (8.1, 3.1, 1.0))  # a 20 cm post, 1 m tall
OTHER_BOX: Aabb = ((5.0, -2.0, 0.0), (5.6, -1.4, 0.8))  # something else the model may box
NEAR_BOX: Aabb = ((7.9, 2.3, 0.0), (8.1, 2.5, 0.8))  # a neighbour 0.6 m away, never in front of the post
FALLBACK = (1.0, 1.0)
# where the robot stood: two segments, two frames each, 5-9 m from the thing
STANDS = [("rec-000010", 0, (1.5, 0.0)), ("rec-000010", 1, (2.5, -1.0)),
          ("rec-000011", 0, (4.0, 9.0)), ("rec-000011", 2, (1.0, 6.0))]


def corners(aabb: Aabb) -> np.ndarray:
    (x0, y0, z0), (x1, y1, z1) = aabb
    return np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])


def scene(depth: bool = True, distract: tuple[int, ...] = (), bias: dict[int, float] | None = None,
          distractor: Aabb = OTHER_BOX) -> list[FrameObservation]:
    """The four frames looking at the post; ``distract``: frames whose first box is on
    ``distractor`` (with a higher score than the post's); ``bias``: metres added to a frame's
    depth map."""
    cam = make_camera(160, 120, pitch=math.radians(8.0))
    out = []
    for k, (record, frame, (x, y)) in enumerate(STANDS):
        yaw = math.atan2(THING[1] - y, THING[0] - x) + 0.1 * (-1) ** k  # not quite centred
        pose = Pose(x, y, 0.0, yaw)
        boxes = [Box(*_coords(box_of(cam, pose, corners(THING_BOX))), label="post", score=0.6)]
        if k in distract:
            boxes.insert(0, Box(*_coords(box_of(cam, pose, corners(distractor))), label="post", score=0.9))
        dmap = None
        if depth:
            dmap = render(cam, pose, [THING_BOX, OTHER_BOX, NEAR_BOX, FLOOR])
            dmap[dmap > 0] += (bias or {}).get(k, 0.0)
        out.append(FrameObservation(record, frame, pose, cam, boxes, dmap))
    return out


def _coords(box: Box) -> tuple[float, float, float, float]:
    return (float(box.x0), float(box.y0), float(box.x1), float(box.y1))


def off(est) -> float:
    return math.hypot(est.x - THING[0], est.y - THING[1])


def test_depth_over_triangulation_over_segment() -> None:
    est = localize(scene(), FALLBACK)
    assert est.method == "depth"
    assert off(est) < 0.15  # the post's near face, 10 cm from its axis
    assert est.z is not None and 0.2 < est.z < 0.9
    assert [(f["record"], f["frame"]) for f in est.frames] == [(r, f) for r, f, _ in STANDS]
    assert all(f["box"] == scene()[i].boxes[0].to_json() and 4.0 < f["range_m"] < 10.0 for i, f in enumerate(est.frames))

    est = localize(scene(depth=False), FALLBACK)
    assert est.method == "triangulation"
    assert off(est) < 0.15
    assert len(est.frames) == 4 and all("range_m" in f for f in est.frames)
    assert est.z is not None and 0.0 < est.z < 1.0

    one = scene(depth=False)[:1]  # one bearing: nothing to intersect
    est = localize(one, FALLBACK, fallback_uncertainty=7.5)
    assert (est.method, est.x, est.y, est.uncertainty_m, est.frames) == ("segment", 1.0, 1.0, 7.5, [])
    empty = [FrameObservation(o.record_id, o.frame, o.pose, o.camera, [], o.depth) for o in scene()]
    assert localize(empty, FALLBACK).method == "segment"


def test_frames_without_usable_depth_fall_back_frame_by_frame() -> None:
    obs = scene()
    for o in obs[:2]:
        o.depth = np.full_like(o.depth, np.nan)
    est = localize(obs, FALLBACK)
    assert est.method == "depth"
    assert [(f["record"], f["frame"]) for f in est.frames] == [(r, f) for r, f, _ in STANDS[2:]]
    for o in obs[2:]:
        o.depth = np.zeros_like(o.depth)
    est = localize(obs, FALLBACK)
    assert est.method == "triangulation" and off(est) < 0.15


@pytest.mark.parametrize("depth", [True, False])
@pytest.mark.parametrize(("distractor", "frames"), [(OTHER_BOX, (2, 3)), (NEAR_BOX, (0, 2))])
def test_one_box_per_frame_the_consistent_one(depth: bool, distractor: Aabb, frames: tuple[int, ...]) -> None:
    """Two frames also box something else (far off, or a neighbour within a metre), with a higher
    score: each frame keeps the box the other frames agree with, not its highest-scored."""
    obs = scene(depth=depth, distract=frames, distractor=distractor)
    assert obs[frames[0]].boxes[0].score > obs[frames[0]].boxes[1].score
    assert all(0.0 < c < 1.0 for o in obs for b in o.boxes for c in b.center)  # all in view
    est = localize(obs, FALLBACK)
    assert est.method == ("depth" if depth else "triangulation")
    assert off(est) < 0.15
    assert len(est.frames) == 4
    assert [f["box"] for f in est.frames] == [o.boxes[-1].to_json() for o in obs]


def test_single_frame_several_boxes_takes_the_nearest_whatever_the_score() -> None:
    """Two things of the kind in one frame and nothing else to go by: the one nearer the camera
    (the memory is most likely about what it saw up close), not the higher-scored one."""
    from metamemory.localize.backproject import backproject_box

    obs = scene(distract=(2,))[2:3]
    ranges = {b.to_json()[0]: backproject_box(obs[0], b).frames[0]["range_m"] for b in obs[0].boxes}
    nearer = min(obs[0].boxes, key=lambda b: ranges[b.to_json()[0]])
    for order in (False, True):  # the order of the boxes does not decide
        if order:
            obs[0].boxes.reverse()
        est = localize(obs, FALLBACK)
        assert est.method == "depth"
        assert est.frames[0]["box"] == nearer.to_json()
    assert len(set(ranges.values())) == 2


def test_max_offset_rejects_a_fused_depth_no_reading_supports() -> None:
    """One depth map reads 0.9 m long: the two readings agree, and fuse to a point between them.
    Within max_offset_m of a reading it stands; with a tighter max_offset_m it is rejected and
    the bearings, which the bias does not touch, are used."""
    obs = scene(bias={1: 0.9})[:2]
    est = localize(obs, FALLBACK)
    assert est.method == "depth" and len(est.frames) == 2
    assert off(est) > 0.2  # pulled by the biased reading
    est = localize(obs, FALLBACK, max_offset_m=0.3)
    assert est.method == "triangulation"
    assert off(est) < 0.15


def test_max_offset_rejects_a_triangulation_off_every_ray() -> None:
    """Three rays form a 'cocked hat' 0.3 m off the point on each side: their fit is 0.3 m off
    every ray, an intersection none of them supports at max_offset_m=0.2 (each
    corner of the hat is within 1 m of the third ray, so all three are inliers)."""
    cam = make_camera(160, 120)
    obs = []
    for k in range(3):
        a = 2 * math.pi * k / 3
        stand = THING + 7.0 * np.array([math.cos(a), math.sin(a)])
        # aim each box 0.3 m to the right of the thing (as seen from its stand)
        aim = THING + 0.3 * np.array([math.sin(a + math.pi), -math.cos(a + math.pi)])
        pose = Pose(float(stand[0]), float(stand[1]), 0.0, math.atan2(aim[1] - stand[1], aim[0] - stand[0]))
        obs.append(FrameObservation(f"rec-{k}", 0, pose, cam, [Box(0.48, 0.4, 0.52, 0.6)]))
    est = localize(obs, FALLBACK)
    assert est.method == "triangulation"
    assert off(est) < 0.1
    assert len(est.frames) == 3 and all(0.22 < abs(f["residual_m"]) < 0.4 for f in est.frames)
    est = localize(obs, FALLBACK, max_offset_m=0.2)
    assert est.method == "segment" and (est.x, est.y) == FALLBACK


def test_benchmark_runs() -> None:
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "localize.py"
    spec = importlib.util.spec_from_file_location("bench_localize", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert module.main(["--runs", "20"]) == 0
    table = out.getvalue()
    for row in ("back-projection", "triangulation", "segment fallback", "np.median"):
        assert row in table
    assert "5.0 ms" in table or "5 ms" in table
