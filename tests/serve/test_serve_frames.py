"""Frames + poses posted as multipart to POST /v1/segments: spooled durably in the memory's inbox
before the 202, captioned by the server's VLM in the background, stored exactly once (also after a
restart, and after ``kill -9`` of a real server)."""

from __future__ import annotations

import io
import json
import shutil
import time
from pathlib import Path

import pytest
from serve_helpers import assert_error, make_client

#: seconds a background batch may take on a busy 2-core machine
CAPTION_TIMEOUT = 60


def png(i: int, size: tuple[int, int] = (16, 12)) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    Image.new("RGB", size, ((40 * i) % 256, 120, 60)).save(out, "PNG")
    return out.getvalue()


def upload(n: int = 8, t0: float = 2000.0, x0: float = 10.0) -> tuple[dict, list]:
    """``n`` frames one second apart (three 3-second segments for 8) on the line y = 2."""
    poses = [{"time": t0 + i, "position": [x0 + 0.2 * i, 2.0]} for i in range(n)]
    files = [("frame", (f"{t0 + i}.png", png(i), "image/png")) for i in range(n)]
    return {"poses": json.dumps(poses)}, files


def inbox(root: Path) -> list[str]:
    folder = root / "inbox"
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


def kayak_vlm():
    from metamemory.backends.registry import resolve

    return resolve("vlm", "fake", captions=lambda request: "a bright yellow kayak")


@pytest.fixture
def frame_service(hand_memory):
    from metamemory.serve.service import MemoryService

    svc = MemoryService(hand_memory, vlm=kayak_vlm(), workers=1)
    yield svc
    svc.close()


def test_frames_are_spooled_captioned_in_the_background_and_asked(frame_service, hand_memory):
    before = hand_memory.store.count()
    with make_client(frame_service) as client:
        data, files = upload()
        reply = client.post("/v1/segments", data=data, files=files)
        assert reply.status_code == 202, reply.text
        body = reply.json()
        assert body["frames"] == 8 and body["batch"].startswith("upload-")
        deadline = time.monotonic() + CAPTION_TIMEOUT
        while client.get("/v1/status").json()["count"] < before + 3:
            assert time.monotonic() < deadline, client.get("/v1/status").json()["frames"]
            time.sleep(0.1)
        assert frame_service.wait_for_frames(CAPTION_TIMEOUT)
        status = client.get("/v1/status").json()
        assert status["count"] == before + 3
        frames = status["frames"]
        assert frames["batches_pending"] == 0 and frames["frames_pending"] == 0
        assert frames["segments_added"] == 3 and frames["segments_failed"] == 0
        assert frames["first_error"] is None
        assert inbox(hand_memory.root) == []  # the processed batch left the spool
        answer = client.post("/v1/ask", json={"question": "Where is the yellow kayak?"}).json()
        assert answer["evidence"][0]["caption"] == "a bright yellow kayak"
        assert 10.0 <= answer["answer"]["x"] <= 11.5 and answer["answer"]["y"] == pytest.approx(2.0)
        # each stored segment has its tile
        found = client.get("/v1/memories", params={"q": "yellow kayak"}).json()["items"]
        assert len(found) == 3
        assert client.get(f"/v1/memories/{found[0]['id']}/image").status_code == 200
        # the same upload again: the same batch and segment ids, nothing stored twice
        assert client.post("/v1/segments", data=data, files=files).status_code == 202
        assert frame_service.wait_for_frames(CAPTION_TIMEOUT)
        status = client.get("/v1/status").json()
        assert status["count"] == before + 3
        assert status["frames"]["segments_already_stored"] == 3


def test_odometry_text_poses_are_accepted(frame_service, hand_memory):
    before = hand_memory.store.count()
    text = "".join(f"{3000.0 + i} {20.0 + i} 2.0 0.0\n" for i in range(4))
    files = [("frame", (f"{3000.0 + i}.jpg", png(i), "image/png")) for i in range(4)]
    with make_client(frame_service) as client:
        reply = client.post("/v1/segments", files=[("poses", ("odometry.txt", text.encode(), "text/plain")), *files])
        assert reply.status_code == 202, reply.text
        assert frame_service.wait_for_frames(CAPTION_TIMEOUT)
    assert hand_memory.store.count() == before + 2  # 3000..3003: bins [0, 3) and [3, 6)


