"""Answers at the thing, not where the robot stood: a hand-made recording with depth and intrinsics
walks past a known point; a scripted grounding VLM boxes that point exactly where the camera model
projects it, so depth, bearings and the fallbacks can each be checked against the truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from metamemory.backends.boxes import Box
from metamemory.backends.fake import ScriptedVLM
from metamemory.backends.registry import resolve
from metamemory.building.pipeline import build_memory
from metamemory.camera import CameraModel, world_from_optical
from metamemory.memory import Memory
from metamemory.recordings import open_recording
from recording_fixtures import write_depth_recording

CAMERA = CameraModel.from_fov(64, 48, 60.0)
#: the thing: 5 m ahead of the start and 1.5 m to the left of the path (which runs along +x)
THING = np.array([5.0, 1.5, 0.5])
CAPTION = "a red fire extinguisher on the wall"


def _boxes(request, thing: np.ndarray = THING, label: str = "fire extinguisher") -> list[list[Box]]:
    """Where the camera model projects ``thing`` in each frame (a small box around it)."""
    out = []
    for view in request.frames:
        rot, trans = world_from_optical(request.camera, view.pose)
        p = rot.T @ (thing - trans)
        u = (request.camera.fx * p[0] / p[2] + request.camera.cx) / request.camera.width
        v = (request.camera.fy * p[1] / p[2] + request.camera.cy) / request.camera.height
        inside = p[2] > 0 and 0.08 < u < 0.92 and 0.08 < v < 0.92
        out.append([Box(u - 0.08, v - 0.08, u + 0.08, v + 0.08, label)] if inside else [])
    return out


@pytest.fixture(scope="module")
def memory_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("loc")
    write_depth_recording(root / "rec", CAMERA, THING)
    embedder = resolve("embedder", "fake:hash-32")
    memory = Memory.create(root / "mem", embedder.name, embedder.dimension, embedder=embedder)
    with memory:
        stats = build_memory(
            open_recording(root / "rec"), memory, ScriptedVLM(captions=lambda r: CAPTION), embedder, progress=False
        )
    assert stats.depth_segments == stats.added == 2
    return root / "mem"


def _ask(memory_dir, vlm, **kw):
    with Memory.open(memory_dir) as memory:
        return memory.ask("Where is the fire extinguisher?", vlm=vlm, **kw)


def test_with_depth_the_answer_is_the_thing_and_the_route_goes_to_where_it_was_seen(memory_dir):
    vlm = ScriptedVLM(boxes=_boxes)
    answer = _ask(memory_dir, vlm)
    assert answer.localization.method == "depth"
    assert math.dist(answer.position, THING[:2]) < 0.25  # the segments are 1.9 m off or more
    assert min(math.dist(answer.position, (e.x, e.y)) for e in answer.evidence) > 1.5
    sx, sy, _ = answer.seen_from
    assert sy == pytest.approx(0.0) and 0.0 <= sx <= 5.5  # a pose on the path
    assert answer.route and math.dist(answer.route[-1], (sx, sy)) < 1.0
    data = answer.to_json()
    assert data["localization"]["method"] == "depth" and data["localization"]["frames"]
    assert data["seen_from"]["x"] == pytest.approx(sx)
    grounding = [c for c in vlm.calls if c[0] == "ground"]
    assert 1 <= len(grounding) <= 3  # the chosen memory and its neighbour, never the whole memory
    assert answer.trace.totals()["model_calls"] >= 4 * len(grounding)


def test_without_depth_bearings_across_frames_triangulate_the_thing(memory_dir):
    answer = _ask(memory_dir, ScriptedVLM(boxes=_boxes), use_depth=False)
    assert answer.localization.method == "triangulation"
    assert math.dist(answer.position, THING[:2]) < 0.5


def test_no_boxes_or_no_grounding_leave_the_segment_position(memory_dir):
    answer = _ask(memory_dir, ScriptedVLM())  # grounds nothing
    assert answer.localization.method == "segment"
    assert answer.position == pytest.approx((answer.evidence[0].x, answer.evidence[0].y))
    plain = _ask(memory_dir, None)  # no VLM at all
    assert plain.localization.method == "segment" and plain.to_json()["localization"]["method"] == "segment"
    assert plain.seen_from[:2] == pytest.approx(plain.position)


def test_an_older_memory_without_views_still_answers_with_segment_positions(memory_dir, tmp_path):
    import shutil

    old = tmp_path / "old"
    shutil.copytree(memory_dir, old)
    for f in [*old.glob("images/*.views.json"), *old.glob("images/*.depth.png")]:
        f.unlink()
    meta = json.loads((old / "memory.json").read_text())
    meta["format_version"] = 1
    (old / "memory.json").write_text(json.dumps(meta))
    vlm = ScriptedVLM(boxes=_boxes)
    answer = _ask(old, vlm)
    assert answer.position is not None and answer.localization.method == "segment"
    assert not [c for c in vlm.calls if c[0] == "ground"]


#: a second thing, which only the second segment's frames see
THING2 = np.array([8.0, 0.8, 0.5])


def test_a_runner_up_whose_thing_meets_the_relation_better_answers_instead(memory_dir):
    """The planner ranked where the robot stood; "nearest to (8, 0.8)" is about where things are:
    the runner-up segment saw a thing there, the best one a thing 3 m away."""
    from metamemory.agent.localizing import localize_answer
    from metamemory.agent.relations import Relation

    def boxes(request):
        return _boxes(request, THING if request.record.segment_index == 0 else THING2, label="")

    with Memory.open(memory_dir) as memory:
        first, second = sorted(memory.store.get(list(memory.store.positions()[0])), key=lambda r: r.segment_index)
        ask = dict(use_depth=False, runners_up=[second])
        near_thing2 = Relation("nearest", origin=(8.0, 0.8))
        plain = localize_answer(memory, ScriptedVLM(boxes=boxes), "Where is the nearest fire extinguisher?",
                                first.position, [first], use_depth=False)
        vlm = ScriptedVLM(boxes=boxes)
        switched = localize_answer(memory, vlm, "Where is the nearest fire extinguisher?",
                                   first.position, [first], relation=near_thing2, **ask)
        # the best memory's group and the runner-up's share both memories: each is grounded once
        assert sorted(c[1]["request"].record.id for c in vlm.calls if c[0] == "ground") == sorted([first.id, second.id])
        assert switched.calls == 8
        far = Relation("nearest", origin=(4.0, 3.0))  # THING is the nearer one from here: no switch
        kept = localize_answer(memory, ScriptedVLM(boxes=boxes), "Where is the nearest fire extinguisher?",
                               first.position, [first], relation=far, **ask)
    assert math.dist((plain.estimate.x, plain.estimate.y), THING[:2]) < 0.5
    assert switched.record_id == second.id
    assert math.dist((switched.estimate.x, switched.estimate.y), THING2[:2]) < 0.5
    assert kept.record_id == first.id and math.dist((kept.estimate.x, kept.estimate.y), THING[:2]) < 0.5


def test_a_misspelt_target_is_grounded_as_the_planner_corrected_it(memory_dir):
    asked = []

    def boxes(request):
        asked.append(request.target)
        return _boxes(request)

    answer = _ask_text(memory_dir, "Where is the fire extingusher?", ScriptedVLM(boxes=boxes))
    assert asked and set(asked) == {"fire extinguisher"}
    assert answer.localization.method == "depth"


def _ask_text(memory_dir, question, vlm):
    with Memory.open(memory_dir) as memory:
        return memory.ask(question, vlm=vlm)


def test_a_landmark_is_found_where_its_frames_show_it_not_where_the_camera_stood(memory_dir):
    """landmark_finder grounds the landmark's name in the memories that show it: the fire
    extinguisher 1.5 m off the path; a name no frame boxes (a room) leaves the planner's centre."""
    from metamemory.agent.localizing import landmark_finder

    def boxes(request):
        return _boxes(request) if request.target == "fire extinguisher" else [[] for _ in request.frames]

    with Memory.open(memory_dir) as memory:
        ids = tuple(sorted(memory.store.positions()[0]))
        find = landmark_finder(memory, ScriptedVLM(boxes=boxes))
        found = find("fire extinguisher", ids)
        assert found is not None and math.dist(found, THING[:2]) < 0.5
        assert find("Room 235", ids) is None
        assert find("fire extinguisher", ("no-such-memory",)) is None


