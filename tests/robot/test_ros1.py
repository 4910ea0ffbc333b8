"""``metamemory ros1`` against a real ROS 1 master (Debian's roscore on a free loopback port).

The test drives the synthetic corridor (:mod:`drive`) through real topics: a first part, then the
node is killed (SIGKILL) mid-drive and started again while the whole drive is sent again from the
start; the master is restarted; questions go over the question topic and the goal comes back on
/move_base_simple/goal. Skipped without rospy or roscore, unless METAMEMORY_REQUIRE_ROS=1 (CI,
which installs them) makes that a failure.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import pytest
from drive import RED_SPAN

HERE = Path(__file__).resolve().parent
SRC = HERE.parents[1] / "src"
ROSCORE = shutil.which("roscore") or "/usr/bin/roscore"
DEBIAN_ROS = "/usr/lib/python3/dist-packages"


def _ros_missing() -> str:
    if not os.path.exists(ROSCORE):
        return "roscore is not installed (apt-get install python3-rosmaster python3-roslaunch)"
    if not os.path.isdir(os.path.join(DEBIAN_ROS, "rospy")):
        return (
            "rospy is not installed (apt-get install python3-rospy python3-sensor-msgs python3-nav-msgs ...)"
        )
    return ""


missing = _ros_missing()
if missing and os.environ.get("METAMEMORY_REQUIRE_ROS") == "1":
    raise RuntimeError(f"METAMEMORY_REQUIRE_ROS=1 but {missing}")
pytestmark = [pytest.mark.slow, pytest.mark.skipif(bool(missing), reason=missing)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            if condition():
                return
        except (OSError, ValueError, KeyError, xmlrpc.client.Error):
            pass
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


class Ros:
    """A roscore on a free loopback port and the processes of one test, all stopped at the end."""

    def __init__(self, home: Path) -> None:
        self.port = _free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.env = {
            **os.environ,
            "ROS_MASTER_URI": self.uri,
            "ROS_IP": "127.0.0.1",  # every node listens on loopback only
            "ROS_HOME": str(home),
            "PYTHONPATH": os.pathsep.join([str(SRC), str(HERE)]),
            "PYTHONFAULTHANDLER": "1",
        }
        self.env.pop("ROS_HOSTNAME", None)
        self.procs: list[subprocess.Popen] = []
        self.core: subprocess.Popen | None = None

    def start_core(self) -> None:
        self.core = self.spawn([ROSCORE, "-p", str(self.port)], log="roscore")
        master = xmlrpc.client.ServerProxy(self.uri)
        _wait(lambda: master.getPid("/test")[0] == 1, 30, "roscore")

    def stop_core(self) -> None:
        self.stop(self.core, signal.SIGINT)

    def spawn(self, argv: list[str], log: str) -> subprocess.Popen:
        out = open(Path(self.env["ROS_HOME"]) / f"{log}.log", "ab")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen(
            argv, env=self.env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )
        out.close()
        self.procs.append(proc)
        return proc

    def stop(
        self, proc: subprocess.Popen | None, sig: int = signal.SIGKILL, timeout: float = 20
    ) -> int | None:
        if proc is None or proc.poll() is not None:
            return None if proc is None else proc.returncode
        os.killpg(proc.pid, sig)  # the process and its children (rosmaster, rosout; milvus)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:  # its threads' stacks go to its log (PYTHONFAULTHANDLER)
            os.kill(proc.pid, signal.SIGABRT)
            time.sleep(1)
            os.killpg(proc.pid, signal.SIGKILL)
            return proc.wait(5)

    def subscribed(self, topic: str, node: str = "/metamemory") -> bool:
        _, _, (_, subscribers, _) = xmlrpc.client.ServerProxy(self.uri).getSystemState("/test")
        return any(t == topic and node in nodes for t, nodes in subscribers)

    def client(self, *args: str, timeout: float = 60) -> str:
        done = subprocess.run(
            [sys.executable, str(HERE / "ros_client.py"), *args],
            env=self.env, capture_output=True, text=True, timeout=timeout,
        )  # fmt: skip
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout

    def close(self) -> None:
        for proc in reversed(self.procs):  # roscore stops its rosmaster and rosout on SIGINT only
            self.stop(proc, signal.SIGINT if proc.args[0] == ROSCORE else signal.SIGKILL)


@pytest.fixture
def ros(tmp_path):
    r = Ros(tmp_path / "ros")
    (tmp_path / "ros").mkdir()
    r.start_core()
    yield r
    r.close()


def _progress(memory: Path) -> int:
    entry = json.loads((memory / "memory.json").read_text())["recordings"]["corridor"]
    return int(entry.get("segments_progress", entry.get("segments_stored", 0)))


def test_the_node_remembers_a_drive_survives_kills_and_restarts_and_answers_with_a_goal(ros, tmp_path):
    memory = tmp_path / "mem"
    node_argv = [
        sys.executable, str(HERE / "ros_node.py"), "ros1", "--memory", str(memory), "--vlm", "colour",
        "--embedder", "fake:hash-64", "--quiet", "4",
    ]  # fmt: skip
    # a private parameter of the node, as `rosparam load ros1_params.yaml /metamemory` sets it
    xmlrpc.client.ServerProxy(ros.uri).setParam("/test", "/metamemory/recording", "corridor")

    def start_node() -> subprocess.Popen:
        node = ros.spawn(node_argv, log="node")
        _wait(
            lambda: ros.subscribed("/camera/image_raw") and ros.subscribed("/metamemory/question"), 60, "node"
        )
        return node

    node = start_node()
    ros.client("drive", "0", "130", "200")  # 13 s of the drive: four bins complete, the fifth begun
    _wait(lambda: _progress(memory) >= 4, 30, "four segments stored")
    ros.stop(node)  # SIGKILL mid-drive (before --quiet completes the fifth bin): it is lost with the process
    assert _progress(memory) == 4

    node = start_node()  # resumes the recording: the drive sent again from the start stores nothing twice
    ros.client("drive", "0", "240", "200")
    _wait(lambda: _progress(memory) >= 8, 30, "eight segments stored")

    ros.stop_core()  # the master restarts: the node registers its topics with the new one
    ros.start_core()
    _wait(lambda: ros.subscribed("/metamemory/question"), 30, "the node on the new master")

    got = json.loads(ros.client("ask", "Where is the red fire extinguisher?", "20"))
    frame, x, y, seconds = got["goal"]
    assert frame == "map" and RED_SPAN[0] - 2 <= x <= RED_SPAN[1] + 2 and abs(y) < 1, got
    assert seconds < 5 and got["answer"]["kind"] == "position"
    assert got["path"][-1] == [x, y]  # the route ends at the goal
    kinds = {(ns, kind) for ns, kind, _, _ in got["markers"]}
    assert {("metamemory/answer", 2), ("metamemory/evidence", 9)} <= kinds  # a sphere, a caption
    assert got["markers"][0][2] == 3 and any("fire extinguisher" in m[3] for m in got["markers"])
    unseen = json.loads(ros.client("ask", "Where is the grand piano?", "20"))
    assert unseen["goal"] is None and unseen["answer"]["not_seen"] is True

    assert ros.stop(node, signal.SIGINT, timeout=30) == 0  # a clean stop finishes the recording
    sys.path.insert(0, str(SRC))
    from metamemory.memory import Memory

    with Memory.open(memory) as mem:
        ids = [f"corridor-{i:06d}" for i in range(8)]
        assert mem.store.count() == 8 and mem.store.has(ids) == set(ids)
        assert mem.recordings()["corridor"]["segments_stored"] == 8
        records = sorted(mem.store.get(ids), key=lambda r: r.segment_index)
        assert [round(r.x) for r in records] == [1, 4, 7, 10, 13, 16, 19, 22]  # 1 m/s, 3 s bins
        red = [r.id for r in records if r.caption.startswith("a red fire extinguisher")]
        assert red == ["corridor-000003", "corridor-000004"] and all(
            (memory / r.image_path).is_file() for r in records
        )
