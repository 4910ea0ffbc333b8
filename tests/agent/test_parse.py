"""The rule-based question parser: real phrasings of the three kinds, each field checked."""

from __future__ import annotations

import json
from typing import Any

import pytest

from metamemory.errors import MetamemoryError
from metamemory.language.parse import ParsedQuestion, QuestionError, parse_question, split_list
from metamemory.sim.questions import _PHRASES

EMPTY: dict[str, Any] = {
    "at": None,
    "start": None,
    "end": None,
    "landmark": None,
    "direction": None,
    "things": [],
}


def case(question: str, category: str, intent: str, target: str, **fields: Any) -> Any:
    """One expectation; every field not named must be empty."""
    return pytest.param(
        question,
        {"category": category, "intent": intent, "target": target, **EMPTY, **fields},
        id=question[:60],
    )


BASIC = [
    case("Where can I find a black bar stool?", "basic", "find", "black bar stool"),
    case("Where did I put my white ceramic cup?", "basic", "find", "white ceramic cup"),
    case("Where is the red fire extinguisher?", "basic", "find", "red fire extinguisher"),
    case("Show me the blue trash bin", "basic", "find", "blue trash bin"),
    case("Find the whiteboard", "basic", "find", "whiteboard"),
    case("Where's the bike rack?", "basic", "find", "bike rack"),
    case("Where are my keys?", "basic", "find", "keys"),
    case("Where have I seen a fire alarm?", "basic", "find", "fire alarm"),
    case("Tell me where the coffee machine is located.", "basic", "find", "coffee machine"),
    case("Can you tell me where the printer is?", "basic", "find", "printer"),
    case("Hello robot, please find the red chair.", "basic", "find", "red chair"),
    case("Find me a chair", "basic", "find", "chair"),
    case("Take me to the kitchen.", "basic", "find", "kitchen"),
    case("How do I get to the library?", "basic", "find", "library"),
    case("What is the location of the main entrance?", "basic", "find", "main entrance"),
    case("Where could the cat be?", "basic", "find", "cat"),
    case("Where is Room 423?", "basic", "find", "Room 423"),
    case("Where is the only open door in a dimly lit corridor?", "basic", "find", "only open door"),
    case("I'm looking for a red chair. Where is it?", "basic", "find", "red chair"),
    case("I lost my keys. Where are they?", "basic", "find", "keys"),
    case("Is there a sofa somewhere? Where?", "basic", "find", "sofa"),
    case(
        "I forgot where I parked my car. The license plate number is 3D93F.",
        "basic",
        "find",
        "car with license plate number 3D93F",
    ),
    # needs: the target is the need, "place to ..." with possessives dropped
    case("Where can I deposit my money?", "basic", "find", "place to deposit money"),
    case(
        "My bicycle is broken. Where can I get it repaired?", "basic", "find", "place to get bicycle repaired"
    ),
    case(
        "It's raining now. Where can I sit to take shelter from the rain?",
        "basic",
        "find",
        "place to sit to take shelter from the rain",
    ),
    case("Where can I get water?", "basic", "find", "place to get water"),
    case(
        "Where can I play Chinese chess with my friends?",
        "basic",
        "find",
        "place to play Chinese chess with friends",
    ),
    case(
        "Is there a nice spot where my girlfriend and I can sit by the window and chat?",
        "basic",
        "find",
        "nice spot to sit by the window and chat",
    ),
    case("Where can I throw away my trash?", "basic", "find", "place to throw away trash"),
    case("I'm hungry. Where can I eat?", "basic", "find", "place to eat"),
    case("Where do I go to print?", "basic", "find", "place to print"),
    case("I need to print a poster. Where should I go?", "basic", "find", "place to print a poster"),
    case("Is there a place where I can charge my phone?", "basic", "find", "place to charge phone"),
]

