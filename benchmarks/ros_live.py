"""The ROS 1 node live, over a real master: a 30 Hz camera in, segments stored, questions to goals.

Two runs of ``metamemory ros1`` (a subprocess, the offline planner, the ``fake`` VLM so that no
model's time is measured) against Debian's roscore on a free loopback port:

1. **ingestion**: an empty memory; this script publishes ``--seconds`` of a drive (1 m/s along
   +x) as raw 640x480 rgb8 images at ``--camera-hz`` (30) and odometry at the same rate, stamped
   with the wall clock as a live robot stamps them. Reported from the node's own status topic:
   frames received per second (all of them, before the bridge drops to its segmenter's rate),
   frames kept, segments stored, and the store latency: from the arrival of a segment's last
   frame to the segment being in the store (mean and max).
2. **questions**: a copy of ``benchmarks/serve.py``'s synthetic campus memory (``--memories``,
   10,000) with the node on it; ``--questions`` of that benchmark's questions, one at a time, each
   published on /metamemory/question; timed from publishing to the goal arriving on
   /move_base_simple/goal (or to the answer, for an answer with no goal).

Targets (issue 25): >= 30 frames/s received; segments stored within 1 s of their end on average;
question to goal <= 1 s at 10k memories.

    python benchmarks/ros_live.py [--seconds 20] [--camera-hz 30] [--memories 10000] [--questions 20]
                                  [--embedder st:all-MiniLM-L6-v2] [--work DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from pathlib import Path

from serve import built_memory, questions

ROOT = Path(__file__).resolve().parents[1]
W, H = 640, 480


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            if condition():
                return
        except (OSError, xmlrpc.client.Error):
            pass
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


class Node:
    def __init__(self, argv: list[str], env: dict, log: Path) -> None:
        with open(log, "ab") as out:
            self.proc = subprocess.Popen(
                argv, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
            )

    def stop(self, sig: int = signal.SIGINT, timeout: float = 60) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)


def subscribed(uri: str, topic: str) -> bool:
    _, _, (_, subs, _) = xmlrpc.client.ServerProxy(uri).getSystemState("/bench")
    return any(t == topic and "/metamemory" in nodes for t, nodes in subs)


def node_argv(memory: Path, embedder: str) -> list[str]:
    return [sys.executable, "-m", "metamemory", "ros1", "--memory", str(memory), "--vlm", "fake",
            "--embedder", embedder, "--recording", "bench-live", "--quiet", "2"]  # fmt: skip


def ingestion(rospy, uri: str, env: dict, work: Path, args) -> dict:
    from geometry_msgs.msg import Quaternion  # noqa: F401 - the message package loads
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Image
    from std_msgs.msg import String

    status: dict = {}
    rospy.Subscriber("/metamemory/status", String, lambda m: status.update(json.loads(m.data)))
    images = rospy.Publisher("/camera/image_raw", Image, queue_size=10)
    odom = rospy.Publisher("/odom", Odometry, queue_size=10)
    node = Node(node_argv(work / "live-mem", args.embedder), env, work / "node-live.log")
    try:
        wait(lambda: subscribed(uri, "/camera/image_raw") and subscribed(uri, "/odom"), 120, "the node")
        wait(lambda: images.get_num_connections() and odom.get_num_connections(), 30, "connections")
        pixels = bytes(range(256)) * (W * H * 3 // 256)
        n = int(args.seconds * args.camera_hz)
        start = time.monotonic()
        for k in range(n):
            due = start + k / args.camera_hz
            time.sleep(max(0.0, due - time.monotonic()))
            stamp = rospy.Time.now()
            o = Odometry()
            o.header.stamp, o.header.frame_id = stamp, "map"
            o.pose.pose.position.x = k / args.camera_hz  # 1 m/s
            o.pose.pose.orientation.w = 1.0
            o.pose.covariance = [0.0025 if i in (0, 7) else 0.0 for i in range(36)]
            odom.publish(o)
            m = Image()
            m.header.stamp = stamp
            m.encoding, m.width, m.height, m.step, m.data = "rgb8", W, H, W * 3, pixels
            images.publish(m)
        published_s = time.monotonic() - start
        wait(lambda: status.get("frames", {}).get("received", 0) >= n, 30, "every frame received")
        received_at = time.monotonic()  # (the status comes once a second)
        expected = int(args.seconds // 3)
        wait(lambda: status.get("segments_stored", 0) >= expected, 30, f"{expected} segments stored")
        final = dict(status)
        return {
            "published": n,
            "published_fps": n / published_s,
            "received": final["frames"]["received"],
            # all of them arrived while the publisher kept its rate: received at the rate published
            "received_fps": final["frames"]["received"] / published_s,
            "received_after_s": received_at - start - published_s,
            "kept": final["frames"].get("kept", 0),
            "segments": final["segments_stored"],
            "latency_mean": final["store_latency_s"],
            "latency_max": final["store_latency_max_s"],
        }
    finally:
        node.stop()


def asking(rospy, uri: str, env: dict, work: Path, args) -> dict:
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    pristine, facts, _ = built_memory(work, args.memories, args.embedder)
    memory = work / "ask-mem"
    shutil.rmtree(memory, ignore_errors=True)
    shutil.copytree(pristine, memory)
    got: dict = {}
    rospy.Subscriber(
        "/move_base_simple/goal", PoseStamped, lambda m: got.setdefault("goal", time.monotonic())
    )

    def on_answer(m: String) -> None:
        got.setdefault("answer", time.monotonic())
        got["planner"] = (json.loads(m.data).get("trace") or {}).get("seconds")

    rospy.Subscriber("/metamemory/answer", String, on_answer)
    ask = rospy.Publisher("/metamemory/question", String, queue_size=1)
    node = Node(node_argv(memory, args.embedder), env, work / "node-ask.log")
    times, planner, goals = [], [], 0
    try:
        wait(lambda: subscribed(uri, "/metamemory/question"), 300, "the node on the 10k memory")
        wait(lambda: ask.get_num_connections(), 30, "the question connection")
        time.sleep(1.0)
        for i, (_, question) in enumerate(questions(args.memories, args.questions + 1)):
            got.clear()
            sent = time.monotonic()
            ask.publish(String(question))
            wait(lambda: "answer" in got, 60, f"an answer to {question!r}")
            time.sleep(0.05)  # the goal follows the answer within microseconds when there is one
            if i == 0:
                continue  # the first question warms up what the node's start did not
            goals += "goal" in got
            times.append(got.get("goal", got["answer"]) - sent)
            planner.append(got.get("planner") or 0.0)
    finally:
        node.stop()
    times.sort()
    return {
        "memories": facts["n"],
        "questions": len(times),
        "goals": goals,
        "median": statistics.median(times),
        "p90": times[int(0.9 * (len(times) - 1))],
        "max": times[-1],
        "planner_median": statistics.median(planner),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--camera-hz", type=float, default=30.0)
    parser.add_argument("--memories", type=int, default=10_000)
    parser.add_argument("--questions", type=int, default=20)
    parser.add_argument("--embedder", default="st:all-MiniLM-L6-v2")
    parser.add_argument("--work", type=Path, default=None, help="where the 10k memory is built (and reused)")
    args = parser.parse_args()
    roscore = shutil.which("roscore") or "/usr/bin/roscore"
    if not os.path.exists(roscore):
        raise SystemExit("roscore is not installed: apt-get install python3-rosmaster python3-roslaunch ...")
    work = args.work or Path(tempfile.gettempdir()) / "metamemory-bench-ros"
    work.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(work / "live-mem", ignore_errors=True)
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    env = {**os.environ, "ROS_MASTER_URI": uri, "ROS_IP": "127.0.0.1", "ROS_HOME": str(work / "ros"),
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}  # fmt: skip
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME")})
    core = Node([roscore, "-p", str(port)], env, work / "roscore.log")
    try:
        wait(lambda: xmlrpc.client.ServerProxy(uri).getPid("/bench")[0] == 1, 60, "roscore")
        from metamemory.robot.ros1 import import_rospy

        rospy = import_rospy()
        rospy.init_node("metamemory_bench", anonymous=True, disable_signals=True)
        live = ingestion(rospy, uri, env, work, args)
        q = asking(rospy, uri, env, work, args)
    finally:
        core.stop(signal.SIGINT, timeout=20)
    rows = [
        ("camera frames published / s", f"{live['published_fps']:.1f}", ""),
        (
            "frames received by the node / s",
            f"{live['received_fps']:.1f} ({live['received']} of {live['published']})",
            ">= 30",
        ),
        ("frames kept (segmenter rate 4 / s)", str(live["kept"]), ""),
        ("segments stored", str(live["segments"]), ""),
        ("store latency mean / max (s)", f"{live['latency_mean']} / {live['latency_max']}", "mean <= 1"),
        (f"question -> goal, {q['memories']} memories: median (s)", f"{q['median']:.3f}", "<= 1"),
        ("question -> goal p90 / max (s)", f"{q['p90']:.3f} / {q['max']:.3f}", ""),
        ("  of which the planner (answer trace), median (s)", f"{q['planner_median']:.3f}", ""),
        ("questions with a goal", f"{q['goals']} of {q['questions']}", ""),
    ]
    print(f"\nmetamemory ros1 over roscore (loopback), embedder {args.embedder}, fake VLM, offline planner\n")
    print("| measure | value | target |\n|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
