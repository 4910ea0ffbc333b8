"""The robot's side in the ROS test: publish the synthetic drive, ask a question, print what came.

python ros_client.py drive FIRST LAST RATE     publish ticks FIRST..LAST of drive() at RATE Hz
python ros_client.py ask QUESTION TIMEOUT      publish the question; print {"goal", "answer"} JSON
"""

from __future__ import annotations

import json
import sys
import time

sys.path.append("/usr/lib/python3/dist-packages")  # Debian's rospy, after the venv's packages

import rospy  # noqa: E402
from drive import drive  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

CONNECT_TIMEOUT = 15.0


def _connected(pub, timeout=CONNECT_TIMEOUT):
    deadline = time.monotonic() + timeout
    while pub.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise SystemExit(f"nobody subscribed to {pub.name} within {timeout} s")
        time.sleep(0.05)


def publish_drive(first: int, last: int, rate: float) -> None:
    images = rospy.Publisher("/camera/image_raw", Image, queue_size=1000)
    odom = rospy.Publisher("/odom", Odometry, queue_size=1000)
    _connected(images)
    _connected(odom)
    for k, (image, pose) in enumerate(drive()):
        if not first <= k < last:
            continue
        o = Odometry()
        o.header.stamp = rospy.Time.from_sec(pose.stamp)
        o.header.frame_id = "map"
        o.pose.pose.position.x, o.pose.pose.position.y = pose.x, pose.y
        o.pose.pose.orientation.w = 1.0
        o.pose.covariance = list(pose.covariance)
        m = Image()
        m.header.stamp = rospy.Time.from_sec(image.stamp)
        m.encoding, m.width, m.height, m.step = image.encoding, image.width, image.height, image.step
        m.data = image.data
        odom.publish(o)
        images.publish(m)
        time.sleep(1.0 / rate)
    time.sleep(0.5)  # let the last messages leave before the node exits


def ask(question: str, timeout: float) -> None:
    got: dict = {"goal": None, "answer": None, "path": None, "markers": None}
    rospy.Subscriber(
        "/move_base_simple/goal",
        PoseStamped,
        lambda m: got.update(
            goal=[m.header.frame_id, m.pose.position.x, m.pose.position.y, time.monotonic()]
        ),
    )
    rospy.Subscriber("/metamemory/answer", String, lambda m: got.update(answer=json.loads(m.data)))
    rospy.Subscriber("/metamemory/path", Path, lambda m: got.update(path=[[p.pose.position.x, p.pose.position.y]
                                                                          for p in m.poses]))  # fmt: skip
    rospy.Subscriber("/metamemory/markers", MarkerArray, lambda m: got.update(markers=[
        [k.ns, k.type, k.action, k.text] for k in m.markers]))  # fmt: skip
    questions = rospy.Publisher("/metamemory/question", String, queue_size=1)
    _connected(questions)
    time.sleep(0.5)  # the goal and answer subscriptions connect too
    got.update(answer=None, path=None, markers=None)  # latched ones of an earlier question
    sent = time.monotonic()
    questions.publish(String(question))
    deadline = sent + timeout
    while got["answer"] is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.3)  # a goal is published right after the answer
    if got["goal"]:
        got["goal"][3] = round(got["goal"][3] - sent, 3)  # seconds from question to goal
    print(json.dumps(got))


if __name__ == "__main__":
    rospy.init_node("metamemory_test_robot", anonymous=True, disable_signals=True)
    if sys.argv[1] == "drive":
        publish_drive(int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]))
    else:
        ask(sys.argv[2], float(sys.argv[3]))
