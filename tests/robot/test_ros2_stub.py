"""The ROS 2 adapter against a *stub* of rclpy's API (rclpy cannot be installed here): its
subscriptions, QoS choices and publishing run, with Debian's ROS 1 message classes standing in for
ROS 2's (same packages, same fields). This is not a test of rclpy itself; nothing here ran ROS 2."""

from __future__ import annotations

import enum
import os
import sys
import types
from types import SimpleNamespace

import pytest
from drive import colour_vlm, drive

DEBIAN_ROS = "/usr/lib/python3/dist-packages"
if not os.path.isdir(os.path.join(DEBIAN_ROS, "nav_msgs")):
    pytest.skip(
        "ROS 1 message packages are not installed (apt-get install python3-nav-msgs ...)",
        allow_module_level=True,
    )


@pytest.fixture
def stub_rclpy(monkeypatch):
    if DEBIAN_ROS not in sys.path:
        monkeypatch.setattr(sys, "path", [*sys.path, DEBIAN_ROS])
    qos = types.ModuleType("rclpy.qos")

    class DurabilityPolicy(enum.Enum):
        VOLATILE = 2
        TRANSIENT_LOCAL = 1

    qos.DurabilityPolicy = DurabilityPolicy
    qos.QoSProfile = lambda depth, durability=DurabilityPolicy.VOLATILE: SimpleNamespace(
        depth=depth, durability=durability
    )
    qos.qos_profile_sensor_data = SimpleNamespace(
        depth=5, durability=DurabilityPolicy.VOLATILE, best_effort=True
    )
    rclpy = types.ModuleType("rclpy")
    rclpy.qos = qos
    monkeypatch.setitem(sys.modules, "rclpy", rclpy)
    monkeypatch.setitem(sys.modules, "rclpy.qos", qos)


class StubNode:
    def __init__(self):
        self.subs, self.pubs, self.sent = {}, {}, []

    def create_subscription(self, cls, topic, callback, qos):
        self.subs[topic] = (cls, callback, qos)

    def create_publisher(self, cls, topic, qos):
        node = self
        self.pubs[topic] = (cls, qos)
        return SimpleNamespace(publish=lambda msg: node.sent.append((topic, msg)))

    def get_clock(self):
        return SimpleNamespace(now=lambda: SimpleNamespace(to_msg=lambda: SimpleNamespace(sec=1, nanosec=0)))


def test_the_ros2_adapter_wires_topics_and_publishes_a_goal(stub_rclpy, tmp_path):
    from std_msgs.msg import String

    from metamemory.backends.registry import resolve
    from metamemory.memory import Memory
    from metamemory.robot import Bridge, BridgeSettings
    from metamemory.robot.live import wait_until
    from metamemory.robot.ros2 import Ros2Node

    emb = resolve("embedder", "fake:hash-64")
    memory = Memory.create(tmp_path / "mem", emb.name, emb.dimension, store_uri="memory://", embedder=emb)
    settings = BridgeSettings.from_mapping({"recording": "corridor"}, "ros2")
    node = StubNode()
    with Bridge(memory, colour_vlm(), settings=settings) as bridge:
        Ros2Node(node, bridge)
        assert set(node.subs) == {"/camera/image_raw", "/odom", "/metamemory/question"}
        assert getattr(node.subs["/camera/image_raw"][2], "best_effort", False)
        assert node.pubs["/goal_pose"][1] == 1 and node.pubs["/metamemory/answer"][1].depth == 1
        on_image, on_odom = node.subs["/camera/image_raw"][1], node.subs["/odom"][1]
        for image, pose in drive(seconds=24.0):  # the plain values, back into (ROS 1) messages
            on_odom(_odometry(pose))
            on_image(_image(image))
        assert wait_until(lambda: memory.store.count() >= 7, 20)
        node.subs["/metamemory/question"][1](String(data="Where is the red fire extinguisher?"))
        assert wait_until(lambda: any(t == "/goal_pose" for t, _ in node.sent), 30)
    topics = [t for t, _ in node.sent]
    assert topics[-4:] == ["/metamemory/markers", "/metamemory/path", "/metamemory/answer", "/goal_pose"]
    goal = node.sent[-1][1]
    assert goal.header.frame_id == "map" and 8 <= goal.pose.position.x <= 15
    memory.close()


def _odometry(pose):
    from nav_msgs.msg import Odometry

    o = Odometry()
    o.header.stamp = SimpleNamespace(sec=int(pose.stamp), nanosec=int(round(pose.stamp % 1 * 1e9)))
    o.pose.pose.position.x, o.pose.pose.position.y = pose.x, pose.y
    o.pose.pose.orientation.w = 1.0
    o.pose.covariance = list(pose.covariance)
    return o


def _image(image):
    from sensor_msgs.msg import Image

    m = Image()
    m.header.stamp = SimpleNamespace(sec=int(image.stamp), nanosec=int(round(image.stamp % 1 * 1e9)))
    m.encoding, m.width, m.height, m.step, m.data = (
        image.encoding,
        image.width,
        image.height,
        image.step,
        image.data,
    )
    return m
