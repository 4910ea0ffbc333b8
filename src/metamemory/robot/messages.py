"""What the bridge takes in, as plain Python values: no ROS type appears below the adapters.

An adapter (:mod:`.ros1`, :mod:`.ros2`) turns each middleware message into one of these
(:mod:`.convert` does it for both, by attribute names the two ROS versions share); tests and other
middlewares build them directly. Times are seconds (the message's header stamp), positions metres
in the map frame, orientations unit quaternions ``(x, y, z, w)``.

Images are kept as received (raw bytes or the compressed file) and decoded only when the build
tiles them, with the same decoder the rosbag reader uses (:func:`~metamemory.recordings.rosbag.decode_image_msg`).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    from PIL.Image import Image

    from ..camera import CameraModel

#: the message types the rosbag reader's decoders take (rosbags' names)
_RAW, _COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"


@dataclass(frozen=True)
class ImageMsg:
    """A camera image: ``sensor_msgs/Image`` (``encoding``, ``width``, ``height``, ``step``) or, with
    ``compressed``, a ``sensor_msgs/CompressedImage`` (``data`` is a JPEG or PNG file)."""

    stamp: float
    data: bytes
    encoding: str = ""
    width: int = 0
    height: int = 0
    step: int = 0
    is_bigendian: bool = False
    compressed: bool = False
    frame_id: str = ""

    def _as_msg(self) -> Any:
        import numpy as np

        return SimpleNamespace(
            data=np.frombuffer(self.data, dtype=np.uint8),
            encoding=self.encoding,
            width=self.width,
            height=self.height,
            step=self.step,
            is_bigendian=self.is_bigendian,
        )

    def decode(self, source: str = "") -> Image:
        """The image as RGB (raises :class:`~metamemory.errors.UnreadableFrameError` when it cannot)."""
        from ..recordings.rosbag import decode_image_msg

        return decode_image_msg(self._as_msg(), _COMPRESSED if self.compressed else _RAW, source or "image")

    def decode_depth(self, camera: CameraModel, source: str = "") -> np.ndarray:
        """A 16UC1 (millimetres) or 32FC1 (metres) depth image as float32 metres."""
        from ..recordings.rosdepth import decode_depth_msg

        return decode_depth_msg(self._as_msg(), camera, source or "depth")


@dataclass(frozen=True)
class CameraInfoMsg:
    """``sensor_msgs/CameraInfo``: the image size and ``k``, the 3x3 intrinsics row-major."""

    width: int
    height: int
    k: tuple[float, ...]

    def camera(self, depth_encoding: str | None = None) -> CameraModel:
        from ..recordings.rosdepth import camera_from_info

        return camera_from_info(self, depth_encoding, "camera info")


@dataclass(frozen=True)
class PoseMsg:
    """Where the robot's base is in the map frame at ``stamp`` (``nav_msgs/Odometry``,
    ``geometry_msgs/PoseStamped`` or ``PoseWithCovarianceStamped``, or a TF lookup).

    ``covariance`` is the 6x6 row-major pose covariance (x, y, z, roll, pitch, yaw) where the
    message has one; None for a ``PoseStamped`` or a transform."""

    stamp: float
    x: float
    y: float
    z: float = 0.0
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    covariance: tuple[float, ...] | None = None
    frame_id: str = ""


@dataclass(frozen=True)
class TransformMsg:
    """One ``geometry_msgs/TransformStamped`` of ``/tf``: ``child`` in ``parent`` at ``stamp``."""

    stamp: float
    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


__all__ = ["CameraInfoMsg", "ImageMsg", "PoseMsg", "TransformMsg"]
