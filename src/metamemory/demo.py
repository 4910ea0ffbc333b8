"""``metamemory demo``: the whole method end to end on a simulated campus, offline.

Generates a MiniWorld campus, records a tour, builds the memory with the simulated perception
(``sim``: a lossy captioner and a ground-truth verifier, documented as a simulation) and the
bundled MiniLM embedder, answers the campus' generated questions with the offline planner, and
prints per-category success within 15 m and 5 m with the mean error. Writes an HTML report with
the memory map and, per question, its answer, error and cognitive map.
"""

from __future__ import annotations

import html
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .categories import CATEGORIES
from .eval.metrics import summarize
from .eval.rows import row_error
from .redact import scrub

log = logging.getLogger(__name__)


@dataclass
class DemoResult:
    out_dir: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, dict[str, Any]] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    report: Path | None = None


def run_demo(
    out_dir: str | Path = "demo-out",
    *,
    size: str = "medium",
    seed: int = 0,
    per_category: int = 15,
    drop_rate: float = 0.3,
    embedder_spec: str = "st:all-MiniLM-L6-v2",
    progress: bool = True,
) -> DemoResult:
    """Run the demo into ``out_dir`` (reusing a world/memory already there) and return its results."""
    from .backends.registry import resolve
    from .config import Settings
    from .eval.base import MethodConfig
    from .eval.datasets import load_dataset
    from .eval.methods import make_method
    from .eval.runner import answer_case
    from .memory import Memory
    from .models import open_models
    from .sim.build import build_sim_memory
    from .sim.questions import write_questions
    from .sim.record import ensure_sim_world
    from .summary import write_trajectory_map
    from .tools.cogmap import answer_map

    out = Path(out_dir)
    result = DemoResult(out)
    world_dir = out / f"world-{size}-{seed}"
    t = time.perf_counter()
    ensure_sim_world(world_dir, size, seed, progress)
    result.timings["world"] = time.perf_counter() - t

    t = time.perf_counter()
    write_questions(world_dir, n_per_category=per_category, seed=seed)
    # the cases `metamemory eval` reads from the same file: the truth is the thing's own position
    cases = load_dataset(world_dir, format="sim").cases
    embedder = resolve("embedder", embedder_spec)
    memdir = build_sim_memory(world_dir, out / f"memory-{size}-{seed}", drop_rate, embedder, seed, progress)
    with Memory.open(memdir, embedder=embedder) as memory:
        # the models `eval` and `ask` give a simulated memory (the sim VLM), with the demo's seed
        vlm, _ = open_models(memory, Settings(embedder=embedder_spec), seed=seed)
        method = make_method("meta-memory", MethodConfig(vlm=vlm, seed=seed))
        result.timings["build"] = time.perf_counter() - t

        t = time.perf_counter()
        maps = out / "cogmaps"
        maps.mkdir(parents=True, exist_ok=True)
        for case in _progress(cases, progress, "answering"):
            answer, row = answer_case(method, case, memory, seed, world_dir.name)
            if answer.cognitive_map is not None:
                path = maps / f"{case.id}.png"
                answer_map(answer).save(path)  # with the chosen candidate marked
                row.map = str(path.relative_to(out))
            result.rows.append(row.to_json(compact=True))
        result.timings["answer"] = time.perf_counter() - t
        overview = write_trajectory_map(memory, out / "memory-map.png")
    result.summary = summarize(result.rows)
    (out / "results.jsonl").write_text(scrub("".join(json.dumps(r) + "\n" for r in result.rows)))
    result.report = write_report(result, overview)
    return result


def _progress(items: list[Any], enabled: bool, desc: str):
    if not enabled:
        return items
    from tqdm import tqdm

    return tqdm(items, desc=desc, unit="q", dynamic_ncols=True)


def _point(p: list[float] | None) -> str:
    return "-" if p is None else f"({p[0]:.1f}, {p[1]:.1f})"


def format_table(summary: dict[str, dict[str, Any]]) -> str:
    """The per-category table: success within 15 m and 5 m, mean error."""
    lines = ["| category | questions | success@15m | success@5m | mean error (m) |", "|---|---|---|---|---|"]
    for cat in [c for c in CATEGORIES if c in summary] + ["all"]:
        s = summary[cat]
        mean = "-" if s["mean_error"] is None else f"{s['mean_error']:.1f}"
        lines.append(
            f"| {cat} | {s['n']} | {100 * s['success@15']:.1f}% | {100 * s['success@5']:.1f}% | {mean} |"
        )
    return "\n".join(lines)


def write_report(result: DemoResult, overview: Path) -> Path:
    """A self-contained HTML page (images referenced relative to the output folder)."""
    out = result.out_dir
    rows = []
    for r in result.rows:
        ok = row_error(r) <= 15.0
        err = "no answer" if r["answer"] is None else f"{r['error']:.1f} m"
        img = f'<a href="{r["map"]}"><img src="{r["map"]}" width="260"></a>' if r["map"] else ""
        rows.append(
            f"<tr class={'ok' if ok else 'bad'}><td>{r['id']}</td><td>{r['category']}</td>"
            f"<td>{html.escape(r['question'])}</td><td>{_point(r['truth'])}</td><td>{_point(r['answer'])}</td><td>{err}</td>"
            f"<td>{html.escape(r['reasoning'] or r['reason'] or '')}</td><td>{img}</td></tr>"
        )
    table = format_table(result.summary).splitlines()
    summary_html = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in line.strip("|").split("|")) + "</tr>"
        for i, line in enumerate(table)
        if i != 1
    )
    timings = ", ".join(f"{k} {v:.0f} s" for k, v in result.timings.items())
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>metamemory demo</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px;vertical-align:top}} tr.ok td:nth-child(6){{color:#070}}
tr.bad td:nth-child(6){{color:#a00}}</style></head><body>
<h1>metamemory demo: simulated campus</h1>
<p>Perception is <b>simulated</b> (<code>sim</code>: captions from ground-truth visibility with objects dropped
by distance and size; image checks from full visibility with a small error rate). Embedder: bundled
all-MiniLM-L6-v2. Planner: offline rules. Success = answer within 15 m (and 5 m) of the thing's own position, planar, scored as
<code>metamemory eval</code> scores it.
Timings: {timings}.</p>
<table>{summary_html}</table>
<h2>Memory</h2><img src="{overview.relative_to(out)}" width="600">
<h2>Questions</h2>
<table><tr><th>id</th><th>category</th><th>question</th><th>truth</th><th>answer</th><th>error</th>
<th>reasoning</th><th>cognitive map</th></tr>{"".join(rows)}</table></body></html>"""
    path = out / "report.html"
    path.write_text(scrub(page), encoding="utf-8")
    return path
