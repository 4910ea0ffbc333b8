"""The middleware-neutral bridge, without ROS: live segments as the build cuts them, stored with the
build's ids, resumed without duplicates, poor localisation dropped, answers as goals."""

from __future__ import annotations

import dataclasses
import math

import pytest
from drive import RED_SPAN, START, colour_vlm, drive

from metamemory.backends.registry import resolve
from metamemory.memory import Memory
from metamemory.recordings.bins import segment_frames
from metamemory.robot import Bridge, BridgeSettings
from metamemory.robot.live import wait_until
from metamemory.types import Frame, Pose


def _memory(root, store_uri="memory://"):
    emb = resolve("embedder", "fake:hash-64")
    return Memory.create(root, emb.name, emb.dimension, store_uri=store_uri, embedder=emb)


def _feed(bridge, ticks):
    for image, pose in ticks:
        bridge.on_pose(pose)
        bridge.on_image(image)


def test_a_drive_is_stored_as_the_build_cuts_it(tmp_path):
    published = []
    memory = _memory(tmp_path / "mem")
    settings = BridgeSettings(recording="corridor", frame_rate=100.0)  # keep every frame
    with Bridge(memory, colour_vlm(), settings=settings, publish=published.append) as bridge:
        ticks = list(drive(seconds=24.0, fps=4.0))
        _feed(bridge, ticks)
        assert wait_until(lambda: memory.store.count() >= 7, 20)  # the 8th completes at the close
    frames = [Frame(i.stamp, Pose(p.x, p.y), lambda: None) for i, p in ticks]
    expected = list(segment_frames(frames, "corridor", 3.0))  # what `build` cuts of the same frames
    assert memory.store.count() == len(expected) == 8
    stored = {r.id: r for r in memory.store.get([s.id for s in expected])}
    assert set(stored) == {s.id for s in expected}
    for s in expected:
        r = stored[s.id]
        assert math.isclose(r.x, s.position[0]) and (r.start_time, r.end_time) == (s.start_time, s.end_time)
        assert r.image_path == f"images/{s.id}.jpg" and (memory.root / r.image_path).is_file()
    assert stored["corridor-000003"].caption.startswith("a red fire extinguisher")
    entry = memory.recordings()["corridor"]
    assert entry["segments_stored"] == 8 and entry["complete"] and entry["origin"] == START
    assert entry["format"] == "live" and bridge.status()["frames"]["received"] == len(ticks)
    memory.close()


def test_questions_become_goals_and_not_seen_publishes_none(tmp_path):
    published = []
    memory = _memory(tmp_path / "mem")
    with Bridge(
        memory, colour_vlm(), settings=BridgeSettings(recording="corridor"), publish=published.append
    ) as b:
        _feed(b, drive(seconds=24.0))
        assert wait_until(lambda: memory.store.count() >= 7, 20)
        actions = b.ask("Where is the red fire extinguisher?").result(timeout=30)
        assert actions.goal is not None, actions.no_goal
        assert RED_SPAN[0] - 2 <= actions.goal.x <= RED_SPAN[1] + 2 and abs(actions.goal.y) < 1
        assert actions.path and actions.path[-1][:2] == (actions.goal.x, actions.goal.y)
        assert {m.role for m in actions.markers} >= {"answer", "evidence"}
        missing = b.ask("Where is the grand piano?").result(timeout=30)
        assert missing.goal is None and missing.no_goal.startswith("not seen")
        when = b.ask("When did I see the red fire extinguisher?").result(timeout=30)
        assert when.goal is None and '"kind": "time"' in when.answer_json
        assert published == [actions, missing, when]
        assert b.status()["answer_latency_s"] < 5
    memory.close()


def test_poor_localisation_is_not_stored_and_said(tmp_path, caplog):
    memory = _memory(tmp_path / "mem")
    settings = BridgeSettings(recording="corridor", max_position_std=0.5)
    with caplog.at_level("WARNING", logger="metamemory.robot"):
        with Bridge(memory, colour_vlm(), settings=settings) as bridge:
            _feed(bridge, drive(seconds=24.0, poor=(6.0, 12.0)))
        status = bridge.status()
    assert status["frames"]["poor localisation"] > 0
    assert any("localisation is poor" in r.message for r in caplog.records)
    ids = memory.store.has([f"corridor-{i:06d}" for i in range(8)])
    assert "corridor-000002" not in ids and "corridor-000003" not in ids
    assert {"corridor-000000", "corridor-000001", "corridor-000004", "corridor-000007"} <= ids
    memory.close()


