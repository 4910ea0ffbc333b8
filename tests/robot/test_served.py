"""The bridge into a running ``metamemory serve`` (loopback, a real uvicorn process) through the
middleware-neutral bridge API (no ROS): segments cut as a local bridge cuts them, stored there under
the same ids, asked there; the bridge killed with -9 and the server killed with -9 mid-drive, and
nothing is lost or stored twice."""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import time
from contextlib import ExitStack
from pathlib import Path

import pytest
from drive import START, drive
from served_drive import FPS, SECONDS

from metamemory.backends.registry import resolve
from metamemory.errors import MetamemoryError
from metamemory.memory import Memory
from metamemory.recordings.bins import segment_frames
from metamemory.robot import Bridge
from metamemory.serve.client import RemoteMemory
from metamemory.types import Frame, Pose
from served import served

DRIVER = Path(__file__).with_name("served_drive.py")
#: seconds the server may take to caption what it has spooled (fake VLM, busy 2-core machine)
DRAIN_TIMEOUT = 60


@pytest.fixture
def server_memory(tmp_path: Path) -> Path:
    """An empty memory on a Milvus Lite file (what a real `serve` keeps across a restart)."""
    emb = resolve("embedder", "fake:hash-64")
    memory = Memory.create(tmp_path / "mem", emb.name, emb.dimension, embedder=emb)
    memory.store  # noqa: B018 - created now
    memory.close()
    return tmp_path / "mem"


def _expected(seconds: float = SECONDS) -> list:
    ticks = list(drive(seconds=seconds, fps=FPS))
    frames = [Frame(i.stamp, Pose(p.x, p.y), lambda: None) for i, p in ticks]
    return list(segment_frames(frames, "corridor", 3.0))  # what `build` (and a local bridge) cuts


def _drained(remote: RemoteMemory) -> dict:
    deadline = time.monotonic() + DRAIN_TIMEOUT
    while True:
        status = remote.status()
        if not status["frames"]["batches_pending"] and not status["frames"]["processing"]:
            return status
        assert time.monotonic() < deadline, status["frames"]
        time.sleep(0.1)


def _stored(remote: RemoteMemory) -> dict[str, dict]:
    items = remote._request("GET", "/v1/memories?limit=500")["items"]
    ids = [m["id"] for m in items]
    assert len(ids) == len(set(ids))
    return {m["id"]: m for m in items}


def test_the_command_takes_a_memory_or_a_server_and_no_local_models_with_a_server(capsys):
    from metamemory.cli import main

    assert main(["ros1", "--server", "http://127.0.0.1:9", "--vlm", "fake"]) == 2
    assert "--vlm cannot be used with --server" in capsys.readouterr().err
    assert main(["ros1"]) == 2 and "--memory DIR" in capsys.readouterr().err
    assert main(["ros1", "--server", "127.0.0.1:8765"]) == 2 and "http(s) URL" in capsys.readouterr().err
    with pytest.raises(MetamemoryError, match="leave --memory, --vlm and --llm out"):
        Bridge(None, resolve("vlm", "fake"), server=RemoteMemory("http://127.0.0.1:9"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _until_tick(proc: subprocess.Popen, tick: int) -> int:
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("tick ") and int(line.split()[1]) >= tick:
            return int(line.split()[1])
    raise AssertionError(f"the bridge ended before tick {tick}: {proc.wait()}")


def _serve_again(stack: ExitStack, memory: Path, port: int) -> None:
    """A server on the same port once the killed one's Milvus Lite lets go of the file."""
    deadline = time.monotonic() + 30
    while True:
        try:
            stack.enter_context(served(memory, "--vlm", "fake", "--port", str(port)))
            return
        except AssertionError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


def test_kill_9_of_the_bridge_and_of_the_server_mid_drive_lose_and_double_nothing(server_memory):
    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    remote = RemoteMemory(url)
    bridges: list[subprocess.Popen] = []

    def bridge(first_tick: int) -> subprocess.Popen:
        proc = subprocess.Popen(
            [sys.executable, str(DRIVER), url, str(first_tick)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        bridges.append(proc)
        return proc

    try:
        with ExitStack() as first:
            _, server, _ = first.enter_context(served(server_memory, "--vlm", "fake", "--port", str(port)))
            one = bridge(0)
            killed_at = _until_tick(one, 52)  # bin 4 in progress
            deadline = time.monotonic() + 20
            while sum(remote.status()["frames"][k] for k in ("batches_done", "batches_pending")) < 4:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            one.kill()  # -9: the segment in progress and whatever was not acknowledged are gone
            one.wait(timeout=10)
            two = bridge(killed_at - 16)  # the drive again from a little before: bins sent twice
            _until_tick(two, 84)
            server.kill()  # the server -9 mid-drive; the bridge keeps cutting, and retries
            server.wait(timeout=10)
        with ExitStack() as second:
            time.sleep(0.5)  # segments wait in the bridge's outbox meanwhile
            _serve_again(second, server_memory, port)
            out, err = two.communicate(timeout=90)
            assert two.returncode == 0, err[-3000:]
            assert '"outbox": 0' in out and '"segments_dropped": {}' in out, out[-800:]
            assert "reachable again" in err
            expected = _expected()  # what a local bridge (and `build`) cuts of the whole drive
            assert _drained(remote)["count"] == len(expected) == 10
            stored = _stored(remote)
            assert set(stored) == {s.id for s in expected}
            for s in expected:  # every bin whole again: the re-sent drive covered the lost ones
                m = stored[s.id]
                assert math.isclose(m["x"], s.position[0], abs_tol=1e-6) and m["recording_id"] == "corridor"
                assert math.isclose(m["start_time"], s.start_time) and math.isclose(m["end_time"], s.end_time)
            state = remote.recording("corridor")
            assert state["origin"] == START and state["format"] == "live" and state["segments_stored"] == 10
            # a question on the topic is answered by the server, from where the robot is
            published = []
            with Bridge(None, None, server=remote, publish=published.append) as asker:
                asker.on_pose(next(drive(seconds=1.0))[1])
                actions = asker.ask("Where is segment corridor-000003?").result(timeout=60)
            assert actions.goal is not None, actions.no_goal
            assert 9.0 <= actions.goal.x <= 12.0 and published == [actions]
    finally:
        for proc in bridges:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
