"""A memory knows what a build got done even when the build was killed, and a build that is
refused writes nothing: a store lost after a killed build is named as lost (not answered from an
empty memory), settings that cannot apply to a captions file are refused, and a build refused
because another process owns the store leaves memory.json as it was."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from metamemory.cli import main
from metamemory.memory_dir import META_FILE
from recording_fixtures import write_corridor_captions

FAKE = ["--embedder", "fake:hash-8", "--no-progress"]

#: a build killed (os._exit, as kill -9: no finally runs) while embedding its second batch (or the
#: batch DIE_AT says)
KILLED_BUILD = r"""
import os, sys
from metamemory.backends import fake
embed = fake.FakeEmbedder._embed
calls = []
def dying(self, texts):
    calls.append(len(texts))
    if len(calls) == int(os.environ.get("DIE_AT", "2")):
        os._exit(9)
    return embed(self, texts)
fake.FakeEmbedder._embed = dying
from metamemory.cli import main
sys.exit(main(sys.argv[1:]))
"""


def killed_build(tmp_path, captions, mem, die_at: int) -> None:
    killed = subprocess.run(
        [sys.executable, "-c", KILLED_BUILD, "-q", "build", str(captions), "--memory", str(mem), *FAKE],
        capture_output=True, text=True, timeout=120, env={**os.environ, "DIE_AT": str(die_at)}, cwd=tmp_path,
    )  # fmt: skip
    assert killed.returncode == 9, killed.stderr


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["-q", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.slow
def test_a_store_lost_after_a_killed_build_is_named_not_answered_from_empty(tmp_path, capsys) -> None:
    captions = write_corridor_captions(tmp_path / "c.json", n=80)
    mem = tmp_path / "mem"
    killed_build(tmp_path, captions, mem, die_at=2)
    entry = next(iter(json.loads((mem / META_FILE).read_text())["recordings"].values()))
    assert entry["segments_progress"] == 32 and "segments_stored" not in entry
    # the store is there: answers come, and the command says the build did not finish. The killed
    # build's Milvus Lite server may hold the file a moment longer on a loaded machine (CI failed
    # once with an empty stdout): a store still open elsewhere is waited for, briefly
    deadline = time.monotonic() + 20.0
    while True:
        asked = subprocess.run(
            [sys.executable, "-m", "metamemory", "-q", "ask", "where is the red vending machine?", "--memory",
             str(mem), "--embedder", "fake:hash-8", "--json"],
            capture_output=True, text=True, timeout=120, env=dict(os.environ), cwd=tmp_path,
        )  # fmt: skip
        if "open in another process" not in asked.stderr or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    assert asked.returncode == 0, asked.stderr
    answer = json.loads(asked.stdout)
    assert answer["answer"] == {"x": 10.0, "y": 0.0} and "stopped after storing 32" in answer["incomplete"]
    assert "stopped after storing 32 segments" in asked.stderr and "re-run `metamemory build" in asked.stderr
    (mem / "milvus.db").unlink()
    for argv in (["ask", "where is the red vending machine?", "--memory", str(mem)], ["inspect", "--memory", str(mem)]):
        code, out, err = run(capsys, *argv, "--embedder", "fake:hash-8") if argv[0] == "ask" else run(capsys, *argv)
        assert code == 2, (argv, out, err)
        assert "stopped after storing 32 segments" in err and "missing" in err and "--rebuild" in err
    assert not (mem / "milvus.db").exists()  # not silently recreated empty
    # the remedy the message names works
    code, out, err = run(capsys, "build", str(captions), "--memory", str(mem), *FAKE, "--rebuild")
    assert code == 0 and "80 segments added" in out, err
    entry = next(iter(json.loads((mem / META_FILE).read_text())["recordings"].values()))
    assert entry["segments_stored"] == 80 and "segments_progress" not in entry


def test_a_build_killed_before_its_first_batch_is_named_not_answered_as_not_seen(tmp_path, capsys) -> None:
    """The sweep's kill early in a build: the store holds nothing, and ``ask --json`` answered
    "not seen" (reasoning "no memory matches"), exit 0, with the engine's asserts before it."""
    captions = write_corridor_captions(tmp_path / "c.json", n=40)
    mem = tmp_path / "mem"
    killed_build(tmp_path, captions, mem, die_at=1)
    assert next(iter(json.loads((mem / META_FILE).read_text())["recordings"].values()))
    code, out, err = run(capsys, "ask", "where is the red vending machine?", "--memory", str(mem), "--embedder", "fake:hash-8", "--json")
    reply = json.loads(out)  # one JSON document
    assert code == 2 and reply["answer"] is None and "no memory matches" not in out
    assert "holds no segments" in reply["reason"] and "stopped before storing any" in reply["reason"]
    assert f"metamemory build {captions.resolve()} --memory" in reply["reason"]


