"""A need the needs table's cue words miss is met by the table's need nearest in meaning."""

from __future__ import annotations

import pytest

from metamemory.agent.ask import answer_question
from metamemory.language.parse import parse_question
from metamemory.types import NOT_SEEN

CAPTIONS = [
    ((10.0, 0.0), "A charging station with several phone cables mounted on the wall."),
    ((0.0, 10.0), "A wooden bench stands under the window."),
    ((-10.0, 0.0), "A grey trash bin sits beside the door."),
    ((0.0, -10.0), "A potted plant in the corner of a quiet corridor."),
]


@pytest.fixture(scope="module")
def memory(tmp_path_factory):
    from recording_fixtures import caption_memory

    mem = caption_memory(tmp_path_factory.mktemp("needs") / "mem", CAPTIONS, "n")
    yield mem
    mem.close()


def test_a_need_in_words_the_table_lacks_is_met_by_meaning(memory):
    question = "Is there somewhere I can plug in my laptop?"
    parsed = parse_question(question)
    assert parsed.need and not parsed.alternatives  # no cue word of the table: only meaning can help
    answer = answer_question(memory, question, planner="rules")
    assert answer.position == (10.0, 0.0), answer.reasoning
    assert any("need: " in step.content and "charging station" in step.content for step in answer.trace.steps)


def test_a_need_the_table_names_keeps_its_things(memory):
    answer = answer_question(memory, "Where can I throw away this wrapper?", planner="rules")
    assert answer.position == (-10.0, 0.0), answer.reasoning
    assert not any(step.content.startswith("need: ") for step in answer.trace.steps)


def test_a_need_whose_things_the_memory_never_saw_is_not_seen(memory):
    # a printer meets the need; no caption shows one (a bench, a bin, a plant, a charging station do)
    answer = answer_question(memory, "Is there somewhere I could print a document?", planner="rules")
    assert answer.position is None and answer.reason.startswith(NOT_SEEN), answer.reasoning

