"""The places a question names and their parts, read from the words that govern them
(:mod:`metamemory.language.parse.places`), and what the parser makes of them. Hand-made examples,
one feature each; none is a question of a benchmark suite."""

from __future__ import annotations

import pytest

from metamemory.language.parse import parse_question
from metamemory.language.parse.places import Role, mentions, read_places


def _roles(sentence: str, asking: bool = True) -> dict[str, Role]:
    return {m.text: m.role for m in mentions(sentence, asking=asking, lower=False)}


@pytest.mark.parametrize(
    "sentence,expected",
    [
        ("setting out from Lab 7 and ending at the North Hall", {"Lab 7": Role.ORIGIN, "North Hall": Role.DESTINATION}),
        ("Leaving the Music Wing for the Old Gate", {"Music Wing": Role.ORIGIN, "Old Gate": Role.DESTINATION}),
        ("Pier 4 to the Boat House: which kiosk", {"Pier 4": Role.ORIGIN, "Boat House": Role.DESTINATION}),
        ("which lamp is the shortest walk from Hall 9", {"Hall 9": Role.NEAR}),
        ("the kiosk relative to the Boat House", {"Boat House": Role.NEAR}),
        ("the lamp in the Music Wing, where is it", {"Music Wing": Role.CONTAINER}),
        ("I'm in the Music Wing, where is a lamp", {"Music Wing": Role.ORIGIN}),
    ],
)
def test_a_place_takes_its_part_from_the_word_that_governs_it(sentence, expected):
    assert _roles(sentence) == expected


def test_a_place_in_a_context_sentence_is_where_the_asker_is():
    assert _roles("Stuck in Hall 9 with a leaking pen", asking=False) == {"Hall 9": Role.ORIGIN}


def test_a_capitalised_first_word_is_no_name_of_its_own():
    # "Smoke", "Standing", "After" open the sentence; the names are what follows them
    assert _roles("Smoke in the Music Wing", asking=False) == {"Music Wing": Role.ORIGIN}
    assert set(_roles("After Lab 7 I go to the North Hall")) == {"Lab 7", "North Hall"}
    assert set(_roles("Walking Lab 7 -> North Hall")) == {"Lab 7", "North Hall"}


def test_between_two_places_is_a_route():
    found = read_places("any kiosk between leaving Lab 7 and reaching the North Hall", [])
    assert (found.start, found.end) == ("Lab 7", "North Hall")


def test_lower_case_places_are_read_after_their_cue():
    found = read_places("en route from west lawn to the boat house, where is a kiosk", [])
    assert (found.start, found.end) == ("west lawn", "boat house")


def test_a_compass_word_ending_in_est_is_no_superlative():
    # "west walk" is no "shortest walk": "to" after it is where the asker goes
    found = read_places("en route from west walk to the boat house", [])
    assert found.end == "boat house" and not found.measured


@pytest.mark.parametrize(
    "question,start,end",
    [
        ("Starting at Lab 7, ending at the North Hall: is there a kiosk I'd pass?", "Lab 7", "North Hall"),
        ("I'm off to the North Hall, setting out from Lab 7. Which kiosk is along my path?", "Lab 7", "North Hall"),
        ("Making my way to Hall 9 out of Lab 7; grab a lamp on the way - where's one?", "Lab 7", "Hall 9"),
    ],
)
def test_an_origin_and_a_destination_around_another_thing_make_a_route(question, start, end):
    q = parse_question(question)
    assert (q.intent.value, q.start, q.end) == ("on_route", start, end)
    assert q.target in ("kiosk", "lamp")


@pytest.mark.parametrize(
    "question,landmark",
    [
        ("Tell me the kiosk with the least distance from Hall 9.", "Hall 9"),  # measured from a place
        ("The Boat House's closest kiosk - where is it?", "Boat House"),  # a possessive before a superlative
    ],
)
def test_a_superlative_about_a_place_asks_for_the_nearest_to_it(question, landmark):
    q = parse_question(question)
    assert (q.target, q.landmark, q.nearest) == ("kiosk", landmark, True)


def test_where_the_asker_is_is_the_origin_of_nearest():
    q = parse_question("Currently in Hall 9 and I need to toss this - which bin is closest?")
    assert (q.target, q.start, q.nearest) == ("bin", "Hall 9", True)


def test_an_indefinite_thing_near_where_the_asker_is_is_the_nearest_one():
    q = parse_question("There's a spill in the Music Wing! Where's a mop?")
    assert (q.target, q.start, q.nearest) == ("mop", "Music Wing", True)
    assert not parse_question("There's a spill in the Music Wing! Where's the mop?").nearest


def test_a_place_the_asker_goes_to_stays_the_target_when_nothing_else_is_asked():
    assert parse_question("Directions to the Boat House, thanks").target == "Boat House"


def test_a_clause_rule_s_place_gets_its_whole_name():
    q = parse_question("Standing in the Department of Art lobby. Closest kiosk from here?")
    assert q.start == "Department of Art"
