"""The ROS 1 node (rospy): subscribe, convert, hand to the bridge; publish what it answers.

Thin on purpose: every decision is the bridge's (:mod:`.bridge`), every message conversion is
shared with ROS 2 (:mod:`.convert`). rospy is imported here only, when the node starts.

Debian's ROS packages (``apt-get install python3-rospy ...``) install into the system Python's
``/usr/lib/python3/dist-packages``, which a virtual environment does not see; when rospy cannot
be imported that folder (or ``$METAMEMORY_ROS_PYTHONPATH``) is *appended* to ``sys.path``, after
the environment's own packages, so its numpy and Pillow stay the ones in use. A ROS install that
is sourced (``/opt/ros/noetic/setup.bash``) is found without it.
"""

from __future__ import annotations

import logging
import os
import sys
from typing import Any

from ..errors import MetamemoryError
from . import convert
from .actions import Actions
from .bridge import Bridge
from .node import spin

log = logging.getLogger("metamemory.robot")

DEBIAN_ROS_PATH = "/usr/lib/python3/dist-packages"


def import_rospy() -> Any:
    """rospy, from the environment or from Debian's/ROS's packages appended to the path."""
    try:
        import rospy
    except ImportError:
        extra = os.environ.get("METAMEMORY_ROS_PYTHONPATH", DEBIAN_ROS_PATH)
        for folder in extra.split(os.pathsep):
            if folder and os.path.isdir(folder) and folder not in sys.path:
                sys.path.append(folder)
        try:
            import rospy
        except ImportError as exc:
            raise MetamemoryError(
                "the ROS 1 node needs rospy: apt-get install python3-rospy python3-sensor-msgs "
                "python3-nav-msgs python3-geometry-msgs (Debian), or source /opt/ros/noetic/setup.bash; "
                f"set METAMEMORY_ROS_PYTHONPATH to where it is installed otherwise ({exc})"
            ) from None
    return rospy


def params(rospy: Any, names: list[str]) -> dict[str, Any]:
    """The node's private parameters (``~name``) among ``names`` that are set."""
    return {n: rospy.get_param(f"~{n}") for n in names if rospy.has_param(f"~{n}")}


class Ros1Node:
    """Publishers and subscribers of one bridge (after ``rospy.init_node``)."""

    def __init__(self, rospy: Any, bridge: Bridge) -> None:
        from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
        from nav_msgs.msg import Odometry, Path
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image
        from std_msgs.msg import String

        self.rospy, self.bridge = rospy, bridge
        s, t = bridge.settings, bridge.settings.topics
        self._classes = {"pose": PoseStamped, "path": Path}
        self.goal = rospy.Publisher(t.goal, PoseStamped, queue_size=1)
        self.path = rospy.Publisher(t.path, Path, queue_size=1, latch=True)
        self.answer = rospy.Publisher(t.answer, String, queue_size=10, latch=True)
        self.status = rospy.Publisher(t.status, String, queue_size=1, latch=True)
        self.markers = None
        try:
            from geometry_msgs.msg import Point
            from visualization_msgs.msg import Marker, MarkerArray

            self._marker_classes = (MarkerArray, Marker, Point)
            self.markers = rospy.Publisher(t.markers, MarkerArray, queue_size=1, latch=True)
        except ImportError:
            log.info(
                "visualization_msgs is not installed: no markers (apt-get install python3-visualization-msgs)"
            )
        big = 2**24  # rospy's receive buffer must hold a whole image message
        sub = rospy.Subscriber
        if t.image:
            sub(t.image, Image, lambda m: bridge.on_image(convert.image(m)), queue_size=100, buff_size=big)
        if t.compressed_image:
            sub(t.compressed_image, CompressedImage, lambda m: bridge.on_image(convert.image(m, True)),
                queue_size=100, buff_size=big)  # fmt: skip
        if t.depth:
            sub(t.depth, Image, lambda m: bridge.on_depth(convert.image(m)), queue_size=100, buff_size=big)
        if t.camera_info:
            sub(
                t.camera_info,
                CameraInfo,
                lambda m: bridge.on_camera_info(convert.camera_info(m)),
                queue_size=1,
            )
        if s.pose_source == "tf":
            from tf2_msgs.msg import TFMessage

            for topic in ("/tf", "/tf_static"):
                sub(topic, TFMessage, self._on_tf, queue_size=200)
        else:
            kind = {
                "odometry": Odometry,
                "pose": PoseStamped,
                "pose_with_covariance": PoseWithCovarianceStamped,
            }
            source = s.pose_source
            sub(t.pose, kind[source], lambda m: bridge.on_pose(convert.pose(m, source)), queue_size=200)
        sub(t.question, String, lambda m: bridge.ask(m.data), queue_size=10)
        bridge.publish = self.publish
        self.watch = MasterWatch(rospy)

    def _on_tf(self, msg: Any) -> None:
        for transform in convert.transforms(msg):
            self.bridge.on_transform(transform)

    def publish(self, actions: Actions) -> None:
        frame, now = self.bridge.settings.map_frame, self.rospy.Time.now()
        pose_cls, path_cls = self._classes["pose"], self._classes["path"]
        goal = convert.goal(actions, pose_cls, frame, now)
        if self.markers is not None:
            self.markers.publish(convert.markers(actions, *self._marker_classes, frame, now))
        self.path.publish(convert.path(actions, path_cls, pose_cls, frame, now))
        self.answer.publish(actions.answer_json)
        if goal is not None:
            self.goal.publish(goal)

    def publish_status(self, text: str) -> None:
        self.watch.check()
        self.status.publish(text)


