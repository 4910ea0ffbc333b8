"""The store engine never writes into a command's output: what native code prints on file
descriptor 1 (milvus-lite's C++ asserts, protobuf errors, and the server process it starts, which
inherits fd 1) goes to stderr, so ``ask --json`` is one JSON document even on a damaged store.
Run as real processes: only there is stdout a file descriptor."""

from __future__ import annotations

import json
import os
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
    captions = write_corridor_captions(tmp_path / "c.json", n=12)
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
