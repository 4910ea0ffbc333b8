"""One bad number never bricks a memory: every entrance checks values with
:mod:`metamemory.validate` (finite coordinates within the world bound, times 1970..2200, bounded
captions), a rejected segment is counted and reported, and what reaches the store cannot break a
later ``ask``, ``route`` or ``inspect``. Driven through the CLI and the HTTP app (fake models)."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import pytest

from metamemory.cli import main

FAKE = ["--embedder", "fake:hash-8", "--no-progress"]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["-q", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def corridor(n: int = 10) -> list[dict]:
    return [
        {"caption": f"a red door number {i}", "time": 1_700_000_000.0 + 3 * i, "position": [2.0 * i, 0.0]}
        for i in range(n)
    ]


def write(tmp_path: Path, entries: list, name: str = "captions.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(entries))
    return path


def stored(mem: Path) -> list:
    from metamemory.memory import Memory

    with Memory.open(mem) as memory:
        ids, _, _ = memory.store.positions()
        return memory.store.get(ids)


POISONS = [
    ({"position": [1e308, 0.0]}, "not a coordinate"),
    ({"position": [0.0, -2e6]}, "not a coordinate"),
    ({"time": 1e15}, "not a time"),
    ({"time": 1e308}, "not a time"),
    ({"time": -5.0}, "not a time"),
]


def _poisoned(tmp_path: Path) -> Path:
    """Ten sound entries and, after them, one entry per kind of value no memory can hold."""
    bad = [
        {"caption": f"a poisoned entry {k}", "time": 1_700_000_100.0 + k, "position": [1.0, 1.0], **b}
        for k, (b, _) in enumerate(POISONS)
    ]
    return write(tmp_path, [*corridor(), *bad])


def test_the_reader_names_each_value_no_memory_can_hold(tmp_path) -> None:
    from metamemory.recordings.captions import CaptionsRecording

    rec = CaptionsRecording(_poisoned(tmp_path))
    assert len(rec) == 10 and len(rec.rejected) == len(POISONS)
    for k, (reason, (_, words)) in enumerate(zip(rec.rejected, POISONS, strict=True)):
        assert f"(entry {10 + k})" in reason and words in reason


def test_build_leaves_out_and_reports_segments_no_memory_can_hold(tmp_path, capsys) -> None:
    mem = tmp_path / "m"
    code, out, err = run(capsys, "build", str(_poisoned(tmp_path)), "--memory", str(mem), *FAKE)
    assert code == 0, err
    assert f"rejected: {len(POISONS)} segments left out" in out and "(entry 10)" in out
    records = stored(mem)
    assert len(records) == 10 and not any(r.caption.startswith("a poisoned") for r in records)
    # and every later read works
    code, out, err = run(capsys, "inspect", "--memory", str(mem))
    assert code == 0 and "Traceback" not in err
    code, out, err = run(capsys, "route", "--memory", str(mem), "--from", "0,0", "--to", "18,0", "--json")
    assert code == 0, err
    assert json.loads(out)["waypoints"]


def test_a_time_of_five_thousand_digits_is_one_line_not_a_traceback(tmp_path, capsys) -> None:
    path = tmp_path / "c.json"
    path.write_text('[{"caption": "x", "time": ' + "9" * 5000 + ', "position": [1, 0]}]')
    code, _, err = run(capsys, "build", str(path), "--memory", str(tmp_path / "m"), *FAKE)
    assert code == 2
    assert err.startswith("error:") and "not a time" in err and "Traceback" not in err


def test_a_file_of_only_bad_values_is_refused_and_nothing_is_built(tmp_path, capsys) -> None:
    path = write(tmp_path, [{"caption": "x", "time": 1e15, "position": [1, 0]}])
    code, _, err = run(capsys, "build", str(path), "--memory", str(tmp_path / "m"), *FAKE)
    assert code == 2 and "not a time" in err and "no entry of the captions file can be stored" in err


def test_a_huge_caption_is_cut_and_counted_without_a_python_warning(tmp_path, capsys) -> None:
    entries = corridor(3)
    entries[1]["caption"] = "a very long caption " * 500_000  # 10 MB
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, out, err = run(capsys, "build", str(write(tmp_path, entries)), "--memory", str(tmp_path / "m"), *FAKE)
    assert code == 0, err
    assert "cut: 1 captions" in out
    assert not [w for w in caught if issubclass(w.category, UserWarning)], [str(w.message) for w in caught]
    assert "UserWarning" not in err and ".py:" not in err
    from metamemory.validate import MAX_CAPTION_CHARS

    longest = max(len(r.caption) for r in stored(tmp_path / "m"))
    assert 0 < longest <= MAX_CAPTION_CHARS


@pytest.mark.parametrize("flag", ["--from", "--to"])
@pytest.mark.parametrize("value", ["1e300,1e300", "nan,0", "0,inf", "2e6,0"])
def test_route_refuses_a_position_outside_the_world_as_a_usage_error(tmp_path, capsys, flag, value) -> None:
    other = "--to" if flag == "--from" else "--from"
    with pytest.raises(SystemExit) as info:
        main(["-q", "route", "--memory", str(tmp_path / "m"), flag, value, other, "0,0"])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert "not a coordinate" in err and "RuntimeWarning" not in err and "never joined" not in err


def test_ask_at_refuses_a_position_outside_the_world(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["-q", "ask", "where is the door", "--memory", str(tmp_path / "m"), "--at", "1e400,nan"])
    assert info.value.code == 2 and "not a coordinate" in capsys.readouterr().err


def test_the_world_bound_is_configurable(tmp_path, capsys, monkeypatch) -> None:
    far = [{"caption": "a far away red door", "time": 1_700_000_000.0, "position": [5e6, 0.0]}]
    path = write(tmp_path, far)
    code, _, err = run(capsys, "build", str(path), "--memory", str(tmp_path / "a"), *FAKE)
    assert code == 2 and "METAMEMORY_WORLD_BOUND" in err
    monkeypatch.setenv("METAMEMORY_WORLD_BOUND", "1e7")
    code, out, err = run(capsys, "build", str(path), "--memory", str(tmp_path / "b"), *FAKE)
    assert code == 0 and "1 segments added" in out, err


# ---- the served memory ------------------------------------------------------------------------


@pytest.fixture
def client(hand_memory):
    from fastapi.testclient import TestClient

    from metamemory.serve.app import create_app
    from metamemory.serve.service import MemoryService

    service = MemoryService(hand_memory, workers=2)
    with TestClient(create_app(service), raise_server_exceptions=False) as c:
        yield c
    service.close()


@pytest.mark.parametrize(
    "bad",
    [
        {"position": [1e308, 0.0]},
        {"position": [0.0, 1e7]},
        {"time": 1e15},
        {"time": 1e308, "start_time": 1e308, "end_time": 1e308},
    ],
)
def test_post_segments_refuses_values_no_memory_can_hold(client, bad) -> None:
    before = client.get("/v1/health").json()
    entry = {"caption": "a planted red door", "time": 5000.0, "position": [1.0, 2.0], **bad}
    reply = client.post("/v1/segments", json=[entry])
    assert reply.status_code == 422, reply.text
    assert "segments[0]" in reply.json()["detail"]
    assert client.get("/v1/health").json() == before
    ask = client.post("/v1/ask", json={"question": "where is the planted red door?"})
    assert ask.status_code == 200, ask.text
    assert client.get("/v1/route", params={"from": "0,0", "to": "1,1"}).status_code < 500


@pytest.mark.parametrize("point", ["1e300,1e300", "2e6,0", "0,-2e6"])
def test_get_route_refuses_a_point_outside_the_world(client, point) -> None:
    reply = client.get("/v1/route", params={"from": point, "to": "0,0"})
    assert reply.status_code == 422, reply.text
    assert "not a coordinate" in reply.json()["detail"]


@pytest.mark.parametrize(
    "pose", [{"time": 1e15, "position": [0, 0]}, {"time": 5000.0, "position": [1e308, 0]}]
)
def test_the_frame_spool_refuses_a_pose_outside_the_world(pose) -> None:
    from metamemory.serve.errors import InvalidRequestError
    from metamemory.serve.frames import poses_text

    assert poses_text(json.dumps([{"time": 5000.0, "position": [1.0, 2.0]}])).startswith("5000.0 1.0 2.0")
    with pytest.raises(InvalidRequestError, match=r"poses\[0\]"):
        poses_text(json.dumps([pose]))


@pytest.mark.parametrize("at", [(math.inf, 0.0), (math.nan, 1.0), (1e300, 1e300), (2e6, 0.0)])
def test_a_stated_position_no_map_can_hold_is_refused_not_routed_from(hand_memory, at) -> None:
    """The parser drops such positions itself today; the route start checks them again, so a
    parse that ever lets one through is refused by name instead of routed from."""
    import dataclasses

    from metamemory.agent.ask import route_start
    from metamemory.language.parse import parse_question
    from metamemory.tools.context import ToolContext
    from metamemory.validate import InvalidValueError

    parsed = parse_question("I am at [3, 4]. Where is the microwave?")
    assert parsed.at == (3.0, 4.0)
    ctx = ToolContext(hand_memory)
    assert route_start(ctx, parsed, None) is not None
    with pytest.raises(InvalidValueError, match="stated in the question"):
        route_start(ctx, dataclasses.replace(parsed, at=at), None)
