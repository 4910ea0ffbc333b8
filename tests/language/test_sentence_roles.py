"""Which sentence asks and what its words are, one hand-made example per feature (none of these is
a question of a benchmark suite): the sentence with a question mark asks, a list named before
"which room is that" is a local question, relative-position nouns are no things, a noun's "'s"
before a non-noun is "is", needs in other shapes, and a need's named thing."""

from __future__ import annotations

import pytest

from metamemory.language.parse import parse_question
from metamemory.language.words import normalise


def test_the_sentence_with_a_question_mark_sets_the_kind() -> None:
    assert parse_question("Where is the stapler? Have a nice evening.").kind == "position"
    assert parse_question("Did I leave the stapler in the lab?").kind == "binary"


def test_the_sentence_with_a_question_mark_names_the_target() -> None:
    parsed = parse_question("Where is the kettle? I need to boil some water.")
    assert parsed.target == "kettle" and parsed.need is None


@pytest.mark.parametrize(
    "question,things",
    [
        ("A lamp, a rug and a piano are all together somewhere. Where's that?", ["lamp", "rug", "piano"]),
        ("Some lab keeps a microscope and a red stool. Which lab is it?", ["microscope", "red stool"]),
        ("a green rug under a desk with a lamp on it, what room is that", ["green rug", "desk", "lamp"]),
    ],
)
def test_things_named_before_which_place_is_that(question: str, things: list[str]) -> None:
    parsed = parse_question(question)
    assert parsed.intent == "which_place" and parsed.things == things


def test_a_thing_named_before_which_room_is_it_in_is_the_target() -> None:
    assert parse_question("the blue mug, which room is it in").target == "blue mug"


def test_a_where_question_after_a_list_needs_words_saying_together() -> None:
    # without "together" the list is context and "that" points back to a thing
    assert parse_question("I saw a lamp and a rug. Where's that?").intent != "which_place"


def test_nouns_of_relative_position_are_no_things() -> None:
    parsed = parse_question("To my left there's a red chair, on the other side a printer. Where am I?")
    assert parsed.things == ["red chair", "printer"]


def test_a_place_word_in_a_list_is_no_thing() -> None:
    parsed = parse_question("Show me the area where a kiosk, a lamp and a red bin are all together")
    assert parsed.things == ["kiosk", "lamp", "red bin"]


@pytest.mark.parametrize(
    "text,expected",
    [
        ("Which mug's nearest?", "Which mug is nearest?"),
        ("the kettle's still there", "the kettle is still there"),
        ("the kettle's lid", "the kettle's lid"),  # a possessive stays
    ],
)
def test_a_nouns_s_before_a_non_noun_is_is(text: str, expected: str) -> None:
    assert normalise(text) == expected


@pytest.mark.parametrize(
    "question,need",
    [
        ("what do I use to open a bottle", "open a bottle"),  # asks for a thing: a where question
        ("Somewhere quiet to read?", "read"),
        ("any spot we could charge a laptop", "charge a laptop"),
    ],
)
def test_needs_in_other_shapes(question: str, need: str) -> None:
    parsed = parse_question(question)
    assert parsed.kind == "position" and parsed.need == need


def test_a_need_that_names_where_it_is_met_asks_for_that_thing() -> None:
    assert parse_question("Can I buy a drink from a kiosk?").target == "kiosk"


def test_a_things_colour_reaches_what_stands_for_it() -> None:
    assert parse_question("Where is the green fridge?").alternatives == ["green refrigerator"]


def test_a_list_inside_a_reduced_relative_is_not_the_target() -> None:
    assert parse_question("where's the lamp standing by a desk and a chair").target == "lamp"


def test_asking_where_a_thing_used_to_be_is_a_feature_of_the_parse() -> None:
    assert parse_question("Where was the kettle before?").before
    assert not parse_question("Where is the kettle now?").before


def test_the_thing_a_need_names_is_searched_first() -> None:
    parsed = parse_question("where can I grab a snack from a kiosk")
    assert parsed.target == "kiosk" and parsed.alternatives[0] == "kiosk"
