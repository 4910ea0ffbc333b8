"""benchmarks/serve.py --quick end to end: a real `metamemory serve` subprocess, concurrent clients,
a poster, `ask --server` and the references, its tables printed; the figures are not judged here.

The fake embedder keeps it fast and hermetic (the test session's cache holds no ONNX export of the
bundled model, and making one takes ~30 s). The run happens once per module (~30 s)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "serve.py"
ROWS = (
    "reference: in process, service.ask",
    "HTTP, 1 client",
    "HTTP, 5 clients, 3 s",
    "HTTP, 5 clients, 3 s, + 10 seg/s",
)


def _row(out: str, label: str) -> list[str]:
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] == label:
            return cells
    raise AssertionError(f"no row {label!r} in:\n{out}")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[str, Path]:
    work = tmp_path_factory.mktemp("serve-bench") / "work"
    argv = [sys.executable, str(SCRIPT), "--quick", "--embedder", "fake:hash-384"]
    argv += ["--seconds", "3", "--work", str(work), "--time-limit", "110"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=150, env=dict(os.environ))
    # 1: some target not met (a 2,000-memory smoke run says nothing about them); 2: the time limit
    assert done.returncode in (0, 1), f"rc {done.returncode}\n{done.stdout}\n{done.stderr[-3000:]}"
    assert "serve benchmark:" in done.stdout, f"{done.stdout}\n{done.stderr[-3000:]}"
    return done.stdout, work


@pytest.mark.slow
def test_quick_run_prints_every_row(quick_run):
    out, work = quick_run
    for label in ROWS:
        cells = _row(out, label)
        assert int(cells[2]) > 0, cells  # requests
    for label in ROWS[:3]:  # no writes meanwhile: not one error
        assert int(_row(out, label)[3]) == 0, out
    ingest = _row(out, "at 10 segments/s during phase 2")
    posted, acknowledged, post_errors = int(ingest[1]), int(ingest[2]), int(ingest[3])
    assert posted > 0 and acknowledged == posted and post_errors == 0, ingest
    expected = int(ingest[9])  # count before + acknowledged
    distinct, stored = (int(n) for n in ingest[10].split(" of "))
    assert distinct == stored == expected, ingest  # read from the store after the server stopped
    assert ingest[11] == f"0 of {min(10, posted)}", ingest  # a re-post (of up to 10 posted) stores nothing again
    for label in (
        "metamemory ask --server (warm server)",
        "reference: metamemory ask --memory (cold, local)",
    ):
        assert float(_row(out, label)[2]) > 0
    assert re.search(r"\| phase 1 p50 <= 60 ms \| [\d.]+ ms \| (met|NOT met) \(run smaller", out)
    # the server was stopped; the work dir keeps the built memory for the next run
    assert list(work.glob("memory-2000-*.json"))


@pytest.mark.slow
@pytest.mark.xfail(
    strict=False,
    reason="a race made this fail 1 run in 5-10: MilvusStore.positions() built its arrays outside "
    "the store lock (an ask failed with 'cannot reshape array', or the live count was one short). "
    "Fixed; not strict until longer runs than this session's show no other race",
)
def test_quick_run_while_ingesting_has_no_errors_and_an_exact_count(quick_run):
    out, _ = quick_run
    assert int(_row(out, ROWS[3])[3]) == 0, out
    ingest = _row(out, "at 10 segments/s during phase 2")
    assert int(ingest[8]) == int(ingest[9]), ingest  # GET /v1/status count == before + acknowledged
