"""The robot's recent poses: interpolated to frame times, judged by their covariance, and composed
from TF when the pose comes as ``map -> odom -> base_link`` transforms.

A frame is stored with the pose interpolated between the two poses around its stamp (linear in
position, slerp in orientation, as :class:`~metamemory.recordings.poses.PoseTrack` does for bags).
A frame before the oldest pose kept, or between two poses further apart than ``max_gap``, has no
pose: it is dropped, not guessed. A frame next to a pose whose covariance says localisation is poor
(position standard deviation above ``max_position_std`` metres, or yaw above ``max_yaw_std``
radians) is dropped too: a memory placed where the robot was not answers with the wrong place.
"""

from __future__ import annotations

import math
import threading
from bisect import bisect_left
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..recordings.poses import quaternion_to_yaw, slerp
from ..types import Pose
from .messages import PoseMsg, TransformMsg

#: how many seconds of poses are kept (frames wait at most about this long for theirs)
KEEP_SECONDS = 30.0


def position_std(covariance: tuple[float, ...] | None) -> float:
    """The larger of the x and y standard deviations (metres) of a 6x6 covariance; 0 without one."""
    if not covariance or len(covariance) < 8:
        return 0.0
    return math.sqrt(max(covariance[0], covariance[7], 0.0))


def yaw_std(covariance: tuple[float, ...] | None) -> float:
    """The yaw standard deviation (radians) of a 6x6 covariance; 0 without one."""
    if not covariance or len(covariance) < 36:
        return 0.0
    return math.sqrt(max(covariance[35], 0.0))


@dataclass(frozen=True)
class _Entry:
    stamp: float
    xyz: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    #: why localisation was poor at this pose ("" when it was good)
    poor: str


class PoseBuffer:
    """Thread-safe; :meth:`add` from the pose callback, :meth:`at` from the frame path."""

    def __init__(
        self,
        max_position_std: float | None = None,
        max_yaw_std: float | None = None,
        max_gap: float = 1.0,
    ) -> None:
        self.max_position_std = max_position_std
        self.max_yaw_std = max_yaw_std
        self.max_gap = max_gap
        self._poses: deque[_Entry] = deque()
        self._lock = threading.Lock()

    def judge(self, msg: PoseMsg) -> str:
        """Why ``msg``'s localisation is too poor to store frames by ("" when it is good enough)."""
        std = position_std(msg.covariance)
        if self.max_position_std is not None and std > self.max_position_std:
            return f"position std {std:.2f} m > {self.max_position_std:g} m"
        ystd = yaw_std(msg.covariance)
        if self.max_yaw_std is not None and ystd > self.max_yaw_std:
            return f"yaw std {math.degrees(ystd):.1f} deg > {math.degrees(self.max_yaw_std):g} deg"
        return ""

    def add(self, msg: PoseMsg) -> str:
        """Keep ``msg`` (a pose older than the latest is ignored); returns :meth:`judge`'s verdict."""
        entry = _Entry(msg.stamp, (msg.x, msg.y, msg.z), tuple(msg.orientation), self.judge(msg))  # type: ignore[arg-type]
        with self._lock:
            if self._poses and msg.stamp <= self._poses[-1].stamp:
                return entry.poor
            self._poses.append(entry)
            while self._poses and self._poses[0].stamp < msg.stamp - KEEP_SECONDS:
                self._poses.popleft()
        return entry.poor

    @property
    def latest(self) -> _Entry | None:
        with self._lock:
            return self._poses[-1] if self._poses else None

    def at(self, t: float) -> tuple[str, Pose | None]:
        """``("wait", None)`` while no pose at or after ``t`` has come; ``("ok", pose)``; or a
        reason to drop the frame (``"no pose"``, ``"pose gap"``, ``"poor localisation: ..."``)."""
        with self._lock:
            poses = list(self._poses) if self._poses and self._poses[-1].stamp >= t else None
            if poses is None:
                return "wait", None
        stamps = [p.stamp for p in poses]
        j = bisect_left(stamps, t)
        if j == 0 and stamps[0] > t:
            return "no pose", None
        a, b = poses[max(j - 1, 0)], poses[j]
        if b.stamp - a.stamp > self.max_gap:
            return "pose gap", None
        if a.poor or b.poor:
            return f"poor localisation: {a.poor or b.poor}", None
        w = 0.0 if b.stamp == a.stamp else (t - a.stamp) / (b.stamp - a.stamp)
        xyz = [pa + w * (pb - pa) for pa, pb in zip(a.xyz, b.xyz, strict=True)]
        q = slerp(np.asarray(a.quat), np.asarray(b.quat), np.asarray([w]))[0]
        quat = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        return "ok", Pose(xyz[0], xyz[1], xyz[2], quaternion_to_yaw(*quat), orientation=quat)


