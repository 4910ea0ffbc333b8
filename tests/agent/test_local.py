"""Local questions when every named thing is common: the place that shows them together must be
found even though each thing's own best hits all lie elsewhere."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from metamemory.agent import local
from metamemory.agent.ask import answer_question
from metamemory.backends.registry import resolve
from metamemory.memory import Memory
from metamemory.types import MemoryRecord

TOGETHER = (200.0, 200.0)


def _crowded_memory(root: Path) -> Memory:
    """Ten short captions of each thing, each alone and far from the others (so they outrank, for
    that thing alone, the one long caption naming all three), and that caption at TOGETHER."""
    embedder = resolve("embedder", "fake:hash-64")
    memory = Memory.create(root, embedder.name, embedder.dimension, store_uri="memory://", embedder=embedder)
    layout = []
    for t, thing in enumerate(("chair", "lamp", "rug")):
        layout += [(30.0 * i, 60.0 * t, f"a {thing}") for i in range(10)]
    layout.append((*TOGETHER, "a long hallway with a chair, a lamp and a rug beside some doors"))
    vectors = embedder.embed([c for _, _, c in layout])
    memory.store.add(
        [
            MemoryRecord(f"m-{i:06d}", caption, v, 10.0 * i, 10.0 * i - 1, 10.0 * i + 1, x, y)
            for i, ((x, y, caption), v) in enumerate(zip(layout, vectors, strict=True))
        ]
    )
    return memory


@pytest.fixture
def crowded(tmp_path: Path):
    memory = _crowded_memory(tmp_path / "crowded")
    yield memory
    memory.close()


def _ask(memory: Memory, question: str):
    return answer_question(memory, question, vlm=resolve("vlm", "fake"), map_reader="rules")


def test_the_place_naming_every_thing_is_found_past_each_things_own_hits(crowded):
    answer = _ask(crowded, "Which room has a chair, a lamp and a rug?")
    assert answer.position is not None, answer.reason
    assert math.dist(answer.position, TOGETHER) < 1e-6, answer.reason
    # the whole list was looked up once, unchecked
    lookups = [c for c in answer.trace.tool_calls() if c.name == "ssr" and c.arguments.get("check") is False]
    assert [c.arguments["target"] for c in lookups] == ["chair, lamp, rug"]


def test_without_the_joint_lookup_the_place_is_missed(crowded, monkeypatch):
    # the same question with the joint lookup disabled lands on a lone thing: the lookup decides
    monkeypatch.setattr(local, "JOINT_PLACES", 0)
    answer = _ask(crowded, "Which room has a chair, a lamp and a rug?")
    assert answer.position is None or math.dist(answer.position, TOGETHER) > 50.0
