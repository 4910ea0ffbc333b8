"""ROS 1 ``.bag`` files and ROS 2 bag folders (``metadata.yaml`` + ``.db3``/``.mcap``), via ``rosbags``.

No ROS install is needed. The image topic carries ``sensor_msgs/msg/Image`` or
``sensor_msgs/msg/CompressedImage``; the pose topic ``nav_msgs/msg/Odometry``,
``geometry_msgs/msg/PoseStamped`` or ``geometry_msgs/msg/PoseWithCovarianceStamped``. Each is
found automatically when the bag has exactly one candidate, else named with ``image_topic`` /
``pose_topic``. Times are header stamps (the bag's receive time where a stamp is zero). Poses
are sorted by stamp; image messages whose stamp repeats or goes back in time are dropped with a
warning.

Opening the bag reads the pose topic and the image headers (one pass over the image data);
``frames()`` reads the images again and keeps each message's raw bytes until its frame is loaded.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import RecordingError, UnreadableFrameError
from ..types import Frame
from .base import Recording
from .poses import PoseTrack, content_id, fit_frames, quaternion_to_yaw

if TYPE_CHECKING:
    from PIL.Image import Image

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
POSE_TYPES = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
)
#: raw encodings -> (channels, numpy dtype, PIL mode of the array, reversed channel order)
ENCODINGS: dict[str, tuple[int, str, str, bool]] = {
    "rgb8": (3, "u1", "RGB", False),
    "bgr8": (3, "u1", "RGB", True),
    "rgba8": (4, "u1", "RGBA", False),
    "bgra8": (4, "u1", "RGBA", True),
    "mono8": (1, "u1", "L", False),
    "8uc1": (1, "u1", "L", False),
    "8uc3": (3, "u1", "RGB", True),  # OpenCV's default channel order is BGR
    "8uc4": (4, "u1", "RGBA", True),
    "mono16": (1, "u2", "L", False),
    "16uc1": (1, "u2", "L", False),
}


def is_ros2_bag(path: Path) -> bool:
    return path.is_dir() and (path / "metadata.yaml").is_file()


def _stamp(msg: Any, fallback_ns: int) -> float:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return (ns or fallback_ns) * 1e-9


def _pose_of(msg: Any, msgtype: str) -> Any:
    return msg.pose if msgtype == "geometry_msgs/msg/PoseStamped" else msg.pose.pose


def decode_image_msg(msg: Any, msgtype: str, source: str) -> Image:
    """A deserialised Image / CompressedImage message as a PIL RGB image."""
    from PIL import Image as PILImage

    if msgtype == "sensor_msgs/msg/CompressedImage":
        import io

        try:
            with PILImage.open(io.BytesIO(msg.data.tobytes())) as im:
                return im.convert("RGB")
        except (OSError, ValueError, SyntaxError) as err:
            raise UnreadableFrameError(f"{source}: cannot decode the compressed image ({err}).") from err
    enc = msg.encoding.lower()
    if enc not in ENCODINGS:
        raise UnreadableFrameError(
            f"{source}: unsupported image encoding {msg.encoding!r} (supported: {', '.join(ENCODINGS)})."
        )
    ch, kind, mode, reverse = ENCODINGS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    dtype = np.dtype(kind).newbyteorder(">" if msg.is_bigendian else "<")
    row_bytes = w * ch * dtype.itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if h <= 0 or w <= 0 or step < row_bytes or data.size < h * step:
        raise UnreadableFrameError(
            f"{source}: image data ({data.size} bytes) does not match {w}x{h} {msg.encoding} with step {step}."
        )
    rows = data[: h * step].reshape(h, step)[:, :row_bytes]
    arr = np.ascontiguousarray(rows).view(dtype).reshape(h, w, ch)
    if dtype.itemsize == 2:
        arr = (arr >> 8).astype(np.uint8)
    if reverse:
        arr = arr[..., [2, 1, 0, *([3] if ch == 4 else [])]]
    arr = arr[..., 0] if ch == 1 else arr
    return PILImage.fromarray(np.ascontiguousarray(arr), mode=mode).convert("RGB")


def _pick_topic(
    kind: str,
    flag: str,
    option: str,
    wanted: str | None,
    candidates: dict[str, str],
    topics: dict[str, str],
    path: Path,
) -> str:
    if wanted is not None:
        if wanted not in topics:
            raise RecordingError(
                f"{path}: no topic {wanted!r} in the bag; {kind} topics: {_fmt(candidates) or 'none'}."
            )
        if wanted not in candidates:
            raise RecordingError(
                f"{path}: topic {wanted!r} has type {topics[wanted]}, not a {kind} type "
                f"({', '.join(IMAGE_TYPES if kind == 'image' else POSE_TYPES)})."
            )
        return wanted
    if len(candidates) == 1:
        return next(iter(candidates))
    if not candidates:
        raise RecordingError(
            f"{path}: no {kind} topic (types {', '.join(IMAGE_TYPES if kind == 'image' else POSE_TYPES)}) "
            f"in the bag; its topics: {_fmt(topics) or 'none'}."
        )
    raise RecordingError(
        f"{path}: several {kind} topics: {_fmt(candidates)}. Choose one with {option}=TOPIC (CLI {flag} TOPIC)."
    )


def _fmt(topics: dict[str, str]) -> str:
    return ", ".join(f"{t} ({ty})" for t, ty in sorted(topics.items()))


class RosbagRecording(Recording):
    """Images and poses from a ROS 1 or ROS 2 bag."""

    format = "rosbag"

    def __init__(
        self,
        path: str | Path,
        *,
        image_topic: str | None = None,
        pose_topic: str | None = None,
        clip_to_poses: bool = False,
    ) -> None:
        bag = Path(path)
        if bag.is_file() and bag.suffix in (".db3", ".mcap") and is_ros2_bag(bag.parent):
            bag = bag.parent
        if not (bag.is_file() and bag.suffix == ".bag") and not is_ros2_bag(bag):
            raise RecordingError(
                f"{bag}: not a ROS bag; expected a ROS 1 .bag file or a ROS 2 bag folder with metadata.yaml."
            )
        self._bag = bag
        with self._reader() as reader:
            topics = {t: info.msgtype for t, info in reader.topics.items() if info.msgtype}
            images = {t: ty for t, ty in topics.items() if ty in IMAGE_TYPES}
            poses = {t: ty for t, ty in topics.items() if ty in POSE_TYPES}
            self.image_topic = _pick_topic(
                "image", "--image-topic", "image_topic", image_topic, images, topics, bag
            )
            self.pose_topic = _pick_topic(
                "pose", "--pose-topic", "pose_topic", pose_topic, poses, topics, bag
            )
            self.image_type, pose_type = topics[self.image_topic], topics[self.pose_topic]
            self._is2 = reader.is2
            self._typestore = reader.typestore
            digest: list[bytes | str] = [self.image_topic, self.pose_topic]
            self.track = self._read_poses(reader, pose_type, digest)
            stamps = self._read_image_stamps(reader)
        digest.append(stamps.tobytes())
        # the segmenter needs strictly increasing frame times
        ordered = np.concatenate([[True], stamps[1:] > np.maximum.accumulate(stamps)[:-1]])
        if not ordered.all():
            warnings.warn(
                f"{bag}: dropped {int((~ordered).sum())} images on {self.image_topic} whose header stamp "
                "repeats or goes back in time.",
                UserWarning,
                stacklevel=2,
            )
        keep = np.zeros(len(stamps), dtype=bool)
        keep[ordered] = fit_frames(
            stamps[ordered], self.track, source=f"{bag} ({self.image_topic})", clip=clip_to_poses
        )
        self._keep = keep
        self._stamps = stamps
        self.frame_count = int(keep.sum())
        super().__init__(bag, content_id(bag.name, digest))

    @contextmanager
    def _reader(self) -> Iterator[Any]:
        try:
            from rosbags.highlevel import AnyReader
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise RecordingError(
                "Reading ROS bags needs rosbags: pip install 'metamemory[rosbag]' (or pip install rosbags)."
            ) from None
        try:
            reader = AnyReader([self._bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            reader.open()
        except Exception as err:  # rosbags raises several unrelated error types for damaged bags
            raise RecordingError(f"{self._bag}: cannot open the bag ({err}).") from err
        try:
            yield reader
        finally:
            # an unfinished frames() generator is closed at interpreter exit, when rosbags' close()
            # fails re-importing its empty typestore; nothing is left to release by then
            with suppress(Exception):
                reader.close()

    def _messages(self, reader: Any, topic: str) -> Iterator[tuple[int, bytes]]:
        conns = [c for c in reader.connections if c.topic == topic]
        for _conn, ns, raw in reader.messages(connections=conns):
            yield ns, raw

    def _read_poses(self, reader: Any, msgtype: str, digest: list[bytes | str]) -> PoseTrack:
        rows: list[tuple[float, float, float, float, float]] = []
        for i, (ns, raw) in enumerate(self._messages(reader, self.pose_topic)):
            digest.append(bytes(raw))
            try:
                msg = reader.deserialize(raw, msgtype)
            except Exception as err:  # AnyReaderError, or struct/index errors for truncated data
                raise RecordingError(
                    f"{self._bag} ({self.pose_topic}, message {i}): cannot deserialise the pose ({err})."
                ) from err
            pose = _pose_of(msg, msgtype)
            p, q = pose.position, pose.orientation
            rows.append((_stamp(msg, ns), p.x, p.y, p.z, quaternion_to_yaw(q.x, q.y, q.z, q.w)))
        source = f"{self._bag} ({self.pose_topic})"
        if not rows:
            raise RecordingError(f"{source}: the pose topic has no messages.")
        arr = np.asarray(sorted(rows), dtype=np.float64)
        arr = arr[np.concatenate([[True], np.diff(arr[:, 0]) > 0])]  # drop repeated stamps
        return PoseTrack(arr[:, 0], arr[:, 1:4], arr[:, 4], source)

    def _read_image_stamps(self, reader: Any) -> np.ndarray:
        stamps: list[float] = []
        for ns, raw in self._messages(reader, self.image_topic):
            try:
                msg = reader.deserialize(raw, self.image_type)
            except Exception:  # keep it at its bag time: its loader raises UnreadableFrameError
                stamps.append(ns * 1e-9)
                continue
            if not stamps and self.image_type == IMAGE_TYPES[0] and msg.encoding.lower() not in ENCODINGS:
                raise RecordingError(
                    f"{self._bag} ({self.image_topic}): unsupported image encoding {msg.encoding!r}; "
                    f"supported: {', '.join(ENCODINGS)}."
                )
            stamps.append(_stamp(msg, ns))
        if not stamps:
            raise RecordingError(f"{self._bag} ({self.image_topic}): the image topic has no messages.")
        return np.asarray(stamps, dtype=np.float64)

    def time_span(self) -> tuple[float, float]:
        kept = self._stamps[self._keep]
        return float(kept[0]), float(kept[-1])

    def _loader(self, raw: bytes, source: str) -> Callable[[], Image]:
        typestore, msgtype, is2 = self._typestore, self.image_type, self._is2

        def load() -> Image:
            try:
                msg = (
                    typestore.deserialize_cdr(raw, msgtype)
                    if is2
                    else typestore.deserialize_ros1(raw, msgtype)
                )
            except Exception as err:  # a truncated message fails in the deserialiser
                raise UnreadableFrameError(f"{source}: cannot deserialise the message ({err}).") from err
            return decode_image_msg(msg, msgtype, source)

        return load

    def frames(self) -> Iterator[Frame]:
        with self._reader() as reader:
            for i, (_ns, raw) in enumerate(self._messages(reader, self.image_topic)):
                if i >= len(self._keep):
                    break
                if not self._keep[i]:
                    continue
                t = float(self._stamps[i])
                source = f"{self._bag}:{self.image_topic}#{i}"
                yield Frame(t, self.track.at(t), self._loader(bytes(raw), source), source)
