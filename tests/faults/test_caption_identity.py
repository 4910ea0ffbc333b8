"""A captions file edited anywhere adds only what the memory does not hold (issue 24, must-have 5).

Caption segments are named by their entries' content (metamemory.recordings.captions.entry_key),
not by their place in the file: the sweep's "five entries appended with times inside the file's
span" (300 of 605 rows duplicates) and "a hundred prepended" (400 of 900) stored the whole file
again. A memory built before (rows named ``<recording>-<index>``, memory.json without
``segment_ids``) keeps its rows and stores nothing twice. Driven through the CLI (fake embedder)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metamemory.cli import main
from metamemory.memory import Memory
from metamemory.memory_dir import META_FILE
from metamemory.recordings.captions import CONTENT_IDS, CaptionsRecording
from metamemory.types import Segment

FAKE = ["--embedder", "fake:hash-8", "--no-progress"]
N = 30


def entries(n: int = N, t0: float = 1_700_000_000.0, what: str = "a corridor") -> list[dict]:
    return [{"caption": f"{what} {i}", "time": t0 + 3 * i, "position": [2.0 * i, 0.0]} for i in range(n)]


def build(capsys, rec: Path, mem: Path) -> str:
    code = main(["-q", "build", str(rec), "--memory", str(mem), *FAKE])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return captured.out


def stored(mem: Path) -> list[str]:
    with Memory.open(mem) as memory:
        return memory.store.positions()[0]


def recording_entry(mem: Path) -> dict:
    (entry,) = json.loads((mem / META_FILE).read_text())["recordings"].values()
    return entry


@pytest.fixture
def built(tmp_path, capsys) -> tuple[Path, Path, list[str]]:
    rec, mem = tmp_path / "captions.json", tmp_path / "mem"
    rec.write_text(json.dumps(entries()))
    build(capsys, rec, mem)
    return rec, mem, stored(mem)


@pytest.mark.parametrize(
    "edit, added, kept",
    [
        # five entries with times inside the file's span, appended at the end of the list
        (lambda old: old + entries(5, t0=1_700_000_001.5, what="a lounge"), 5, N),
        # a hundred entries before the file's first
        (lambda old: entries(100, t0=1_600_000_000.0, what="a lobby") + old, 100, N),
        # one entry edited in the middle: the edited one is new (the old one stays stored)
        (lambda old: old[:10] + [{**old[10], "caption": "a vending machine"}] + old[11:], 1, N - 1),
    ],
    ids=["append-inside-span", "prepend-100", "edit-one"],
)
def test_an_edited_captions_file_adds_only_its_new_entries(built, capsys, edit, added, kept):
    rec, mem, before = built
    rec.write_text(json.dumps(edit(json.loads(rec.read_text()))))
    out = build(capsys, rec, mem)
    assert f"{added} segments added, {kept} already stored" in out
    after = stored(mem)
    assert len(after) == len(set(after)) == N + added and set(before) <= set(after)
    entry = recording_entry(mem)  # one recording, still
    assert entry["segments_stored"] == N + added and entry["segment_ids"] == CONTENT_IDS


def test_a_memory_built_before_content_ids_stores_nothing_twice(tmp_path, capsys, monkeypatch):
    """An old memory: rows named by index, memory.json without segment_ids (as the code before
    wrote it); an unchanged and then a prepended file add only the new entries."""
    rec, mem = tmp_path / "captions.json", tmp_path / "mem"
    rec.write_text(json.dumps(entries()))
    content_named = CaptionsRecording.segments

    def by_index(self, seconds: float = 3.0):  # the naming before: <recording>-<index>
        for s in content_named(self, seconds):
            yield Segment(s.recording_id, s.index, s.start_time, s.end_time, s.position, s.yaw, caption=s.caption)

    monkeypatch.setattr(CaptionsRecording, "segments", by_index)
    build(capsys, rec, mem)
    meta = json.loads((mem / META_FILE).read_text())
    (rid,) = meta["recordings"]
    meta["recordings"][rid].pop("segment_ids", None)
    (mem / META_FILE).write_text(json.dumps(meta))
    old = stored(mem)
    assert sorted(old) == [f"{rid}-{i:06d}" for i in range(N)]
    monkeypatch.undo()

    assert f"0 segments added, {N} already stored" in build(capsys, rec, mem)
    assert recording_entry(mem)["segment_ids"] == 1  # the old naming, now said
    rec.write_text(json.dumps(entries(7, t0=1_600_000_000.0, what="a lobby") + entries()))
    assert f"7 segments added, {N} already stored" in build(capsys, rec, mem)
    after = stored(mem)
    assert len(after) == N + 7 and set(old) <= set(after)
    assert recording_entry(mem)["segments_stored"] == N + 7
