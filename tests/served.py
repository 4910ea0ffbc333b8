"""A real ``metamemory serve`` in a subprocess on 127.0.0.1 and an ephemeral port, for the tests
that talk to one over HTTP (tests/serve, tests/robot). Every server is stopped by its test."""

from __future__ import annotations

import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

#: seconds a server may take to start (imports, Milvus Lite) on a busy 2-core machine
START_TIMEOUT = 90


@contextmanager
def served(mem: Path, *flags: str) -> Iterator[tuple[str, subprocess.Popen[str], list[str]]]:
    """``metamemory serve`` on 127.0.0.1 and a free port; yields its URL, process and log lines,
    then stops it."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "metamemory", "serve", "--memory", str(mem), "--port", "0", *flags],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: queue.Queue[str] = queue.Queue()
    log: list[str] = []

    def drain() -> None:  # keeps reading, so the access log never fills the pipe
        assert proc.stderr is not None
        for line in proc.stderr:
            log.append(line)
            lines.put(line)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + START_TIMEOUT
        url = None
        while url is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or proc.poll() is not None:
                raise AssertionError(f"the server did not start: {''.join(log)[-2000:]}")
            try:
                found = re.search(r"on (http://127\.0\.0\.1:\d+)", lines.get(timeout=min(remaining, 1.0)))
            except queue.Empty:
                continue
            url = found.group(1) if found else None
        yield url, proc, log
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        reader.join(timeout=10)  # the last lines, up to the pipe's end
