"""More of understanding a question nobody here wrote, one hand-made example per feature: the
kind follows the relation the parse found, a thing is named as the captions name it, decimals are
a position, a yes/no about a thing never seen is "not seen", clause verbs end noun phrases, and
local questions in other shapes. None of these is a question of a benchmark suite."""

from __future__ import annotations

import numpy as np
import pytest

from metamemory.agent.ask import answer_question
from metamemory.backends.registry import resolve
from metamemory.language.parse import parse_question
from metamemory.language.parse.position import extract_position
from metamemory.tools.caption_match import SYNONYM_SIM, nearest_name
from metamemory.types import NOT_SEEN


@pytest.mark.parametrize(
    "question,kind",
    [
        ("What's the lamp just north of the Boat House?", "position"),  # which lamp: where
        ("What colour is the lamp next to the Boat House?", "text"),  # a property: a word
        ("What kiosk is the shortest walk from Hall 9?", "position"),  # "what" before a thing
        ("What happened near the Boat House?", "text"),
        ("Leaving Lab 7 for the North Hall. Will I walk past a kiosk?", "position"),  # the way ahead
        ("I went from Lab 7 to the North Hall. Did I pass a kiosk?", "binary"),  # what the memory holds
    ],
)
def test_the_kind_follows_the_relation_the_parse_found(question: str, kind: str) -> None:
    assert parse_question(question).kind == kind


class _Words:
    """A stub embedder: each listed word has its own direction; a synonym shares its word's."""

    name = "stub-words"
    dimension = 4

    def __init__(self, same: dict[str, str]) -> None:
        self.same = same
        self.axes = {"sofa": 0, "lamp": 1, "kiosk": 2}

    def embed(self, texts: list[str]) -> list[np.ndarray]:
        out = []
        for t in texts:
            v = np.full(4, 0.05)
            v[self.axes.get(self.same.get(t, t), 3)] = 1.0
            out.append(v / np.linalg.norm(v))
        return out


def test_nearest_name_takes_a_caption_word_of_the_same_meaning_only() -> None:
    words = _Words({"couch": "sofa"})
    found = nearest_name("couch", ["lamp", "sofa", "kiosk"], words)
    assert found is not None and found[0] == "sofa" and found[1] >= SYNONYM_SIM
    assert nearest_name("harp", ["lamp", "sofa"], words) is None  # nothing means it


class _Icebox:
    """The hand memory's embedder, except that "icebox" means "refrigerator"."""

    def __init__(self, inner) -> None:
        self.inner, self.name, self.dimension = inner, inner.name, inner.dimension

    def embed(self, texts):
        return self.inner.embed(["refrigerator" if "icebox" in t else t for t in texts])

    def embed_one(self, text):
        return self.embed([text])[0]


def test_a_thing_is_asked_for_as_the_captions_name_it(hand_memory) -> None:
    hand_memory._embedder = _Icebox(hand_memory.embedder)
    answer = answer_question(hand_memory, "Where is the white icebox?", vlm=resolve("vlm", "fake"), map_reader="rules")
    assert not answer.refused and answer.position is not None
    assert answer.position[0] in (40.0, 100.0)  # a refrigerator's memory
    assert any("the captions call 'icebox' 'refrigerator'" in n for n in answer.trace.notes())


def test_a_closed_compound_is_asked_for_by_its_head_when_the_captions_use_it(hand_memory) -> None:
    answer = answer_question(hand_memory, "Where is the minimicrowave?", vlm=resolve("vlm", "fake"), map_reader="rules")
    assert any("'minimicrowave' is a kind of 'microwave'" in n for n in answer.trace.notes())
    assert answer.position == (42.0, 0.0)


def test_a_yes_no_question_about_a_thing_never_seen_is_not_seen(hand_memory) -> None:
    answer = answer_question(hand_memory, "Have you seen a harp anywhere near the gym today?", vlm=resolve("vlm", "fake"))
    assert answer.position is None
    answer = answer_question(hand_memory, "Did you see a harp?", vlm=resolve("vlm", "fake"))
    assert answer.kind == "binary" and answer.value.value is False and answer.reason == NOT_SEEN


@pytest.mark.parametrize(
    "text,xy",
    [
        ("my phone's GPS says 12.5 -4.25, where's a bin?", (12.5, -4.25)),
        ("It took 2 3 minutes", None),  # bare integers with spaces need a cue
        ("Room 12 has 3 chairs", None),
    ],
)
def test_decimals_are_a_position_without_a_cue(text: str, xy) -> None:
    assert extract_position(text)[0] == xy