def _bad(kind: str) -> tuple[dict, list, str]:
    data, files = upload(4)
    poses = json.loads(data["poses"])
    if kind == "no_poses":
        return {}, files, "poses"
    if kind == "poses_not_json":
        return {"poses": "[{oops"}, files, "poses"
    if kind == "pose_not_finite":
        poses[1]["position"] = [float("inf"), 0.0]  # json.dumps writes Infinity
        return {"poses": json.dumps(poses)}, files, "poses[1].position[0]"
    if kind == "pose_unknown_field":
        poses[0]["speed"] = 1
        return {"poses": json.dumps(poses)}, files, "poses[0].speed"
    if kind == "poses_out_of_order":
        poses[1]["time"], poses[2]["time"] = poses[2]["time"], poses[1]["time"]
        return {"poses": json.dumps(poses)}, files, "poses"
    if kind == "frame_outside_poses":
        return {"poses": json.dumps(poses[:2])}, files, "poses"
    if kind == "frame_not_a_timestamp":
        files[2] = ("frame", ("inf.png", png(2), "image/png"))
        return data, files, "frame[2]"
    if kind == "frame_not_an_image":
        files[1] = ("frame", ("2001.0.png", b"not a png at all", "image/png"))
        return data, files, "frame[1]"
    if kind == "frame_truncated":
        files[3] = ("frame", ("2003.0.png", png(3)[:40], "image/png"))
        return data, files, "frame[3]"
    if kind == "no_frames":
        return {}, [("poses", ("p.json", data["poses"].encode(), "application/json"))], "frames"
    if kind == "unknown_text_part":
        return {**data, "colour": "red"}, files, "colour"
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind",
    [
        "no_poses",
        "poses_not_json",
        "pose_not_finite",
        "pose_unknown_field",
        "poses_out_of_order",
        "frame_outside_poses",
        "frame_not_a_timestamp",
        "frame_not_an_image",
        "frame_truncated",
        "no_frames",
        "unknown_text_part",
    ],
)
def test_bad_uploads_are_4xx_naming_the_field_and_spool_nothing(frame_service, hand_memory, kind):
    data, files, field = _bad(kind)
    with make_client(frame_service) as client:
        reply = client.post("/v1/segments", data=data, files=files)
        body = assert_error(reply, 422, "invalid_request")
        assert body["field"] == field, body
        assert str(hand_memory.root) not in body["detail"]  # no server paths in the reply
    assert [name for name in inbox(hand_memory.root) if not name.startswith(".tmp-done")] == []


def test_an_upload_over_the_body_limit_is_413(frame_service):
    data, files = upload(4)
    with make_client(frame_service, max_body_bytes=2000) as client:
        files = [("frame", ("2000.0.png", png(0, (200, 200)) + b"\0" * 4000, "image/png"))]
        assert_error(client.post("/v1/segments", data=data, files=files), 413, "body_too_large")


def test_frames_without_a_vlm_are_refused(client, service):
    data, files = upload(4)
    body = assert_error(client.post("/v1/segments", data=data, files=files), 409, "no_vlm")
    assert "--vlm" in body["detail"]
    assert inbox(service.opened.root) == []
    assert service.status()["frames"]["captioning"] is False


def test_a_spooled_batch_is_resumed_on_start_and_stored_once(hand_memory):
    from metamemory.serve.service import MemoryService

    before = hand_memory.store.count()
    spooled = MemoryService(hand_memory, vlm=kayak_vlm(), workers=1, caption_worker=False)
    try:
        with make_client(spooled) as client:
            data, files = upload()
            assert client.post("/v1/segments", data=data, files=files).status_code == 202
            frames = client.get("/v1/status").json()["frames"]
            assert frames["batches_pending"] == 1 and frames["frames_pending"] == 8
    finally:
        spooled.close()
    [batch] = inbox(hand_memory.root)
    assert hand_memory.store.count() == before  # acknowledged, not yet captioned
    keep = hand_memory.root.parent / "kept-batch"
    shutil.copytree(hand_memory.root / "inbox" / batch, keep)
    (hand_memory.root / "inbox" / ".tmp-killed-upload").mkdir()  # an unacknowledged upload

    resumed = MemoryService(hand_memory, vlm=kayak_vlm(), workers=1)
    try:
        assert resumed.wait_for_frames(CAPTION_TIMEOUT)
        assert hand_memory.store.count() == before + 3
        assert inbox(hand_memory.root) == []
    finally:
        resumed.close()

    # a crash after the store but before the delete: the batch is processed again, stores nothing
    shutil.copytree(keep, hand_memory.root / "inbox" / batch)
    again = MemoryService(hand_memory, vlm=kayak_vlm(), workers=1)
    try:
        assert again.wait_for_frames(CAPTION_TIMEOUT)
        frames = again.status()["frames"]
        assert frames["segments_added"] == 0 and frames["segments_already_stored"] == 3
        assert hand_memory.store.count() == before + 3
        assert inbox(hand_memory.root) == []
    finally:
        again.close()


