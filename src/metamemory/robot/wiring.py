"""Which topics a node subscribes and publishes, with which message classes: one table for both
ROS versions (their message packages have the same module and class names), so an adapter only
maps each subscription's ``kind`` to its own queue size or QoS and calls its own publish.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

from . import convert
from .actions import Actions
from .bridge import Bridge

log = logging.getLogger("metamemory.robot")

#: the kinds of subscription: camera streams, poses, TF (dynamic and static), questions
KINDS = ("sensor", "pose", "tf", "tf_static", "question")


@dataclass(frozen=True)
class Subscription:
    topic: str
    cls: type
    callback: Callable[[Any], None]
    kind: str


def message_classes(with_tf: bool) -> SimpleNamespace:
    """The message classes the node uses (ROS 1's or ROS 2's, whichever is importable)."""
    from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry, Path
    from sensor_msgs.msg import CameraInfo, CompressedImage, Image
    from std_msgs.msg import String

    ns = SimpleNamespace(**{c.__name__: c for c in (Point, PoseStamped, PoseWithCovarianceStamped, Odometry,
                                                    Path, CameraInfo, CompressedImage, Image, String)})  # fmt: skip
    ns.MarkerArray = ns.Marker = ns.TFMessage = None
    try:
        from visualization_msgs.msg import Marker, MarkerArray

        ns.MarkerArray, ns.Marker = MarkerArray, Marker
    except ImportError:
        log.info("visualization_msgs is not installed: no markers are published")
    if with_tf:
        from tf2_msgs.msg import TFMessage

        ns.TFMessage = TFMessage
    return ns


def subscriptions(bridge: Bridge, m: SimpleNamespace) -> list[Subscription]:
    """Every subscription of the node, by the bridge's settings."""
    s, t = bridge.settings, bridge.settings.topics
    subs = []
    if t.image:
        subs.append(Subscription(t.image, m.Image, lambda x: bridge.on_image(convert.image(x)), "sensor"))
    if t.compressed_image:
        on = lambda x: bridge.on_image(convert.image(x, True))  # noqa: E731
        subs.append(Subscription(t.compressed_image, m.CompressedImage, on, "sensor"))
    if t.depth:
        subs.append(Subscription(t.depth, m.Image, lambda x: bridge.on_depth(convert.image(x)), "sensor"))
    if t.camera_info:
        on = lambda x: bridge.on_camera_info(convert.camera_info(x))  # noqa: E731
        subs.append(Subscription(t.camera_info, m.CameraInfo, on, "sensor"))
    if s.pose_source == "tf":

        def on_tf(msg: Any) -> None:
            for transform in convert.transforms(msg):
                bridge.on_transform(transform)

        subs += [
            Subscription("/tf", m.TFMessage, on_tf, "tf"),
            Subscription("/tf_static", m.TFMessage, on_tf, "tf_static"),
        ]
    else:
        cls = {
            "odometry": m.Odometry,
            "pose": m.PoseStamped,
            "pose_with_covariance": m.PoseWithCovarianceStamped,
        }
        source = s.pose_source
        on = lambda x: bridge.on_pose(convert.pose(x, source))  # noqa: E731
        subs.append(Subscription(t.pose, cls[source], on, "pose"))
    subs.append(Subscription(t.question, m.String, lambda x: bridge.ask(x.data), "question"))
    return subs


#: what the node publishes: topic setting, message class name, latched (transient local)
PUBLICATIONS = (
    ("goal", "PoseStamped", False),
    ("path", "Path", True),
    ("markers", "MarkerArray", True),
    ("answer", "String", True),
    ("status", "String", True),
)


def outgoing(actions: Actions, m: SimpleNamespace, frame: str, stamp: Any) -> list[tuple[str, Any]]:
    """The messages one answer publishes, in order (markers, path, answer, then the goal if any)."""
    out: list[tuple[str, Any]] = []
    if m.MarkerArray is not None:
        out.append(("markers", convert.markers(actions, m.MarkerArray, m.Marker, m.Point, frame, stamp)))
    out.append(("path", convert.path(actions, m.Path, m.PoseStamped, frame, stamp)))
    out.append(("answer", m.String(data=actions.answer_json)))
    goal = convert.goal(actions, m.PoseStamped, frame, stamp)
    if goal is not None:
        out.append(("goal", goal))
    return out


__all__ = ["KINDS", "PUBLICATIONS", "Subscription", "message_classes", "outgoing", "subscriptions"]