LOCAL = [
    case(
        "Where can I find a chair, a table and a lamp?",
        "local",
        "which_place",
        "place with chair, table and lamp",
        things=["chair", "table", "lamp"],
    ),
    case(
        "I see a red sofa and a lamp. It is quite dark here. Where am I?",
        "local",
        "where_am_i",
        "place with red sofa and lamp",
        things=["red sofa", "lamp"],
    ),
    case(
        "Can you tell me where I am? I see a sink and a mirror.",
        "local",
        "where_am_i",
        "place with sink and mirror",
        things=["sink", "mirror"],
    ),
    case(
        "Which room has a refrigerator, a microwave and a window?",
        "local",
        "which_place",
        "room with refrigerator, microwave and window",
        things=["refrigerator", "microwave", "window"],
    ),
    case(
        "Where is the room that has a sink, a kettle, and a coffee machine?",
        "local",
        "which_place",
        "room with sink, kettle and coffee machine",
        things=["sink", "kettle", "coffee machine"],
    ),
    case(
        "Where can I find an area with a sofa, a TV and a plant?",
        "local",
        "which_place",
        "area with sofa, TV and plant",
        things=["sofa", "TV", "plant"],
    ),
    case(
        "Where can I find an area with more than eight chairs?",
        "local",
        "which_place",
        "area with more than eight chairs",
        things=["more than eight chairs"],
    ),
    case(
        "Which area contains a piano as well as a guitar?",
        "local",
        "which_place",
        "area with piano and guitar",
        things=["piano", "guitar"],
    ),
    case(
        "In which room can I find a projector and a whiteboard?",
        "local",
        "which_place",
        "room with projector and whiteboard",
        things=["projector", "whiteboard"],
    ),
    case(
        "Which meeting room is the printer in?",
        "local",
        "which_place",
        "meeting room with printer",
        things=["printer"],
    ),
    case(
        "Show me the place with two sofas and a coffee table.",
        "local",
        "which_place",
        "place with two sofas and coffee table",
        things=["two sofas", "coffee table"],
    ),
    case(
        "I see a red chair, a green chair and a black sofa. Where am I?",
        "local",
        "where_am_i",
        "place with red chair, green chair and black sofa",
        things=["red chair", "green chair", "black sofa"],
    ),
    case(
        "There's a printer, a water dispenser and a whiteboard around me. Where am I?",
        "local",
        "where_am_i",
        "place with printer, water dispenser and whiteboard",
        things=["printer", "water dispenser", "whiteboard"],
    ),
    case(
        "Where am I if I can see a piano as well as a black and white rug?",
        "local",
        "where_am_i",
        "place with piano and black and white rug",
        things=["piano", "black and white rug"],
    ),
    case(
        "I can see a vending machine and two bicycles; where am I now?",
        "local",
        "where_am_i",
        "place with vending machine and two bicycles",
        things=["vending machine", "two bicycles"],
    ),
    case(
        "What's around me: a desk, a lamp and a bookshelf. Where am I?",
        "local",
        "where_am_i",
        "place with desk, lamp and bookshelf",
        things=["desk", "lamp", "bookshelf"],
    ),
    case(
        "Around me there are a red chair, a blue bin, and a sofa. What place is this?",
        "local",
        "where_am_i",
        "place with red chair, blue bin and sofa",
        things=["red chair", "blue bin", "sofa"],
    ),
]

