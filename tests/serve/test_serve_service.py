"""MemoryService: the JSON it gives, ingestion (durable, idempotent, all or nothing), concurrency."""

from __future__ import annotations

import json
import threading

import pytest
from serve_helpers import SECRET, entry

from metamemory.serve.errors import (
    AskFailedError,
    BusyError,
    InvalidRequestError,
    NoImageError,
    NoRouteError,
    UnknownMemoryError,
)
from metamemory.serve.service import MAX_QUESTION_CHARS, MemoryService

HAND_COUNT = 96  # points of tests/conftest.py's hand_layout


def _without_timings(answer: dict) -> dict:
    """An answer's JSON minus what differs from run to run (clock readings)."""
    answer = json.loads(json.dumps(answer))
    trace = answer["trace"]
    trace["started"] = trace["seconds"] = 0
    trace["totals"]["seconds"] = trace["totals"]["tool_seconds"] = trace["totals"]["model_seconds"] = 0
    for step in trace["steps"]:
        for call in step["tool_calls"]:
            call["seconds"] = 0
    return answer


def test_ask_gives_the_json_of_ask_json(service, hand_memory):
    got = service.ask("Where is the red vending machine?", at=(0.0, 0.0))
    local = json.loads(
        json.dumps(
            hand_memory.ask("Where is the red vending machine?", at=(0.0, 0.0)).to_json(), default=float
        )
    )
    assert _without_timings(got) == _without_timings(local)
    assert got["answer"] == {"x": 10.0, "y": 0.0}
    assert got["route"]["start"]["source"] == "at"


def test_ask_refuses_bad_questions_and_points(service):
    for bad in ("", "   ", None, "x" * (MAX_QUESTION_CHARS + 1)):
        with pytest.raises(InvalidRequestError, match="question"):
            service.ask(bad)  # type: ignore[arg-type]
    for at in ([1.0], [float("nan"), 0.0], "0,0", [True, 1.0]):
        with pytest.raises(InvalidRequestError, match="'at'"):
            service.ask("Where is the gym?", at=at)  # type: ignore[arg-type]


def test_route_gives_the_json_of_route_json(service, hand_memory):
    from metamemory.replies import route_json

    got = service.route((0.0, 0.0), (100.0, 50.0))
    assert got == route_json(hand_memory.topomap().shortest_path((0.0, 0.0), (100.0, 50.0)))
    assert got["waypoints"][0] == [0.0, 0.0] and got["waypoints"][-1] == [100.0, 50.0]
    assert got["length"] == pytest.approx(150.0, abs=2.0)


def test_route_between_parts_never_joined_is_no_route(service):
    far = [entry(i, "an island hut", position=[1000.0 + i, 1000.0], recording="island") for i in range(3)]
    service.add_segments(far)
    with pytest.raises(NoRouteError, match="never joined"):
        service.route((0.0, 0.0), (1001.0, 1000.0))


def test_route_over_an_empty_memory_is_no_route(tmp_path):
    from metamemory.backends.registry import resolve
    from metamemory.memory import Memory

    emb = resolve("embedder", "fake:hash-64")
    with (
        Memory.create(
            tmp_path / "empty", emb.name, emb.dimension, store_uri="memory://", embedder=emb
        ) as memory,
        MemoryService(memory) as svc,
    ):
        with pytest.raises(NoRouteError, match="empty"):
            svc.route((0.0, 0.0), (1.0, 1.0))
        assert svc.status()["count"] == 0 and svc.status()["extent"] is None


def test_search_by_box_time_and_text_with_pagination(service):
    page = service.search(box=(0.0, -1.0, 20.0, 1.0), limit=4)
    assert page["total"] == 11  # x = 0, 2, ..., 20 on the corridor
    assert [m["x"] for m in page["items"]] == [0.0, 2.0, 4.0, 6.0]
    rest = service.search(box=(0.0, -1.0, 20.0, 1.0), limit=4, offset=8)
    assert [m["x"] for m in rest["items"]] == [16.0, 18.0, 20.0]
    timed = service.search(time_min=1000.0, time_max=1006.0)
    assert [m["id"] for m in timed["items"]] == ["main-000000", "main-000001", "main-000002"]
    vending = service.search(text="vending machine")
    assert vending["total"] >= 4
    assert all("vending" in m["caption"] for m in vending["items"][:4])
    item = vending["items"][0]
    assert set(item) >= {"id", "x", "y", "time", "caption", "image", "score"} and "embedding" not in item


