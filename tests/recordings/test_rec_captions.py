"""Caption-only recordings (a JSON list of captioned, positioned segments)."""

from __future__ import annotations

import json

import pytest

from metamemory.errors import RecordingError
from metamemory.recordings import open_recording
from metamemory.recordings.captions import CaptionsRecording, entry_key

ENTRIES = [
    {
        "caption": "a lobby with a red sofa",
        "time": 20.0,
        "position": [1.0, 2.0],
        "start_time": 18.5,
        "end_time": 21.5,
    },
    {
        "caption": "  a vending machine by the stairs ",
        "time": 10.0,
        "position": [5.0, -1.0, 3.0],
        "theta": 1.2,
    },
    {"caption": "a corridor", "time": 15.0, "position": [0, 0, 0], "yaw": -0.5},
]


def write(tmp_path, doc, name: str = "captions.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_captions_segments_sorted_with_defaults(tmp_path) -> None:
    r = open_recording(write(tmp_path, ENTRIES))
    assert isinstance(r, CaptionsRecording) and r.format == "captions"
    assert list(r.frames()) == []
    segs = list(r.segments(3.0))
    assert [s.index for s in segs] == [0, 1, 2]
    assert [s.caption for s in segs] == [
        "a vending machine by the stairs",
        "a corridor",
        "a lobby with a red sofa",
    ]
    first, _, last = segs
    assert (first.start_time, first.end_time, first.position, first.yaw) == (
        10.0,
        10.0,
        (5.0, -1.0, 3.0),
        1.2,
    )
    assert (last.start_time, last.end_time, last.position, last.yaw) == (18.5, 21.5, (1.0, 2.0, 0.0), 0.0)
    assert segs[1].yaw == -0.5 and segs[1].frames == []
    # named by what is stored of the entry, not by its place in the file
    key = entry_key(first.start_time, first.end_time, first.position, first.yaw, first.caption)
    assert first.recording_id == r.id and first.id == f"{r.id}-{key}"
    assert len({s.id for s in segs}) == 3
    assert r.time_span() == (10.0, 21.5)


def test_captions_segments_key_and_stable_id(tmp_path) -> None:
    a = open_recording(write(tmp_path, {"segments": ENTRIES}, "walk.json"))
    assert len(list(a.segments())) == 3
    assert a.id == open_recording(tmp_path / "walk.json").id and a.id.startswith("walk-")
    changed = [dict(ENTRIES[0], caption="a lobby"), *ENTRIES[1:]]
    assert open_recording(write(tmp_path, changed, "walk.json")).id != a.id


@pytest.mark.parametrize(
    ("entry", "pattern"),
    [
        ({"time": 1.0, "position": [0, 0]}, r"'caption'"),
        ({"caption": "x", "position": [0, 0]}, r"missing field 'time'"),
        ({"caption": "x", "time": "noon", "position": [0, 0]}, r"'time' must be a finite number"),
        ({"caption": "x", "time": 1.0}, r"'position'"),
        ({"caption": "x", "time": 1.0, "position": [0]}, r"'position' must be"),
        ({"caption": "x", "time": 1.0, "position": [0, "a"]}, r"'position' must be"),
        (
            {"caption": "x", "time": 1.0, "position": [0, 0], "start_time": 3.0, "end_time": 2.0},
            r"before start_time",
        ),
        ("just a string", r"expected an object"),
    ],
)
def test_captions_bad_entry_names_index_and_field(tmp_path, entry, pattern) -> None:
    path = write(tmp_path, [ENTRIES[0], entry])
    with pytest.raises(RecordingError, match=pattern) as info:
        open_recording(path)
    assert f"{path} (entry 1)" in str(info.value)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [("[]", "no entries"), ("{not json", "not valid JSON"), ('{"a": 1}', "expected a JSON list")],
)
def test_captions_bad_file(tmp_path, text, pattern) -> None:
    path = tmp_path / "c.json"
    path.write_text(text)
    with pytest.raises(RecordingError, match=pattern):
        CaptionsRecording(path)


def test_captions_segment_count_is_one_per_entry_whatever_the_seconds(tmp_path) -> None:
    # the progress bar's total: a span / seconds estimate would say 88 for these 30 entries at 1 s
    entries = [{"caption": f"c{i}", "time": 100.0 + 3 * i, "position": [i, 0, 0]} for i in range(30)]
    path = tmp_path / "c.json"
    path.write_text(json.dumps(entries))
    rec = CaptionsRecording(path)
    for seconds in (1.0, 3.0, 10.0):
        assert rec.segment_count(seconds) == len(list(rec.segments(seconds))) == 30
