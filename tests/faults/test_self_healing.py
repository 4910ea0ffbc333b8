"""Derived files never brick a memory: a topological map or word statistics that fail to load or
hold non-finite values are rebuilt with a warning, and rows stored before values were checked at
every entrance are left out of the map instead of breaking every ask."""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pytest

from metamemory.memory_dir import TOPOMAP_FILE


def _route(memory) -> list:
    """The waypoints of a route over the memory's map from its first stored position to its last."""
    _, xyz, _ = memory.store.positions()
    start, end = (float(xyz[0, 0]), float(xyz[0, 1])), (float(xyz[-1, 0]), float(xyz[-1, 1]))
    route = memory.topomap().shortest_path(start, end)
    assert route is not None
    return [tuple(map(float, w)) for w in route.waypoints]


def _poison_map(memory, how: str) -> None:
    """Write a topomap.npz that a careless tool (or a bit flip) left with bad values, keeping the
    fingerprint of the memory so the cache would be reused as it is."""
    from metamemory.topomap import TopoMap, persist

    path = memory.root / TOPOMAP_FILE
    memory.topomap()  # written
    if how == "garbage":
        path.write_bytes(b"PK\x03\x04" + b"\x00" * 200)
        memory._topomap = None
        return
    tm = TopoMap.load(path)
    if how == "nan":
        tm._xy[3] = (math.nan, 0.0)
    elif how == "huge":
        tm._xy[3] = (1e308, 1e308)
    elif how == "inf_edge":
        tm.graph.data[:] = np.inf
    elif how == "bad_index":
        tm._knn[0, 0] = 10**6
    persist.save(tm, path)
    memory._topomap = None  # as a fresh process would open it


def _plant_legacy_row(memory) -> None:
    """A row an older version stored without checking its values: a position of 1e308."""
    from metamemory.types import MemoryRecord

    vector = memory.embedder.embed(["a poisoned red door"])[0]
    memory.store.add(
        [MemoryRecord("main-999999", "a poisoned red door", vector, 5e3, 5e3, 5e3, 1e308, 0.0, recording_id="main")]
    )
    memory._topomap = None


@pytest.mark.parametrize("how", ["garbage", "nan", "huge", "inf_edge", "bad_index"])
def test_a_poisoned_topomap_is_rebuilt_with_a_warning(hand_memory, caplog, how) -> None:
    healthy = _route(hand_memory)
    _poison_map(hand_memory, how)
    with caplog.at_level(logging.WARNING, logger="metamemory.topomap"):
        route = _route(hand_memory)
    assert route == healthy
    assert any("rebuilding" in r.getMessage() for r in caplog.records), caplog.text
    assert np.isfinite(hand_memory.topomap()._xy).all()
    # and the file on disk is sound again: the next process does not rebuild
    hand_memory._topomap = None
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="metamemory.topomap"):
        hand_memory.topomap()
    assert not caplog.records


def test_serve_starts_and_routes_on_a_memory_with_a_poisoned_topomap(hand_memory) -> None:
    from fastapi.testclient import TestClient

    from metamemory.serve.app import create_app
    from metamemory.serve.service import MemoryService

    _plant_legacy_row(hand_memory)
    _poison_map(hand_memory, "huge")
    service = MemoryService(hand_memory, workers=1)
    try:
        with TestClient(create_app(service), raise_server_exceptions=False) as client:
            assert client.get("/healthz").status_code == 200
            reply = client.get("/v1/route", params={"from": "0,0", "to": "40,0"})
            assert reply.status_code == 200, reply.text
            assert reply.json()["waypoints"]
    finally:
        service.close()


@pytest.mark.parametrize(
    "content",
    [
        "[]",
        '"just text"',
        '{"count": COUNT, "idf": {"door": NaN}, "vocabulary": {"door": 1}}',
        '{"count": COUNT, "idf": {"door": "high"}, "vocabulary": {"door": 1}}',
        '{"count": COUNT, "idf": [1, 2], "vocabulary": {}}',
        '{"count": COUNT, "idf": {"door": 1.0}, "vocabulary": {"door": -3}}',
        "{not json",
    ],
)
def test_damaged_word_statistics_are_computed_again(hand_memory, content) -> None:
    from metamemory.tools import caption_words as context

    path = hand_memory.root / context.STATS_FILE
    count = hand_memory.store.count()
    path.write_text(content.replace("COUNT", str(count)))
    context.CAPTION_STATS.clear()
    stats = context.caption_stats(hand_memory)
    assert stats.idf and all(isinstance(v, float) and math.isfinite(v) for v in stats.idf.values())
    assert all(isinstance(v, int) and v > 0 for v in stats.vocabulary.values())
    saved = json.loads(path.read_text())
    assert saved["count"] == count and saved["idf"] == stats.idf


def test_a_row_stored_before_values_were_checked_does_not_break_the_map(hand_memory, caplog) -> None:
    """A memory built by an older version holds a position of 1e308: the map leaves it out (with a
    warning) and routes, asks and the server work on the rest."""
    from metamemory.agent.ask import answer_question

    healthy = _route(hand_memory)
    _plant_legacy_row(hand_memory)
    with caplog.at_level(logging.WARNING):
        topo = hand_memory.topomap()
    assert "main-999999" not in topo._ids and topo.n == hand_memory.store.count() - 1
    assert "left out of the map" in caplog.text
    assert np.isfinite(topo._xy).all()
    assert topo.shortest_path(healthy[0], healthy[-1]) is not None
    assert hand_memory.last_position() is not None and max(map(abs, hand_memory.last_position())) < 1e6
    answer = answer_question(hand_memory, "where is the microwave?")
    assert answer.position == pytest.approx((42.0, 0.0), abs=3.0) and answer.route