def test_a_direction_relation_counts_the_degrees_outside_its_cone():
    from metamemory.agent.relations import Relation

    south = Relation("direction", origin=(0.0, 0.0), direction="south")
    assert south.value((0.0, -10.0)) == pytest.approx(10.0)
    assert south.value((8.0, -10.0)) == pytest.approx(math.hypot(8.0, 10.0))  # 39 degrees: inside
    assert south.value((10.0, 0.0)) == pytest.approx(10.0 + 30.0)  # east: 30 degrees outside


def test_the_planner_moves_a_landmark_to_where_it_was_localised_within_reason():
    from metamemory.agent.planner import MAX_LANDMARK_SHIFT_M, Place, RulePlanner
    from metamemory.trace import Trace

    place = Place("ATM", 100.0, 20.0, ("m1",))
    moved = RulePlanner(None, Trace("q"), place_finder=lambda name, ids: (95.0, 13.0))._refined(place)
    assert moved.position == (95.0, 13.0) and moved.ids == ("m1",)
    far = (100.0 + MAX_LANDMARK_SHIFT_M + 1.0, 20.0)
    assert RulePlanner(None, Trace("q"), place_finder=lambda n, i: far)._refined(place) == place
    assert RulePlanner(None, Trace("q"), place_finder=lambda n, i: None)._refined(place) == place
    assert RulePlanner(None, Trace("q"))._refined(place) == place


def test_a_direction_search_looks_as_far_as_the_nearest_thing_in_the_cone_and_in_that_half():
    from metamemory.agent.planner import RulePlanner
    from metamemory.tools.results import Candidate, Check
    from metamemory.trace import Trace

    seen = Check(True, "caption", "caption-match")
    east = Candidate("east", 10.0, 0.0, 0.0, "a table", check=seen)  # near, but not south
    south = Candidate("south", 0.0, -40.0, 0.0, "a table", check=seen)
    calls = []

    class Recording(RulePlanner):
        def srr(self, x, y, radius, target, k=None):
            calls.append((round(x, 1), round(y, 1), round(radius, 1)))
            return []

    Recording(None, Trace("q"))._nearer((0.0, 0.0), "table", [east, south], direction="south")
    assert calls == [(0.0, 0.0, 40.0), (0.0, -20.0, 20.0)]
    calls.clear()
    Recording(None, Trace("q"))._nearer((0.0, 0.0), "table", [east, south])
    assert calls == [(0.0, 0.0, 10.0)]  # no direction: the nearest verified one, east, sets the radius