def test_a_finished_build_leaves_no_progress_record(tmp_path, capsys) -> None:
    captions = write_corridor_captions(tmp_path / "c.json", n=40)
    code, _, err = run(capsys, "build", str(captions), "--memory", str(tmp_path / "m"), *FAKE)
    assert code == 0, err
    entry = next(iter(json.loads((tmp_path / "m" / META_FILE).read_text())["recordings"].values()))
    assert entry["segments_stored"] == 40 and "segments_progress" not in entry


@pytest.mark.parametrize(
    "flags", [["--segment-seconds", "5"], ["--no-consolidate"], ["--consolidate"]]
)
def test_settings_that_cannot_apply_to_a_captions_file_are_refused_and_nothing_written(tmp_path, capsys, flags) -> None:
    captions = write_corridor_captions(tmp_path / "c.json", n=10)
    mem = tmp_path / "m"
    code, _, err = run(capsys, "build", str(captions), "--memory", str(mem), *FAKE, *flags)
    assert code == 2 and "captions file" in err and flags[0] in err and "leave it out" in err
    assert not (mem / META_FILE).exists()
    assert run(capsys, "build", str(captions), "--memory", str(mem), *FAKE)[0] == 0
    before = (mem / META_FILE).read_bytes()
    code, _, err = run(capsys, "build", str(captions), "--memory", str(mem), *FAKE, *flags)
    assert code == 2 and (mem / META_FILE).read_bytes() == before


def test_a_build_refused_because_another_process_owns_the_store_writes_nothing(tmp_path, capsys) -> None:
    captions = write_corridor_captions(tmp_path / "c.json", n=10)
    mem = tmp_path / "m"
    assert run(capsys, "build", str(captions), "--memory", str(mem), *FAKE)[0] == 0
    before = (mem / META_FILE).read_bytes()
    other = tmp_path / "other.json"
    other.write_text(json.dumps([{"caption": "a new red door", "time": 5000.0, "position": [1.0, 1.0]}]))
    lock = mem / ".milvus.db.lock"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import fcntl, sys, time; f = open(sys.argv[1], 'a'); "
         "fcntl.lockf(f, fcntl.LOCK_EX); print('held', flush=True); time.sleep(60)", str(lock)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        code, _, err = run(capsys, "build", str(other), "--memory", str(mem), *FAKE)
    finally:
        holder.kill()
        holder.wait()
    assert code == 2 and err.startswith("error:"), err
    assert (mem / META_FILE).read_bytes() == before
    time.sleep(0.1)
    assert run(capsys, "build", str(other), "--memory", str(mem), *FAKE)[0] == 0
    assert b"new red door" not in before and len(json.loads((mem / META_FILE).read_text())["recordings"]) == 2


def test_entries_repeated_inside_one_captions_file_are_stored_once(tmp_path, capsys) -> None:
    entries = [{"caption": f"a red door {i}", "time": 1_700_000_000.0 + 3 * i, "position": [2.0 * i, 0.0]} for i in range(8)]
    path = tmp_path / "c.json"
    path.write_text(json.dumps(entries * 3))
    code, out, err = run(capsys, "build", str(path), "--memory", str(tmp_path / "m"), *FAKE)
    assert code == 0, err
    assert "8 segments added" in out and "duplicates: 16 entries" in out
    from metamemory.memory import Memory

    with Memory.open(tmp_path / "m") as memory:
        assert memory.store.count() == 8
        ids, _, _ = memory.store.positions()
        assert sorted(r.caption for r in memory.store.get(ids)) == sorted(e["caption"] for e in entries)
    # a near-duplicate (another time) is a distinct entry
    path.write_text(json.dumps([*entries, {**entries[0], "time": entries[0]["time"] + 1}]))
    code, out, err = run(capsys, "build", str(path), "--memory", str(tmp_path / "m2"), *FAKE)
    assert code == 0 and "9 segments added" in out and "duplicates" not in out, err
