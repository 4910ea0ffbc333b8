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
