"""Regression: a position stated in a NaVQA-style question is context, not a request for the nearest.

Every NaVQA question says where the robot is ("... you are located at [x, y, z]. Where is the yellow
police call pole?"). The planner once read that as "the nearest", and with no image check it took
the nearest unverified memory over the one whose caption plainly describes the thing.
"""

from __future__ import annotations

import pytest

from metamemory.agent.ask import answer_question

CAPTIONS = [
    ((-22.0, 37.0), "The robot moves along a brick walkway lined with trees. Lamp posts stand on both sides."),
    ((-25.0, 40.0), "A wide courtyard with benches. Students walk past a glass facade."),
    ((-75.8, 93.4), "1. **Objects**: There is a bright yellow emergency call box labeled POLICE HELP by the path.\n"
     "2. **People**: No one is around."),
    ((-60.0, 196.0), "A statue of rectangular blocks stands in the middle of the courtyard."),
]
QUESTION = (
    "You started moving at 2023-01-16 10:50:05. The current time is 2023-01-16 11:02:08 and you are "
    "located at [-22.67, 37.41, -1.5]. \n Where is the yellow police call pole?"
)


@pytest.fixture(scope="module")
def caption_memory(tmp_path_factory):
    from recording_fixtures import caption_memory as build

    memory = build(tmp_path_factory.mktemp("navqa") / "mem", CAPTIONS, "seq")
    yield memory
    memory.close()


def test_the_described_thing_wins_over_the_memory_next_to_the_asker(caption_memory):
    answer = answer_question(caption_memory, QUESTION, planner="rules")  # no VLM: caption checks
    assert answer.position == (-75.8, 93.4), answer.reasoning
    assert "verified by caption" in answer.reasoning
    # the stated position still starts the route
    assert answer.route_start is not None and answer.route_start.source == "question"


def test_asking_for_the_nearest_does_bring_distance_in(caption_memory):
    question = "I am at [-22.67, 37.41]. Where is the nearest bench?"
    answer = answer_question(caption_memory, question, planner="rules")
    assert answer.position == (-25.0, 40.0)