def test_search_refuses_bad_windows(service):
    for kwargs, field in (
        ({"limit": 0}, "limit"),
        ({"limit": 100_000}, "limit"),
        ({"offset": -1}, "offset"),
        ({"box": (10.0, 0.0, 0.0, 1.0)}, "box"),
        ({"time_min": 5.0, "time_max": 1.0}, "time_min"),
        ({"text": "x" * 10_000}, "q"),
    ):
        with pytest.raises(InvalidRequestError) as err:
            service.search(**kwargs)
        assert err.value.field == field


def test_memory_and_its_errors(service):
    got = service.memory("main-000005")
    assert got["caption"] == "a red vending machine next to a wooden door" and (got["x"], got["y"]) == (
        10.0,
        0.0,
    )
    with pytest.raises(UnknownMemoryError, match="no memory has id 'main-999999'") as err:
        service.memory("main-999999")
    assert isinstance(err.value, KeyError)
    for bad in ("../../etc/passwd", "/etc/passwd", "..", ".hidden", "a\\b", "a'b", "", "x" * 300):
        with pytest.raises(InvalidRequestError, match="not a memory id"):
            service.memory(bad)


def _with_image(service, memory_id: str, image_path: str) -> None:
    from dataclasses import replace

    store = service.opened.store
    store.add([replace(store.get(["main-000005"])[0], id=memory_id, image_path=image_path)])


def test_image_path_stays_inside_the_memory_directory(service, tmp_path):
    root = service.opened.root
    (root / "images").mkdir(exist_ok=True)
    (root / "images" / "tile-a.jpg").write_bytes(b"\xff\xd8\xff fake jpeg")
    _with_image(service, "tile-a", "images/tile-a.jpg")
    assert service.image_path("tile-a") == (root / "images" / "tile-a.jpg").resolve()

    outside = tmp_path / "outside.jpg"
    outside.write_bytes(b"secret")
    (root / "images" / "link.jpg").symlink_to(outside)
    for mid, stored in (
        ("evil-1", "../outside.jpg"),
        ("evil-2", str(outside)),
        ("evil-3", "images/link.jpg"),
    ):
        _with_image(service, mid, stored)
        with pytest.raises(NoImageError, match="inside the memory directory"):
            service.image_path(mid)
    _with_image(service, "gone-1", "images/gone.jpg")
    with pytest.raises(NoImageError, match="missing"):
        service.image_path("gone-1")
    with pytest.raises(NoImageError, match="no image"):
        service.image_path("main-000005")  # caption-only


def test_add_segments_stores_once_and_records_them(service):
    first = service.add_segments([entry(i) for i in range(5)])
    assert len(first["added"]) == 5 and first["already_stored"] == [] and first["count"] == HAND_COUNT + 5
    again = service.add_segments([entry(i) for i in range(7)])  # 5 old, 2 new
    assert sorted(again["already_stored"]) == sorted(first["added"])
    assert len(again["added"]) == 2 and again["count"] == HAND_COUNT + 7
    assert all(i.startswith("api-") for i in first["added"] + again["added"])
    assert service.opened.recordings()["api"]["segments_stored"] == 7
    # a repeat inside one request is one segment
    assert len(service.add_segments([entry(50), entry(50)])["added"]) == 1
    ids, _, _ = service.opened.store.positions()
    assert len(ids) == len(set(ids)) == HAND_COUNT + 8


def test_add_segments_is_all_or_nothing(service):
    batch = [entry(0), {"caption": "no position", "time": 1.0}, entry(2)]
    with pytest.raises(InvalidRequestError, match=r"segments\[1\].*position") as err:
        service.add_segments(batch)
    assert err.value.field == "segments[1]"
    with pytest.raises(InvalidRequestError, match="unknown field"):
        service.add_segments([entry(0, colour="red")])
    with pytest.raises(InvalidRequestError, match="at least one"):
        service.add_segments([])
    assert service.opened.store.count() == HAND_COUNT


def test_posted_segments_are_found_by_ask_route_and_word_statistics(service):
    from metamemory.tools.context import caption_stats

    assert "extinguisher" not in caption_stats(service.opened).vocabulary
    service.ask("Where is the gym?")  # the map and the statistics are built before the write
    service.add_segments([entry(30, "a red fire extinguisher on the wall", position=[30.0, 1.0])])
    assert "extinguisher" in caption_stats(service.opened).vocabulary  # refreshed with the count
    got = service.ask("Where is the fire extinguisher?", at=(0.0, 0.0))
    assert got["answer"] == {"x": 30.0, "y": 1.0}
    assert len(service.opened.topomap()) == HAND_COUNT + 1


