"""The video + pose CSV reader, on a tiny mp4 written with PyAV."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from metamemory.errors import RecordingError
from metamemory.recordings import open_recording
from metamemory.recordings.video import VideoRecording

av = pytest.importorskip("av")

N, W, H, FPS = 10, 64, 48, 10


def color(i: int) -> tuple[int, int, int]:
    return (20 * i + 30, 200 - 15 * i, 120)


def write_mp4(path: Path, n: int = N) -> Path:
    with av.open(str(path), mode="w") as out:
        stream = out.add_stream("mpeg4", rate=FPS)
        stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
        for i in range(n):
            arr = np.zeros((H, W, 3), dtype=np.uint8)
            arr[:] = color(i)
            for packet in stream.encode(av.VideoFrame.from_ndarray(arr, format="rgb24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return path


def write_csv(path: Path, rows: list[tuple[float, ...]], header: str = "timestamp,x,y,z,yaw") -> Path:
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


@pytest.fixture
def walk(tmp_path) -> Path:
    video = write_mp4(tmp_path / "walk.mp4")
    write_csv(tmp_path / "walk.csv", [(1000.0, 0, 0, 0, 0.0), (1001.0, 10, 0, 0, math.pi / 2)])
    return video


def test_video_frames_times_poses_images(walk) -> None:
    r = open_recording(walk)
    assert isinstance(r, VideoRecording) and r.format == "video"
    frames = list(r.frames())
    assert len(frames) == N
    assert [f.timestamp for f in frames] == pytest.approx([1000.0 + i / FPS for i in range(N)])
    assert [f.pose.x for f in frames] == pytest.approx([i for i in range(N)])
    assert frames[5].pose.yaw == pytest.approx(math.pi / 4)
    assert r.time_span() == pytest.approx((1000.0, 1000.9))
    for i in (0, 4, 9):
        img = frames[i].image()
        assert img.mode == "RGB" and img.size == (W, H)
        got = np.asarray(img, dtype=float).reshape(-1, 3).mean(axis=0)
        assert got == pytest.approx(color(i), abs=8)  # lossy codec
    assert frames[4].image() is frames[4].image()  # converted once


def test_video_start_time_and_quaternion_csv(tmp_path) -> None:
    video = write_mp4(tmp_path / "clip.mp4")
    q = (0, 0, math.sin(0.25), math.cos(0.25))
    write_csv(tmp_path / "poses.csv", [(0.0, 0, 0, 0, *q), (5.0, 5, 5, 0, *q)], "timestamp,x,y,z,qx,qy,qz,qw")
    r = open_recording(video, start_time=2.0)
    frames = list(r.frames())
    assert frames[0].timestamp == pytest.approx(2.0)
    assert (frames[3].pose.x, frames[3].pose.y, frames[3].pose.yaw) == pytest.approx((2.3, 2.3, 0.5))


def test_video_frames_outside_poses_and_clip(tmp_path) -> None:
    video = write_mp4(tmp_path / "v.mp4")
    csv = write_csv(tmp_path / "other.csv", [(0.0, 0, 0, 0, 0), (0.42, 1, 0, 0, 0)])
    with pytest.raises(RecordingError) as info:
        open_recording(video, poses=csv)
    assert "5 of 10 frames" in str(info.value) and "--clip-to-poses" in str(info.value)
    with pytest.warns(UserWarning, match="dropped 5 of 10"):
        r = open_recording(video, poses=csv, clip_to_poses=True)
    assert [f.timestamp for f in r.frames()] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])


def test_video_missing_csv_and_bad_video(tmp_path) -> None:
    video = write_mp4(tmp_path / "v.mp4")
    with pytest.raises(RecordingError, match=r"no pose CSV.*--poses"):
        open_recording(video)
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"\x00" * 100)
    write_csv(tmp_path / "bad.csv", [(0.0, 0, 0, 0, 0), (1.0, 1, 0, 0, 0)])
    with pytest.raises(RecordingError, match=r"bad\.mp4"):
        open_recording(bad)


def test_video_id_stable_and_content_derived(walk, tmp_path) -> None:
    a = open_recording(walk).id
    assert a == open_recording(walk).id and a.startswith("walk-")
    assert open_recording(walk, start_time=1000.1, clip_to_poses=True).id != a
    write_csv(tmp_path / "walk.csv", [(1000.0, 0, 0, 0, 0.0), (1001.0, 11, 0, 0, 0.0)])
    assert open_recording(walk).id != a
