"""The bridge's parameters: one value, read from CLI flags or ROS parameters by the same names.

Every name below is a ROS parameter of the node (``~name`` in ROS 1, a declared parameter in
ROS 2; see ``params.yaml`` beside this module) and a flag of ``metamemory ros1`` / ``ros2``
(``--name-with-dashes``). Topics default to what ReMEmbR-style stacks and move_base / Nav2 use.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

from ..errors import MetamemoryError

#: how the robot's pose reaches the node (the type of ``pose_topic``, or TF)
POSE_SOURCES = ("odometry", "pose", "pose_with_covariance", "tf")
#: where the published goal lies: where the robot stood when it saw the thing (reachable: it was
#: there), or the thing's own position
GOAL_AT = ("seen_from", "answer")
#: the goal topic move_base (ROS 1) and Nav2's bt_navigator (ROS 2) listen to
GOAL_TOPICS = {"ros1": "/move_base_simple/goal", "ros2": "/goal_pose"}


@dataclass(frozen=True)
class Topics:
    image: str = "/camera/image_raw"
    #: a sensor_msgs/CompressedImage topic instead of (or beside) ``image``; "" for none
    compressed_image: str = ""
    depth: str = ""
    camera_info: str = ""
    pose: str = "/odom"
    question: str = "/metamemory/question"
    goal: str = GOAL_TOPICS["ros1"]
    path: str = "/metamemory/path"
    markers: str = "/metamemory/markers"
    answer: str = "/metamemory/answer"
    #: the node's counts (frames, segments stored, latencies) as JSON, once a second
    status: str = "/metamemory/status"


@dataclass(frozen=True)
class BridgeSettings:
    #: the recording the drive is stored as; the same name resumes it ("{date}" becomes the UTC
    #: date at start, so each day is a visit of its own and later days can supersede sightings)
    recording: str = "robot"
    pose_source: str = "odometry"
    map_frame: str = "map"
    base_frame: str = "base_link"
    #: frames kept per second (a segment's tile shows four; the rest are dropped on arrival)
    frame_rate: float = 4.0
    #: seconds without frames after which the segment in progress is complete
    quiet: float = 5.0
    #: localisation is poor, and frames are not stored, above this position standard deviation
    #: (metres, from the pose covariance); 0 turns the check off
    max_position_std: float = 1.0
    #: ... or above this yaw standard deviation (degrees); 0 turns it off
    max_yaw_std: float = 0.0
    #: the longest gap (s) between two poses a frame may be interpolated across
    max_pose_gap: float = 1.0
    goal_at: str = "seen_from"
    topics: Topics = field(default_factory=Topics)

    def __post_init__(self) -> None:
        for name in ("frame_rate", "quiet", "max_pose_gap"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise MetamemoryError(f"{name} must be a number above 0, got {value!r}")
        for name in ("max_position_std", "max_yaw_std"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise MetamemoryError(f"{name} must be a number >= 0 (0: no check), got {value!r}")
        if self.pose_source not in POSE_SOURCES:
            raise MetamemoryError(
                f"pose_source must be one of {', '.join(POSE_SOURCES)}, got {self.pose_source!r}"
            )
        if self.goal_at not in GOAL_AT:
            raise MetamemoryError(f"goal_at must be one of {', '.join(GOAL_AT)}, got {self.goal_at!r}")
        if not self.recording.strip():
            raise MetamemoryError("recording must be a non-empty name")

    @classmethod
    def from_mapping(cls, values: dict[str, Any], middleware: str = "ros1") -> BridgeSettings:
        """Settings from flat names (``frame_rate``, ``image_topic``, ``goal_topic``, ...): the ROS
        parameters and CLI flags. An unknown name is refused (most likely a typo); None is "default"."""
        values = {k: v for k, v in values.items() if v is not None}
        plain = {f.name for f in fields(cls)} - {"topics"}
        topic_names = {f"{f.name}_topic": f.name for f in fields(Topics)}
        unknown = set(values) - plain - set(topic_names)
        if unknown:
            known = sorted(plain | set(topic_names))
            raise MetamemoryError(
                f"unknown parameter(s) {sorted(unknown)}; the bridge takes {', '.join(known)}"
            )
        topics = {topic_names[k]: str(v) for k, v in values.items() if k in topic_names}
        topics.setdefault("goal", GOAL_TOPICS.get(middleware, Topics.goal))
        return cls(**{k: v for k, v in values.items() if k in plain}, topics=Topics(**topics))

    def names(self) -> dict[str, Any]:
        """The flat names and values (what :meth:`from_mapping` reads)."""
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "topics"}
        out.update({f"{k}_topic": v for k, v in dataclasses.asdict(self.topics).items()})
        return out


__all__ = ["GOAL_AT", "GOAL_TOPICS", "POSE_SOURCES", "BridgeSettings", "Topics"]
