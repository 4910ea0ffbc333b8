"""A memory that never lies about itself: builds that mix settings, recordings that grow, builds
that fail, stores that vanish, a memory.json that points elsewhere or is damaged, and leftovers
of a killed build. Driven end to end through the CLI (fake VLM and embedder: no model load)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from PIL import Image

from metamemory.cli import main
from metamemory.memory_dir import META_FILE
from recording_fixtures import write_folder_recording

FAKE = ["--vlm", "fake", "--embedder", "fake:hash-8", "--no-progress"]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["-q", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def build(capsys, rec: Path, mem: Path, *extra: str) -> tuple[int, str, str]:
    return run(capsys, "build", str(rec), "--memory", str(mem), *FAKE, *extra)


def meta(mem: Path) -> dict:
    return json.loads((mem / META_FILE).read_text())


def stored_ids(mem: Path) -> dict[str, float]:
    """Segment id -> end time of every stored memory."""
    from metamemory.memory import Memory

    with Memory.open(mem) as memory:
        ids, _, _ = memory.store.positions()
        return {r.id: r.end_time for r in memory.store.get(ids)}


def append_frames(root: Path, n_old: int, n_new: int, fps: float = 2.0, t0: float = 1_700_000_000.0) -> None:
    """Grow a write_folder_recording folder by ``n_new`` frames (and their poses), as a robot that
    keeps recording into the same folder would."""
    for i in range(n_old, n_old + n_new):
        t = t0 + i / fps
        Image.new("RGB", (64, 48), (i % 256, 0, 0)).save(root / "camera" / f"{t:.6f}.png")
    n_poses = int(math.ceil((n_old + n_new - 1) / fps / 0.25)) + 1
    lines = [f"{t0 + j * 0.25:.6f} {j * 0.25:.4f} 0.0 0.0 0 0 0 1" for j in range(n_poses)]
    (root / "odometry.txt").write_text("\n".join(lines) + "\n")


@pytest.fixture
def captions_file(tmp_path: Path) -> Path:
    entries = [
        {"caption": f"a corridor {i}", "time": 100.0 + 3 * i, "position": [2.0 * i, 0.0]} for i in range(30)
    ]
    path = tmp_path / "captions.json"
    path.write_text(json.dumps(entries))
    return path


# ---- 1. one segmentation per memory ----------------------------------------------------------


def test_a_build_with_other_segment_seconds_is_refused_until_rebuild(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=40)  # 20 s: 7 segments of 3 s
    mem = tmp_path / "mem"
    assert build(capsys, rec, mem)[0] == 0
    assert meta(mem)["segmenting"]["segment_seconds"] == 3.0

    code, out, err = build(capsys, rec, mem, "--segment-seconds", "1")
    assert code == 2
    assert "3" in err and "1" in err and "--rebuild" in err and "--memory" in err
    assert len(err.strip().splitlines()) == 1
    assert len(stored_ids(mem)) == 7  # nothing was mixed in

    # no --segment-seconds: the memory's own are used
    code, out, _ = build(capsys, rec, mem)
    assert code == 0 and "0 segments added, 7 already stored" in out

    code, out, _ = build(capsys, rec, mem, "--segment-seconds", "1", "--rebuild")
    assert code == 0 and "20 segments added, 0 already stored" in out
    assert len(stored_ids(mem)) == 20
    assert len(list((mem / "images").glob("*.jpg"))) == 20  # the 3 s tiles went with their segments
    assert meta(mem)["segmenting"]["segment_seconds"] == 1.0


def test_an_older_memory_adopts_the_segmenting_of_its_recordings(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=40)
    mem = tmp_path / "mem"
    assert build(capsys, rec, mem, "--segment-seconds", "2")[0] == 0
    old = meta(mem)
    del old["segmenting"]  # as written before the setting was recorded
    (mem / META_FILE).write_text(json.dumps(old))
    code, _, err = build(capsys, rec, mem, "--segment-seconds", "3")
    assert code == 2 and "--rebuild" in err
    assert build(capsys, rec, mem)[0] == 0
    assert meta(mem)["segmenting"]["segment_seconds"] == 2.0


def test_a_recording_whose_bins_would_start_elsewhere_is_refused(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=12)
    mem = tmp_path / "mem"
    assert build(capsys, rec, mem)[0] == 0
    data = meta(mem)
    (entry,) = data["recordings"].values()
    entry["origin"] -= 1.5  # as if an earlier build had cut it from other frames (clipped, re-timed)
    (mem / META_FILE).write_text(json.dumps(data))
    code, _, err = build(capsys, rec, mem)
    assert code == 2 and "--rebuild" in err and "line up" in err
    assert meta(mem)["recordings"] == data["recordings"]  # nothing recorded over


# ---- 2. a recording that grows is the same recording ------------------------------------------


def test_a_grown_folder_adds_only_its_new_segments(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=20)  # 10 s: bins 0..3, the last one partial
    mem = tmp_path / "mem"
    assert build(capsys, rec, mem)[0] == 0
    before = stored_ids(mem)
    assert len(before) == 4

    append_frames(rec, 20, 20)  # 20 s now: 7 segments
    code, out, _ = build(capsys, rec, mem)
    assert code == 0, out
    after = stored_ids(mem)
    assert len(after) == 7 and set(before) <= set(after)  # old ids kept, no duplicates
    last = sorted(before)[-1]
    assert after[last] > before[last]  # the partial last segment was redone with its new frames
    (entry,) = meta(mem)["recordings"].values()
    assert entry["segments_stored"] == 7 and entry["complete"] is True
    assert len(list((mem / "images").glob("*.jpg"))) == 7


def test_a_grown_captions_file_adds_only_its_new_entries(tmp_path, captions_file, capsys):
    mem = tmp_path / "mem"
    assert build(capsys, captions_file, mem)[0] == 0
    entries = json.loads(captions_file.read_text())
    entries += [
        {"caption": f"a lounge {i}", "time": 200.0 + i, "position": [0.0, float(i)]} for i in range(5)
    ]
    captions_file.write_text(json.dumps(entries))
    code, out, _ = build(capsys, captions_file, mem)
    assert code == 0 and "5 segments added, 30 already stored" in out
    (entry,) = meta(mem)["recordings"].values()
    assert entry["segments_stored"] == 35


def test_a_replaced_folder_at_the_same_path_is_not_taken_for_a_grown_one(tmp_path, capsys):
    """A frame folder whose earlier frames changed is a new recording (a captions file edited
    anywhere is the same one: see test_caption_identity)."""
    rec = write_folder_recording(tmp_path / "rec", n_frames=20)
    mem = tmp_path / "mem"
    assert build(capsys, rec, mem)[0] == 0
    first = sorted((rec / "camera").iterdir())[0]
    first.rename(first.with_name(f"{float(first.stem) + 0.1:.6f}.png"))  # a frame re-timed
    code, out, _ = build(capsys, rec, mem)
    assert code == 0 and "4 segments added, 0 already stored" in out
    assert len(meta(mem)["recordings"]) == 2


# ---- 3. a failed build is not complete ---------------------------------------------------------


def test_a_vlm_that_fails_every_request_leaves_an_incomplete_build(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=40)
    mem = tmp_path / "mem"
    # real requests are blocked in tests: every caption request fails
    code, out, err = run(
        capsys,
        "build",
        str(rec),
        "--memory",
        str(mem),
        "--vlm",
        "openai:gpt-4o",
        "--api-key",
        "x",
        "--embedder",
        "fake:hash-8",
        "--no-progress",
    )
    assert code != 0
    assert "7 of 7 segments failed" in err and "blocked" in err
    assert len(err.strip().splitlines()) == 1
    (entry,) = meta(mem)["recordings"].values()
    assert entry["complete"] is False and entry["segments_stored"] == 0

    code, out, _ = build(capsys, rec, mem)  # the re-run retries them
    assert code == 0 and "7 segments added" in out
    (entry,) = meta(mem)["recordings"].values()
    assert entry["complete"] is True and entry["segments_stored"] == 7


def test_a_vlm_that_fails_some_requests_keeps_the_rest(tmp_path):
    from metamemory.backends.registry import resolve
    from metamemory.building.pipeline import build_memory
    from metamemory.errors import BackendError
    from metamemory.memory import Memory
    from metamemory.recordings import open_recording

    rec = write_folder_recording(tmp_path / "rec", n_frames=40)

    def caption(request):
        if request.segment_id.endswith(("000002", "000005")):
            raise BackendError("HTTP 500: the model crashed " + "x" * 500)
        return "a caption"

    embedder = resolve("embedder", "fake:hash-8")
    with Memory.create(tmp_path / "mem", embedder.name, embedder.dimension, embedder=embedder) as memory:
        stats = build_memory(
            open_recording(rec), memory, resolve("vlm", "fake", captions=caption), embedder, progress=False
        )
        assert memory.store.count() == 5
        (entry,) = memory.recordings().values()
    assert stats.failed == 2 and not stats.complete and entry["complete"] is False
    assert "the model crashed" in stats.first_error and len(stats.first_error) < 300
    with Memory.create(tmp_path / "mem", embedder.name, embedder.dimension, embedder=embedder) as memory:
        again = build_memory(open_recording(rec), memory, resolve("vlm", "fake"), embedder, progress=False)
    assert again.added == 2 and again.already_stored == 5 and again.complete


def test_a_build_stops_after_many_model_failures_in_a_row(tmp_path):
    from metamemory.backends.registry import resolve
    from metamemory.building.pipeline import MAX_FAILURES_IN_A_ROW, build_memory
    from metamemory.memory import Memory
    from metamemory.recordings import open_recording

    rec = write_folder_recording(tmp_path / "rec", n_frames=300, size=(8, 8))  # 150 s: 50 segments
    embedder = resolve("embedder", "fake:hash-8")
    vlm = resolve("vlm", "fake", fail_times=10_000)
    with Memory.create(tmp_path / "mem", embedder.name, embedder.dimension, embedder=embedder) as memory:
        stats = build_memory(open_recording(rec), memory, vlm, embedder, progress=False, batch_size=8)
    assert stats.stopped_early and not stats.complete
    assert MAX_FAILURES_IN_A_ROW <= len(vlm.calls) < 50
    assert "stopped after" in stats.failure_message("rec") and "scripted failure" in stats.first_error


def test_a_recording_with_no_readable_frame_fails_the_build(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=12)
    for f in (rec / "camera").iterdir():
        f.write_bytes(b"not a png")
    mem = tmp_path / "mem"
    with pytest.warns(UserWarning, match="unreadable"):
        code, out, err = build(capsys, rec, mem)
    assert code != 0
    assert "2 of 2 segments failed" in err and "cannot decode" in err
    (entry,) = meta(mem)["recordings"].values()
    assert entry["complete"] is False


# ---- 4. a store that lost its memories is noticed ---------------------------------------------


@pytest.mark.parametrize("damage", ["truncate", "delete"])
def test_an_emptied_or_missing_store_fails_loudly(tmp_path, captions_file, capsys, damage):
    mem = tmp_path / "mem"
    assert build(capsys, captions_file, mem)[0] == 0
    db = mem / "milvus.db"
    if damage == "truncate":
        db.write_bytes(b"")
    else:
        db.unlink()
    code, _, err = run(capsys, "inspect", "--memory", str(mem))
    assert code == 2
    assert "30" in err and "--rebuild" in err and "restore" in err
    assert len(err.strip().splitlines()) == 1
    assert (db.stat().st_size == 0) if damage == "truncate" else not db.exists()  # left as found

    code, out, _ = build(capsys, captions_file, mem, "--rebuild")
    assert code == 0 and "30 segments added" in out
    assert run(capsys, "inspect", "--memory", str(mem))[0] == 0


# ---- 5. the store lives inside the memory directory -------------------------------------------


@pytest.mark.parametrize("uri", ["../elsewhere/x.db", "ABSOLUTE"])
def test_a_store_uri_outside_the_memory_directory_is_refused(tmp_path, captions_file, capsys, uri):
    mem = tmp_path / "mem"
    assert build(capsys, captions_file, mem)[0] == 0
    if uri == "ABSOLUTE":
        uri = str(tmp_path / "abs" / "x.db")
    data = meta(mem)
    data["store_uri"] = uri
    (mem / META_FILE).write_text(json.dumps(data))
    code, _, err = run(capsys, "inspect", "--memory", str(mem))
    assert code == 2 and "store_uri" in err and "inside" in err
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "abs").exists()

    code, _, err = run(
        capsys,
        "build",
        str(captions_file),
        "--memory",
        str(tmp_path / "m2"),
        "--embedder",
        "fake:hash-8",
        "--store-uri",
        str(tmp_path / "abs" / "y.db"),
    )
    assert code == 2 and "store_uri" in err and not (tmp_path / "abs").exists()


# ---- 6. user errors are one line, never a traceback -------------------------------------------


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_segment_seconds_must_be_a_positive_number(tmp_path, capsys, value):
    rec = write_folder_recording(tmp_path / "rec", n_frames=4)
    with pytest.raises(SystemExit) as exit_info:
        main(["build", str(rec), "--memory", str(tmp_path / "m"), *FAKE, "--segment-seconds", value])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--segment-seconds" in err and value in err and "positive" in err
    assert not (tmp_path / "m").exists()


DAMAGE = {
    "a JSON list": (b"[1, 2]", "JSON object"),
    "no embedder": ({"format_version": 1, "store_uri": "milvus.db", "recordings": {}}, "embedder"),
    "recordings a string": (
        {
            "format_version": 1,
            "embedder": {"name": "fake:hash-8", "dimension": 8},
            "store_uri": "milvus.db",
            "recordings": "oops",
        },
        "recordings",
    ),
    "non-UTF-8 bytes": (b'{"format_version": 1, "x": "\xff\xfe"}', "UTF-8"),
    "a string version": (
        {
            "format_version": "1",
            "embedder": {"name": "fake:hash-8", "dimension": 8},
            "store_uri": "milvus.db",
            "recordings": {},
        },
        "format_version",
    ),
    "a bad dimension": (
        {
            "format_version": 1,
            "embedder": {"name": "fake:hash-8", "dimension": "8"},
            "store_uri": "milvus.db",
            "recordings": {},
        },
        "dimension",
    ),
}


@pytest.mark.parametrize("case", list(DAMAGE))
@pytest.mark.parametrize("command", ["inspect", "build"])
def test_a_damaged_memory_json_is_one_line_naming_the_file_and_field(
    tmp_path, captions_file, capsys, case, command
):
    content, field = DAMAGE[case]
    mem = tmp_path / "mem"
    mem.mkdir()
    (mem / META_FILE).write_bytes(content if isinstance(content, bytes) else json.dumps(content).encode())
    argv = (
        ["inspect", "--memory", str(mem)]
        if command == "inspect"
        else ["build", str(captions_file), "--memory", str(mem)]
    )
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert err.startswith("error:") and len(err.strip().splitlines()) == 1
    assert META_FILE in err and field in err


# ---- 7. leftovers of a killed build ------------------------------------------------------------


def test_leftover_temporary_tiles_are_removed_by_the_next_build(tmp_path, capsys):
    rec = write_folder_recording(tmp_path / "rec", n_frames=8)
    mem = tmp_path / "mem"
    assert build(capsys, rec, mem)[0] == 0
    leftover = mem / "images" / ".tile.k1ll3d.jpg"
    leftover.write_bytes(b"half a jpeg")
    half_meta = mem / ".memory.abc123.json"
    half_meta.write_text("{")
    assert build(capsys, rec, mem)[0] == 0
    assert not leftover.exists() and not half_meta.exists()
    assert len(list((mem / "images").glob("*.jpg"))) == 2


def test_a_simulated_build_that_stored_less_than_it_cut_is_an_error(tmp_path, folder_recording, monkeypatch):
    # eval --sim and the demo would otherwise score a partial memory as if it were whole
    from metamemory.building import pipeline
    from metamemory.sim.build import build_sim_memory

    monkeypatch.setattr(pipeline, "build_memory", lambda *a, **k: pipeline.BuildStats(failed=2, first_error="boom"))
    with pytest.raises(pipeline.BuildIncompleteError, match="2 of 2 segments failed"):
        build_sim_memory(folder_recording, tmp_path / "mem", 0.0, "fake:hash-64")
