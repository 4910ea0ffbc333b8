"""A recording written as a ROS 1 bag, to try the node with no robot: ``metamemory bag``.

Any recording metamemory reads (the simulated campus' tour, a SpaceLocQA folder, a video with
poses) becomes a ``.bag`` that ``rosbag play`` publishes as a robot would: each frame as a
``sensor_msgs/CompressedImage`` (the frame's PNG or JPEG file as it is, else the decoded frame as
JPEG) on ``/camera/image_raw/compressed`` and its pose as ``nav_msgs/Odometry`` on ``/odom`` in
the map frame, both stamped with the frame's time; a recording with depth (the simulated campus
has it) also gets each frame's depth map as a 16UC1 ``sensor_msgs/Image`` (millimetres) on
``/camera/depth/image_raw`` and its intrinsics as ``sensor_msgs/CameraInfo`` on
``/camera/camera_info``. Written with ``rosbags`` (the rosbag extra), no ROS install needed.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import MetamemoryError

if TYPE_CHECKING:
    from ..recordings.base import Recording
    from ..types import Frame

IMAGE_TOPIC = "/camera/image_raw/compressed"
POSE_TOPIC = "/odom"
DEPTH_TOPIC = "/camera/depth/image_raw"
CAMERA_INFO_TOPIC = "/camera/camera_info"
COMPRESSED, ODOMETRY = "sensor_msgs/msg/CompressedImage", "nav_msgs/msg/Odometry"
RAW, CAMERA_INFO = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
#: the position standard deviation the odometry claims (metres): well inside the node's default bound
POSITION_STD = 0.05


def _image_bytes(frame: Frame) -> tuple[str, bytes]:
    source = Path(frame.source) if frame.source else None
    if source is not None and source.suffix.lower() in (".png", ".jpg", ".jpeg") and source.is_file():
        return ("png" if source.suffix.lower() == ".png" else "jpeg"), source.read_bytes()
    out = io.BytesIO()
    frame.image().convert("RGB").save(out, format="JPEG", quality=90)
    return "jpeg", out.getvalue()


def write_bag(
    recording: Recording,
    out: str | Path,
    map_frame: str = "map",
    base_frame: str = "base_link",
    depth: bool = True,
) -> tuple[int, int]:
    """Write ``recording``'s frames and poses (and depth, unless ``depth`` is False) to the ROS 1
    bag ``out``; returns how many frames were written, and how many of them with depth."""
    try:
        from rosbags.rosbag1 import Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MetamemoryError("writing a bag needs rosbags: pip install 'metamemory[rosbag]'") from None
    out = Path(out)
    if out.exists():
        raise MetamemoryError(f"{out} exists; remove it or choose another file")
    ts = get_typestore(Stores.ROS1_NOETIC)
    t = ts.types
    cov = np.zeros(36, dtype=np.float64)
    cov[0] = cov[7] = POSITION_STD**2
    cov[35] = math.radians(2.0) ** 2
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    n = with_depth = 0
    depth_conn = info_conn = None
    with Writer(out) as writer:
        images = writer.add_connection(IMAGE_TOPIC, COMPRESSED, typestore=ts)
        poses = writer.add_connection(POSE_TOPIC, ODOMETRY, typestore=ts)
        for frame in recording.frames():
            sec, frac = divmod(frame.timestamp, 1.0)
            stamp = t["builtin_interfaces/msg/Time"](
                sec=int(sec), nanosec=min(int(round(frac * 1e9)), 999_999_999)
            )
            ns = int(sec) * 1_000_000_000 + stamp.nanosec

            def header(frame_id: str, seq: int = n, stamp: Any = stamp) -> Any:
                return t["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)

            p = frame.pose
            q = p.orientation or (0.0, 0.0, math.sin(p.yaw / 2), math.cos(p.yaw / 2))
            pose = t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=p.x, y=p.y, z=p.z),
                orientation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
            )
            odom = t[ODOMETRY](
                header=header(map_frame),
                child_frame_id=base_frame,
                pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
                twist=t["geometry_msgs/msg/TwistWithCovariance"](
                    twist=t["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
                ),
            )
            fmt, data = _image_bytes(frame)
            image = t[COMPRESSED](
                header=header("camera"), format=fmt, data=np.frombuffer(data, dtype=np.uint8)
            )
            writer.write(poses, ns, ts.serialize_ros1(odom, ODOMETRY))
            writer.write(images, ns, ts.serialize_ros1(image, COMPRESSED))
            if depth and frame.depth is not None and frame.camera is not None:
                if depth_conn is None:
                    depth_conn = writer.add_connection(DEPTH_TOPIC, RAW, typestore=ts)
                    info_conn = writer.add_connection(CAMERA_INFO_TOPIC, CAMERA_INFO, typestore=ts)
                info = _camera_info(t, header("camera"), frame.camera)
                writer.write(info_conn, ns, ts.serialize_ros1(info, CAMERA_INFO))
                writer.write(depth_conn, ns, ts.serialize_ros1(_depth_image(t, header("camera"), frame), RAW))
                with_depth += 1
            n += 1
    return n, with_depth


def _camera_info(t: Any, header: Any, c: Any) -> Any:
    k = np.array([c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0])
    p = np.array([c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return t[CAMERA_INFO](
        header=header, height=int(c.height), width=int(c.width), distortion_model="plumb_bob",
        D=np.zeros(5), K=k, R=np.eye(3).reshape(-1), P=p, binning_x=0, binning_y=0, roi=roi,
    )  # fmt: skip


def _depth_image(t: Any, header: Any, frame: Frame) -> Any:
    metres = np.nan_to_num(np.asarray(frame.depth(), dtype=np.float64), nan=0.0)  # type: ignore[misc]
    mm = np.clip(np.round(metres * 1000.0), 0, 65535).astype("<u2")
    h, w = mm.shape
    data = np.frombuffer(mm.tobytes(), dtype=np.uint8)
    return t[RAW](header=header, height=h, width=w, encoding="16UC1", is_bigendian=0, step=2 * w, data=data)


__all__ = ["CAMERA_INFO_TOPIC", "DEPTH_TOPIC", "IMAGE_TOPIC", "POSE_TOPIC", "write_bag"]