def _compose(
    a: tuple[tuple[float, ...], tuple[float, ...]], b: tuple[tuple[float, ...], tuple[float, ...]]
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """Transform ``a`` then ``b`` (``b`` expressed in ``a``'s child frame)."""
    (ta, qa), (tb, qb) = a, b
    x, y, z, w = qa
    # rotate tb by qa: v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    u = np.array([x, y, z])
    v = np.asarray(tb, dtype=float)
    c = np.cross(u, v)
    rotated = v + 2 * w * c + 2 * np.cross(u, c)
    t = tuple(float(p) for p in np.asarray(ta, dtype=float) + rotated)
    bx, by, bz, bw = qb
    q = (
        w * bx + x * bw + y * bz - z * by,
        w * by - x * bz + y * bw + z * bx,
        w * bz + x * by - y * bx + z * bw,
        w * bw - x * bx - y * by - z * bz,
    )
    return t, q  # type: ignore[return-value]


class TransformTree:
    """The latest transform of each frame in its parent (from ``/tf``), composed into the pose of
    ``base_frame`` in ``map_frame`` whenever a transform on that chain arrives: the pose's stamp is
    the newest link's (the map -> odom link of a localiser changes slowly; odom -> base is fresh)."""

    MAX_DEPTH = 16

    def __init__(self, map_frame: str = "map", base_frame: str = "base_link") -> None:
        self.map_frame = map_frame.lstrip("/")
        self.base_frame = base_frame.lstrip("/")
        self._parent: dict[str, tuple[str, float, tuple[float, ...], tuple[float, ...]]] = {}
        self._lock = threading.Lock()

    def add(self, msg: TransformMsg) -> PoseMsg | None:
        """Keep ``msg``; the base's pose in the map when the chain is complete and ``msg`` is on it."""
        child, parent = msg.child.lstrip("/"), msg.parent.lstrip("/")
        with self._lock:
            self._parent[child] = (parent, msg.stamp, msg.translation, msg.rotation)
            chain, frame = [], self.base_frame
            while frame != self.map_frame:
                link = self._parent.get(frame)
                if link is None or len(chain) >= self.MAX_DEPTH:
                    return None
                chain.append(link)
                frame = link[0]
        if not any(link[0] == parent and f == child for f, link in self._links(chain)):
            return None
        pose: tuple[tuple[float, ...], tuple[float, ...]] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        for _parent, _stamp, t, q in reversed(chain):
            pose = _compose(pose, (t, q))
        stamp = max(link[1] for link in chain)
        (x, y, z), quat = pose
        return PoseMsg(stamp, x, y, z, tuple(quat), None, self.map_frame)  # type: ignore[arg-type]

    def _links(self, chain: list[tuple[str, float, tuple[float, ...], tuple[float, ...]]]):  # noqa: ANN202
        frame = self.base_frame
        for link in chain:
            yield frame, link
            frame = link[0]


__all__ = ["KEEP_SECONDS", "PoseBuffer", "TransformTree", "position_std", "yaw_std"]
