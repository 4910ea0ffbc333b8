from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections import Counter
from pathlib import Path

import pytest

from metamemory.backends.registry import resolve
from metamemory.building.pipeline import build_memory
from metamemory.errors import MemoryMismatchError
from metamemory.memory import Memory
from metamemory.recordings import open_recording
from recording_fixtures import write_folder_recording


def _build(rec_dir: Path, mem_dir: Path, **vlm_options):
    embedder = resolve("embedder", "fake:hash-32")
    vlm = resolve("vlm", "fake", **vlm_options)
    memory = Memory.create(mem_dir, embedder.name, embedder.dimension, embedder=embedder)
    with memory:
        stats = build_memory(open_recording(rec_dir), memory, vlm, embedder, progress=False, batch_size=4)
        ids, xyz, times = memory.store.positions()
    return stats, ids, xyz, times, vlm


def test_build_stores_one_memory_per_segment_with_tile_and_pose(tmp_path):
    rec = write_folder_recording(tmp_path / "rec", n_frames=40, fps=2.0)  # 20 s -> 7 segments of 3 s
    stats, ids, xyz, times, vlm = _build(rec, tmp_path / "mem")
    assert stats.added == 7 and stats.already_stored == 0
    assert len(ids) == 7 and len(set(ids)) == 7
    # positions are the segment means of x = t - t0 (1 m/s); first segment covers t in [0, 2.5]
    assert xyz[0, 0] == pytest.approx(1.25, abs=1e-6)
    assert list(times) == sorted(times)
    with Memory.open(tmp_path / "mem") as memory:
        record = memory.store.get([ids[0]])[0]
        assert record.caption.startswith(f"segment {ids[0]}")
        tile = memory.root / record.image_path
        from PIL import Image

        assert Image.open(tile).size == (128, 96)  # 2x2 of 64x48 frames
        assert memory.meta["recordings"][record.recording_id]["complete"] is True
    assert sum(1 for task, _ in vlm.calls if task == "caption") == 7


def test_rerun_skips_everything_already_stored(tmp_path):
    rec = write_folder_recording(tmp_path / "rec", n_frames=20)
    _build(rec, tmp_path / "mem")
    stats, ids, *_, vlm = _build(rec, tmp_path / "mem")
    assert stats.added == 0 and stats.already_stored == len(ids) == 4
    assert not [c for c in vlm.calls if c[0] == "caption"]


def test_unreadable_frames_are_skipped_counted_and_warned(tmp_path):
    rec = write_folder_recording(tmp_path / "rec", n_frames=12)
    frames = sorted((rec / "camera").iterdir())
    frames[0].write_bytes(b"not a png")
    with pytest.warns(UserWarning, match="unreadable"):
        stats, ids, *_ = _build(rec, tmp_path / "mem")
    assert stats.unreadable_frames == 1
    assert len(ids) == 2  # the segment still has readable frames


def test_failing_vlm_keeps_what_was_stored(tmp_path):
    rec = write_folder_recording(tmp_path / "rec", n_frames=40)
    embedder = resolve("embedder", "fake:hash-32")
    calls = {"n": 0}

    def caption(request):
        calls["n"] += 1
        if calls["n"] > 4:
            raise RuntimeError("endpoint died")
        return "a caption"

    vlm = resolve("vlm", "fake", captions=caption)
    memory = Memory.create(tmp_path / "mem", embedder.name, embedder.dimension, embedder=embedder)
    with memory, pytest.raises(RuntimeError):
        build_memory(open_recording(rec), memory, vlm, embedder, progress=False, batch_size=4, concurrency=1)
    with Memory.open(tmp_path / "mem") as memory:
        assert memory.store.count() == 4  # the first batch survived
    stats, ids, *_ = _build(rec, tmp_path / "mem")
    assert stats.already_stored == 4 and len(ids) == 7


def test_opening_with_another_embedder_names_the_one_it_was_built_with(tmp_path):
    rec = write_folder_recording(tmp_path / "rec", n_frames=8)
    _build(rec, tmp_path / "mem")
    with pytest.raises(MemoryMismatchError, match="fake:hash-32"):
        Memory.open(tmp_path / "mem", embedder_name="st:all-MiniLM-L6-v2")
    with pytest.raises(MemoryMismatchError, match="fake:hash-32"):
        Memory.create(tmp_path / "mem", "fake:hash-64", 64)


SLOW_BUILD = textwrap.dedent(
    """
    import sys, time
    from metamemory.backends.registry import resolve
    from metamemory.building.pipeline import build_memory
    from metamemory.memory import Memory
    from metamemory.recordings import open_recording

    def caption(request):
        time.sleep(0.05)
        return "caption of " + request.segment_id

    embedder = resolve("embedder", "fake:hash-32")
    vlm = resolve("vlm", "fake", captions=caption)
    memory = Memory.create(sys.argv[2], embedder.name, embedder.dimension, embedder=embedder)
    build_memory(open_recording(sys.argv[1]), memory, vlm, embedder, progress=False, batch_size=2, concurrency=1)
    """
)


@pytest.mark.slow
def test_sigkilled_build_resumes_without_duplicates(tmp_path):
    rec = write_folder_recording(tmp_path / "rec", n_frames=240, size=(32, 24))  # 120 s -> 40 segments
    mem = tmp_path / "mem"
    script = tmp_path / "slow_build.py"
    script.write_text(SLOW_BUILD)
    proc = subprocess.Popen([sys.executable, str(script), str(rec), str(mem)], env={**os.environ})
    deadline = time.time() + 60
    images = mem / "images"
    while time.time() < deadline and (not images.exists() or len(list(images.glob("*.jpg"))) < 8):
        assert proc.poll() is None, "the build finished or crashed before it could be killed"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with Memory.open(mem) as memory:
        partial = memory.store.count()
        assert memory.meta["recordings"]  # the recording was registered before the kill
    assert 0 < partial < 40
    stats, ids, *_ = _build(rec, mem)
    assert stats.already_stored == partial
    assert stats.added == 40 - partial
    counts = Counter(ids)
    assert len(ids) == 40 and max(counts.values()) == 1