GLOBAL = [
    case("Where is the nearest bench from where I am?", "global", "nearest", "bench"),
    case("Where can I get coffee on the way?", "global", "nearest", "place to get coffee"),
    # where the asker says they are is the start ("I'm in X", "From X, ...")
    case("I'm in Room 423. Where is the nearest printer?", "global", "nearest", "printer", start="Room 423"),
    case(
        "Where can I park my bike near the library?",
        "global",
        "near_landmark",
        "place to park bike",
        landmark="library",
    ),
    case(
        "Where can I find a bus stop between the library and the gym?",
        "global",
        "on_route",
        "bus stop",
        start="library",
        end="gym",
    ),
    case(
        "I am at [-41.5, -71.0]. Where is the nearest restroom?",
        "global",
        "nearest",
        "restroom",
        at=(-41.5, -71.0),
    ),
    case(
        "I'm currently located at [-43.91, -69.96, 0.53]. Where is the closest vending machine?",
        "global",
        "nearest",
        "vending machine",
        at=(-43.91, -69.96),
    ),
    case("my position is 3.5, -2. where is the nearest bench", "global", "nearest", "bench", at=(3.5, -2.0)),
    case("Where is the nearest bench? I am at [1, 2].", "global", "nearest", "bench", at=(1.0, 2.0)),
    case("From [3.0, -4.5], which bin is nearest?", "global", "nearest", "bin", at=(3.0, -4.5)),
    case("Where is the bench nearest to [3, 4]?", "global", "nearest", "bench", at=(3.0, 4.0)),
    # a stated position alone is context (where the asker is), not a request for the nearest one
    case("I'm at (1.5 , 2.5). Where can I buy coffee?", "basic", "find", "place to buy coffee", at=(1.5, 2.5)),
    case("Is there a vending machine nearby?", "global", "nearest", "vending machine"),
    case("Where is the closest trash bin to me?", "global", "nearest", "trash bin"),
    case(
        "Where is the vending machine on the route from the basketball court to the soccer field?",
        "global",
        "on_route",
        "vending machine",
        start="basketball court",
        end="soccer field",
    ),
    case(
        "I am currently located at [-43.91, -69.96, 0.53]. Where can I find a trash bin on my way to Room 423?",
        "global",
        "on_route",
        "trash bin",
        at=(-43.91, -69.96),
        end="Room 423",
    ),
    case(
        "I'm going from Room 423 to Room 426 for a meeting. Where can I get water?",
        "global",
        "on_route",
        "place to get water",
        start="Room 423",
        end="Room 426",
    ),
    case(
        "Where is the fire hydrant located between the two bus stops?",
        "global",
        "on_route",
        "fire hydrant",
        start="bus stop",
        end="bus stop",
    ),
    case(
        "Where is the ATM between the gym and the library?",
        "global",
        "on_route",
        "ATM",
        start="gym",
        end="library",
    ),
    case(
        "On my way to the library, where can I find a restroom?",
        "global",
        "on_route",
        "restroom",
        end="library",
    ),
    case(
        "I want to go from the gym to the library. Where can I grab a snack on the way?",
        "global",
        "on_route",
        "place to grab a snack",
        start="gym",
        end="library",
    ),
    case(
        "I'm heading to the gym. Where can I buy a drink on the way?",
        "global",
        "on_route",
        "place to buy a drink",
        end="gym",
    ),
    case(
        "Where is the water fountain along the path from the cafeteria to the dorm?",
        "global",
        "on_route",
        "water fountain",
        start="cafeteria",
        end="dorm",
    ),
    case(
        "Where is the bench beside the pond on the way from the dorm to the lab?",
        "global",
        "on_route",
        "bench",
        start="dorm",
        end="lab",
        landmark="pond",
    ),
    case(
        "Where is the refrigerator near the Department of EE?",
        "global",
        "near_landmark",
        "refrigerator",
        landmark="Department of EE",
    ),
    case("Where is the bench next to the fountain?", "global", "near_landmark", "bench", landmark="fountain"),
    case("the bench next to the fountain", "global", "near_landmark", "bench", landmark="fountain"),
    case(
        "Where is the statue in front of the library?",
        "global",
        "near_landmark",
        "statue",
        landmark="library",
    ),
    case(
        "Which vending machine is closest to the gym?",
        "global",
        "near_landmark",
        "vending machine",
        landmark="gym",
    ),
    case(
        "Where is the nearest restroom to the library?",
        "global",
        "near_landmark",
        "restroom",
        landmark="library",
    ),
    case(
        "Find a trash bin near Room 101 please.", "global", "near_landmark", "trash bin", landmark="Room 101"
    ),
    case(
        "Where is the bin near the sign that reads 'EXIT'?",
        "global",
        "near_landmark",
        "bin",
        landmark="sign that reads 'EXIT'",
    ),
    case(
        "Where is the chair next to the black and white table?",
        "global",
        "near_landmark",
        "chair",
        landmark="black and white table",
    ),
    case(
        "Where is the nearest chair west of the kitchen?",
        "global",
        "direction",
        "chair",
        landmark="kitchen",
        direction="west",
    ),
    case(
        "Find the bin to the north of the gym",
        "global",
        "direction",
        "bin",
        landmark="gym",
        direction="north",
    ),
    case(
        "Which trash can is on the east side of the gym?",
        "global",
        "direction",
        "trash can",
        landmark="gym",
        direction="east",
    ),
    case(
        "Where is the vending machine closest to the west side of the court?",
        "global",
        "direction",
        "vending machine",
        landmark="court",
        direction="west",
    ),
    case(
        "Which bin is closest to the Kitchen on its south side?",
        "global",
        "direction",
        "bin",
        landmark="Kitchen",
        direction="south",
    ),
    case(
        "I need a bin west of the Kitchen. Where is the nearest one?",
        "global",
        "direction",
        "bin",
        landmark="Kitchen",
        direction="west",
    ),
    case(
        "I am standing at (-3.2, 4.75, 1.0) right now. Which bin is north-west of the cafe?",
        "global",
        "direction",
        "bin",
        at=(-3.2, 4.75),
        landmark="cafe",
        direction="north-west",
    ),
    case(
        "Where is the bench in the northeastern part of the campus?",
        "global",
        "direction",
        "bench",
        landmark="campus",
        direction="north-east",
    ),
    case(
        "From the library, where is the nearest ATM to the east?",
        "global",
        "direction",
        "ATM",
        start="library",
        direction="east",
    ),
    case(
        "I'm at [1,2]. Is there a toilet to the south?",
        "global",
        "direction",
        "toilet",
        at=(1.0, 2.0),
        direction="south",
    ),
    case("Where is the westernmost bench?", "global", "direction", "bench", direction="west"),
]

