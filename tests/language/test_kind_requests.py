"""A yes/no form addressed to the robot with any modal verb is a request: it asks where."""

import pytest

from metamemory.language.parse import parse_question
from metamemory.language.parse.value import Kind


@pytest.mark.parametrize("modal", ["Could", "Would", "Might", "May"])
def test_a_modal_you_question_asks_where(modal):
    assert parse_question(f"{modal} you know the whereabouts of the green kettle?").kind == Kind.POSITION


def test_a_yes_no_question_about_the_past_stays_yes_no():
    assert parse_question("Did you see a green kettle?").kind == Kind.BINARY


def test_who_holds_a_thing_asks_where_it_is():
    p = parse_question("Who stocks batteries on this floor?")
    assert (p.kind, p.target) == (Kind.POSITION, "batteries")


def test_whose_room_asks_for_a_place_and_who_did_asks_a_text_question():
    assert parse_question("Whose office has the green kettle?").kind == Kind.POSITION
    assert parse_question("Who did I meet at the door?").kind == Kind.TEXT
