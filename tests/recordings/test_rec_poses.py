"""PoseTrack interpolation and validation, yaw helpers, range checks, ids."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metamemory.errors import RecordingError
from metamemory.recordings.poses import (
    PoseTrack,
    content_id,
    fit_frames,
    quaternion_to_yaw,
    read_pose_csv,
    read_pose_text,
    stamp_scale,
    yaw_from_motion,
)


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


@pytest.mark.parametrize("yaw", [0.0, 0.3, math.pi / 2, -2.5, 3.0])
def test_quaternion_to_yaw_round_trips(yaw: float) -> None:
    assert quaternion_to_yaw(*yaw_quat(yaw)) == pytest.approx(yaw)


def test_quaternion_with_pitch_keeps_yaw() -> None:
    # yaw 0.7 then pitch 0.2: q = qz(0.7) * qy(0.2)
    cz, sz, cy, sy = math.cos(0.35), math.sin(0.35), math.cos(0.1), math.sin(0.1)
    q = (-sz * sy, cz * sy, sz * cy, cz * cy)
    assert quaternion_to_yaw(*q) == pytest.approx(0.7)


def test_interpolation_linear_and_shortest_angle() -> None:
    a, b = math.radians(170), math.radians(-170)
    track = PoseTrack([0.0, 2.0], [[0, 0, 0], [4, -2, 1]], [a, b])
    p = track.at(0.5)
    assert (p.x, p.y, p.z) == pytest.approx((1.0, -0.5, 0.25))
    # 170 -> -170 goes through 180, not through 0
    assert abs(abs(track.at(1.0).yaw) - math.pi) < 1e-9
    assert track.at(0.5).yaw == pytest.approx(math.radians(175))
    # clamped at the ends
    assert track.at(-1.0).x == 0.0 and track.at(5.0).x == 4.0


def test_out_of_order_names_label() -> None:
    with pytest.raises(RecordingError, match=r"odom\.txt \(line 7\).*out of order"):
        PoseTrack([0, 1, 1], np.zeros((3, 3)), np.zeros(3), "odom.txt", ["line 3", "line 5", "line 7"])


def test_yaw_from_motion() -> None:
    xyz = np.array([[0, 0, 0], [0, 0, 0], [0, 1, 0], [0, 1, 0], [-1, 1, 0]], dtype=float)
    yaw = yaw_from_motion(xyz)
    assert yaw == pytest.approx([math.pi / 2, math.pi / 2, math.pi / 2, math.pi, math.pi])
    assert yaw_from_motion(np.zeros((3, 3))) == pytest.approx([0, 0, 0])


def test_stamp_scale() -> None:
    assert stamp_scale(1.7e9) == 1.0
    assert stamp_scale(1.7e12) == 1e-3
    assert stamp_scale(1.7e18) == 1e-9
    assert stamp_scale(12.5) == 1.0


def test_read_pose_text_formats(tmp_path) -> None:
    f = tmp_path / "odometry.txt"
    f.write_text("# t x y z\n\n0 0 0 0\n1,2,0,0  # comma separated\n 2\t2 2 0\n")
    track = read_pose_text(f)
    assert track.times == pytest.approx([0, 1, 2])
    assert track.yaw == pytest.approx([0, math.pi / 2, math.pi / 2])  # faces the next pose
    f.write_text("0 0 0 0 1.5\n1 1 0 0 -1.5\n")
    assert read_pose_text(f).yaw == pytest.approx([1.5, -1.5])


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("0 0 0\n", r"line 1.*4 or 8"),
        ("0 0 0 0\n1 0 0 0 0 0 0 1\n", r"line 2.*same columns"),
        ("0 0 0 0\n1 a 0 0\n", r"line 2.*not a number"),
        ("# only\n\n", r"no poses"),
        ("0 0 0 0\n2 0 0 0\n1 0 0 0\n", r"line 3.*out of order"),
        ("0 0 0 0\n1 nan 0 0\n", r"line 2.*finite"),
    ],
)
def test_read_pose_text_errors(tmp_path, text: str, pattern: str) -> None:
    f = tmp_path / "odometry.txt"
    f.write_text(text)
    with pytest.raises(RecordingError, match=pattern) as info:
        read_pose_text(f)
    assert str(f) in str(info.value)


def test_read_pose_csv(tmp_path) -> None:
    f = tmp_path / "p.csv"
    f.write_text(
        "Timestamp,X,Y,Z,qx,qy,qz,qw,extra\n"
        + "10,1,2,3,{},{},{},{},x\n".format(*yaw_quat(0.5))
        + "11,2,2,3,0,0,0,1,y\n"
    )
    track = read_pose_csv(f)
    assert track.times == pytest.approx([10, 11])
    assert track.xyz[0] == pytest.approx([1, 2, 3])
    assert track.yaw == pytest.approx([0.5, 0.0])
    f.write_text("time,x,y,yaw\n0,0,0,1.0\n1,1,1,2.0\n")
    track = read_pose_csv(f)
    assert track.xyz[:, 2] == pytest.approx([0, 0]) and track.yaw == pytest.approx([1.0, 2.0])


def test_read_pose_csv_errors(tmp_path) -> None:
    f = tmp_path / "p.csv"
    f.write_text("x,y,z\n1,2,3\n")
    with pytest.raises(RecordingError, match="timestamp"):
        read_pose_csv(f)
    f.write_text("timestamp,x,y\n0,0,0\n1,zz,0\n")
    with pytest.raises(RecordingError, match="line 3"):
        read_pose_csv(f)
    f.write_text("timestamp,x,y\n1,0,0\n0,0,0\n")
    with pytest.raises(RecordingError, match=r"line 3.*out of order"):
        read_pose_csv(f)
    with pytest.raises(RecordingError, match="not found"):
        read_pose_csv(tmp_path / "nope.csv")


def test_fit_frames_error_clip_and_tolerance() -> None:
    track = PoseTrack([10.0, 20.0], np.zeros((2, 3)), np.zeros(2), "odo.txt")
    keep = fit_frames([9.97, 15.0, 20.04], track, source="rec", clip=False)
    assert keep.all()
    with pytest.raises(RecordingError) as info:
        fit_frames([5.0, 15.0, 25.0, 26.0], track, source="rec", clip=False)
    msg = str(info.value)
    for part in (
        "rec",
        "3 of 4 frames",
        "5.000..26.000",
        "10.000..20.000",
        "clip_to_poses=True",
        "--clip-to-poses",
    ):
        assert part in msg
    with pytest.warns(UserWarning, match="dropped 3 of 4"):
        keep = fit_frames([5.0, 15.0, 25.0, 26.0], track, source="rec", clip=True)
    assert keep.tolist() == [False, True, False, False]
    with pytest.raises(RecordingError, match="nothing is left"):
        fit_frames([1.0, 2.0], track, source="rec", clip=True)
    with pytest.raises(RecordingError, match="rec: the recording has no frames"):
        fit_frames([], track, source="rec", clip=True)


def test_content_id() -> None:
    a = content_id("My Walk #1", [b"abc", "d"])
    assert a == content_id("My Walk #1", [b"abc", "d"])
    assert a.startswith("my-walk-1-") and len(a.rsplit("-", 1)[1]) == 12
    assert a != content_id("My Walk #1", [b"ab", "cd"])
