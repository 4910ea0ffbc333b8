"""Posted segments join the topological map (issue 23): a segment posted a few metres off the
walked corridor gets a route, as the README's own ``POST /v1/segments`` then ``ask`` does; one too
far from any walked place says why it has none."""

from __future__ import annotations

import numpy as np
import pytest
from serve_helpers import entry

from metamemory.topomap import TopoMap


def test_a_posted_segment_off_the_corridor_is_routed_to_over_http(client):
    # the corridor runs along y = 0: (30, 7) is 7 m from it, beyond the 4 m link radius
    posted = entry(0, "a red fire extinguisher on the wall", position=[30.0, 7.0])
    assert client.post("/v1/segments", json=[posted]).status_code == 200
    got = client.post("/v1/ask", json={"question": "Where is the fire extinguisher?", "at": [0, 0]}).json()
    assert got["answer"] == {"x": 30.0, "y": 7.0}
    route = got["route"]
    assert route["waypoints"][0] == [0.0, 0.0] and route["waypoints"][-1] == [30.0, 7.0], route
    assert route["length"] == pytest.approx(37.0, abs=0.5) and route["reason"] is None
    reply = client.get("/v1/route", params={"from": "0,0", "to": "30,7"})
    assert reply.status_code == 200 and reply.json()["length"] == pytest.approx(37.0, abs=0.5)


def test_a_posted_segment_far_from_any_walk_says_why_it_has_no_route(client):
    posted = entry(0, "a red fire extinguisher on the wall", position=[30.0, 60.0])
    assert client.post("/v1/segments", json=[posted]).status_code == 200
    got = client.post("/v1/ask", json={"question": "Where is the fire extinguisher?", "at": [0, 0]}).json()
    assert got["answer"] == {"x": 30.0, "y": 60.0}
    assert got["route"]["waypoints"] == [] and got["route"]["reason"].startswith("no route:")


def test_only_posted_parts_are_bridged_and_build_equals_extend(tmp_path):
    walk = np.c_[np.arange(0.0, 20.0, 2.0), np.zeros(10)]
    other = walk + [0.0, 10.0]  # another walked recording 10 m away: never bridged
    xy = np.r_[walk, other, [[9.5, -8.0]], [[9.0, -60.0]]]
    rec = ["a"] * 10 + ["b"] * 10 + ["api", "api"]
    ids = [f"n{i}" for i in range(len(xy))]
    tm = TopoMap.build(ids, xy, np.arange(len(xy), dtype=float), rec, posted=["api"])
    assert tm.shortest_path((0, 0), (0, 10)) is None  # walks stay as they were
    route = tm.shortest_path((0, 0), (9.5, -8))
    assert route is not None and route.length == pytest.approx(10 + np.hypot(0.5, 8), abs=1e-6)
    assert tm.shortest_path((0, 0), (9, -60)) is None  # beyond max_step (20 m)
    assert (
        TopoMap.build(ids, xy, np.arange(len(xy), dtype=float), rec).shortest_path((0, 0), (9.5, -8)) is None
    )
    grown = TopoMap.build(ids[:20], xy[:20], np.arange(20.0), rec[:20]).extended(
        ids[20:], xy[20:], np.arange(20.0, 22.0), rec[20:], posted=["api"]
    )
    assert (grown.graph != tm.graph).nnz == 0
    path = tmp_path / "map.npz"
    tm.save(path)
    assert TopoMap.load(path).posted == {"api"}


def test_frames_spooled_to_the_inbox_count_as_posted(tmp_path):
    from metamemory.memory_meta import INBOX_DIR, posted_recordings

    recordings = {
        "walk": {"format": "folder", "path": str(tmp_path / "day1")},
        "api": {"format": "api"},
        "upload-1": {"format": "folder", "path": str(tmp_path / INBOX_DIR / "batch-1")},
    }
    assert posted_recordings(recordings, tmp_path) == {"api", "upload-1"}
