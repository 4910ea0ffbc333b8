"""``inspect --rerun`` and ``ask --rerun``: the .rrd read back with the Rerun SDK."""

from __future__ import annotations

import json

import pytest
from drive import colour_vlm, drive

rr = pytest.importorskip("rerun", reason="rerun-sdk is not installed (pip install 'metamemory[rerun]')")


@pytest.fixture
def corridor_memory(tmp_path):
    """The synthetic corridor stored live (tests/robot/test_bridge.py), closed, in a Lite file."""
    from metamemory.backends.registry import resolve
    from metamemory.memory import Memory
    from metamemory.robot import Bridge, BridgeSettings

    emb = resolve("embedder", "fake:hash-64")
    memory = Memory.create(tmp_path / "mem", emb.name, emb.dimension, embedder=emb)
    with Bridge(memory, colour_vlm(), settings=BridgeSettings(recording="corridor")) as bridge:
        for image, pose in drive(seconds=24.0):
            bridge.on_pose(pose)
            bridge.on_image(image)
    memory.close()
    return tmp_path / "mem"


def _entities(path):
    from rerun.chunk import RrdReader

    rows: dict[str, int] = {}
    for chunk in RrdReader(path).store().stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def test_inspect_and_ask_write_a_rerun_recording_of_the_memory(
    corridor_memory, tmp_path, capsys, monkeypatch
):
    from metamemory.cli import main

    monkeypatch.setenv("METAMEMORY_EMBEDDER", "fake:hash-64")
    out = tmp_path / "memory.rrd"
    assert main(["inspect", "--memory", str(corridor_memory), "--rerun", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (
        summary["rerun"]["segments"] == 8
        and summary["rerun"]["tiles"] == 8
        and summary["rerun"]["edges"] >= 7
    )
    rows = _entities(out)
    assert rows["/map/segments"] == 1 and rows["/map/trajectory/corridor"] == 1 and rows["/map/edges"] == 1
    assert rows["/memory/position"] == rows["/memory/caption"] == rows["/memory/tile"] == 8

    asked = tmp_path / "answer.rrd"
    question = "Where is the red fire extinguisher?"
    assert main(["ask", question, "--memory", str(corridor_memory), "--rerun", str(asked)]) == 0
    rows = _entities(asked)
    assert {"/answer/position", "/answer/seen_from", "/answer/evidence", "/answer/text"} <= set(rows)
    assert rows["/memory/tile"] == 8
