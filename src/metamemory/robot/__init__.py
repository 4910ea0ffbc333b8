"""metamemory on a robot: remember while driving, answer with a navigation goal.

The bridge (:class:`Bridge`) takes images and poses as plain values (:mod:`.messages`), stores
them live through the build pipeline and answers questions as :class:`Actions` (a goal, a path,
markers, the answer's JSON). The middleware adapters are thin: :mod:`.ros1` (rospy, tested
against a real ROS 1 master) and :mod:`.ros2` (rclpy). Nothing here imports a ROS package at
import time, and nothing in the core library imports this package. Names are imported on first
use, so the CLI's flags (:mod:`.settings`) cost no numpy.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "Actions": ".actions",
    "Goal": ".actions",
    "Marker": ".actions",
    "actions_of": ".actions",
    "goal_of": ".actions",
    "Bridge": ".bridge",
    "recording_name": ".bridge",
    "LiveRecording": ".live",
    "CameraInfoMsg": ".messages",
    "ImageMsg": ".messages",
    "PoseMsg": ".messages",
    "TransformMsg": ".messages",
    "PoseBuffer": ".poses",
    "TransformTree": ".poses",
    "BridgeSettings": ".settings",
    "Topics": ".settings",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
