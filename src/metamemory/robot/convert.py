"""ROS messages to and from the bridge's plain values, for ROS 1 and ROS 2 alike.

rospy and rclpy messages of the same type have the same fields but for a few spellings (a stamp's
``secs``/``nsecs`` vs ``sec``/``nanosec``, CameraInfo's ``K`` vs ``k``), so one set of functions,
reading fields by name, serves both adapters: everything an adapter does besides these is
subscribing and publishing. Outgoing messages are filled in place; the adapter makes them (its
own classes) and the stamp (its own clock).
"""

from __future__ import annotations

import time
from typing import Any

from .actions import Actions, Marker
from .messages import CameraInfoMsg, ImageMsg, PoseMsg, TransformMsg

#: visualization_msgs/Marker types and actions (the same numbers in ROS 1 and ROS 2)
SPHERE, LINE_STRIP, TEXT_VIEW_FACING = 2, 4, 9
ADD, DELETEALL = 0, 3


def seconds(stamp: Any) -> float:
    """A ROS 1 or ROS 2 time as float seconds; a zero stamp (a driver that sets none) is the time
    it was received, as the bag reader takes a bag's receive time for it."""
    if hasattr(stamp, "nanosec"):
        t = int(stamp.sec) + int(stamp.nanosec) * 1e-9
    else:
        t = int(stamp.secs) + int(stamp.nsecs) * 1e-9
    return t if t > 0 else time.time()


def image(msg: Any, compressed: bool = False) -> ImageMsg:
    stamp = seconds(msg.header.stamp)
    if compressed:
        return ImageMsg(
            stamp, bytes(msg.data), str(msg.format), compressed=True, frame_id=msg.header.frame_id
        )
    return ImageMsg(
        stamp, bytes(msg.data), str(msg.encoding), int(msg.width), int(msg.height), int(msg.step),
        bool(msg.is_bigendian), frame_id=msg.header.frame_id,
    )  # fmt: skip


def camera_info(msg: Any) -> CameraInfoMsg:
    k = getattr(msg, "k", None)
    return CameraInfoMsg(
        int(msg.width), int(msg.height), tuple(float(v) for v in (k if k is not None else msg.K))
    )


def pose(msg: Any, source: str) -> PoseMsg:
    """An Odometry ("odometry"), PoseStamped ("pose") or PoseWithCovarianceStamped ("pose_with_covariance")."""
    covariance = None
    if source == "pose":
        p = msg.pose
    else:
        p, covariance = msg.pose.pose, tuple(float(c) for c in msg.pose.covariance)
    q = p.orientation
    return PoseMsg(
        seconds(msg.header.stamp), float(p.position.x), float(p.position.y), float(p.position.z),
        (float(q.x), float(q.y), float(q.z), float(q.w)), covariance, msg.header.frame_id,
    )  # fmt: skip


def transforms(msg: Any) -> list[TransformMsg]:
    """The transforms of a tf2_msgs/TFMessage."""
    out = []
    for t in msg.transforms:
        tr, r = t.transform.translation, t.transform.rotation
        out.append(
            TransformMsg(
                seconds(t.header.stamp),
                t.header.frame_id,
                t.child_frame_id,
                (float(tr.x), float(tr.y), float(tr.z)),
                (float(r.x), float(r.y), float(r.z), float(r.w)),
            )  # fmt: skip
        )
    return out


def fill_pose(msg: Any, x: float, y: float, yaw_quaternion: tuple[float, float, float, float]) -> Any:
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), 0.0
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = yaw_quaternion
    return msg


def _header(msg: Any, frame_id: str, stamp: Any) -> Any:
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    return msg


def goal(actions: Actions, pose_stamped: type, frame_id: str, stamp: Any) -> Any | None:
    """A geometry_msgs/PoseStamped of the goal, or None when the answer gives none."""
    g = actions.goal
    if g is None:
        return None
    return fill_pose(_header(pose_stamped(), frame_id, stamp), g.x, g.y, g.quaternion)


def path(actions: Actions, path_cls: type, pose_stamped: type, frame_id: str, stamp: Any) -> Any:
    """A nav_msgs/Path of the route (empty when there is none)."""
    from .actions import Goal

    msg = _header(path_cls(), frame_id, stamp)
    msg.poses = [
        fill_pose(_header(pose_stamped(), frame_id, stamp), x, y, Goal(x, y, yaw).quaternion)
        for x, y, yaw in actions.path
    ]
    return msg


def markers(
    actions: Actions, array_cls: type, marker_cls: type, point_cls: type, frame_id: str, stamp: Any
) -> Any:
    """A visualization_msgs/MarkerArray: a DELETEALL (the last answer's markers go), then this one's."""
    clear = _header(marker_cls(), frame_id, stamp)
    clear.ns, clear.action = "metamemory", DELETEALL
    out = array_cls()
    out.markers = [clear, *(_marker(m, marker_cls, point_cls, frame_id, stamp) for m in actions.markers)]
    return out


def _marker(m: Marker, marker_cls: type, point_cls: type, frame_id: str, stamp: Any) -> Any:
    msg = _header(marker_cls(), frame_id, stamp)
    msg.ns, msg.id, msg.action = f"metamemory/{m.role}", int(m.id), ADD
    msg.pose.orientation.w = 1.0
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = m.rgba
    if m.kind == "line":
        msg.type = LINE_STRIP
        msg.scale.x = 0.15
        msg.points = [_point(point_cls, x, y) for x, y in m.points]
        return msg
    msg.pose.position.x, msg.pose.position.y = float(m.x), float(m.y)
    if m.kind == "text":
        msg.type, msg.text = TEXT_VIEW_FACING, m.text
        msg.pose.position.z = 1.2
        msg.scale.z = 0.4
    else:
        msg.type = SPHERE
        msg.scale.x = msg.scale.y = msg.scale.z = 0.6 if m.role == "answer" else 0.4
    return msg


def _point(point_cls: type, x: float, y: float) -> Any:
    p = point_cls()
    p.x, p.y, p.z = float(x), float(y), 0.0
    return p


__all__ = ["camera_info", "goal", "image", "markers", "path", "pose", "seconds", "transforms"]
