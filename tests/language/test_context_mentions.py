"""What a question says around its asking clause: one hand-made example per feature.

Superlatives of nearness by their structure, "what" / "name" asking for a place, a dash as a
clause break, the things other sentences (and quotations) name as candidates for grounding,
a stated place with an indefinite thing asking for the nearest, no pronoun as a landmark.
"""

from __future__ import annotations

import pytest

from metamemory.language.parse import parse_question
from metamemory.language.words import asks_nearest


@pytest.mark.parametrize(
    "text,nearest",
    [
        ("Which printer can I reach quickest?", True),  # the superlative of an adjective of nearness
        ("Which locker means the least trek for me?", True),  # a least-word before a word of how far
        ("the kiosk that is least far away", True),
        ("the bin at the smallest distance from the lab", True),
        ("What is the tallest tree?", False),  # a superlative, but not of nearness
        ("Where is the furthest kiosk?", False),
        ("Where did I spot the last kiosk?", False),
    ],
)
def test_a_superlative_of_nearness_asks_for_the_nearest(text: str, nearest: bool) -> None:
    assert asks_nearest(text) is nearest


def test_what_or_name_of_a_place_asks_where() -> None:
    assert parse_question("What part of the building is this?").kind == "position"
    assert parse_question("Name the corner where the blue scooter was left.").kind == "position"
    assert parse_question("What is inside the locker room?").kind == "text"  # asks what, not which place


def test_a_place_asked_for_with_things_seen_is_a_which_place_question() -> None:
    q = parse_question("Standing by a green lamp and a grey stool, what part of the building is this?")
    assert q.intent == "which_place" and q.things == ["green lamp", "grey stool"]


def test_a_dash_breaks_clauses_for_the_kind() -> None:
    q = parse_question("Busy day, is not it. Grandma waits by the orange kiosk — where is that kiosk?")
    assert q.kind == "position"


def test_other_sentences_and_quotations_name_fallback_things() -> None:
    quoted = parse_question("Her note said 'under the green umbrella' and nothing else. Where could that be?")
    assert "green umbrella" in quoted.mentions
    placed = parse_question("I am supposed to find my cousin beside the orange kiosk, where is that?")
    assert placed.mentions[:1] == ["orange kiosk"]  # a thing the asking clause places its target by
    named = parse_question("Any grey lamp in the gym?")
    assert named.mentions == []  # a place named is no thing to fall back to
    coloured = parse_question("I dropped my glove on the red bench. Could you point me to it?")
    assert "red bench" in coloured.mentions + [coloured.target]  # a coloured landmark is a thing


def test_a_stated_place_and_an_indefinite_thing_ask_for_the_nearest() -> None:
    q = parse_question("I'm waiting in Room 318 with a leaking pen. Where's a sink?")
    assert q.start == "Room 318" and q.nearest
    assert not parse_question("I'm in the Studio. Where is the green lamp?").nearest  # that one lamp


def test_a_clause_after_nearby_is_no_landmark() -> None:
    q = parse_question("Is there a kettle nearby we could borrow from?")
    assert q.landmark is None and q.target == "kettle"


def test_a_question_fragment_asking_for_the_nearest_is_the_question() -> None:
    q = parse_question("I want the least trek to recharge. Closest socket?")
    assert q.target == "socket" and q.nearest


def test_a_place_that_says_nowhere_leaves_the_landmark_to_the_next_clause() -> None:
    q = parse_question("Is a stapler kicking around somewhere near Room 402?")
    assert q.landmark == "Room 402"


def test_a_direction_from_where_the_asker_comes_starts_there() -> None:
    q = parse_question("Walking north out of the Atrium with a soda can. Any recycling bin that way?")
    assert q.direction == "north" and q.start == "Atrium"


def test_do_they_have_asks_where_one_is() -> None:
    assert parse_question("Does anyone have a spare charger around the Studio?").kind == "position"
    assert parse_question("Did they repaint the bench?").kind == "binary"


def test_a_place_is_no_thing_to_fall_back_to() -> None:
    from metamemory.language.parse.structure import names_place

    assert names_place("campus") and names_place("Room 546") and names_place("the EE Pantry")
    assert not names_place("blue sofa") and not names_place("vending machine")


def test_things_listed_before_a_which_corner_question_are_seen_together() -> None:
    q = parse_question("Purple scooter at my feet, a lamp, and a stool. Which corner of the campus am I in?")
    assert q.intent == "which_place" and q.things == ["Purple scooter", "lamp", "stool"]  # no feet
    single = parse_question("did you ever spot a green kettle at all. which hall")
    assert single.intent != "which_place"  # one thing seen, no list


def test_a_dash_ends_a_sentence_unless_what_follows_names_nothing() -> None:
    from metamemory.language.parse.common import sentences

    assert sentences("My arms ache after the gym class — closest sofa please?") == [
        "My arms ache after the gym class",
        "closest sofa please?",
    ]
    assert sentences("Library's nearest kiosk — where is it?") == ["Library's nearest kiosk — where is it?"]
    assert parse_question("My arms ache after the gym class — closest sofa please?").target == "sofa"


def test_a_hyphenated_compound_reads_as_the_captions_write_it() -> None:
    from metamemory.language.words import normalise

    assert normalise("where is the nearest wi-fi router?") == "where is the nearest wi fi router?"
    assert normalise("I'm at x=-15, y=20") == "I am at x=-15, y=20"  # a minus sign stays
