"""Pose interpolation, TF composition and answers turned into goals, without ROS."""

from __future__ import annotations

import math

from metamemory.robot import PoseBuffer, PoseMsg, TransformMsg, TransformTree, actions_of


def test_poses_are_interpolated_waited_for_and_judged():
    buf = PoseBuffer(max_position_std=0.5)
    assert buf.at(10.0) == ("wait", None)
    buf.add(PoseMsg(10.0, 0.0, 0.0))
    buf.add(PoseMsg(11.0, 2.0, 0.0, orientation=(0.0, 0.0, math.sin(0.5), math.cos(0.5))))
    status, pose = buf.at(10.5)
    assert status == "ok" and math.isclose(pose.x, 1.0) and math.isclose(pose.yaw, 0.5)
    assert buf.at(9.0)[0] == "no pose" and buf.at(11.5)[0] == "wait"
    buf.add(PoseMsg(13.0, 2.0, 0.0))
    assert buf.at(12.0)[0] == "pose gap"
    cov = (4.0,) + (0.0,) * 35
    buf.add(PoseMsg(13.5, 2.0, 0.0, covariance=cov))
    assert buf.at(13.2)[0].startswith("poor localisation: position std 2.00 m")


def test_tf_chain_map_odom_base_gives_the_pose_in_the_map():
    tree = TransformTree("map", "base_link")
    quarter = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))  # 90 degrees about z
    assert tree.add(TransformMsg(1.0, "odom", "base_link", (1.0, 0.0, 0.0), (0, 0, 0, 1))) is None
    pose = tree.add(TransformMsg(1.0, "/map", "odom", (10.0, 5.0, 0.0), quarter))
    assert pose is not None and math.isclose(pose.x, 10.0) and math.isclose(pose.y, 6.0)
    moved = tree.add(TransformMsg(2.0, "odom", "base_link", (2.0, 0.0, 0.0), (0, 0, 0, 1)))
    assert moved.stamp == 2.0 and math.isclose(moved.y, 7.0, abs_tol=1e-9)
    assert tree.add(TransformMsg(2.0, "base_link", "camera", (0.1, 0.0, 0.5), (0, 0, 0, 1))) is None


def _answer(**over):
    result = {
        "kind": "position",
        "answer": {"x": 12.0, "y": 3.0},
        "seen_from": {"x": 10.0, "y": 3.0, "yaw": 1.0},
        "reason": None,
        "evidence": [{"id": "r-000001", "caption": "a red fire extinguisher " * 5, "x": 10.0, "y": 3.0}],
        "route": {"waypoints": [[0.0, 0.0], [10.0, 0.0], [10.0, 3.0]], "length": 13.0},
    }
    return {**result, **over}


def test_a_position_answer_is_a_goal_where_the_robot_stood_facing_the_thing():
    actions = actions_of(_answer())
    assert (actions.goal.x, actions.goal.y) == (10.0, 3.0) and math.isclose(actions.goal.yaw, 0.0)
    assert [p[:2] for p in actions.path] == [(0.0, 0.0), (10.0, 0.0), (10.0, 3.0)]
    assert math.isclose(actions.path[1][2], math.pi / 2)
    at_thing = actions_of(_answer(), goal_at="answer").goal
    assert (at_thing.x, at_thing.y) == (12.0, 3.0)
    texts = [m.text for m in actions.markers if m.kind == "text"]
    assert len(texts) == 1 and len(texts[0]) == 60 and texts[0].endswith("...")


def test_not_seen_and_other_kinds_give_no_goal():
    seen_none = actions_of(_answer(answer=None, seen_from=None, reason="not seen: no harp", route={}))
    assert seen_none.goal is None and seen_none.no_goal.startswith("not seen") and not seen_none.path
    when = actions_of(_answer(kind="time", answer={"time": "2026-12-22T08:00:00+00:00"}))
    assert when.goal is None and "time answer" in when.no_goal


def test_the_backlog_is_bounded_and_closing_never_blocks(monkeypatch):
    from drive import drive

    from metamemory.robot import live

    monkeypatch.setattr(live, "MAX_BACKLOG", 5)
    rec = live.LiveRecording("corridor", PoseBuffer(), frame_rate=100.0)
    for image, pose in drive(seconds=2.0):  # 20 frames and nobody taking them
        rec.poses.add(pose)
        rec.add_image(image)
    assert rec.counts["kept"] == 5 and rec.counts["backlog"] == 15
    rec.close()
    assert [len(s.frames) for s in rec.segments(3.0)] == [4]  # one old frame made room for the end


def test_message_stamps_of_both_ros_versions_and_a_missing_one():
    import time
    from types import SimpleNamespace

    from metamemory.robot.convert import seconds

    assert seconds(SimpleNamespace(secs=3, nsecs=500_000_000)) == 3.5  # ROS 1
    assert seconds(SimpleNamespace(sec=3, nanosec=250_000_000)) == 3.25  # ROS 2
    assert abs(seconds(SimpleNamespace(sec=0, nanosec=0)) - time.time()) < 5  # none: when received
