"""What an evaluation run leaves in its output folder besides ``results.jsonl``.

- ``results-compact.jsonl``: every row without its trace, small enough to commit;
- ``timing.json``: the run's wall time, summed over resumed invocations, so the report states
  the whole cost;
- ``report.md`` (and its plot): see :mod:`metamemory.eval.report`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..redact import scrub
from .report import write_report

COMPACT_FILE = "results-compact.jsonl"
TIMING_FILE = "timing.json"


def write_compact(out: Path, rows: list[dict[str, Any]]) -> Path:
    """Write the rows without their traces to ``out/results-compact.jsonl``."""
    compact = [{k: v for k, v in r.items() if k != "trace"} for r in rows]
    path = out / COMPACT_FILE
    path.write_text(scrub("".join(json.dumps(r) + "\n" for r in compact)))
    return path


def add_run_time(out: Path, seconds: float) -> dict[str, float]:
    """Add one invocation of ``seconds`` to ``out/timing.json``; return the totals."""
    path = out / TIMING_FILE
    timing = json.loads(path.read_text()) if path.exists() else {"seconds": 0.0, "invocations": 0}
    timing = {"seconds": timing["seconds"] + seconds, "invocations": timing["invocations"] + 1}
    path.write_text(json.dumps(timing))
    return timing


def write_run_outputs(
    out: Path,
    rows: list[dict[str, Any]],
    *,
    methods: Sequence[str],
    command: str,
    seconds: float,
    sweep_rows: list[dict[str, Any]] | None = None,
) -> Path:
    """The compact results, the summed timing and the report of one invocation; returns the report."""
    write_compact(out, rows + (sweep_rows or []))
    timing = add_run_time(out, seconds)
    return write_report(
        rows,
        out,
        methods=list(methods),
        command=command,
        seconds=timing["seconds"],
        invocations=int(timing["invocations"]),
        sweep_rows=sweep_rows,
    )