def test_a_restart_resumes_the_recording_and_stores_nothing_twice(tmp_path):
    root = tmp_path / "mem"
    ticks = list(drive(seconds=30.0))
    memory = _memory(root, store_uri=None)
    with Bridge(memory, colour_vlm(), settings=BridgeSettings(recording="corridor")) as bridge:
        _feed(bridge, ticks[:130])  # 13 s: four bins and a part of the fifth
    first = memory.store.count()
    memory.close()
    memory = Memory.open(root, embedder=resolve("embedder", "fake:hash-64"))
    with Bridge(memory, colour_vlm(), settings=BridgeSettings(recording="corridor")) as bridge:
        _feed(bridge, ticks)  # the drive sent again from its start, then on
    assert first == 5 and memory.store.count() == 10
    assert memory.recordings()["corridor"]["segments_stored"] == 10
    assert bridge.status()["frames"].get("late", 0) == 0
    memory.close()


def test_settings_refuse_unknown_names_and_take_ros2_defaults():
    from metamemory.errors import MetamemoryError

    s = BridgeSettings.from_mapping({"image_topic": "/cam", "frame_rate": 2.0}, "ros2")
    assert s.topics.image == "/cam" and s.topics.goal == "/goal_pose" and s.frame_rate == 2.0
    assert BridgeSettings.from_mapping({}).topics.goal == "/move_base_simple/goal"
    with pytest.raises(MetamemoryError, match="unknown parameter"):
        BridgeSettings.from_mapping({"fram_rate": 2.0})
    with pytest.raises(MetamemoryError, match="pose_source"):
        BridgeSettings(pose_source="gps")


def test_a_parked_robot_is_consolidated_as_build_does(tmp_path):
    """24 s driving, then 15 s parked: the parked bins between the stretch's first and last are
    merged, never captioned, and counted as consolidated, as a build of the same frames does."""
    memory = _memory(tmp_path / "mem")
    vlm = colour_vlm()
    with Bridge(memory, vlm, settings=BridgeSettings(recording="corridor")) as bridge:
        ticks = list(drive(seconds=24.0))
        _feed(bridge, ticks)
        parked_at = ticks[-1][1].x
        for k in range(150):  # 15 s standing still at the end of the corridor
            image, pose = ticks[-1]
            t = image.stamp + (k + 1) / 10
            bridge.on_pose(dataclasses.replace(pose, stamp=t, x=parked_at))
            bridge.on_image(dataclasses.replace(image, stamp=t))
    entry = memory.recordings()["corridor"]
    assert entry["consolidated"] == 3  # bins 9-11; 8 (arriving) and 12 (the last) are kept
    assert entry["segments_stored"] == memory.store.count() == 10
    assert len([c for c in vlm.calls if c[0] == "caption"]) == entry["segments_stored"]
    memory.close()


def test_compressed_images_depth_and_camera_info_and_tf_poses(tmp_path):
    import io

    import numpy as np

    from metamemory.robot import CameraInfoMsg, ImageMsg, TransformMsg

    memory = _memory(tmp_path / "mem")
    settings = BridgeSettings(recording="corridor", pose_source="tf")
    with Bridge(memory, colour_vlm(), settings=settings) as bridge:
        bridge.on_camera_info(CameraInfoMsg(32, 24, (20.0, 0, 16, 0, 20.0, 12, 0, 0, 1)))
        odom = (0.0, 0.0, 0.0, 1.0)
        bridge.on_transform(TransformMsg(START, "map", "odom", (100.0, 0.0, 0.0), odom))
        for image, pose in drive(seconds=7.0):
            bridge.on_transform(TransformMsg(pose.stamp, "odom", "base_link", (pose.x, 0.0, 0.0), odom))
            out = io.BytesIO()
            image.decode().save(out, format="JPEG")
            bridge.on_depth(
                ImageMsg(image.stamp, np.full((24, 32), 2000, "<u2").tobytes(), "16UC1", 32, 24, 64)
            )
            bridge.on_image(ImageMsg(image.stamp, out.getvalue(), "jpeg", compressed=True))
    stats = bridge.build_stats
    assert stats.added == 3 and stats.depth_segments == 3
    xs = sorted(r.x for r in memory.store.get([f"corridor-{i:06d}" for i in range(3)]))
    assert 100.0 < xs[0] < 102.0 and 106.0 < xs[2] < 108.0  # the map -> odom -> base_link chain
    memory.close()


def test_recording_names_expand_the_date():
    from metamemory.robot import recording_name

    assert recording_name("Robot {date}", now=1_766_400_000.0) == "robot-2025-12-22"
    assert recording_name("corridor") == "corridor"


def test_a_vlm_that_keeps_failing_stops_the_node_with_the_reason(tmp_path):
    from metamemory.backends.fake import ScriptedVLM

    memory = _memory(tmp_path / "mem")
    bridge = Bridge(
        memory, ScriptedVLM(fail_times=10_000), settings=BridgeSettings(recording="corridor")
    ).start()
    _feed(bridge, drive(seconds=105.0, fps=2.0))  # 35 segments: the pipeline stops after 32 failures
    assert wait_until(lambda: bridge.error is not None, 30)
    assert "32 failures in a row" in str(bridge.error) and "scripted failure" in str(bridge.error)
    bridge.close(timeout=10)
    assert memory.store.count() == 0
    memory.close()
