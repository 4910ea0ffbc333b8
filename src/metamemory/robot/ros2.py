"""The ROS 2 node (rclpy): the ROS 1 node's twin, as thin.

NOT RUN HERE: rclpy cannot be installed on the machines this project is developed and tested on,
so this module has never been executed. It shares every decision with the tested ROS 1 node (the
bridge, :mod:`.bridge`) and every message conversion (:mod:`.convert`); what is its own is only
rclpy's API: parameters, QoS, the executor, the clock. Images are subscribed with the sensor-data
QoS (best effort, as camera drivers publish); the answer, path and markers are transient-local
(latched), the goal is volatile as Nav2's ``/goal_pose`` expects.
"""

from __future__ import annotations

import logging
import threading
from typing import Any

from ..errors import MetamemoryError
from . import wiring
from .actions import Actions
from .bridge import Bridge
from .node import spin

log = logging.getLogger("metamemory.robot")


def import_rclpy() -> Any:
    try:
        import rclpy
    except ImportError as exc:
        raise MetamemoryError(
            f"the ROS 2 node needs rclpy: source your ROS 2 install (e.g. /opt/ros/jazzy/setup.bash) ({exc})"
        ) from None
    return rclpy


class Ros2Node:
    """Publishers and subscriptions of one bridge on an rclpy node."""

    def __init__(self, node: Any, bridge: Bridge) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data

        self.node, self.bridge = node, bridge
        topics = bridge.settings.topics
        self.msgs = m = wiring.message_classes(bridge.settings.pose_source == "tf")
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        qos = {
            "sensor": qos_profile_sensor_data,  # best effort, as camera drivers publish
            "pose": 200,
            "tf": 200,
            "tf_static": QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL),
            "question": 10,
        }
        self.pubs = {
            name: node.create_publisher(getattr(m, cls), getattr(topics, name), latched if latch else 1)
            for name, cls, latch in wiring.PUBLICATIONS
            if getattr(m, cls) is not None
        }
        for sub in wiring.subscriptions(bridge, m):
            node.create_subscription(sub.cls, sub.topic, sub.callback, qos[sub.kind])
        bridge.publish = self.publish

    def publish(self, actions: Actions) -> None:
        stamp = self.node.get_clock().now().to_msg()
        for name, msg in wiring.outgoing(actions, self.msgs, self.bridge.settings.map_frame, stamp):
            self.pubs[name].publish(msg)

    def publish_status(self, text: str) -> None:
        self.pubs["status"].publish(self.msgs.String(data=text))


def run(bridge_factory: Any, name: str = "metamemory", ros_args: list[str] | None = None) -> int:
    """Start the node (parameters from ``--ros-args -p name:=value`` or ``--params-file``), spin
    it in a background executor until stopped, close cleanly."""
    rclpy = import_rclpy()
    from rclpy.executors import MultiThreadedExecutor

    args = ["metamemory", "--ros-args", *ros_args] if ros_args else None
    try:  # spin() handles SIGINT / SIGTERM itself: a clean close
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except ImportError:  # before Humble
        rclpy.init(args=args)
    node = rclpy.create_node(name, automatically_declare_parameters_from_overrides=True)
    try:

        def read(names: list[str]) -> dict[str, Any]:
            return {n: node.get_parameter(n).value for n in names if node.has_parameter(n)}

        bridge = bridge_factory(read)
        adapter = Ros2Node(node, bridge)
        executor = MultiThreadedExecutor()
        executor.add_node(node)
        threading.Thread(target=executor.spin, name="metamemory-rclpy", daemon=True).start()
        try:
            return spin(bridge, rclpy.ok, adapter.publish_status)
        finally:
            executor.shutdown()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


__all__ = ["Ros2Node", "import_rclpy", "run"]