class MasterWatch:
    """rospy registers a node's topics with the master once, at start: a roscore that restarts
    forgets them, and the node would hear and say nothing more. This notices a new master (its
    pid changed) and registers every publication and subscription again, through the master's
    and the node's own XML-RPC APIs, as rospy did at start."""

    def __init__(self, rospy: Any) -> None:
        import rosgraph

        self.rospy = rospy
        self.master = rosgraph.Master(rospy.get_name())
        self.pid = self._pid()
        self.restarts = 0

    def _pid(self) -> int | None:
        try:
            return int(self.master.getPid())
        except Exception:  # unreachable (restarting): socket errors, XML-RPC faults
            return None

    def check(self) -> bool:
        """Register again if the master restarted since the last check; True when it did."""
        pid = self._pid()
        if pid is None or pid == self.pid:
            return False
        import xmlrpc.client

        from rospy.impl.registration import get_topic_manager

        uri, topics = self.rospy.get_node_uri(), get_topic_manager()
        try:
            for topic, kind in topics.get_publications():
                self.master.registerPublisher(topic, kind, uri)
            node = xmlrpc.client.ServerProxy(uri)
            for topic, kind in topics.get_subscriptions():
                node.publisherUpdate("/master", topic, self.master.registerSubscriber(topic, kind, uri))
        except Exception as exc:  # the new master went away again: the next check retries
            log.warning("the ROS master restarted; registering again failed (%s), retrying", exc)
            return False
        self.pid = pid
        self.restarts += 1
        log.warning("the ROS master restarted: topics registered again (%d time(s))", self.restarts)
        return True


def _log_to_stderr() -> None:
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("metamemory: %(message)s"))
    logging.getLogger("metamemory").addHandler(handler)


def run(bridge_factory: Any, name: str = "metamemory") -> int:
    """Start the node (``bridge_factory(params)`` opens the bridge from the node's parameters),
    spin until stopped, close cleanly."""
    rospy = import_rospy()
    rospy.init_node(name, disable_signals=True)  # spin() handles SIGINT / SIGTERM: a clean close
    _log_to_stderr()  # rospy sent the root logger to its log file only
    bridge = bridge_factory(lambda names: params(rospy, names))
    node = Ros1Node(rospy, bridge)
    log.info("%s: listening on %s (poses: %s), questions on %s", name, bridge.settings.topics.image,
             bridge.settings.pose_source, bridge.settings.topics.question)  # fmt: skip
    try:
        return spin(bridge, lambda: not rospy.is_shutdown(), node.publish_status)
    finally:
        rospy.signal_shutdown("metamemory stopped")


__all__ = ["DEBIAN_ROS_PATH", "Ros1Node", "import_rospy", "run"]
