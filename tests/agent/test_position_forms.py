"""A stated position in any common written form, and the numbers that are not a position."""

from __future__ import annotations

import pytest

from metamemory.language.parse import extract_position, parse_question


@pytest.mark.parametrize(
    ("text", "xy"),
    [
        ("I am at 12, -4", (12.0, -4.0)),
        ("at 12, -4", (12.0, -4.0)),
        ("(12,-4)", (12.0, -4.0)),
        ("[12, -4, 0.5]", (12.0, -4.0)),
        ("x 12 y -4", (12.0, -4.0)),
        ("x=12, y=-4", (12.0, -4.0)),
        ("x: 12 y: -4", (12.0, -4.0)),
        ("X=12 Y=-4", (12.0, -4.0)),
        ("x=1.5,y=-2,z=0.3", (1.5, -2.0)),
        ("coordinates 12 -4", (12.0, -4.0)),
        ("coords: 12.5/-4", (12.5, -4.0)),
        ("position 12 -4", (12.0, -4.0)),
        ("12,-4", (12.0, -4.0)),
        ("I'm at 12 -4", (12.0, -4.0)),
        ("I am at +12 -4.5", (12.0, -4.5)),
        ("we are at .5; 7", (0.5, 7.0)),
        ("I am at [ -1.25 ,  3 ]", (-1.25, 3.0)),
        ("coords: 2000/1500", (2000.0, 1500.0)),  # no day or month: not a date
    ],
)
def test_each_written_form_is_a_position(text: str, xy: tuple[float, float]) -> None:
    assert extract_position(text)[0] == xy


@pytest.mark.parametrize(
    "text",
    [
        "I am at 12, -4",
        "I'm at 12 -4",
        "I am standing at 3 4",
        "my position is x: 1 y: 2",
        "coordinates 12 -4",
        "my coords are (1, 2)",
        "From 3/4, which bin is nearest?",
        "[25, 5] is where I am",
    ],
)
def test_introduced_as_the_speakers_position_it_is_stated_and_cut(text: str) -> None:
    at, rest, stated = extract_position(text)
    assert at is not None and stated
    assert not any(c.isdigit() for c in rest), rest


@pytest.mark.parametrize(
    ("text", "rest"),
    [
        ("Where is the bench nearest to [3, 4]?", "Where is the bench nearest to my position?"),
        ("Which bin is closest to x=3, y=4?", "Which bin is closest to my position?"),
        ("the bin nearest to point 3 4", "the bin nearest to my position"),
        ("the bin nearest to 3,4", "the bin nearest to my position"),
    ],
)
def test_a_coordinate_not_introduced_as_the_speakers_becomes_my_position(text: str, rest: str) -> None:
    at, got, stated = extract_position(text)
    assert at is not None and not stated
    assert got == rest


def test_a_stated_position_wins_over_an_earlier_bare_one() -> None:
    at, _, stated = extract_position("Is [1, 2] closer than the door? I am at [5, 6].")
    assert (at, stated) == ((5.0, 6.0), True)


def test_a_count_after_a_three_number_run_leaves_the_first_two() -> None:
    assert extract_position("I am at 12, -4, 5 minutes ago")[0] == (12.0, -4.0)


def test_a_name_or_time_before_the_position_does_not_hide_it() -> None:
    assert extract_position("Room 221 is far. I am at 2, 3.")[0] == (2.0, 3.0)
    assert extract_position("At 10:30 I was at 7, 8")[0] == (7.0, 8.0)


NOT_POSITIONS = {
    "room or building names": [
        "Where is Room 221?",
        "Building 3",
        "Hall 2, 3rd floor",
        "the lab in room 4-12",
        "between rooms 12, 14",
        "at gate 3 4",
        "on level 2, 3",
    ],
    "times and dates": [
        "I was there at 10:30",
        "at 3 pm",
        "between 3, 4 pm",
        "at 3, 4 o'clock",
        "5 minutes ago",
        "10, 15 minutes ago",
        "on 2023-01-16 10:05",
        "on 16/01/2023",
        "on 12/4/23",
        "at Jan 12, 2023",
    ],
    "counts": [
        "I saw 2 chairs",
        "three or 4 benches",
        "I have seen 2, 3 times",
        "2, 3 chairs",
        "at 1,000 chairs",
        "items 1, 2, 3, 4",
        "at 1, 2 and 3",
    ],
    "distances": ["within 10 m", "5 meters", "10, 20 metres away", "at 3, 4 km"],
    "ordinals": ["the 3rd bin", "on the 2nd floor"],
    "codes and labels": [
        "plate 3D93F",
        'the sign that reads "12, 4"',
        "the sign that reads '12 4'",
        "plate 12, 34",
        "the B2, 3 bus",
        "a 3 x 4 board",
    ],
    "bare numbers with spaces only": ["I saw 12 4", "the 3 4"],
    "absurd or malformed values": ["I am at 1e9, 3", "I am at 2000000, 3", "I am at 3, . 5", "y=3, x=4"],
}


@pytest.mark.parametrize(
    "text", [pytest.param(t, id=f"{family}: {t}") for family, ts in NOT_POSITIONS.items() for t in ts]
)
def test_numbers_that_name_something_else_are_not_a_position(text: str) -> None:
    assert extract_position(text) == (None, text, False)


def test_the_parser_reads_a_new_form_into_at() -> None:
    p = parse_question("I'm at x: 12 y: -4. Where is the nearest bench?")
    assert p.at == (12.0, -4.0) and p.intent == "nearest" and p.target == "bench"


def test_the_parser_keeps_a_room_number_as_the_place() -> None:
    p = parse_question("Where can I find a trash bin on my way to Room 423?")
    assert p.at is None and p.end == "Room 423"
