"""The store engine never writes into a command's output: what native code prints on file
descriptor 1 (milvus-lite's C++ asserts, protobuf errors, and the server process it starts, which
inherits fd 1) goes to stderr, so ``ask --json`` is one JSON document even on a damaged store.
Run as real processes: only there is stdout a file descriptor.

The real thing, tried by hand on a 40-entry captions memory (86 KB ``milvus.db``, milvus-lite
2.5.1): 512 random bytes at a random offset (seeds 0-15), then ``ask --json``. stdout was one JSON
document in 16 of 16; 6 answered right (the bytes hit no row the question reads), 7 failed naming
the damage as SQLite saw it, and 3 (seeds 0, 10, 11) failed in milvus-lite's segment core with
``Assert "suc" => failed to parse insert data ... segcore error`` (printed on stderr), which the
reason called a failed "Milvus query", not damage: now it says ``the Milvus Lite file ... is
damaged``, in one line. kill -9 of a 3,000-entry build after 1.0, 1.5, 2.0, 2.5, 3.5 and 5 s: one
JSON document every time; killed before its first batch (memory.json recording nothing), ``ask``
answered "not seen" with exit 0 and the engine's ``Invalid sparse row`` asserts on stderr (a text
search of an empty collection): now a refusal naming the empty memory
(test_interrupted_builds.py). :func:`test_seeded_overwrites_are_one_json_document_naming_damage`
replays five of the overwrite seeds in one process."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

from metamemory.cli import main
from recording_fixtures import write_corridor_captions

pytestmark = pytest.mark.slow

#: runs the CLI with the memory's opening patched to write to fd 1 as native code does
NOISY = r"""
import os, sys
import metamemory.memory as mm
opened = mm.Memory.open.__func__
def noisy(cls, *args, **kwargs):
    os.write(1, b'Assert "std::isfinite(element.val)" => Invalid sparse row: NaN or Inf value\n')
    return opened(cls, *args, **kwargs)
mm.Memory.open = classmethod(noisy)
from metamemory.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.fixture
def memory(tmp_path) -> Path:
    mem = tmp_path / "mem"
    captions = write_corridor_captions(tmp_path / "c.json", n=40)
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    return mem


def _cli(tmp_path: Path, *argv: str, code: str | None = None) -> subprocess.CompletedProcess[str]:
    runner = ["-c", code] if code else ["-m", "metamemory"]
    return subprocess.run(
        [sys.executable, *runner, "-q", *argv],
        capture_output=True, text=True, timeout=120, env=dict(os.environ), cwd=tmp_path,
    )  # fmt: skip


def test_native_output_on_fd1_goes_to_stderr_and_json_stays_json(memory, tmp_path) -> None:
    question = ["ask", "where is the red vending machine?", "--memory", str(memory), "--embedder", "fake:hash-64"]
    done = _cli(tmp_path, *question, "--json", code=NOISY)
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout)  # one JSON document, nothing before it
    assert answer["answer"] == {"x": 10.0, "y": 0.0}
    assert "Invalid sparse row" in done.stderr and "Invalid sparse row" not in done.stdout


def test_ask_json_on_a_damaged_store_is_one_json_document_naming_the_damage(memory, tmp_path) -> None:
    db = memory / "milvus.db"
    data = bytearray(db.read_bytes())
    half = len(data) // 2
    data[half:] = b"\xa5" * (len(data) - half)  # the second half of every page overwritten
    db.write_bytes(bytes(data))
    done = _cli(tmp_path, "ask", "where is the red vending machine?", "--memory", str(memory), "--embedder", "fake:hash-64", "--json")
    reply = json.loads(done.stdout)
    assert done.returncode != 0 and reply["answer"] is None
    assert "damaged" in done.stderr + reply.get("reason", "")
    assert "no memory matches" not in done.stderr + reply.get("reason", "")


#: asks each memory in argv in turn, each ask's fd 1 pointed at a file of its own (as a shell would)
ASK_EACH = r"""
import os, sys
from metamemory.cli import main
out_dir, *memories = [a for a in sys.argv[1:] if a != "-q"]
for i, mem in enumerate(memories):
    fd = os.open(os.path.join(out_dir, f"{i}.out"), os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    saved = os.dup(1)
    os.dup2(fd, 1)
    os.close(fd)
    try:
        main(["-q", "ask", "where is the red vending machine?", "--memory", mem, "--embedder", "fake:hash-64", "--json"])
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
"""

#: seeds that hit rows in the hand trials (SQLite damage; the segment core's parse asserts)
SEEDS = (0, 2, 5, 10, 11)


def test_seeded_overwrites_are_one_json_document_naming_damage(memory, tmp_path) -> None:
    """512 random bytes at a seeded offset of milvus.db: stdout is one JSON document, and a failed
    answer names the damage (never "no memory matches")."""
    import shutil

    data = (memory / "milvus.db").read_bytes()
    copies = []
    for seed in SEEDS:
        rng = random.Random(seed)
        copy = tmp_path / f"m{seed}"
        shutil.copytree(memory, copy)
        offset = rng.randrange(0, len(data) - 512)
        damaged = data[:offset] + bytes(rng.randrange(256) for _ in range(512)) + data[offset + 512 :]
        (copy / "milvus.db").write_bytes(damaged)
        copies.append(str(copy))
    out = tmp_path / "out"
    out.mkdir()
    done = _cli(tmp_path, str(out), *copies, code=ASK_EACH)
    assert done.returncode == 0, done.stderr
    named = 0
    for i, seed in enumerate(SEEDS):
        reply = json.loads((out / f"{i}.out").read_text())  # one JSON document, nothing before it
        if reply["answer"] is None:
            assert "is damaged (" in reply["reason"] and "\n" not in reply["reason"], (seed, reply["reason"])
            assert "no memory matches" not in str(reply.get("reasoning")) + reply["reason"], seed
            named += 1
        else:
            assert reply["answer"] == {"x": 10.0, "y": 0.0}, seed
    assert named >= 2  # the damage was reached
