"""The caption drop-rate sweep over a simulated world (recorded without rendering: tiny frames)."""

from __future__ import annotations

from pathlib import Path

import pytest

from metamemory.config import Settings
from metamemory.eval.sweep import run_sweep
from metamemory.memory import Memory
from metamemory.models import open_models
from metamemory.sim.questions import write_questions
from recording_fixtures import write_unrendered_world


def _captions(memdir: Path) -> list[str]:
    with Memory.open(memdir) as memory:
        ids, _, _ = memory.store.positions()
        return [r.caption for r in memory.store.get(ids)]


@pytest.mark.slow
def test_sweep_rebuilds_each_drop_rate_and_resumes(tmp_path):
    world = write_unrendered_world(tmp_path / "campus", n_frames=60)  # 30 s at 2 fps: 10 segments
    write_questions(world, n_per_category=2, seed=3)

    def models(seed, memory):
        return open_models(memory, Settings(), seed=seed)

    def sweep():
        return run_sweep([world], [0.0, 0.9], ["meta-memory", "remembr"], [0], tmp_path / "out",
                         embedder_spec="fake:hash-64", models=models, progress=False)  # fmt: skip

    rows = sweep()
    assert len(rows) == 2 * 2 * 6  # drop rates x methods x questions
    assert {(r["drop_rate"], r["method"]) for r in rows} == {
        (d, m) for d in (0.0, 0.9) for m in ("meta-memory", "remembr")
    }
    for drop in ("0", "0.9"):
        assert len((tmp_path / "out" / f"sweep-drop{drop}.jsonl").read_text().splitlines()) == 12
    kept = _captions(tmp_path / "out" / "sweep-memories" / "campus-drop0")
    dropped = _captions(tmp_path / "out" / "sweep-memories" / "campus-drop0.9")
    assert len(kept) == len(dropped) == 10
    assert sum(map(len, dropped)) < 0.8 * sum(map(len, kept))  # the captioner dropped most objects
    with Memory.open(tmp_path / "out" / "sweep-memories" / "campus-drop0.9") as memory:
        assert memory.info()["sim_drop_rate"] == 0.9
    # a rerun keeps every row and recomputes none
    again = sweep()
    assert [(r["method"], r["id"], r["answer"], r["drop_rate"]) for r in again] == [
        (r["method"], r["id"], r["answer"], r["drop_rate"]) for r in rows
    ]
    assert len((tmp_path / "out" / "sweep-drop0.9.jsonl").read_text().splitlines()) == 12
