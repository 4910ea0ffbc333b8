"""NaVQA on real captions: every method over caption-only memories built from the question files.

    python benchmarks/navqa.py --questions RAVEN/data/questions --sequences 0,3,4 --out results/navqa

``--questions`` is a folder of ``<seq>/human_qa.json`` (RAVEN's public ``data/questions``, from
github.com/princeton-prism/RAVEN; fetch it yourself: nothing of it is committed here, its licence
is not ours) or one ``human_qa.json``. For each sequence this script

1. turns the file's contexts into a captions file (``WORK/<seq>/captions.json``: the real
   gpt-4o-mini captions of the CODa campus the answers rest on, with their positions and times;
   :mod:`metamemory.eval.datasets.navqa_captions`);
2. builds a caption-only memory from it with the bundled MiniLM embedder (``WORK/<seq>/memory``,
   resumed if there);
3. answers the position questions with every method offline (no LLM, no VLM: captions are checked
   against the question by the caption matcher), each question seeing only the memories inside its
   time window, and writes ``OUT/report.md`` (mean / median error per sequence and method) and the
   compact per-question results.

``--kinds all`` (or a list: ``position,time,duration,binary,text``) also asks NaVQA's time, duration,
yes/no and free-text questions, scored as ReMEmbR scores them (:mod:`metamemory.eval.rows`), and
adds a per-kind table with the published figures beside ours (:data:`PUBLISHED`).

Development used sequences 0, 3 and 4 only; keep the others for independent checks.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from metamemory import Memory, build_memory, open_recording, resolve
from metamemory.config import DEFAULT_EMBEDDER
from metamemory.eval.base import KINDS, parse_kinds
from metamemory.eval.datasets import load_dataset
from metamemory.eval.datasets.navqa import navqa_files
from metamemory.eval.datasets.navqa_captions import write_navqa_captions
from metamemory.eval.metrics import error_stats
from metamemory.eval.report import kinds_table, row_kind
from metamemory.eval.results import COMPACT_FILE, write_run_outputs
from metamemory.eval.rows import row_error
from metamemory.eval.runner import Suite, run_eval
from metamemory.redact import redact_argv

METHODS = "meta-memory,no-srr,no-mi,remembr,embodied-rag"

#: published NaVQA figures for the non-position kinds, quoted beside ours. The Meta-Memory paper
#: reports NaVQA position error only. ReMEmbR's Table I (arXiv 2409.13682) gives a temporal error
#: and a descriptive (yes/no) accuracy per video length over all seven sequences, not per kind on
#: sequences 0, 3, 4; its numbers could not be retrieved where this was written, so none is quoted
#: (its "Temporal Error (s)" label is minutes in its eval.py: NVIDIA-AI-IOT/remembr issue 19)
PUBLISHED: dict[str, dict[str, str | None]] = {
    "Meta-Memory paper": {"time": "not reported", "duration": "not reported", "binary": "not reported"},
    "ReMEmbR paper (Table I)": {
        "time": "temporal error, by length; not quoted",
        "duration": "not quoted",
        "binary": "descriptive accuracy, by length; not quoted",
    },
}


def question_files(path: Path, sequences: list[str] | None) -> dict[str, Path]:
    """``{sequence: human_qa.json}`` for the folder (or the one file) given."""
    if not path.exists():
        sys.exit(
            f"navqa: {path} does not exist. The NaVQA questions are not committed: fetch RAVEN's public "
            "repository yourself and pass its data/questions folder (or one human_qa.json) with --questions"
        )
    files = [path] if path.is_file() else navqa_files(path)
    found = {(f.parent.parent.name if f.parent.name == "questions" else f.parent.name): f for f in files}
    if sequences:
        missing = [s for s in sequences if s not in found]
        if missing:
            sys.exit(f"navqa: no human_qa.json for sequence(s) {missing} under {path}")
        found = {s: found[s] for s in sequences}
    if not found:
        sys.exit(f"navqa: no human_qa.json under {path}; pass RAVEN's data/questions folder")
    return found


def build(seq: str, questions: Path, work: Path, embedder: Any, progress: bool) -> Path:
    captions = write_navqa_captions(questions, work / seq / "captions.json")
    memdir = work / seq / "memory"
    with Memory.create(memdir, embedder.name, embedder.dimension, embedder=embedder) as memory:
        build_memory(open_recording(captions), memory, None, embedder, progress=progress)
    return memdir


#: fields of a result row that quote the dataset (its questions and answers are RAVEN's, under its
#: licence): left out of the compact results meant for committing; ids, answers and errors stay
DATASET_TEXT = ("question", "reasoning", "reason", "truth", "truth_value", "route_start")


def strip_dataset_text(path: Path) -> None:
    rows = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    path.write_text("".join(json.dumps({k: v for k, v in r.items() if k not in DATASET_TEXT}) + "\n" for r in rows))


def errors_table(rows: list[dict[str, Any]], methods: list[str], sequences: list[str]) -> str:
    """Mean / median planar error (m) per method and sequence, and over all questions."""
    head = "| method | " + " | ".join(f"seq {s} mean / median" for s in sequences) + " | all mean | all median |"
    lines = [head, "|---" * (len(sequences) + 3) + "|"]
    for m in methods:
        cells = []
        for s in [*sequences, None]:
            errs = [row_error(r) for r in rows if r["method"] == m and (s is None or r["sequence"] == s)]
            st = error_stats(errs)
            if s is None:
                cells += [f"{st['mean_error']:.1f}", f"{st['median_error']:.1f}"]
            else:
                cells.append(f"{st['mean_error']:.1f} / {st['median_error']:.1f}")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def published_table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """Time / duration error (mean, as ReMEmbR averages) and yes/no accuracy per method, over the
    questions each answered (n answered / n), then the published rows."""
    lines = [
        "| source | time: mean error (min) | duration: mean error (min) | yes/no accuracy (%) |",
        "|---|---|---|---|",
    ]
    for m in methods:
        cells = []
        for kind in ("time", "duration", "binary"):
            mine = [r for r in rows if r["method"] == m and row_kind(r) == kind]
            if not mine:
                cells.append("-")
                continue
            answered = [r for r in mine if r.get("answered")]
            if kind == "binary":
                acc = 100 * sum(1 for r in mine if r.get("correct")) / len(mine)
                cells.append(f"{acc:.1f} ({len(answered)}/{len(mine)} answered)")
            else:
                st = error_stats(row_error(r) for r in mine)
                mean = "-" if st["mean_error"] is None else f"{st['mean_error']:.2f}"
                cells.append(f"{mean} ({st['answered']}/{st['n']} answered)")
        lines.append(f"| ours: {m} | {' | '.join(cells)} |")
    binary = [r for r in rows if r["method"] == methods[0] and row_kind(r) == "binary"]
    if binary:  # the yes/no truths lean one way: the majority answer is the floor to beat
        yes = sum(1 for r in binary if r.get("truth_value")) / len(binary)
        lines.append(f"| reference: always the majority answer | - | - | {100 * max(yes, 1 - yes):.1f} |")
    for source, figures in PUBLISHED.items():
        cells = [figures.get(k) or "-" for k in ("time", "duration", "binary")]
        lines.append(f"| {source} | {' | '.join(cells)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--questions", required=True, type=Path, help="RAVEN data/questions folder or a human_qa.json")
    parser.add_argument("--sequences", help="comma-separated sequences (default: every one found)")
    parser.add_argument("--out", required=True, type=Path, help="results folder (report.md, results)")
    parser.add_argument("--work", type=Path, help="captions files and memories (default OUT/work; keep it out of git)")
    parser.add_argument("--methods", default=METHODS, help=f"comma-separated (default {METHODS})")
    parser.add_argument("--embedder", default=DEFAULT_EMBEDDER, help=f"embedder (default {DEFAULT_EMBEDDER})")
    parser.add_argument(
        "--kinds", default="position", help=f"answer kinds to ask, comma-separated from {', '.join(KINDS)}, or all"
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    kinds = parse_kinds(args.kinds)
    started = time.perf_counter()
    sequences = [s.strip() for s in args.sequences.split(",")] if args.sequences else None
    files = question_files(args.questions, sequences)
    work = args.work or args.out / "work"
    embedder = resolve("embedder", args.embedder)
    suites = []
    for seq, path in files.items():
        memdir = build(seq, path, work, embedder, not args.no_progress)
        cases = load_dataset(path, format="navqa", kinds=kinds).cases
        suites.append(Suite(seq, cases, memdir))
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    rows = run_eval(suites, methods, [0], args.out, lambda seed, memory: (None, None), progress=not args.no_progress)
    command = "python benchmarks/navqa.py " + " ".join(shlex.quote(a) for a in redact_argv(argv or sys.argv[1:]))
    report = write_run_outputs(args.out, rows, methods=methods, command=command, seconds=time.perf_counter() - started)
    strip_dataset_text(args.out / COMPACT_FILE)
    positions = [r for r in rows if row_kind(r) == "position"]
    table = errors_table(positions, methods, list(files))
    counts = {s: sum(1 for r in rows if r["sequence"] == s and r["method"] == methods[0]) for s in files}
    text = report.read_text()
    title = "position questions" if kinds == ["position"] else f"questions of kinds {', '.join(kinds)}"
    head = (
        f"# NaVQA {title} on real captions (offline)\n\n"
        f"Caption-only memories built from the question files' contexts; bundled embedder "
        f"`{embedder.name}`; no LLM and no VLM. Questions per sequence: {json.dumps(counts)}.\n\n"
        f"## Planar error (m), mean / median\n\n{table}\n\n"
    )
    if kinds != ["position"]:
        head += f"## By kind, with the published figures\n\n{published_table(rows, methods)}\n\n"
    report.write_text(head + text)
    print(table)
    if positions:
        means = {m: statistics.fmean(row_error(r) for r in positions if r["method"] == m) for m in methods}
        print("mean error (m): " + ", ".join(f"{m} {v:.1f}" for m, v in means.items()))
    if kinds != ["position"]:
        print(kinds_table(rows, methods))
    print(f"report: {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
