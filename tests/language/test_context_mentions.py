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
        ("Which bin can I reach fastest?", True),  # the superlative of an adjective of nearness
        ("Which bench is the least walk?", True),  # a least-word before a word of how far
        ("which first aid kit is the least far from there", True),
        ("whichever is the minimum distance from the Gym", True),
        ("What is the biggest room?", False),  # a superlative, but not of nearness
        ("Where is the furthest bench?", False),
        ("Where did I see the last bench?", False),
    ],
)
def test_a_superlative_of_nearness_asks_for_the_nearest(text: str, nearest: bool) -> None:
    assert asks_nearest(text) is nearest


def test_what_or_name_of_a_place_asks_where() -> None:
    assert parse_question("What part of campus is this?").kind == "position"
    assert parse_question("Name the spot where the red car is parked.").kind == "position"
    assert parse_question("What is in the storage room?").kind == "text"  # asks what, not which place


def test_a_place_asked_for_with_things_seen_is_a_which_place_question() -> None:
    q = parse_question("Looking at a red ball and a brown bench right now, what part of campus is this?")
    assert q.intent == "which_place" and q.things == ["red ball", "brown bench"]


def test_a_dash_breaks_clauses_for_the_kind() -> None:
    q = parse_question("Lovely day, is not it. I am to meet her by the white car — where is that parked?")
    assert q.kind == "position"


def test_other_sentences_and_quotations_name_fallback_things() -> None:
    quoted = parse_question("My buddy texted 'meet at the red sofa' and her phone died. Any idea where she means?")
    assert "red sofa" in quoted.mentions
    placed = parse_question("I was told to meet my tutor by the white car, where is that?")
    assert placed.mentions[:1] == ["white car"]  # a thing the asking clause places its target by
    named = parse_question("Any yellow bookshelf in the library?")
    assert named.mentions == []  # a place named is no thing to fall back to
    coloured = parse_question("I left my scarf on the blue sofa. Could you point me to it?")
    assert "blue sofa" in coloured.mentions + [coloured.target]  # a coloured landmark is a thing


def test_a_stated_place_and_an_indefinite_thing_ask_for_the_nearest() -> None:
    q = parse_question("I'm sitting in Room 624 with used tissues. Where's a bin?")
    assert q.start == "Room 624" and q.nearest
    assert not parse_question("I'm in the Library. Where is the red sofa?").nearest  # that one sofa


def test_a_clause_after_nearby_is_no_landmark() -> None:
    q = parse_question("Is there a microwave nearby I could pop out to?")
    assert q.landmark is None and q.target == "microwave"


def test_a_question_fragment_asking_for_the_nearest_is_the_question() -> None:
    q = parse_question("I would like the least walking to refill my flask. Closest dispenser?")
    assert q.target == "dispenser" and q.nearest


def test_a_place_that_says_nowhere_leaves_the_landmark_to_the_next_clause() -> None:
    q = parse_question("Is there a keycard lying around somewhere close to Room 143?")
    assert q.landmark == "Room 143" and q.target == "keycard"


def test_a_direction_from_where_the_asker_comes_starts_there() -> None:
    q = parse_question("Heading east out of Room 643 with a bag of rubbish. Any bin on that side?")
    assert q.direction == "east" and q.start == "Room 643"


def test_do_they_have_asks_where_one_is() -> None:
    assert parse_question("Do they have any snack machines around the CS Lounge?").kind == "position"
    assert parse_question("Did they move the sofa?").kind == "binary"


def test_a_place_is_no_thing_to_fall_back_to() -> None:
    from metamemory.language.parse.structure import names_place

    assert names_place("campus") and names_place("Room 546") and names_place("the EE Pantry")
    assert not names_place("blue sofa") and not names_place("vending machine")


def test_things_listed_before_a_which_spot_question_are_seen_together() -> None:
    q = parse_question("Yellow ball at my feet, a bench, and a trash bin. Which spot on campus am I at?")
    assert q.intent == "which_place" and q.things == ["Yellow ball", "bench", "trash bin"]  # no feet
    single = parse_question("did your camera pick up a black couch at some point. which building")
    assert single.intent != "which_place"  # one thing seen, no list


def test_a_dash_ends_a_sentence_unless_what_follows_names_nothing() -> None:
    from metamemory.language.parse.common import sentences

    assert sentences("My legs are jelly after spin class — nearest bench please?") == [
        "My legs are jelly after spin class",
        "nearest bench please?",
    ]
    assert sentences("Gym's nearest fire hydrant — where is it?") == ["Gym's nearest fire hydrant — where is it?"]
    assert parse_question("My legs are jelly after spin class — nearest bench please?").target == "bench"


def test_a_hyphenated_compound_reads_as_the_captions_write_it() -> None:
    from metamemory.language.words import normalise

    assert normalise("closest first-aid kit?") == "closest first aid kit?"
    assert normalise("I'm at x=-15, y=20") == "I am at x=-15, y=20"  # a minus sign stays
