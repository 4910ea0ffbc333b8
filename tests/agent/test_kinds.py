"""The kind of answer a question asks for, from its wording (no memory)."""

from __future__ import annotations

import pytest

from metamemory.language.parse import parse_question, position_form, question_kind

PREAMBLE = (
    "You started moving at 2023-01-16 10:55:32. The current time is 2023-01-16 11:03:02 and you are "
    "located at [1.42, 2.28, -0.17]. \n "
)

CASES = {
    "time": [
        "When did I last see a fire extinguisher?",
        "when was the last time you saw my keys",
        "What time did I leave the office?",
        "At what time did you enter the kitchen",
        "How long ago did I see the bike?",
        "Since when have you been in the lobby?",
        "Sorry to bother you, but when did you last see the cat?",
        "Do you remember when I saw the red toolbox?",
        'When did I see an "EMERGENCY EXIT ONLY" marker',
        "WHEN DID I SEE A DOG",
    ],
    "duration": [
        "How long was I in the Library?",
        "For how long did I stay in the lounge?",
        "how many minutes did I spend in the kitchen",
        "How much time did I spend in the gym?",
        "How long have you been outside?",
        "Tell me how long I was in the gym.",
    ],
    "binary": [
        "Did I pass a vending machine on the way to the Gym?",
        "Have I seen a red chair?",
        "was there a dog",
        "Do you see a human picture",
        "Was the brick sidewalk busy?",
        "Are you in the building?",
        "Can I drive a car on this road?",
        "Could we sit in the lounge?",
        "Can I skate along the path you took?",
        "I wonder whether you saw a dog.",
        "I'm going from the gym to the library. Did I pass a bin?",
        "On my way to the Gym today, did I see a bin?",
    ],
    "text": [
        "What colour was the sofa?",
        "Which colour is the door?",
        "Describe the lobby.",
        "How many people were in the room?",
        "Who opened the door?",
        "Did you turn left or turn right?",
        "When you left the building, what did you see?",
        "Which way did you turn?",
    ],
    "position": [
        "Where was the red toolbox this morning?",
        "Where is the nearest vending machine?",
        "Is there a bench near the gym?",
        "Take me to the library",
        "Can you take me to the second floor?",
        "Can you tell me where the printer is?",
        "Have you seen it anywhere?",
        "Can I get water on the way?",
        "Which vending machine is closest to the gym?",
        "What's the nearest sofa to the Parking Lot?",
        "Which room has a chair, a lamp and a rug?",
        "I see a red sofa and a lamp. Where am I?",
        "How do I get to the Cafeteria?",
        "nearest bin?",
        "Is there a fire extinguisher somewhere? Where?",
    ],
}


@pytest.mark.parametrize("kind,question", [(k, q) for k, qs in CASES.items() for q in qs])
def test_kind_from_wording(kind, question):
    assert question_kind(question) == kind
    assert parse_question(question).kind == kind


@pytest.mark.parametrize(
    "question,kind",
    [
        ("When did you leave the building?", "time"),
        ("how long do you wait for entering the building?", "duration"),
        ("Did I see red sofas with people sitting on them", "binary"),
        ("What is the color of the car that passed the gate?", "text"),
        ("Where is the yellow police call pole?", "position"),
    ],
)
def test_the_stated_clock_does_not_decide_the_kind(question, kind):
    # "You started moving at ..." and "The current time is ..." are no question leads
    assert question_kind(PREAMBLE + question) == kind


@pytest.mark.parametrize(
    "question,target",
    [
        ("When did I last see a fire extinguisher?", "fire extinguisher"),
        ("How long was I in the Library?", "Library"),
        ("How long have you been outside?", "outside"),
        ("when was the last time you saw my keys", "keys"),
        ("Have I seen a red chair?", "red chair"),
        ("Did I see a bin today?", "bin"),
    ],
)
def test_a_question_asked_as_where_names_its_target(question, target):
    asked = position_form(question)
    assert asked.lower().startswith("where")
    assert parse_question(asked).target == target


def test_the_where_form_keeps_route_clauses_and_drops_the_clock():
    asked = position_form("On my way to the Gym, did I see a bin?")
    parsed = parse_question(asked)
    assert parsed.end == "Gym" and parsed.target == "bin"
    assert "2023" not in position_form(PREAMBLE + "When did you leave the building?")
    # a position question is left as it is
    assert position_form("Where is the bin?") == "Where is the bin?"
