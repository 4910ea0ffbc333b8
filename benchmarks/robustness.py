"""The robustness suite: hand-written questions, phrased as real users phrase them, over simulated
worlds; pass rate within 15 m per kind of phrasing, per method, and how often each method refuses
("not seen") questions about absent things and answerable ones.

    python benchmarks/robustness.py --out results/robustness [--work DIR] [--split dev|test|both]
                                    [--methods meta-memory,remembr,embodied-rag] [--seeds 1]

The suite has two halves (``--split``): ``dev`` (``benchmarks/robustness/suite.json``, worlds
``medium-4`` and ``medium-5``; planner rules are tuned on it) and ``test``
(``benchmarks/robustness/test.json``, worlds ``medium-11`` and ``medium-12``; written blind and never
edited after, run only to report). ``both`` reports each in its own section of one report.
``--suite PATH`` runs one other suite file instead.

What it does, in order:

1. reads the split's suite file(s): questions typed by hand, each with a kind (need, context,
   stated_position, route, landmark, together, superlative, padding, lowercase, typo,
   no_question_mark, absent) and a truth that names objects or rooms of its world -- or, for an
   ``absent`` question, the thing asked about that the world does not hold;
2. generates and films each world the suite names unless ``WORK/worlds/NAME`` holds it already
   (a medium world: about a minute on 2 cores);
3. builds each memory like ``metamemory eval --sim``: SIMULATED perception (``sim`` VLM, caption
   drop rate 0.3, seeded by the world's seed), the bundled all-MiniLM-L6-v2 embedder, into
   ``WORK/memories/NAME`` (resumed if there);
4. resolves every truth from the world's ``world.json`` (a ref that is not there, or a stated
   basis -- "the nearest bench to the Library" -- that no longer holds, stops the run) and answers every question with every method and seed (``run_eval``, resumable: rows already
   in ``OUT/results.jsonl`` for the same question text are kept);
5. scores each answer against the nearest accepted position (an ``any_of`` truth accepts several)
   and writes ``OUT/report.md`` (pass rate per kind and overall, mean/median error),
   ``OUT/failures.md`` (every question a method got wrong) and ``OUT/results-compact.jsonl``.
   An answer *refuses* when it gives no position and its reason starts with "not seen"
   (:func:`metamemory.eval.handwritten.refused`). Absent questions are right only when refused:
   they are left out of every pass-rate table and get their own ("absent refused %"); the share of
   answerable questions refused is reported beside it.

``--out`` is required: the run never writes into ``results/`` unless told to.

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
from metamemory.eval.handwritten import is_absent, load_suite, rescore, suite_cases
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
#: the two halves of the suite: tune on ``dev``; ``test`` was written blind and is run only to report
SPLITS = {"dev": HERE / "robustness" / "suite.json", "test": HERE / "robustness" / "test.json"}
DEFAULT_SUITE = SPLITS["dev"]
DROP_RATE = 0.3  # as `metamemory eval --sim`


def prepare(
    suite_path: Path | list[Path], work: Path, embedder_spec: str, progress: bool
) -> tuple[list[Suite], dict]:
    """Worlds, memories and cases for every world the suite(s) name; cases keyed by (world, id)."""
    from metamemory.backends.registry import resolve

    paths = suite_path if isinstance(suite_path, list) else [suite_path]
    specs: dict[str, dict] = {}
    loaded = []
    for path in paths:
        suite = load_suite(path)
        for name in sorted({q.world for q in suite.questions}):
            if name in specs and specs[name] != suite.worlds[name]:
                raise SystemExit(
                    f"{path}: world {name!r} is {suite.worlds[name]}, another suite's is {specs[name]}"
                )
            specs[name] = suite.worlds[name]
        loaded.append(suite)
    embedder = None
    suites, cases = [], {}
    for name in sorted(specs):
        spec = specs[name]
        world_dir = ensure_sim_world(work / "worlds" / name, spec["size"], spec["seed"], progress)
        world = load_world(world_dir / "world.json")
        world_cases = [c for suite in loaded for c in suite_cases(suite, name, world)]
        memory_dir = work / "memories" / name
        if embedder is None:
            embedder = resolve("embedder", embedder_spec)  # loaded once for every memory
        build_sim_memory(world_dir, memory_dir, DROP_RATE, embedder, seed=spec["seed"], progress=progress)
        suites.append(Suite(name, world_cases, memory_dir))
        cases.update({(name, c.id): c for c in world_cases})
    return suites, cases


def drop_stale_rows(out: Path, cases: dict[tuple[str, str], Case]) -> int:
    """Remove rows of questions that were edited or removed, so a resumed run recomputes them.

    Rows of worlds this run does not ask about (another split's) are kept."""
    path = out / RESULTS_FILE
    rows = load_rows(path)
    worlds = {w for w, _ in cases}
    keep = [r for r in rows if r["sequence"] not in worlds or _current(r, cases)]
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
        secs = f"{statistics.fmean(r.get('seconds', 0.0) for r in mine):.2f}" if mine else "-"
        lines.append(f"| {m} | {100 * success_rate(errors, 15.0):.1f} | {mean} | {median} | {secs} |")
    return "\n".join(lines)


def _pct(part: int, whole: int) -> str:
    return "-" if not whole else f"{100 * part / whole:.1f}"


def refusal_table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """Per method: how often it refused (gave no position, "not seen") absent and answerable
    questions, all seeds pooled. Refusing an absent question is right; an answerable one, a miss."""
    lines = [
        "| method | absent questions | absent refused (%) | absent answered with a position | "
        "answerable questions | answerable refused (%) |",
        "|---|---|---|---|---|---|",
    ]
    for m in methods:
        mine = [r for r in rows if r["method"] == m]
        absent = [r for r in mine if is_absent(r)]
        answerable = [r for r in mine if not is_absent(r)]
        lines.append(
            f"| {m} | {len({r['id'] for r in absent})} | {_pct(sum(r['refused'] for r in absent), len(absent))} "
            f"| {sum(r['answer'] is not None for r in absent)}/{len(absent)} "
            f"| {len({r['id'] for r in answerable})} "
            f"| {_pct(sum(r['refused'] for r in answerable), len(answerable))} |"
        )
    return "\n".join(lines)


def split_sections(
    rows: list[dict[str, Any]], methods: list[str], level: str = "##", note: str = ""
) -> list[str]:
    """The report's tables for one split: pass rates over the answerable questions, then refusals."""
    answerable = [r for r in rows if not is_absent(r)]
    kinds = sorted({r["category"] for r in answerable})
    seeds = sorted({int(r["seed"]) for r in rows})
    n_q = len({(r["sequence"], r["id"]) for r in answerable})
    n_absent = len({(r["sequence"], r["id"]) for r in rows if is_absent(r)})
    worlds = sorted({r["sequence"] for r in rows})
    parts = [
        f"{n_q} answerable questions and {n_absent} about absent things, typed by hand over the simulated "
        f"worlds {', '.join(worlds)}{note}, {len(seeds)} seed(s) {seeds}, methods: {', '.join(methods)}.",
        "",
        f"{level} Pass rate (%) within 15 m, by kind (mean ± std over seeds; average = mean over kinds)",
        "",
        methods_table(answerable, methods),
        "",
        f"{level} Overall",
        "",
        overall_table(answerable, methods),
        "",
        f"{level} By world",
        "",
        sequences_table(answerable, methods),
        "",
        f"{level} Refusals (absent questions: refused = right; answerable questions: refused = a miss)",
        "",
        refusal_table(rows, methods),
    ]
    for m in methods:
        parts += ["", f"{level} {m}: by kind (all seeds pooled)", "", kind_table(answerable, m, kinds)]
    return parts


#: what each split is, in the report
SPLIT_NOTES = {
    "dev": " (the dev half: planner rules are tuned on it)",
    "test": " (the held-out test half: written blind, never tuned on)",
}


def write_report(
    rows: list[dict[str, Any]],
    out: Path,
    methods: list[str],
    command: str,
    seconds: float,
    split_of: dict[tuple[str, str], str] | None = None,
) -> Path:
    """``split_of`` maps (world, id) to its split name; with more than one split, a section each."""
    split_of = split_of or {}
    names = list(dict.fromkeys(split_of.get((r["sequence"], r["id"]), "") for r in rows))
    parts = [
        "# Robustness suite: hand-written questions",
        "",
        "Every method runs its offline planner; perception is SIMULATED (`sim` VLM, caption drop rate "
        f"{DROP_RATE}), embedder all-MiniLM-L6-v2. Success = planar answer within 15 m of the truth "
        "(for `any_of` truths, of the nearest accepted object). A question about a thing the world does "
        'not hold (`absent`) is right when the answer refuses (no position, reason "not seen"); those '
        "are left out of the pass rates.",
        "",
        "Reproduce with:",
        "",
        "```",
        command,
        "```",
        "",
        f"Wall time: {seconds / 60:.1f} min on this machine (this invocation).",
        "",
    ]
    if len(names) <= 1:
        parts += split_sections(rows, methods, "##", SPLIT_NOTES.get(names[0] if names else "", ""))
    else:
        for name in names:
            mine = [r for r in rows if split_of.get((r["sequence"], r["id"]), "") == name]
            parts += [f"## Split: {name}", ""]
            parts += split_sections(mine, methods, "###", SPLIT_NOTES.get(name, ""))
            parts.append("")
    path = out / "report.md"
    path.write_text("\n".join(parts).rstrip("\n") + "\n", encoding="utf-8")
    return path


def write_failures(rows: list[dict[str, Any]], out: Path, methods: list[str]) -> Path:
    parts = ["# Questions answered more than 15 m from the truth", ""]
    for m in methods:
        failed = sorted(
            (r for r in rows if r["method"] == m and not is_absent(r) and not r["success@15"]),
            key=_failure_order,
        )
        parts += [
            f"## {m} ({len(failed)} rows)",
            "",
            "| seed | id | kind | question | error (m) |",
            "|---|---|---|---|---|",
        ]
        for r in failed:
            err = (
                ("refused" if r.get("refused") else "unanswered")
                if r["error"] is None
                else f"{r['error']:.1f}"
            )
            parts.append(
                f"| {r['seed']} | {r['id']} | {r['category']} | {r['question'].replace('|', '/')} | {err} |"
            )
        parts.append("")
    parts += ["# Questions about absent things that were not refused", ""]
    for m in methods:
        wrong = sorted(
            (r for r in rows if r["method"] == m and is_absent(r) and not r["refused"]), key=_failure_order
        )
        parts += [
            f"## {m} ({len(wrong)} rows)",
            "",
            "| seed | id | question | answer | reason |",
            "|---|---|---|---|---|",
        ]
        for r in wrong:
            at = "-" if r["answer"] is None else f"({r['answer'][0]:.1f}, {r['answer'][1]:.1f})"
            reason = str(r.get("reason") or "").replace("|", "/")
            parts.append(f"| {r['seed']} | {r['id']} | {r['question'].replace('|', '/')} | {at} | {reason} |")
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
        "--split",
        choices=[*SPLITS, "both"],
        help="dev (suite.json, the default), test (test.json) or both (a report section each)",
    )
    p.add_argument("--suite", type=Path, help="run this one suite file instead of a split")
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
    if args.suite is not None and args.split is not None:
        p.error("give --split or --suite, not both")
    if args.suite is not None:
        chosen = {args.suite.stem: args.suite}
    else:
        split = args.split or "dev"
        chosen = dict(SPLITS) if split == "both" else {split: SPLITS[split]}
    work = args.work or args.out
    args.out.mkdir(parents=True, exist_ok=True)
    suites, cases = prepare(list(chosen.values()), work, args.embedder, not args.no_progress)
    split_of = {(q.world, q.id): name for name, path in chosen.items() for q in load_suite(path).questions}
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
    report = write_report(rows, args.out, methods, command, time.perf_counter() - started, split_of)
    write_failures(rows, args.out, methods)
    print(report.read_text())
    print(f"report: {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
