"""The demo end to end on the small campus (fake embedder and few questions to stay quick)."""

from __future__ import annotations

import json

import pytest

from metamemory.demo import format_table, run_demo


@pytest.mark.slow
def test_demo_runs_end_to_end_and_writes_a_report(tmp_path):
    result = run_demo(
        tmp_path, size="small", seed=3, per_category=2, embedder_spec="fake:hash-64", progress=False
    )
    assert len(result.rows) == 6
    assert {r["category"] for r in result.rows} == {"basic", "local", "global"}
    for row in result.rows:
        assert row["error"] >= 0.0
    table = format_table(result.summary)
    assert "| all | 6 |" in table
    report = result.report.read_text()
    assert report.count("<tr class=") == 6 and "memory-map.png" in report
    assert (tmp_path / "memory-map.png").exists()
    maps = [r["map"] for r in result.rows if r["map"]]
    assert all((tmp_path / m).exists() for m in maps)
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert len(lines) == 6 and json.loads(lines[0])["question"]
    # a second run reuses the recorded world and the stored memory
    again = run_demo(
        tmp_path, size="small", seed=3, per_category=2, embedder_spec="fake:hash-64", progress=False
    )
    assert [r["answer"] for r in again.rows] == [r["answer"] for r in result.rows]