@pytest.mark.parametrize(
    "question,target",
    [
        ("Which kiosk stands beside the Boat House?", "kiosk"),  # the clause's verb after "which N"
        ("Have you seen a goose wandering around the Boat House?", "goose"),  # a reduced relative
        ("I've lost track of where the green umbrella ended up", "green umbrella"),  # "track of where"
        ("Closest kiosk relative to Hall 9?", "kiosk"),  # a complex preposition ends the phrase
        ("Where are the mugs and plates?", "mugs and plates"),  # a coordination stays whole
    ],
)
def test_clause_words_end_the_noun_phrase(question: str, target: str) -> None:
    assert parse_question(question).target == target


@pytest.mark.parametrize(
    "question,intent,things",
    [
        ("Beside me: a lamp, a kiosk and a mop. Where on the grounds am I?", "where_am_i", ["lamp", "kiosk", "mop"]),
        ("In what hall would a lamp, a kiosk and a mop all be kept?", "which_place", ["lamp", "kiosk", "mop"]),
    ],
)
def test_local_questions_in_other_shapes(question: str, intent: str, things: list[str]) -> None:
    q = parse_question(question)
    assert (q.intent.value, q.things) == (intent, things)


def test_a_chatty_list_of_no_things_is_no_place_question() -> None:
    q = parse_question("sorry to bug you for a sec - the lamp, the green one, where is it?")
    assert (q.intent.value, q.target) == ("find", "green lamp")


def test_a_need_for_something_to_do_is_a_need() -> None:
    q = parse_question("I grazed my knee and need something to patch it up")
    assert q.target_kind.value == "need" and "first aid kit" in q.alternatives


def test_a_caption_that_quotes_a_name_reads_a_sign_one_that_names_it_is_there() -> None:
    from metamemory.tools.caption_match import names_unquoted

    assert names_unquoted("This is the Boat House kitchen. A sign: 'Hall 9'.", "Boat House")
    assert not names_unquoted("A corridor. There is a sign saying 'Boat House'.", "Boat House")
    assert not names_unquoted('A corridor with a sign that says "Boat House"', "boat house")


@pytest.mark.parametrize(
    "question,kind",
    [
        ("is the lamp in the north hall still there, where exactly", "position"),  # a where clause
        ("Have you come across a kiosk anywhere near Hall 9?", "position"),  # whether one is: where
        ("Did you see a kiosk?", "binary"),
    ],
)
def test_a_clause_asking_where_makes_a_where_question(question: str, kind: str) -> None:
    assert parse_question(question).kind == kind


@pytest.mark.parametrize(
    "question,target",
    [
        ("umbrella", "umbrella"),  # a greeting word is no prefix of a word ("um", "so", "hi")
        ("sofa?", "sofa"),
        ("I'd love to know where the kiosk is.", "kiosk"),  # the thing of the embedded question
        ("I left a mug somewhere this morning. Have you come across it?", "mug"),
        ("no hurry at all, but have you spotted a kiosk anywhere?", "kiosk"),  # "no hurry" asks nothing
        ("Somebody left a scarf here, where is it?", "scarf"),  # the subject's verb ends its phrase
        ("Which kiosk is right by the red lamp?", "kiosk"),
    ],
)
def test_more_phrases_that_name_no_thing(question: str, target: str) -> None:
    assert parse_question(question).target == target


def test_a_place_word_with_a_relative_need_clause_is_a_need() -> None:
    q = parse_question("Is there any quiet place where we could sit for a while?")
    assert q.target_kind.value == "need" and q.need.startswith("sit")


@pytest.mark.parametrize(
    "question,start,end,landmark",
    [
        ("Hall 9 to Lab 7. Kiosk I'd pass?", "Hall 9", "Lab 7", None),  # a bare "A to B" sentence
        ("After leaving Lab 7 heading for Hall 9, any kiosk on the way?", "Lab 7", "Hall 9", None),
        ("There's smoke in meeting room 12! Where's the nearest mop?", "meeting room 12", None, None),
        ("Hall 9's nearest kiosk - where?", None, None, "Hall 9"),
    ],
)
def test_places_without_the_usual_wording(question, start, end, landmark) -> None:
    q = parse_question(question)
    assert (q.start, q.end, q.landmark) == (start, end, landmark)


def test_things_listed_with_plus_signs_or_where_could_i_be() -> None:
    q = parse_question("red lamp + blue kiosk + green mop in front of me. where is this")
    assert (q.intent.value, q.things) == ("where_am_i", ["red lamp", "blue kiosk", "green mop"])
    q = parse_question("I'm beside a red lamp, a kiosk and a mop - where could I be?")
    assert q.intent.value == "where_am_i"
    assert parse_question("Where would I be able to find a kiosk?").intent.value != "where_am_i"


def test_what_a_subject_has_is_asked_for_and_a_named_subject_holds_it() -> None:
    q = parse_question("Does the Music Wing have a kiosk, and where is it?")
    assert (q.target, q.landmark) == ("kiosk", "Music Wing")
    assert parse_question("Does this campus have a harp anywhere?").target == "harp"
