"""The demo end to end on the small campus (fake embedder and few questions to stay quick).

Measured on small campus 3 with 5 questions per category: 12/15 answers within 15 m and 10/15
within 5 m. Answering a random pose of the tour gets about 40% within 15 m and 10% within 5 m,
the campus centre 40% and 0%: the floors below sit between, so a regression to guessing fails.
"""

from __future__ import annotations

import json

import pytest

from metamemory.backends.sim import SimulatedVLM
from metamemory.cli import main
from metamemory.config import Settings
from metamemory.demo import format_table, run_demo
from metamemory.eval.datasets import load_dataset
from metamemory.eval.metrics import summarize
from metamemory.eval.report import methods_table
from metamemory.eval.runner import Suite, run_eval
from metamemory.memory import Memory
from metamemory.models import open_models


@pytest.mark.slow
def test_demo_runs_end_to_end_and_writes_a_report(tmp_path, capsys):
    result = run_demo(
        tmp_path, size="small", seed=3, per_category=5, embedder_spec="fake:hash-64", progress=False
    )
    assert len(result.rows) == 15
    assert {r["category"] for r in result.rows} == {"basic", "local", "global"}
    overall = result.summary["all"]
    assert overall["success@15"] >= 0.6 and overall["success@5"] >= 0.5, overall
    assert all(result.summary[c]["success@15"] >= 0.4 for c in ("basic", "local", "global")), result.summary
    table = format_table(result.summary)
    assert f"| all | 15 | {100 * overall['success@15']:.1f}% |" in table
    report = result.report.read_text()
    assert report.count("<tr class=") == 15 and "memory-map.png" in report
    assert (tmp_path / "memory-map.png").exists()
    maps = [r["map"] for r in result.rows if r["map"]]
    assert all((tmp_path / m).exists() for m in maps)
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert len(lines) == 15 and json.loads(lines[0])["question"]
    # the demo scores as `metamemory eval` does on the same memory and questions: the thing's own
    # position is the truth, and the table is the eval rows' table
    assert all(r["truth_of"] == "object" for r in result.rows)
    world, memdir = tmp_path / "world-small-3", tmp_path / "memory-small-3"
    suite = Suite(world.name, load_dataset(world, format="sim").cases, memdir)
    rows = run_eval(
        [suite],
        ["meta-memory"],
        [3],
        tmp_path / "eval",
        lambda seed, memory: open_models(memory, Settings(embedder="fake:hash-64"), seed=seed),
        progress=False,
    )
    key = ("id", "answer", "error", "success@15", "success@5")
    assert [tuple(r[k] for k in key) for r in rows] == [tuple(r[k] for k in key) for r in result.rows]
    assert format_table(summarize(rows)) == table
    every = methods_table(rows, ["meta-memory"]).splitlines()[-1]
    assert f"| meta-memory | {100 * result.summary['basic']['success@15']:.1f} |" in every, every
    assert f"({result.rows[0]['truth'][0]:.1f}, {result.rows[0]['truth'][1]:.1f})" in report
    # one default-backend rule: Memory.open(...).ask, `ask` and `build` give a simulated memory
    # (recording) the simulated perception without being told
    question = result.rows[0]["question"]
    with Memory.open(memdir) as memory:
        assert isinstance(memory.default_vlm(), SimulatedVLM)
        library = memory.ask(question).to_json()
    capsys.readouterr()
    assert main(["-q", "ask", question, "--memory", str(memdir), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["answer"] == library["answer"] and cli["evidence"] == library["evidence"]
    assert main(["-q", "build", str(world), "--memory", str(tmp_path / "built"), "--embedder", "fake:hash-64"]) == 0
    # a second run reuses the recorded world and the stored memory
    again = run_demo(
        tmp_path, size="small", seed=3, per_category=5, embedder_spec="fake:hash-64", progress=False
    )
    assert [r["answer"] for r in again.rows] == [r["answer"] for r in result.rows]
