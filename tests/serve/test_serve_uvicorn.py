"""A real ``metamemory serve`` (uvicorn on 127.0.0.1, an ephemeral port) in a subprocess, asked by
``metamemory ask --server`` in another: the same output as a local ask, a token, a light client,
and segments that survive ``kill -9`` once acknowledged. Every server is stopped by its test."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from serve_helpers import TOKEN, entry

from metamemory.cli import main
from served import served

QUESTION = "Where is the red vending machine?"
#: what the client path must not import (as tests/test_imports.py's HEAVY, plus the server stack)
HEAVY = (
    "numpy", "scipy", "torch", "sentence_transformers", "onnxruntime", "tokenizers", "pymilvus", "milvus_lite",
    "PIL", "matplotlib", "httpx", "fastapi", "starlette", "uvicorn", "pydantic",
)  # fmt: skip


@pytest.fixture
def built(tmp_path: Path) -> tuple[Path, Path]:
    """A Milvus Lite memory built from a captions file, and a token file."""
    entries = [
        {"caption": "a corridor with grey walls", "time": 100.0 + 3 * i, "position": [2.0 * i, 0.0]}
        for i in range(30)
    ]
    entries[5]["caption"] = "a red vending machine next to a door"
    captions = tmp_path / "captions.json"
    captions.write_text(json.dumps(entries))
    mem = tmp_path / "mem"
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    token = tmp_path / "token"
    token.write_text(TOKEN)
    token.chmod(0o600)
    return mem, token


def _cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "metamemory", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def _loaded_by_the_client(url: str) -> list[str]:
    probe = (
        "import json, sys\nfrom metamemory.cli import main\n"
        f"code = main(['-q', 'ask', {QUESTION!r}, '--server', {url!r}, '--json'])\n"
        f"print(json.dumps([code, sorted(m for m in {HEAVY!r} if m in sys.modules)]))"
    )
    env = {**os.environ, "METAMEMORY_TOKEN": TOKEN}
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, env=env
    )
    code, loaded = json.loads(result.stdout.strip().splitlines()[-1])
    assert code == 0, result.stderr
    return loaded


def _comparable(answer: dict) -> dict:
    return {k: answer[k] for k in ("question", "answer", "reason", "reasoning", "evidence", "route")}


def test_ask_server_end_to_end_prints_what_a_local_ask_prints(built):
    mem, token = built
    with served(mem, "--token-file", str(token)) as (url, proc, log):
        started = time.perf_counter()
        remote_json = _cli(
            "ask", QUESTION, "--server", url, "--token-file", str(token), "--at", "0,0", "--json"
        )
        wall = time.perf_counter() - started
        assert remote_json.returncode == 0, remote_json.stderr
        remote_text = _cli("ask", QUESTION, "--server", url, "--token-file", str(token), "--at", "0,0")
        assert remote_text.returncode == 0, remote_text.stderr
        refused = _cli("ask", QUESTION, "--server", url)
        assert (
            refused.returncode == 2 and "--token-file" in refused.stderr and "needs a token" in refused.stderr
        )
        assert _loaded_by_the_client(url) == []
        assert wall < 10, f"ask --server took {wall:.2f} s"  # ~0.2 s here; generous for a loaded CI box
    # SIGTERM: a graceful shutdown (uvicorn then ends by the signal it caught), the store closed first
    assert proc.returncode in (0, -signal.SIGTERM)
    assert "Application shutdown complete" in "".join(log) and "closed the memory" in "".join(log)

    local_json = _cli("ask", QUESTION, "--memory", str(mem), "--at", "0,0", "--json")
    local_text = _cli("ask", QUESTION, "--memory", str(mem), "--at", "0,0")
    remote, local = json.loads(remote_json.stdout), json.loads(local_json.stdout)
    assert remote["answer"] == {"x": 10.0, "y": 0.0}
    assert _comparable(remote) == _comparable(local)
    assert list(remote) == list(local) and set(remote["trace"]) == set(local["trace"])
    # the human output: identical but for the timing at the end of the trace line
    strip = re.compile(r", [0-9.]+ s$", re.M)
    assert strip.sub("", remote_text.stdout) == strip.sub("", local_text.stdout)
    assert remote_text.stdout.startswith("answer    (10.00, 0.00)")


def test_acknowledged_segments_survive_kill_9(built):
    from metamemory.memory import Memory
    from metamemory.serve.client import RemoteMemory

    mem, _ = built
    with served(mem) as (url, proc, _):
        remote = RemoteMemory(url)
        reply = remote.add_segments([entry(i, "a durable crate") for i in range(4)])
        assert len(reply["added"]) == 4 and reply["count"] == 34
        assert remote.add_segments([entry(i, "a durable crate") for i in range(4)])["added"] == []
        assert remote.status()["count"] == 34
        proc.kill()  # SIGKILL: no flush, no close, no shutdown hook
        proc.wait(timeout=10)
    deadline = time.monotonic() + 30
    while True:  # Milvus Lite's own server process lets go of the file lock shortly after
        try:
            memory = Memory.open(mem)
            count = memory.store.count()
            break
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)
    try:
        assert count == 34
        assert set(reply["added"]) <= memory.store.has(reply["added"])
        assert memory.stored_count() == 34  # memory.json agrees with the store: no "damaged" on open
    finally:
        memory.close()