EDGE = [
    case("WHERE CAN I FIND A BLACK BAR STOOL", "basic", "find", "black bar stool"),
    case("   where   is  the   red   chair  ", "basic", "find", "red chair"),
    case("where is the blue sofa", "basic", "find", "blue sofa"),
    case("I am at [ -1.25 ,  3 ]. where is the nearest sink", "global", "nearest", "sink", at=(-1.25, 3.0)),
    case("I am at [10, 20, 0.5]. Where is the closest exit?", "global", "nearest", "exit", at=(10.0, 20.0)),
    case("My position is x=3, y=-4. Where is the sofa?", "basic", "find", "sofa", at=(3.0, -4.0)),
    case(
        "I\u2019m at [\u22125.5, 2]. Where\u2019s the nearest bin?",
        "global",
        "nearest",
        "bin",
        at=(-5.5, 2.0),
    ),
    case("Where is the bin near the East Gate?", "global", "near_landmark", "bin", landmark="East Gate"),
    case("blah blah", "basic", "find", "blah blah"),
    case("Where are the chairs and tables?", "basic", "find", "chairs and tables"),  # two items: one find
    case("I'm in a hurry. Where is the toilet?", "basic", "find", "toilet"),  # not a named place
    case("What about the red chair?", "basic", "find", "red chair"),
]


@pytest.mark.parametrize(("question", "expected"), BASIC + LOCAL + GLOBAL + EDGE)
def test_parse(question: str, expected: dict[str, Any]) -> None:
    p = parse_question(question)
    got = {k: getattr(p, k) for k in expected}
    assert got == expected
    assert p.text == question


def test_to_json_round_trips_through_json() -> None:
    p = parse_question("I am at [1.5, -2]. Where is the bin on my way to the library?")
    d = json.loads(json.dumps(p.to_json()))
    assert d["at"] == [1.5, -2.0]
    assert d["intent"] == "on_route" and d["end"] == "library"
    assert set(d) == {f for f in ParsedQuestion.__dataclass_fields__}


@pytest.mark.parametrize("bad", ["", "   ", "?!", None, 42])
def test_empty_or_non_text_question_is_a_clear_error(bad: Any) -> None:
    with pytest.raises(QuestionError) as info:
        parse_question(bad)
    assert isinstance(info.value, MetamemoryError)
    assert "question" in str(info.value)


@pytest.mark.parametrize(
    "question",
    ["Hmm", "?? what ??", "and then", "Where", "to the north", "I am at [1, 2].", "it", "1, 2", "[1, 2]"],
)
def test_unknown_phrasing_never_crashes_and_names_something(question: str) -> None:
    p = parse_question(question)
    assert p.target and p.target.strip()
    assert p.category in ("basic", "local", "global")


@pytest.mark.parametrize(
    ("text", "items"),
    [
        ("a red chair, a green chair and a black sofa", ["red chair", "green chair", "black sofa"]),
        ("a sink, a kettle, and a mug", ["sink", "kettle", "mug"]),
        ("a desk as well as a lamp", ["desk", "lamp"]),
        ("both a fridge and a black and white rug", ["fridge", "black and white rug"]),
        ("a plant", ["plant"]),
        ("a locker, a bench and a barrier all together", ["locker", "bench", "barrier"]),
        ("two sofas and more than eight chairs", ["two sofas", "more than eight chairs"]),
    ],
)
def test_split_list(text: str, items: list[str]) -> None:
    assert split_list(text) == items


def test_generated_simulator_phrasings_parse_to_their_kind() -> None:
    """Every template of the simulated question generator maps to the intent its answer assumes."""
    fill = {
        "noun": "red chair", "a_noun": "a red chair", "kind": "bin", "a_kind": "a bin", "x": 3.0, "y": -4.5,
        "objects": "a red chair, a blue bin and a sofa", "a": "the Library", "b": "Room 101",
        "landmark": "the sign that reads 'EXIT'", "direction": "west",
    }  # fmt: skip
    intents = {
        "attribute": "find", "unique_kind": "find", "room_by_objects": "which_place", "where_am_i": "where_am_i",
        "nearest_from_point": "nearest", "on_route": "on_route", "near_landmark": "near_landmark",
        "direction_of_landmark": "direction",
    }  # fmt: skip
    for template, phrasings in _PHRASES.items():
        for phrasing in phrasings:
            p = parse_question(phrasing.format(**fill))
            assert p.intent == intents[template], phrasing
            if p.intent in ("where_am_i", "which_place"):
                assert p.things == ["red chair", "blue bin", "sofa"], phrasing
            elif template in ("attribute", "unique_kind"):
                assert p.target in ("red chair", "bin"), phrasing
            else:
                assert p.target == "bin", phrasing
            if p.intent == "on_route":
                assert (p.start, p.end) == ("Library", "Room 101"), phrasing
            if p.intent in ("near_landmark", "direction"):
                assert p.landmark == "sign that reads 'EXIT'", phrasing
            if p.intent == "direction":
                assert p.direction == "west", phrasing
            if p.intent == "nearest":
                assert p.at == (3.0, -4.5), phrasing
