"""A list of things seen together keeps the things the memory's captions speak of: words the list
took in that name nothing the memory saw ("in the clip you took") are left out, and a thing's
trailing words no caption uses are cut. Hand-made memory and questions."""

from __future__ import annotations

import pytest

from metamemory.agent.ask import answer_question

CAPTIONS = [
    ((0.0, 0.0), "A hallway with a potted fern."),
    ((40.0, 0.0), "A lounge with a red armchair and a tall lamp."),
    ((40.0, 3.0), "A lounge with a tall lamp and a wooden crate."),
    ((80.0, 0.0), "A workshop with a wooden crate and a drill press."),
    ((80.0, 3.0), "A workshop with a red armchair."),
]


@pytest.fixture(scope="module")
def memory(tmp_path_factory):
    from recording_fixtures import caption_memory

    memory = caption_memory(tmp_path_factory.mktemp("listed") / "mem", CAPTIONS, "rec")
    yield memory
    memory.close()


def test_words_of_the_telling_are_left_out_of_the_list(memory):
    answer = answer_question(
        memory, "Remember the red armchair, the tall lamp and a crate next to one another in the clip you took? Which room is it?", planner="rules"
    )
    notes = " ".join(str(s.content) for s in answer.trace.steps)
    assert "the listed things the captions speak of" in notes
    assert answer.position is not None and abs(answer.position[0] - 40.0) < 5


def test_a_list_of_things_the_memory_saw_is_kept_whole(memory):
    answer = answer_question(memory, "Which room has a wooden crate and a drill press?", planner="rules")
    notes = " ".join(str(s.content) for s in answer.trace.steps)
    assert "the listed things the captions speak of" not in notes
    assert answer.position is not None and abs(answer.position[0] - 80.0) < 5


def test_a_thing_said_with_an_article_stays_even_if_never_seen(memory):
    # "a harp" is a thing the asker says is there: kept for the memory's support to judge
    answer = answer_question(memory, "Which room has a harp, a wooden crate and a drill press?", planner="rules")
    notes = " ".join(str(s.content) for s in answer.trace.steps)
    assert "the listed things the captions speak of" not in notes
