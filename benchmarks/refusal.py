"""Calibrate the planner's "not seen" threshold on dev runs: how often answerable questions would
be refused and questions about absent things answered, for each threshold.

    python benchmarks/refusal.py RESULTS.jsonl [RESULTS.jsonl ...] [--method meta-memory]

Each file is a ``results.jsonl`` written by ``benchmarks/robustness.py --split dev`` or
``benchmarks/navqa.py`` (dev sequences only) with traces. The planner notes, for every position
question it scores, the best stored-caption match of its pool (``support: {"caption_match": ...}``);
an answer is supported when that match reaches ``metamemory.agent.scoring.SUPPORT_MATCH`` (a VLM
looked at the images) or ``CAPTION_SUPPORT_MATCH`` (captions only). This
script reads that number back, so one run serves every threshold: it prints, per file and pooled,
the share of answerable questions refused (false refusals) and of absent questions answered (false
answers) at each threshold, and F1 of refusing as a classifier. Run it on dev data only: the test
half of the robustness suite and the reserved NaVQA sequences are never used to tune.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from metamemory.agent.scoring import CAPTION_SUPPORT_MATCH, SUPPORT_MATCH

THRESHOLDS = [0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65]


def support_of(row: dict) -> float | None:
    """The best stored-caption match the planner noted for a row (None: not a scored position answer)."""
    for step in (row.get("trace") or {}).get("steps", []):
        content = step.get("content") or ""
        if step.get("kind") == "note" and content.startswith("support: "):
            terms = json.loads(content[len("support: ") :])
            if not terms.get("judged", True):
                return None  # an event, or a need no known thing meets: never refused
            return float(terms.get("support", terms["caption_match"]))
    return None


def is_absent(row: dict) -> bool:
    return bool(row.get("absent")) or "-absent-" in str(row.get("id", ""))


def read(path: Path, method: str) -> list[tuple[bool, float]]:
    """(absent?, support) of every scored position row of ``method``."""
    out = []
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            row = json.loads(line)
            if row.get("method") != method:
                continue
            s = support_of(row)
            if s is not None:
                out.append((is_absent(row), s))
    return out


def table(name: str, points: list[tuple[bool, float]]) -> str:
    absent = [s for a, s in points if a]
    answerable = [s for a, s in points if not a]
    lines = [
        f"## {name}: {len(answerable)} answerable, {len(absent)} absent",
        "",
        "| threshold | answerable refused % | absent answered % | refusal F1 |",
        "|---|---|---|---|",
    ]
    for t in THRESHOLDS:
        false_refusals = sum(s < t for s in answerable)
        refused_absent = sum(s < t for s in absent)
        precision = refused_absent / max(1, refused_absent + false_refusals)
        recall = refused_absent / len(absent) if absent else math.nan
        f1 = 2 * precision * recall / (precision + recall) if absent and precision + recall else math.nan
        mark = " (now, images)" if math.isclose(t, SUPPORT_MATCH) else ""
        mark += " (now, captions only)" if math.isclose(t, CAPTION_SUPPORT_MATCH) else ""
        lines.append(
            f"| {t:.2f}{mark} | {100 * false_refusals / max(1, len(answerable)):.1f} | "
            f"{100 * (len(absent) - refused_absent) / len(absent) if absent else math.nan:.1f} | {f1:.3f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", nargs="+", type=Path, help="results.jsonl files of dev runs (with traces)")
    ap.add_argument("--method", default="meta-memory")
    args = ap.parse_args(argv)
    pooled: list[tuple[bool, float]] = []
    for path in args.results:
        if not path.is_file():
            print(f"{path}: no such file; run benchmarks/robustness.py or benchmarks/navqa.py first", file=sys.stderr)
            return 2
        points = read(path, args.method)
        pooled += points
        print(table(str(path), points) + "\n")
    if len(args.results) > 1:
        print(table("pooled", pooled))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
