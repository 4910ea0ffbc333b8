"""``metamemory bag``: a recording written as a ROS 1 bag reads back as the same frames and poses."""

from __future__ import annotations

import pytest

pytest.importorskip("rosbags")


def test_a_folder_recording_becomes_a_bag_with_its_frames_and_poses(folder_recording, tmp_path, capsys):
    from metamemory.cli import main
    from metamemory.recordings import open_recording
    from metamemory.recordings.rosbag import RosbagRecording

    out = tmp_path / "rec.bag"
    assert main(["bag", str(folder_recording), str(out)]) == 0
    assert "40 frames on /camera/image_raw/compressed" in capsys.readouterr().out
    source, bag = list(open_recording(folder_recording).frames()), list(RosbagRecording(out).frames())
    assert [f.timestamp for f in bag] == pytest.approx([f.timestamp for f in source], abs=1e-6)
    assert [f.pose.x for f in bag] == pytest.approx([f.pose.x for f in source], abs=1e-9)
    assert bag[3].image().tobytes() == source[3].image().tobytes()  # the PNG as it was
    assert main(["bag", str(folder_recording), str(out)]) == 2  # never overwritten


def test_depth_and_intrinsics_go_into_the_bag(tmp_path, capsys):
    """A folder with depth maps and camera.json (the simulated campus' layout)."""
    import json

    import numpy as np
    from PIL import Image

    from metamemory.cli import main
    from metamemory.recordings import open_recording
    from metamemory.recordings.rosbag import RosbagRecording

    root = tmp_path / "rec"
    for k, stamp in enumerate(["1", "2", "3"]):
        (root / "camera").mkdir(parents=True, exist_ok=True)
        (root / "depth").mkdir(exist_ok=True)
        Image.new("RGB", (8, 6), (10 * k, 20, 30)).save(root / "camera" / f"{stamp}.png")
        Image.fromarray(np.full((6, 8), 1000 * (k + 1), dtype=np.uint16)).save(
            root / "depth" / f"{stamp}.png"
        )
    (root / "odometry.txt").write_text("0 0 0 0\n10 10 0 0\n")
    (root / "camera.json").write_text(
        json.dumps({"fx": 10.0, "fy": 11.0, "cx": 4.0, "cy": 3.0, "width": 8, "height": 6})
    )
    assert main(["bag", str(root), str(tmp_path / "rec.bag")]) == 0
    assert "3 depth maps on /camera/depth/image_raw" in capsys.readouterr().out
    bag = RosbagRecording(tmp_path / "rec.bag")
    assert bag.depth_topic == "/camera/depth/image_raw" and (bag.camera.fx, bag.camera.cy) == (10.0, 3.0)
    source, frames = list(open_recording(root).frames()), list(bag.frames())
    assert np.allclose(frames[2].depth(), source[2].depth()) and np.allclose(frames[2].depth(), 3.0)