def test_a_failed_caption_keeps_the_batch_and_reports_the_first_error(hand_memory):
    from metamemory.backends.registry import resolve
    from metamemory.serve.service import MemoryService

    before = hand_memory.store.count()
    svc = MemoryService(hand_memory, vlm=resolve("vlm", "fake", fail_times=100), workers=1)
    try:
        with make_client(svc) as client:
            data, files = upload()
            assert client.post("/v1/segments", data=data, files=files).status_code == 202
            deadline = time.monotonic() + CAPTION_TIMEOUT
            while not (frames := client.get("/v1/status").json()["frames"])["first_error"]:
                assert time.monotonic() < deadline
                time.sleep(0.1)
            assert "scripted failure" in frames["first_error"]
            assert frames["segments_failed"] == 3
            # asks are served meanwhile (this VLM fails their image checks too: an answered 502, not a wait)
            ask = client.post("/v1/ask", json={"question": "Where is the red vending machine?"})
            assert ask.status_code in (200, 502) and "result" in ask.json() or ask.status_code == 200
    finally:
        svc.close()
    assert hand_memory.store.count() == before
    assert len(inbox(hand_memory.root)) == 1  # kept for a retry


def test_spooled_frames_survive_kill_9_of_a_real_server(tmp_path):
    import httpx
    from test_serve_uvicorn import served

    from metamemory.cli import main

    entries = [
        {"caption": "a corridor with grey walls", "time": 100.0 + 3 * i, "position": [2.0 * i, 0.0]}
        for i in range(10)
    ]
    captions = tmp_path / "captions.json"
    captions.write_text(json.dumps(entries))
    mem = tmp_path / "mem"
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0

    data, files = upload(t0=5000.0)
    with served(mem, "--vlm", "fake") as (url, proc, _):
        reply = httpx.post(f"{url}/v1/segments", data=data, files=files, timeout=30)
        assert reply.status_code == 202, reply.text
        proc.kill()  # SIGKILL right after the acknowledgement: no flush, no close
        proc.wait(timeout=10)
    # acknowledged: in the spool, or (if the worker was quick) already stored
    deadline = time.monotonic() + 90
    while True:  # Milvus Lite's own server process lets go of the file lock shortly after
        try:
            with served(mem, "--vlm", "fake") as (url, _, log):
                while True:
                    status = httpx.get(f"{url}/v1/status", timeout=30).json()
                    frames = status["frames"]
                    if not frames["batches_pending"] and not frames["processing"] and status["count"] >= 13:
                        break
                    assert time.monotonic() < deadline, (status, "".join(log)[-2000:])
                    time.sleep(0.2)
                found = httpx.get(f"{url}/v1/memories", params={"q": "segment", "limit": 50}, timeout=30)
                ids = [m["id"] for m in found.json()["items"] if m["id"].startswith("upload-")]
                assert status["count"] == 13, status  # 10 + 3 segments: none twice
                assert len(ids) == len(set(ids)) == 3
            break
        except AssertionError as exc:
            if "did not start" not in str(exc) or time.monotonic() > deadline:
                raise
            time.sleep(0.5)
    assert inbox(mem) == []


def test_a_segment_part_stores_the_upload_as_that_segment_once_and_refuses_other_bins(
    frame_service, hand_memory
):
    """A robot bridge's upload: stored as <recording>-<index> whatever frames it holds, so the same
    bin sent again from other frames (a restarted bridge) is not stored twice."""
    before = hand_memory.store.count()
    data, files = upload(n=3, t0=5006.0)  # three frames of bin 2 of a recording starting at t=5000
    segment = {"recording": "Rover 1", "index": 2, "origin": 5000.0, "start_time": 5004.5}
    with make_client(frame_service) as client:
        reply = client.post("/v1/segments", data={**data, "segment": json.dumps(segment)}, files=files)
        assert reply.status_code == 202, reply.text
        assert frame_service.wait_for_frames(CAPTION_TIMEOUT)
        stored = client.get("/v1/memories/rover-1-000002").json()
        assert stored["recording_id"] == "rover-1" and stored["start_time"] == 5004.5
        assert hand_memory.store.count() == before + 1
        state = client.get("/v1/recordings/rover-1").json()
        assert state["origin"] == 5000.0 and state["format"] == "live" and state["segments_stored"] == 1
        again_data, again_files = upload(n=2, t0=5007.0)  # the same bin, other frames
        again = {**again_data, "segment": json.dumps({**segment, "start_time": 5007.0})}
        assert client.post("/v1/segments", data=again, files=again_files).status_code == 202
        assert frame_service.wait_for_frames(CAPTION_TIMEOUT)
        assert hand_memory.store.count() == before + 1
        assert client.get("/v1/memories/rover-1-000002").json()["start_time"] == 5004.5
        moved = {**data, "segment": json.dumps({**segment, "origin": 5001.0})}
        assert_error(client.post("/v1/segments", data=moved, files=files), 409, "origin_mismatch")
        late = {**data, "segment": json.dumps({**segment, "start_time": 5006.5})}
        assert_error(client.post("/v1/segments", data=late, files=files), 422, "invalid_request")
        assert client.get("/v1/recordings/nobody").json()["origin"] is None
