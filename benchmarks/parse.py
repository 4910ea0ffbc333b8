"""What parsing a question costs: ``parse_question`` over the robustness suite's dev questions.

    python benchmarks/parse.py [--suite benchmarks/robustness/suite.json] [--repeat 3]

Each question is parsed once cold (the chunker's phrase cache and lemminflect's lookups empty for
it, as a new question is) and then ``--repeat`` times warm; the table gives median, p90 and p99
milliseconds per parse beside the target (5 ms median) and a machine reference measured in the
same run (a fixed pure-Python loop of 10^5 steps), so a slow machine is visible as such.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from metamemory.language.chunk import clear_phrase_cache
from metamemory.language.parse import parse_question

HERE = Path(__file__).resolve().parent
TARGET_MS = 5.0


def _reference_ms() -> float:
    t = time.perf_counter()
    total = 0
    for i in range(100_000):
        total += i % 7
    return (time.perf_counter() - t) * 1000


def _quantile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", type=Path, default=HERE / "robustness" / "suite.json")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    questions = [q["question"] for q in json.loads(args.suite.read_text(encoding="utf-8"))["questions"]]
    parse_question("Where is the nearest vending machine?")  # imports and lexicon load, not per question
    clear_phrase_cache()
    cold, warm = [], []
    for text in questions:
        t = time.perf_counter()
        parse_question(text)
        cold.append((time.perf_counter() - t) * 1000)
        for _ in range(args.repeat):
            t = time.perf_counter()
            parse_question(text)
            warm.append((time.perf_counter() - t) * 1000)
    reference = statistics.median(_reference_ms() for _ in range(5))
    print(f"{len(questions)} questions from {args.suite}\n")
    print("| parse | median ms | p90 ms | p99 ms | target (median) |")
    print("|---|---|---|---|---|")
    for name, values in (("first time (cold)", cold), ("again (warm)", warm)):
        print(
            f"| {name} | {statistics.median(values):.2f} | {_quantile(values, 0.9):.2f} | "
            f"{_quantile(values, 0.99):.2f} | <= {TARGET_MS:.0f} |"
        )
    print(f"| reference: 10^5-step Python loop | {reference:.2f} | | | |")
    return 0 if statistics.median(cold) <= TARGET_MS else 1


if __name__ == "__main__":
    raise SystemExit(main())
