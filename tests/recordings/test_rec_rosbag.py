"""The rosbag reader on ROS 2 and ROS 1 bags written with rosbags' own writers."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from metamemory.errors import RecordingError, UnreadableFrameError
from metamemory.recordings import open_recording
from metamemory.recordings.rosbag import RosbagRecording

pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_typestore  # noqa: E402

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
IMAGE, COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"
ODOM, POSE = "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped"
T0 = 1_700_000_000


def header(ts, t: float):
    sec, frac = divmod(t, 1.0)
    stamp = ts.types["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=round(frac * 1e9))
    H = ts.types["std_msgs/msg/Header"]
    return H(seq=0, stamp=stamp, frame_id="map") if ts is ROS1 else H(stamp=stamp, frame_id="map")


def pose(ts, x: float, y: float, yaw: float):
    T = ts.types
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.5),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
    )


def odometry(ts, t: float, x: float, y: float, yaw: float):
    T = ts.types
    cov = np.zeros(36, dtype=np.float64)
    vec = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return T[ODOM](
        header=header(ts, t),
        child_frame_id="base",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(ts, x, y, yaw), covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vec, angular=vec), covariance=cov
        ),
    )


def raw_image(ts, t: float, rgb: tuple[int, int, int], encoding: str = "rgb8", w: int = 6, h: int = 4):
    px = {"rgb8": rgb, "bgr8": rgb[::-1], "rgba8": (*rgb, 255), "bgra8": (*rgb[::-1], 255), "mono8": rgb[:1]}[
        encoding
    ]
    step = w * len(px) + 2  # padded rows, as some drivers write
    rows = np.zeros((h, step), dtype=np.uint8)
    rows[:, : w * len(px)] = np.tile(np.array(px, dtype=np.uint8), w)
    return ts.types[IMAGE](
        header=header(ts, t),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=rows.reshape(-1),
    )


def compressed_image(ts, t: float, rgb: tuple[int, int, int]):
    buf = io.BytesIO()
    Image.new("RGB", (6, 4), rgb).save(buf, format="PNG")
    return ts.types[COMPRESSED](
        header=header(ts, t), format="png", data=np.frombuffer(buf.getvalue(), np.uint8)
    )


def write_bag(
    path: Path,
    messages: list[tuple[str, str, object]],
    ros1: bool,
    mcap: bool = False,
    truncate: int | None = None,
) -> Path:
    """``messages``: (topic, msgtype, message), in receive order; bag time = the header stamp, or
    just after the previous message for one received late. ``truncate``: cut the last message to
    that many bytes."""
    ts = ROS1 if ros1 else ROS2
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
        writer = Writer(path, version=9, storage_plugin=plugin)
    with writer:
        conns, last = {}, 0
        for i, (topic, msgtype, msg) in enumerate(messages):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_ros1(msg, msgtype) if ros1 else ts.serialize_cdr(msg, msgtype)
            if truncate is not None and i == len(messages) - 1:
                data = data[:truncate]
            st = msg.header.stamp
            last = max(st.sec * 1_000_000_000 + st.nanosec, last + 1)
            writer.write(conns[topic], last, data)
    return path


def standard_messages(ts, image=raw_image, **kw) -> list[tuple[str, str, object]]:
    msgs: list[tuple[str, str, object]] = []
    for i in range(5):  # odometry at 0, 1, ..., 4 s moving along +x, turning to +y
        msgs.append(("/odom", ODOM, odometry(ts, T0 + i, float(i), 0.0, i * math.pi / 8)))
    for i in range(4):  # images at 0.5, 1.5, 2.5, 3.5 s
        msgs.append(
            (
                "/camera/image",
                IMAGE if image is raw_image else COMPRESSED,
                image(ts, T0 + i + 0.5, (40 * i, 100, 200), **kw),
            )
        )
    msgs.sort(key=lambda m: (m[2].header.stamp.sec, m[2].header.stamp.nanosec))
    return msgs


def check_standard(r: RosbagRecording) -> None:
    frames = list(r.frames())
    assert [f.timestamp for f in frames] == pytest.approx([T0 + 0.5, T0 + 1.5, T0 + 2.5, T0 + 3.5])
    assert [f.pose.x for f in frames] == pytest.approx([0.5, 1.5, 2.5, 3.5])
    assert frames[0].pose.z == pytest.approx(0.5)
    assert frames[1].pose.yaw == pytest.approx(1.5 * math.pi / 8)
    for i in (0, 3):
        img = frames[i].image()
        assert img.mode == "RGB" and img.size == (6, 4)
        assert img.getpixel((5, 3)) == (40 * i, 100, 200)
    assert r.time_span() == pytest.approx((T0 + 0.5, T0 + 3.5))


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "rgba8", "bgra8"])
def test_ros2_bag_raw_images_and_odometry(tmp_path, encoding) -> None:
    bag = write_bag(tmp_path / "walk_bag", standard_messages(ROS2, encoding=encoding), ros1=False)
    r = open_recording(bag)
    assert isinstance(r, RosbagRecording) and r.format == "rosbag"
    assert (r.image_topic, r.pose_topic) == ("/camera/image", "/odom")
    check_standard(r)


def test_ros2_mcap_bag(tmp_path) -> None:
    bag = write_bag(tmp_path / "m", standard_messages(ROS2, image=compressed_image), ros1=False, mcap=True)
    assert list(bag.glob("*.mcap"))
    check_standard(open_recording(bag))
    check_standard(open_recording(next(bag.glob("*.mcap"))))  # the storage file inside works too


def test_ros2_bag_mono8(tmp_path) -> None:
    bag = write_bag(tmp_path / "b", standard_messages(ROS2, encoding="mono8"), ros1=False)
    frames = list(open_recording(bag).frames())
    assert frames[2].image().getpixel((0, 0)) == (80, 80, 80)


def test_ros1_bag_compressed_images_and_pose_stamped(tmp_path) -> None:
    msgs: list[tuple[str, str, object]] = [
        (
            "/pose",
            POSE,
            ROS1.types[POSE](header=header(ROS1, T0 + i), pose=pose(ROS1, float(i), 0.0, i * math.pi / 8)),
        )
        for i in range(5)
    ]
    msgs += [
        ("/camera/image", COMPRESSED, compressed_image(ROS1, T0 + i + 0.5, (40 * i, 100, 200)))
        for i in range(4)
    ]
    msgs.sort(key=lambda m: m[2].header.stamp.sec + m[2].header.stamp.nanosec * 1e-9)
    bag = write_bag(tmp_path / "walk.bag", msgs, ros1=True)
    r = open_recording(bag)
    assert r.id.startswith("walk-bag-")
    check_standard(r)


def test_ros1_bag_raw_odometry(tmp_path) -> None:
    bag = write_bag(tmp_path / "w.bag", standard_messages(ROS1, encoding="bgr8"), ros1=True)
    check_standard(open_recording(bag, format="rosbag"))


def test_topic_ambiguity_and_choice(tmp_path) -> None:
    msgs = standard_messages(ROS2)
    msgs += [("/camera2/image", COMPRESSED, compressed_image(ROS2, T0 + 1.0, (1, 2, 3)))]
    msgs += [("/odom_filtered", ODOM, odometry(ROS2, T0 + 2.0, 0.0, 0.0, 0.0))]
    bag = write_bag(tmp_path / "b", msgs, ros1=False)
    with pytest.raises(RecordingError) as info:
        open_recording(bag)
    msg = str(info.value)
    assert (
        "/camera/image" in msg and "/camera2/image" in msg and "--image-topic" in msg and "image_topic" in msg
    )
    with pytest.raises(RecordingError, match=r"/odom_filtered.*--pose-topic"):
        open_recording(bag, image_topic="/camera/image")
    r = open_recording(bag, image_topic="/camera2/image", pose_topic="/odom")
    frames = list(r.frames())
    assert len(frames) == 1 and frames[0].image().getpixel((0, 0)) == (1, 2, 3)
    assert frames[0].pose.x == pytest.approx(1.0)
    with pytest.raises(RecordingError, match=r"no topic '/nope'"):
        open_recording(bag, image_topic="/nope", pose_topic="/odom")
    with pytest.raises(RecordingError, match=r"'/odom' has type nav_msgs/msg/Odometry, not a image"):
        open_recording(bag, image_topic="/odom", pose_topic="/odom")


def test_bag_without_pose_topic(tmp_path) -> None:
    msgs = [m for m in standard_messages(ROS2) if m[0] != "/odom"]
    bag = write_bag(tmp_path / "b", msgs, ros1=False)
    with pytest.raises(RecordingError, match=r"no pose topic.*/camera/image"):
        open_recording(bag)


def test_bag_frames_outside_poses_and_clip(tmp_path) -> None:
    msgs = standard_messages(ROS2)
    msgs.append(("/camera/image", IMAGE, raw_image(ROS2, T0 + 9.0, (0, 0, 0))))
    bag = write_bag(tmp_path / "b", msgs, ros1=False)
    with pytest.raises(RecordingError, match=r"1 of 5 frames.*--clip-to-poses"):
        open_recording(bag)
    with pytest.warns(UserWarning, match="dropped 1 of 5"):
        r = open_recording(bag, clip_to_poses=True)
    assert len(list(r.frames())) == 4


def test_bag_images_with_repeated_or_backward_stamps_are_dropped(tmp_path) -> None:
    msgs = standard_messages(ROS2)
    # a repeat of the 1.5 s stamp and a late message stamped 1.0 s, recorded after the 2.5 s one
    msgs.insert(6, ("/camera/image", IMAGE, raw_image(ROS2, T0 + 1.5, (0, 0, 0))))
    msgs.append(("/camera/image", IMAGE, raw_image(ROS2, T0 + 1.0, (0, 0, 0))))
    bag = write_bag(tmp_path / "b", msgs, ros1=False)
    with pytest.warns(UserWarning, match="dropped 2 images"):
        r = open_recording(bag)
    frames = list(r.frames())
    assert [f.timestamp for f in frames] == pytest.approx([T0 + 0.5, T0 + 1.5, T0 + 2.5, T0 + 3.5])
    assert frames[1].image().getpixel((0, 0)) == (40, 100, 200)


def test_bag_bad_image_data_is_unreadable_frame(tmp_path) -> None:
    msgs = standard_messages(ROS2)
    broken = raw_image(ROS2, T0 + 3.9, (0, 0, 0))
    broken.data = broken.data[:10]  # fewer bytes than height * step
    msgs.append(("/camera/image", IMAGE, broken))
    bag = write_bag(tmp_path / "b", msgs, ros1=False)
    frames = list(open_recording(bag).frames())
    assert frames[3].image().size == (6, 4)
    with pytest.raises(UnreadableFrameError, match=r"/camera/image#4.*does not match"):
        frames[4].image()


@pytest.mark.parametrize("ros1", [False, True])
def test_bag_truncated_image_message_is_unreadable_frame(tmp_path, ros1) -> None:
    ts = ROS1 if ros1 else ROS2
    msgs = standard_messages(ts)
    msgs.append(("/camera/image", IMAGE, raw_image(ts, T0 + 3.9, (0, 0, 0))))
    bag = write_bag(tmp_path / ("b.bag" if ros1 else "b"), msgs, ros1=ros1, truncate=30)
    frames = list(open_recording(bag).frames())
    assert len(frames) == 5 and frames[4].timestamp == pytest.approx(T0 + 3.9)  # kept at its bag time
    with pytest.raises(UnreadableFrameError, match=r"/camera/image#4: cannot deserialise"):
        frames[4].image()


def test_unsupported_encoding_is_reported_at_open(tmp_path) -> None:
    msgs = standard_messages(ROS2)
    msgs = [m for m in msgs if m[0] == "/odom"]
    img = raw_image(ROS2, T0 + 1.0, (1, 2, 3))
    img.encoding = "bayer_rggb8"
    bag = write_bag(tmp_path / "b", [*msgs, ("/camera/image", IMAGE, img)], ros1=False)
    with pytest.raises(RecordingError, match=r"bayer_rggb8.*supported: rgb8"):
        open_recording(bag)


def test_bag_id_stable_and_content_derived(tmp_path) -> None:
    a = write_bag(tmp_path / "a", standard_messages(ROS2), ros1=False)
    msgs = standard_messages(ROS2)
    msgs[0] = ("/odom", ODOM, odometry(ROS2, T0, 0.25, 0.0, 0.0))
    b = write_bag(tmp_path / "b", msgs, ros1=False)
    id_a = open_recording(a).id
    assert id_a == open_recording(a).id
    assert id_a.rsplit("-", 1)[1] != open_recording(b).id.rsplit("-", 1)[1]


def test_not_a_bag(tmp_path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(RecordingError, match="not a ROS bag"):
        RosbagRecording(tmp_path / "d")
    (tmp_path / "x.bag").write_bytes(b"garbage")
    with pytest.raises(RecordingError, match=r"x\.bag: cannot open the bag"):
        open_recording(tmp_path / "x.bag")
