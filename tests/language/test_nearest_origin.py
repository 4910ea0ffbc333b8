"""Where a nearest question measures from when it states no origin, and nearness said by order
("which would I reach first") or by an adverb's superlative ("soonest"). Hand-made examples."""

from metamemory.language.parse import parse_question
from metamemory.language.words import asks_nearest


def test_the_one_place_a_question_names_is_its_origin_even_without_a_governing_word():
    p = parse_question("Room 17 is freezing; which heater is closest?")
    assert (p.target, p.start, p.nearest) == ("heater", "Room 17", True)


def test_a_lower_case_numbered_room_in_the_same_sentence():
    p = parse_question("working in lab 9 today, where is the nearest stapler?")
    assert (p.target, p.start, p.nearest) == ("stapler", "lab 9", True)


def test_a_lone_acronym_is_no_origin():
    p = parse_question("The map is in metres, not NATO grid. Which heater is closest?")
    assert p.start is None and p.nearest


def test_two_places_and_none_the_asker_is_in_give_no_origin():
    p = parse_question("Tom likes the Atrium and Sara the Annex. Which heater is closest?")
    assert p.start is None


def test_first_reached_is_the_nearest_but_first_seen_is_an_order():
    assert asks_nearest("which lamp would I reach first")
    assert asks_nearest("which lamp will we pass first")
    assert not asks_nearest("which lamp did I see first")


def test_an_adverbs_superlative_of_nearness():
    assert asks_nearest("which lamp could I get to soonest")
    assert not asks_nearest("which lamp is the brightest")


def test_an_ordinal_names_no_thing():
    p = parse_question("Heading out of the Annex now; among the lockers, which one will I pass first?")
    assert p.target == "locker" and p.start == "Annex" and p.nearest


def test_that_spot_after_a_stated_position_is_the_position_not_a_landmark():
    p = parse_question("I stand at 3, 4 at the moment; the lamp closest to that spot, please?")
    assert p.at == (3.0, 4.0) and p.landmark is None and p.nearest


def test_an_infinitive_after_on_the_way_is_no_destination():
    p = parse_question("Breakfast at the Atrium, then on towards Room 12: I want a bin on the way to toss my cup")
    assert (p.target, p.start, p.end) == ("bin", "Atrium", "Room 12")


def test_near_it_is_near_the_last_thing_the_context_names():
    p = parse_question("I parked my scooter by the red kiosk. Is there a bin near it?")
    assert (p.target, p.landmark) == ("bin", "red kiosk")


def test_near_that_before_a_noun_is_no_pronoun():
    p = parse_question("I have a class in Room 12 and no pen. Which locker is closest to that room?")
    assert p.landmark != "pen"


def test_contractions_typed_without_apostrophes():
    from metamemory.language.words import normalise

    assert normalise("whats near, theres a bin, dont go, its lid") == "what is near, there is a bin, do not go, its lid"
    assert normalise("im here") == "i am here"  # the asker's own case: no capital, so none for names either


def test_a_lower_case_asker_on_a_lower_case_place():
    p = parse_question("im wandering along the river walk, nearest kiosk to me?")
    assert (p.target, p.start, p.nearest) == ("kiosk", "river walk", True)


def test_a_superlative_of_nearness_is_the_relation_not_part_of_the_thing():
    p = parse_question("From the Atrium, the quickest kiosk to get to?")
    assert (p.target, p.start, p.nearest) == ("kiosk", "Atrium", True)
