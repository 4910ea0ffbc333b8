"""A captions file edited anywhere adds only what the memory does not hold (issue 24, must-have 5).

Caption segments are named by their entries' content (metamemory.recordings.captions.entry_key),
not by their place in the file: the sweep's "five entries appended with times inside the file's
span" (300 of 605 rows duplicates) and "a hundred prepended" (400 of 900) stored the whole file
again. A memory built before (rows named ``<recording>-<index>``, memory.json without
``segment_ids``) keeps its rows and stores nothing twice. Driven through the CLI (fake embedder)."""

from __future__ import annotations

import json
from pathlib import Path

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


#: the sweep's edits, one after another on one file: (what, edit, entries added, entries found stored)
EDITS = [
    # five entries with times inside the file's span, appended at the end of the list
    ("append-inside-span", lambda old: old + entries(5, t0=1_700_000_001.5, what="a lounge"), 5),
    # a hundred entries before the file's first
    ("prepend-100", lambda old: entries(100, t0=1_600_000_000.0, what="a lobby") + old, 100),
    # one entry edited in the middle: the edited one is new (the old one stays stored)
    ("edit-one", lambda old: old[:60] + [{**old[60], "caption": "a vending machine"}] + old[61:], 1),
]


def test_an_edited_captions_file_adds_only_its_new_entries(tmp_path, capsys):
    rec, mem = tmp_path / "captions.json", tmp_path / "mem"
    rec.write_text(json.dumps(entries()))
    build(capsys, rec, mem)
    first, held = stored(mem), N
    for what, edit, added in EDITS:
        file = edit(json.loads(rec.read_text()))
        rec.write_text(json.dumps(file))
        out = build(capsys, rec, mem)
        held += added
        assert f"{added} segments added, {len(file) - added} already stored" in out, what
        assert f" {held} memories in " in out, what  # the store's own count
        entry = recording_entry(mem)  # one recording, still
        assert entry["segments_stored"] == held and entry["segment_ids"] == CONTENT_IDS, what
    after = stored(mem)
    assert len(after) == len(set(after)) == held and set(first) <= set(after)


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
