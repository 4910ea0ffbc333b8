"""The folder reader (camera/<timestamp>.png + odometry.txt) and the TUM RGB-D reader."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from PIL import Image

from metamemory.errors import RecordingError, UnreadableFrameError
from metamemory.recordings import open_recording
from metamemory.recordings.folder import FolderRecording
from metamemory.recordings.tum import TumRecording


def write_png(path: Path, color: tuple[int, int, int], mode: str = "RGB") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    im = Image.new("RGB", (8, 6), color)
    (im.convert(mode) if mode != "RGB" else im).save(path)


def quat(yaw: float) -> str:
    return f"0 0 {math.sin(yaw / 2):.12f} {math.cos(yaw / 2):.12f}"


def make_folder(root: Path, stamps: list[str], odometry: str) -> Path:
    for i, s in enumerate(stamps):
        write_png(root / "camera" / f"{s}.png", (10 * i, 0, 0))
    (root / "odometry.txt").write_text(odometry)
    return root


ODOMETRY = (
    "# timestamp x y z qx qy qz qw\n"
    f"9 0 0 0 {quat(0.0)}\n"
    "\n"
    f"11,2,4,0,{quat(math.pi / 2).replace(' ', ',')}\n"
    f"101 2 4 10 {quat(math.pi / 2)}\n"
)


def test_folder_numeric_sort_and_interpolated_poses(tmp_path) -> None:
    rec = make_folder(tmp_path / "walk", ["100", "10.0", "9.5", "11"], ODOMETRY)
    (rec / "camera" / "notes.txt").write_text("not a frame")
    r = open_recording(rec)
    assert isinstance(r, FolderRecording) and r.format == "folder"
    frames = list(r.frames())
    # numeric order, not name order ("10.0" < "100" < "11" < "9.5" as strings)
    assert [f.timestamp for f in frames] == [9.5, 10.0, 11.0, 100.0]
    assert [Path(f.source).name for f in frames] == ["9.5.png", "10.0.png", "11.png", "100.png"]
    p = frames[0].pose  # a quarter of the way from t=9 to t=11
    assert (p.x, p.y, p.z) == pytest.approx((0.5, 1.0, 0.0))
    assert p.yaw == pytest.approx(math.pi / 8)
    assert frames[1].pose.yaw == pytest.approx(math.pi / 4)
    assert frames[3].pose.z == pytest.approx(10 * 89 / 90)
    assert r.time_span() == (9.5, 100.0)
    img = frames[2].image()
    assert img.mode == "RGB" and img.size == (8, 6) and img.getpixel((0, 0)) == (30, 0, 0)


def test_folder_jpg_grayscale_and_ms_names(tmp_path) -> None:
    root = tmp_path / "r"
    write_png(root / "camera" / "1700000000500.jpg", (200, 200, 200), mode="L")
    write_png(root / "camera" / "1700000001000.jpeg", (50, 50, 50))
    (root / "odometry.txt").write_text("1700000000 0 0 0\n1700000002 2 0 0\n")
    frames = list(open_recording(root).frames())
    assert [f.timestamp for f in frames] == pytest.approx([1700000000.5, 1700000001.0])
    assert frames[0].pose.x == pytest.approx(0.5) and frames[0].pose.yaw == 0.0
    assert frames[0].image().mode == "RGB"


def test_folder_yaw_from_motion_without_quaternion(tmp_path) -> None:
    # pose i faces pose i+1: yaws pi/2, pi, pi; frames interpolate between them
    rec = make_folder(tmp_path / "r", ["0", "0.5", "1.5"], "0 0 0 0\n1 0 1 0\n2 -1 1 0\n")
    poses = [f.pose for f in open_recording(rec).frames()]
    assert [p.yaw for p in poses] == pytest.approx([math.pi / 2, 3 * math.pi / 4, math.pi])


def test_folder_out_of_order_odometry(tmp_path) -> None:
    rec = make_folder(tmp_path / "r", ["1"], "0 0 0 0\n# c\n2 0 0 0\n2 1 0 0\n")
    with pytest.raises(RecordingError, match=r"odometry\.txt \(line 4\).*out of order"):
        open_recording(rec)


def test_folder_frames_outside_pose_range_and_clip(tmp_path) -> None:
    rec = make_folder(tmp_path / "r", ["0", "5", "6", "20", "21"], "4 0 0 0\n10 6 0 0\n")
    with pytest.raises(RecordingError) as info:
        open_recording(rec)
    msg = str(info.value)
    assert "3 of 5 frames" in msg and "0.000..21.000" in msg and "4.000..10.000" in msg
    assert "clip_to_poses=True" in msg and "--clip-to-poses" in msg
    with pytest.warns(UserWarning, match="dropped 3 of 5"):
        r = open_recording(rec, clip_to_poses=True)
    assert [f.timestamp for f in r.frames()] == [5.0, 6.0]
    assert r.time_span() == (5.0, 6.0)


def test_folder_corrupt_png_raises_on_load_only(tmp_path) -> None:
    rec = make_folder(tmp_path / "r", ["1", "2"], "0 0 0 0\n3 3 0 0\n")
    bad = rec / "camera" / "2.png"
    bad.write_bytes(bad.read_bytes()[:40])  # truncated
    frames = list(open_recording(rec).frames())
    assert frames[0].image().size == (8, 6)
    with pytest.raises(UnreadableFrameError, match=r"2\.png"):
        frames[1].image()
    (rec / "camera" / "1.png").write_bytes(b"not a png at all")
    with pytest.raises(UnreadableFrameError, match=r"1\.png"):
        frames[0].image()


@pytest.mark.parametrize(
    ("setup", "pattern"),
    [
        (lambda r: (r / "camera").mkdir(parents=True), r"no frames"),
        (lambda r: write_png(r / "camera" / "frame_a.png", (0, 0, 0)), r"frame_a\.png.*not a unix timestamp"),
    ],
)
def test_folder_bad_frames(tmp_path, setup, pattern) -> None:
    root = tmp_path / "r"
    setup(root)
    (root / "odometry.txt").write_text("0 0 0 0\n")
    with pytest.raises(RecordingError, match=pattern) as info:
        FolderRecording(root)
    assert str(root) in str(info.value)


def test_folder_duplicate_timestamps(tmp_path) -> None:
    rec = make_folder(tmp_path / "r", ["1", "1.0"], "0 0 0 0\n3 3 0 0\n")
    with pytest.raises(RecordingError, match=r"1\.0\.png and 1\.png have the same timestamp"):
        open_recording(rec)


def test_folder_empty_odometry_and_missing_parts(tmp_path) -> None:
    rec = make_folder(tmp_path / "r", ["1"], "# nothing\n")
    with pytest.raises(RecordingError, match=r"odometry\.txt: no poses"):
        open_recording(rec)
    (rec / "odometry.txt").unlink()
    with pytest.raises(RecordingError, match="odometry.txt"):
        FolderRecording(rec)


def test_folder_id_stable_and_content_derived(tmp_path) -> None:
    rec = make_folder(tmp_path / "My Walk", ["1", "2"], "0 0 0 0\n3 3 0 0\n")
    a, b = open_recording(rec).id, open_recording(rec).id
    assert a == b and a.startswith("my-walk-")
    (rec / "odometry.txt").write_text("0 0 0 0\n3 4 0 0\n")
    c = open_recording(rec).id
    write_png(rec / "camera" / "2.5.png", (1, 2, 3))
    d = open_recording(rec).id
    assert len({a, c, d}) == 3


# --- TUM RGB-D ---------------------------------------------------------------------------


def make_tum(root: Path, rgb_lines: list[str], gt: str) -> Path:
    root.mkdir(parents=True)
    names = []
    for i, line in enumerate(rgb_lines):
        t = line.split()[0]
        write_png(root / "rgb" / f"{t}.png", (0, 20 * i, 0))
        names.append(f"{t} rgb/{t}.png")
    (root / "rgb.txt").write_text("# color images\n# timestamp filename\n" + "\n".join(names) + "\n")
    (root / "groundtruth.txt").write_text(
        "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n" + gt
    )
    return root


GT = f"100.0 0 0 1 {quat(0.0)}\n102.0 2 -2 1 {quat(-math.pi / 2)}\n"


def test_tum_reads_frames_and_poses(tmp_path) -> None:
    seq = make_tum(tmp_path / "rgbd_dataset_freiburg1_xyz", ["100.5", "101.0", "102.0"], GT)
    r = open_recording(seq)
    assert isinstance(r, TumRecording) and r.format == "tum"
    frames = list(r.frames())
    assert [f.timestamp for f in frames] == [100.5, 101.0, 102.0]
    p = frames[1].pose
    assert (p.x, p.y, p.z, p.yaw) == pytest.approx((1.0, -1.0, 1.0, -math.pi / 4))
    assert frames[2].image().getpixel((0, 0)) == (0, 40, 0)
    assert r.time_span() == (100.5, 102.0)
    assert r.id == open_recording(seq).id and r.id.startswith("rgbd_dataset_freiburg1_xyz-")


def test_tum_out_of_order_rgb_names_line(tmp_path) -> None:
    seq = make_tum(tmp_path / "s", ["100.5", "101.0"], GT)
    (seq / "rgb.txt").write_text("# c\n101.0 rgb/101.0.png\n100.5 rgb/100.5.png\n")
    with pytest.raises(RecordingError, match=r"rgb\.txt \(line 3\).*out of order"):
        open_recording(seq)


def test_tum_ground_truth_starts_late_needs_clip(tmp_path) -> None:
    seq = make_tum(tmp_path / "s", ["99.0", "100.5", "101.0"], GT)
    with pytest.raises(RecordingError, match="1 of 3 frames"):
        open_recording(seq, format="tum")
    with pytest.warns(UserWarning, match="dropped 1 of 3"):
        r = open_recording(seq, format="tum", clip_to_poses=True)
    assert [f.timestamp for f in r.frames()] == [100.5, 101.0]


def test_tum_missing_image_is_unreadable_frame(tmp_path) -> None:
    seq = make_tum(tmp_path / "s", ["100.5", "101.0"], GT)
    (seq / "rgb" / "101.0.png").unlink()
    frames = list(open_recording(seq).frames())
    with pytest.raises(UnreadableFrameError, match=r"101\.0\.png"):
        frames[1].image()


def test_tum_missing_groundtruth(tmp_path) -> None:
    seq = make_tum(tmp_path / "s", ["100.5"], GT)
    (seq / "groundtruth.txt").unlink()
    with pytest.raises(RecordingError, match=r"groundtruth\.txt"):
        TumRecording(seq)


def test_folder_segment_count_matches_the_segments(folder_recording) -> None:
    rec = open_recording(folder_recording)
    for seconds in (1.0, 3.0):
        assert rec.segment_count(seconds) == len(list(rec.segments(seconds)))
