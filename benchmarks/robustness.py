"""The robustness suite: hand-written questions, phrased as real users phrase them, over simulated
worlds nobody tuned the planner on; pass rate within 15 m per kind of phrasing, per method.

    python benchmarks/robustness.py --out results/robustness [--work DIR]
                                    [--methods meta-memory,remembr,embodied-rag] [--seeds 1]

What it does, in order:

1. reads ``benchmarks/robustness/suite.json`` (``--suite``): questions typed by hand, each with a
   kind (need, context, stated_position, route, landmark, together, superlative, padding,
   lowercase, typo, no_question_mark) and a truth that names objects or rooms of its world;
2. generates and films each world the suite names unless ``WORK/worlds/NAME`` holds it already
   (``medium-4`` and ``medium-5``: about a minute each on 2 cores);
3. builds each memory like ``metamemory eval --sim``: SIMULATED perception (``sim`` VLM, caption
   drop rate 0.3, seeded by the world's seed), the bundled all-MiniLM-L6-v2 embedder, into
   ``WORK/memories/NAME`` (resumed if there);
4. resolves every truth from the world's ``world.json`` (a ref that is not there, or a stated
   basis -- "the nearest bench to the Library" -- that no longer holds, stops the run) and answers every question with every method and seed (``run_eval``, resumable: rows already
   in ``OUT/results.jsonl`` for the same question text are kept);
5. scores each answer against the nearest accepted position (an ``any_of`` truth accepts several)
   and writes ``OUT/report.md`` (pass rate per kind and overall, mean/median error),
   ``OUT/failures.md`` (every question a method got wrong) and ``OUT/results-compact.jsonl``.

Worlds and memories are large: keep ``--work`` out of git (the default, ``OUT``, puts them in
``OUT/worlds`` and ``OUT/memories``, which .gitignore already excludes).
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

from metamemory.config import DEFAULT_EMBEDDER, load_settings
from metamemory.eval.base import Case
from metamemory.eval.handwritten import load_suite, rescore, suite_cases
from metamemory.eval.methods import METHODS
from metamemory.eval.metrics import error_stats, success_rate
from metamemory.eval.report import methods_table, sequences_table
from metamemory.eval.rows import row_error
from metamemory.eval.runner import RESULTS_FILE, Suite, load_rows, run_eval
from metamemory.models import open_models
from metamemory.redact import redact_argv
from metamemory.sim.build import build_sim_memory
from metamemory.sim.record import ensure_sim_world
from metamemory.sim.world import load_world

HERE = Path(__file__).resolve().parent
DEFAULT_SUITE = HERE / "robustness" / "suite.json"
DROP_RATE = 0.3  # as `metamemory eval --sim`


def prepare(suite_path: Path, work: Path, embedder_spec: str, progress: bool) -> tuple[list[Suite], dict]:
    """Worlds, memories and cases for every world the suite names; cases keyed by (world, id)."""
    from metamemory.backends.registry import resolve

    suite = load_suite(suite_path)
    embedder = None
    suites, cases = [], {}
    for name in sorted({q.world for q in suite.questions}):
        spec = suite.worlds[name]
        world_dir = ensure_sim_world(work / "worlds" / name, spec["size"], spec["seed"], progress)
        world_cases = suite_cases(suite, name, load_world(world_dir / "world.json"))
        memory_dir = work / "memories" / name
        if embedder is None:
            embedder = resolve("embedder", embedder_spec)  # loaded once for every memory
        build_sim_memory(world_dir, memory_dir, DROP_RATE, embedder, seed=spec["seed"], progress=progress)
        suites.append(Suite(name, world_cases, memory_dir))
        cases.update({(name, c.id): c for c in world_cases})
    return suites, cases


def drop_stale_rows(out: Path, cases: dict[tuple[str, str], Case]) -> int:
    """Remove rows of questions that were edited or removed, so a resumed run recomputes them."""
    path = out / RESULTS_FILE
    rows = load_rows(path)
    keep = [r for r in rows if _current(r, cases)]
    if len(keep) != len(rows):
        path.write_text("".join(json.dumps(r) + "\n" for r in keep), encoding="utf-8")
    return len(rows) - len(keep)


def _current(row: dict[str, Any], cases: dict[tuple[str, str], Case]) -> bool:
    case = cases.get((row["sequence"], row["id"]))
    return case is not None and case.question == row["question"]


# ---------------------------------------------------------------------------------------------
# report


def kind_table(rows: list[dict[str, Any]], method: str, kinds: list[str]) -> str:
    """One method: per kind (and overall) questions, pass rate within 15 m and 5 m, mean/median error."""
    lines = [
        "| kind | questions | pass@15m (%) | pass@5m (%) | mean error (m) | median error (m) | answered |",
        "|---|---|---|---|---|---|---|",
    ]
    mine = [r for r in rows if r["method"] == method]
    for kind in [*kinds, "all"]:
        group = [r for r in mine if kind == "all" or r["category"] == kind]
        if not group:
            continue
        errors = [row_error(r) for r in group]
        stats = error_stats(errors)
        mean = "-" if stats["mean_error"] is None else f"{stats['mean_error']:.1f}"
        median = "-" if stats["median_error"] is None else f"{stats['median_error']:.1f}"
        label = "**all**" if kind == "all" else kind
        lines.append(
            f"| {label} | {len({r['id'] for r in group})} | {100 * success_rate(errors, 15.0):.1f} "
            f"| {100 * success_rate(errors, 5.0):.1f} | {mean} | {median} | {stats['answered']}/{stats['n']} |"
        )
    return "\n".join(lines)


def overall_table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    lines = [
        "| method | pass@15m (%) | mean error (m) | median error (m) | seconds / q |",
        "|---|---|---|---|---|",
    ]
    for m in methods:
        mine = [r for r in rows if r["method"] == m]
        errors = [row_error(r) for r in mine]
        stats = error_stats(errors)
        mean = "-" if stats["mean_error"] is None else f"{stats['mean_error']:.1f}"
        median = "-" if stats["median_error"] is None else f"{stats['median_error']:.1f}"
        secs = statistics.fmean(r.get("seconds", 0.0) for r in mine)
        lines.append(f"| {m} | {100 * success_rate(errors, 15.0):.1f} | {mean} | {median} | {secs:.2f} |")
    return "\n".join(lines)


def write_report(
    rows: list[dict[str, Any]], out: Path, methods: list[str], command: str, seconds: float
) -> Path:
    kinds = sorted({r["category"] for r in rows})
    seeds = sorted({int(r["seed"]) for r in rows})
    n_q = len({(r["sequence"], r["id"]) for r in rows})
    worlds = sorted({r["sequence"] for r in rows})
    parts = [
        "# Robustness suite: hand-written questions",
        "",
        f"{n_q} questions typed by hand over the simulated worlds {', '.join(worlds)} (held out: no planner "
        f"rule was tuned on them), {len(seeds)} seed(s) {seeds}, methods: {', '.join(methods)}.",
        "Every method runs its offline planner; perception is SIMULATED (`sim` VLM, caption drop rate "
        f"{DROP_RATE}), embedder all-MiniLM-L6-v2. Success = planar answer within 15 m of the truth "
        "(for `any_of` truths, of the nearest accepted object).",
        "",
        "Reproduce with:",
        "",
        "```",
        command,
        "```",
        "",
        f"Wall time: {seconds / 60:.1f} min on this machine (this invocation).",
        "",
        "## Pass rate (%) within 15 m, by kind (mean ± std over seeds; average = mean over kinds)",
        "",
        methods_table(rows, methods),
        "",
        "## Overall",
        "",
        overall_table(rows, methods),
        "",
        "## By world",
        "",
        sequences_table(rows, methods),
    ]
    for m in methods:
        parts += ["", f"## {m}: by kind (all seeds pooled)", "", kind_table(rows, m, kinds)]
    path = out / "report.md"
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path


def write_failures(rows: list[dict[str, Any]], out: Path, methods: list[str]) -> Path:
    parts = ["# Questions answered more than 15 m from the truth", ""]
    for m in methods:
        failed = sorted((r for r in rows if r["method"] == m and not r["success@15"]), key=_failure_order)
        parts += [
            f"## {m} ({len(failed)} rows)",
            "",
            "| seed | id | kind | question | error (m) |",
            "|---|---|---|---|---|",
        ]
        for r in failed:
            err = "unanswered" if r["error"] is None else f"{r['error']:.1f}"
            parts.append(
                f"| {r['seed']} | {r['id']} | {r['category']} | {r['question'].replace('|', '/')} | {err} |"
            )
        parts.append("")
    path = out / "failures.md"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def _failure_order(row: dict[str, Any]) -> tuple:
    return (row["category"], row["id"], row["seed"])


# ---------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="results folder (report.md, failures.md, results)")
    p.add_argument(
        "--work", type=Path, help="where worlds and memories live (default: OUT; keep it out of git)"
    )
    p.add_argument(
        "--suite", type=Path, default=DEFAULT_SUITE, help=f"suite file (default {DEFAULT_SUITE.name})"
    )
    p.add_argument(
        "--methods",
        default="meta-memory,remembr,embodied-rag",
        help="comma-separated methods of `metamemory eval`",
    )
    p.add_argument("--seeds", type=int, default=1, help="repeat each question with seeds 0..N-1 (default 1)")
    p.add_argument("--embedder", default=DEFAULT_EMBEDDER, help=f"embedder spec (default {DEFAULT_EMBEDDER})")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)

    started = time.perf_counter()
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        p.error(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(METHODS)}")
    work = args.work or args.out
    args.out.mkdir(parents=True, exist_ok=True)
    suites, cases = prepare(args.suite, work, args.embedder, not args.no_progress)
    stale = drop_stale_rows(args.out, cases)
    if stale:
        print(
            f"{stale} stored rows belong to edited or removed questions; they are recomputed", file=sys.stderr
        )
    settings = load_settings(embedder=args.embedder)

    def models(seed: int, memory: Any) -> tuple[Any, Any]:
        return open_models(memory, settings, seed=seed)

    seeds = list(range(max(1, args.seeds)))
    rows = run_eval(suites, methods, seeds, args.out, models, progress=not args.no_progress)
    rows = [
        rescore(r, cases[(r["sequence"], r["id"])])
        for r in rows
        if _current(r, cases) and r["method"] in methods and int(r["seed"]) in seeds
    ]
    compact = [{k: v for k, v in r.items() if k != "trace"} for r in rows]
    (args.out / "results-compact.jsonl").write_text("".join(json.dumps(r) + "\n" for r in compact))
    command = "python benchmarks/robustness.py " + " ".join(shlex.quote(a) for a in redact_argv(argv or sys.argv[1:]))
    report = write_report(rows, args.out, methods, command, time.perf_counter() - started)
    write_failures(rows, args.out, methods)
    print(report.read_text())
    print(f"report: {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
