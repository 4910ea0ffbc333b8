"""Yes/no questions about the robot's own motion, answered from its poses, on a hand-made memory.

One recording, a segment every 3 s: the robot walks 2 m a segment along +x, stands still at
x = 16 for segments 8..11 (by a red door), walks on to a fountain at x = 32 (segment 19).
"""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import pytest

from metamemory.backends.registry import resolve
from metamemory.language.parse.when import stop_of
from metamemory.memory import Memory
from metamemory.types import MemoryRecord

T0 = datetime(2026, 12, 15, 9, 0, tzinfo=UTC).timestamp()
STEP = 3.0
N = 20
SHOWS = {9: "a red door", 19: "a fountain"}


def _x(i: int) -> float:
    return 2.0 * min(i, 8) + 2.0 * max(0, i - 11)


@pytest.fixture
def memory(tmp_path: Path):
    embedder = resolve("embedder", "fake:hash-64")
    m = Memory.create(tmp_path / "mem", embedder.name, embedder.dimension, store_uri="memory://", embedder=embedder)
    captions = [SHOWS.get(i, "a grey corridor with white walls") for i in range(N)]
    m.store.add(
        [
            MemoryRecord(f"r-{i:06d}", c, v, T0 + STEP * i, T0 + STEP * i - 1.5, T0 + STEP * i + 1.5, _x(i), 0.0,
                         recording_id="r", segment_index=i)  # fmt: skip
            for i, (c, v) in enumerate(zip(captions, embedder.embed(captions), strict=True))
        ]
    )
    yield m
    m.close()


def _yes(memory: Memory, question: str, **kw) -> bool:
    answer = memory.ask(question, **kw)
    assert answer.kind == "binary" and answer.answered, answer.reason
    return answer.value.value


def test_which_questions_ask_about_stopping():
    assert stop_of("Did you stop in front of the building?") is not None
    assert stop_of("Are you stopped in a loading zone right now?") is not None
    assert stop_of("Did we come to a halt near the gate?") is not None
    assert stop_of("Did you see the back of a stop sign?") is None
    assert stop_of("Did you pass a bus stop?") is None
    assert stop_of("Did you stop in front of the building?").place == "building"
    assert stop_of("Did you stop?").place is None


def test_a_stop_is_read_from_the_poses_not_the_captions(memory):
    assert _yes(memory, "Did you stop?")
    answer = memory.ask("Did you stop at the red door?")
    assert answer.value.value is True and "r-000009" in [e.id for e in answer.evidence]
    fountain = memory.ask("Did you stop at the fountain?")
    assert fountain.value.value is False and "none of the 1 stop(s)" in fountain.reasoning
    # the last 20 s of the memory were walked without stopping
    assert not _yes(memory, "Did you stop in the last 20 seconds?")


def test_the_askers_stated_pose_counts_as_the_latest_one(memory):
    end = datetime.fromtimestamp(T0 + STEP * (N - 1) + 12, UTC).strftime("%Y-%m-%d %H:%M:%S")
    start = datetime.fromtimestamp(T0, UTC).strftime("%Y-%m-%d %H:%M:%S")
    stated = f"You started moving at {start}. The current time is {end} and you are located at [{_x(N - 1) + 0.4}, 0.0, 0.0]."
    assert _yes(memory, f"{stated} Are you stopped right now?")
    moved_on = stated.replace(f"[{_x(N - 1) + 0.4}", f"[{_x(N - 1) + 12.0}")
    assert not _yes(memory, f"{moved_on} Are you stopped right now?")
