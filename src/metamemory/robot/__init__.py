"""metamemory on a robot: remember while driving, answer with a navigation goal.

The bridge (:class:`Bridge`) takes images and poses as plain values (:mod:`.messages`), stores
them live through the build pipeline and answers questions as :class:`Actions` (a goal, a path,
markers, the answer's JSON). The middleware adapters are thin: :mod:`.ros1` (rospy, tested
against a real ROS 1 master) and :mod:`.ros2` (rclpy). Nothing here imports a ROS package at
import time, and nothing in the core library imports this package.
"""

from __future__ import annotations

from .actions import Actions, Goal, Marker, actions_of, goal_of
from .bridge import Bridge, recording_name
from .live import LiveRecording
from .messages import CameraInfoMsg, ImageMsg, PoseMsg, TransformMsg
from .poses import PoseBuffer, TransformTree
from .settings import BridgeSettings, Topics

__all__ = [
    "Actions",
    "Bridge",
    "BridgeSettings",
    "CameraInfoMsg",
    "Goal",
    "ImageMsg",
    "LiveRecording",
    "Marker",
    "PoseBuffer",
    "PoseMsg",
    "Topics",
    "TransformMsg",
    "TransformTree",
    "actions_of",
    "goal_of",
    "recording_name",
]