def test_concurrent_asks_while_segments_are_posted(hand_memory):
    errors: list[BaseException] = []
    answers: list[dict] = []
    with MemoryService(hand_memory, workers=3) as svc:

        def asker() -> None:
            try:
                for _ in range(4):
                    answers.append(svc.ask("Where is the red vending machine?", at=(0.0, 0.0)))
            except BaseException as exc:
                errors.append(exc)

        def poster(start: int) -> None:
            try:
                for b in range(5):  # overlapping batches: entries start..start+14, each posted up to 3 times
                    svc.add_segments([entry(start + b * 3 + j) for j in range(6)])
            except BaseException as exc:
                errors.append(exc)

        threads = [threading.Thread(target=asker) for _ in range(3)]
        threads += [threading.Thread(target=poster, args=(s,)) for s in (0, 10)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=120)
        assert not any(t.is_alive() for t in threads)
        assert not errors, errors
        assert len(answers) == 12 and all(a["answer"] == {"x": 10.0, "y": 0.0} for a in answers)
        unique_entries = {json.dumps(entry(i)) for i in range(28)}  # 0..17 and 10..27
        ids, _, _ = svc.opened.store.positions()
        assert len(ids) == len(set(ids)) == HAND_COUNT + len(unique_entries)
        status = svc.status()
        assert status["count"] == HAND_COUNT + 28
        assert status["ingestion"]["segments_added"] == 28 and status["ingestion"]["requests"] == 10
        assert hand_memory.recordings()["api"]["segments_stored"] == 28
        assert len(svc.opened.topomap()) == HAND_COUNT + 28


def test_asks_beyond_the_queue_are_refused_as_busy(hand_memory, monkeypatch):
    release = threading.Event()
    with MemoryService(hand_memory, workers=1) as svc:
        monkeypatch.setattr(svc, "_answer", lambda q, at: release.wait(30) and {"question": q})
        futures = [svc.submit_ask("Where is the gym?") for _ in range(svc.workers * 9)]
        with pytest.raises(BusyError, match="busy"):
            svc.submit_ask("Where is the gym?")
        release.set()
        assert all(f.result(timeout=30) == {"question": "Where is the gym?"} for f in futures)
        assert svc.ask("Where is the gym?") == {"question": "Where is the gym?"}  # slots were given back


def test_a_failed_ask_is_answer_shaped_and_scrubbed(service, monkeypatch):
    import metamemory.agent.ask
    from metamemory.errors import EndpointUnreachableError
    from metamemory.redact import forget_secrets, register_secret

    register_secret(SECRET)

    def fails(*args, **kwargs):
        raise EndpointUnreachableError(f"http://llm/v1 said: bad key {SECRET}")

    monkeypatch.setattr(metamemory.agent.ask, "answer_question", fails)
    try:
        with pytest.raises(AskFailedError) as err:
            service.ask("Where is the gym?")
        assert SECRET not in str(err.value) and "***" in str(err.value)
        result = err.value.result  # type: ignore[attr-defined]
        assert result["answer"] is None and result["question"] == "Where is the gym?"
        assert SECRET not in json.dumps(result)
    finally:
        forget_secrets()


def test_open_loads_a_lite_memory_once_and_close_releases_it(tmp_path):
    from metamemory.cli import main
    from metamemory.config import Settings
    from metamemory.memory import Memory

    captions = tmp_path / "captions.json"
    captions.write_text(json.dumps([entry(i) for i in range(10)]))
    assert (
        main(["-q", "build", str(captions), "--memory", str(tmp_path / "mem"), "--embedder", "fake:hash-64"])
        == 0
    )
    svc = MemoryService.open(tmp_path / "mem", Settings(), workers=2)
    try:
        assert svc.status()["count"] == 10 and svc.status()["embedder"]["name"] == "fake:hash-64"
        assert svc.add_segments([entry(100)])["count"] == 11
    finally:
        svc.close()
    with Memory.open(tmp_path / "mem") as memory:  # the Lite file was released, the write kept
        assert memory.store.count() == 11 and memory.stored_count() == 11
