"""The speller never breaks a word that already means something: acronyms, codes, names, and words the
memory uses in another form are left as they are; only a lower-case typo of a caption word changes."""

from __future__ import annotations

import pytest

from metamemory.language.spelling import correct, correct_word

VOCABULARY = {"atom": 4, "arm": 3, "exit": 2, "vending": 5, "machine": 9, "benches": 2, "shelves": 1,
              "mensa": 2, "code": 1, "iphone": 1, "cs": 1}  # fmt: skip


@pytest.mark.parametrize("word", ["ATM", "EXIT", "CS", "ARN"])
def test_a_word_in_capitals_is_an_acronym_and_survives(word: str) -> None:
    assert correct_word(word, VOCABULARY) is None
    assert correct(f"where is the {word} sign", VOCABULARY) == (f"where is the {word} sign", {})


@pytest.mark.parametrize("code", ["3D93F", "B2", "iPhone", "atm2", "42"])
def test_a_code_with_digits_or_mixed_case_survives(code: str) -> None:
    text = f"the plate {code} near the vending machine"
    assert correct(text, VOCABULARY) == (text, {})


def test_a_capitalised_name_mid_sentence_survives() -> None:
    # a short name, or one more than one edit from any caption word, is a name, not a typo
    assert correct("Where did Atim put the cup?", VOCABULARY) == ("Where did Atim put the cup?", {})
    assert correct("is the bin next to the Mendoza", VOCABULARY) == ("is the bin next to the Mendoza", {})


def test_a_long_name_one_edit_from_a_caption_word_is_a_typo_of_it() -> None:
    assert correct("is the bin next to the Mensb", VOCABULARY) == ("is the bin next to the Mensa", {"Mensb": "Mensa"})
    # two edits are allowed for long lower-case words, never for a name
    assert correct("the vendinxx hall", VOCABULARY)[1] == {"vendinxx": "vending"}
    assert correct("the Vendinxx hall", VOCABULARY) == ("the Vendinxx hall", {})


def test_a_capitalised_first_word_of_a_sentence_may_still_be_a_typo() -> None:
    assert (
        correct("Vendng machine, please. Vendng too", VOCABULARY)[0] == "Vending machine, please. Vending too"
    )


def test_a_lowercase_typo_of_a_caption_word_is_corrected_and_reported() -> None:
    assert correct("where is the vendng machine", VOCABULARY) == (
        "where is the vending machine",
        {"vendng": "vending"},
    )


@pytest.mark.parametrize("word", ["bench", "shelf"])
def test_a_word_the_memory_uses_in_its_plural_is_not_changed(word: str) -> None:
    assert correct_word(word, VOCABULARY) is None
    assert correct(f"the {word} by the exit", VOCABULARY) == (f"the {word} by the exit", {})


def test_a_typo_whose_singular_the_memory_uses_is_not_changed() -> None:
    """ "benchs" is the memory's "benches" written another way: no caption word is nearer."""
    assert correct("the benchs", VOCABULARY)[1] == {}
