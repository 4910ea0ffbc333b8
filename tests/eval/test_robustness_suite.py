"""The hand-written robustness suite -- both halves: dev (``suite.json``) and test (``test.json``) -- is
well-formed and its truths are right; the truth resolver and the basis checks behave on a small
hand-made world."""

from __future__ import annotations

import json
import math
import re
from collections import Counter
from pathlib import Path

import pytest

from metamemory.eval.base import Case
from metamemory.eval.handwritten import (
    EXPECTED_KEYS,
    SuiteError,
    load_suite,
    rescore,
    resolve_truth,
    suite_cases,
)
from metamemory.eval.truth_checks import BasisError
from metamemory.sim import generate_world

HERE = Path(__file__).resolve().parents[2] / "benchmarks" / "robustness"
SUITE = HERE / "suite.json"
TEST = HERE / "test.json"
#: per half: the file, its least number of answerable questions, of each answerable kind, of absent ones
SPLITS = {"dev": (SUITE, 220, 20, 24), "test": (TEST, 110, 10, 25)}
KINDS = (
    "need",
    "context",
    "stated_position",
    "route",
    "landmark",
    "together",
    "superlative",
    "padding",
    "lowercase",
    "typo",
    "no_question_mark",
)


@pytest.fixture(scope="module", params=sorted(SPLITS))
def split(request):
    return request.param


@pytest.fixture(scope="module")
def suite(split):
    return load_suite(SPLITS[split][0])


@pytest.fixture(scope="module")
def worlds(suite):
    """The suite's worlds as world.json dicts, generated in-process (layout + furniture, no filming)."""
    return {
        name: json.loads(json.dumps(generate_world(spec["size"], spec["seed"]).to_json()))
        for name, spec in suite.worlds.items()
    }


# ---- the suite files --------------------------------------------------------------------------


def test_suite_size_and_kinds(suite, split):
    _, least, per_kind, absent = SPLITS[split]
    counts = suite.kinds()
    assert len(suite.questions) - counts.get("absent", 0) >= least
    assert set(counts) == {*KINDS, "absent"}
    assert all(counts[k] >= per_kind for k in KINDS), counts
    assert counts["absent"] >= absent
    assert len({q.id for q in suite.questions}) == len(suite.questions)
    assert len({q.question.lower() for q in suite.questions}) == len(suite.questions), (
        "a question is repeated"
    )


def test_the_halves_share_no_world_and_no_question():
    dev, test = load_suite(SUITE), load_suite(TEST)
    assert set(dev.worlds) == {"medium-4", "medium-5"}
    assert set(test.worlds) == {"medium-11", "medium-12"}
    assert not {q.id for q in dev.questions} & {q.id for q in test.questions}
    assert not {q.question.lower() for q in dev.questions} & {q.question.lower() for q in test.questions}
    assert all(re.fullmatch(r"t1[12]-[a-z_]+-\d\d", q.id) for q in test.questions)
    for q in test.questions:
        assert q.id.startswith(f"t{q.world.removeprefix('medium-')}-"), q.id


def test_every_truth_resolves_and_its_basis_holds(suite, worlds):
    """Every ref exists in its world and every stated reason (nearest, route, unique, absent...) still
    holds."""
    total = 0
    for name, world in worlds.items():
        cases = suite_cases(suite, name, world)
        total += len(cases)
        for case in cases:
            assert case.category in (*KINDS, "absent")
            assert case.kind == "position"
            if case.meta["absent"]:
                assert case.meta["candidates"] == [] and all(math.isnan(v) for v in case.truth)
            else:
                assert case.meta["candidates"]
                assert all(math.isfinite(v) for c in case.meta["candidates"] for v in c)
    assert total == len(suite.questions)


def test_absent_questions(suite):
    """Absent questions ask about one thing each, in every style but need, plain and spatial."""
    absent = [q for q in suite.questions if q.kind == "absent"]
    assert absent
    for q in absent:
        assert q.truth["refs"] == [] and q.truth["rule"] == "absent", q.id
        assert len(q.truth["basis"]["absent"]) == 1, q.id
        assert "need" not in q.tags, q.id
    styles = Counter(t for q in absent for t in q.tags)
    assert {"stated_position", "superlative", "route", "together", "near_miss", "typo"} <= set(styles), styles
    assert sum(not q.tags or q.tags == ["near_miss"] for q in absent) >= 2  # some plain ones
    near_misses = [q for q in absent if "near_miss" in q.tags]
    assert len(near_misses) >= 4
    assert all(" " in q.truth["basis"]["absent"][0] for q in near_misses)  # "colour kind"


def test_most_truths_carry_a_basis(suite):
    """Only plain room look-ups ("where is Room 224?") may go without a stated reason."""
    unbased = [q for q in suite.questions if "basis" not in q.truth]
    assert all(q.truth.get("basis", {}).get("absent") for q in suite.questions if q.kind == "absent")
    assert all(q.truth["rule"] == "room_centroid" for q in unbased), [q.id for q in unbased]


def test_kind_specific_surface(suite):
    for q in suite.questions:
        if q.kind == "lowercase" or "lowercase" in q.tags:
            assert q.question == q.question.lower(), q.id
        if q.kind == "no_question_mark" or "no_question_mark" in q.tags:
            assert "?" not in q.question, q.id
        if q.kind == "stated_position":
            assert q.expected["at"] is not None, q.id
        if q.kind == "route":
            assert q.expected["end"] is not None and (q.expected["start"] or q.expected["at"]), q.id
        if q.kind == "together":
            assert q.expected["things"] and len(q.expected["things"]) >= 3, q.id
        if q.kind == "need":
            assert q.truth["rule"] == "any_of", q.id
        assert (q.kind == "absent") == (q.truth["rule"] == "absent"), q.id


def test_stated_positions_are_written_in_the_question(suite, split):
    """``expected.at`` is the x, y the question states (z dropped), in that order."""
    stated = [q for q in suite.questions if q.expected["at"] is not None]
    assert len(stated) >= (20 if split == "dev" else 15)
    for q in stated:
        numbers = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", q.question)]
        pairs = list(zip(numbers, numbers[1:], strict=False))
        assert tuple(q.expected["at"]) in pairs, (q.id, q.expected["at"], numbers)


def _edit_kind(wrote: str, meant: str) -> str | None:
    """The one-letter edit turning ``meant`` into ``wrote`` (insert/delete/substitute/swap), or None."""
    if len(wrote) == len(meant) + 1 and any(wrote[:i] + wrote[i + 1 :] == meant for i in range(len(wrote))):
        return "insert"
    if len(wrote) + 1 == len(meant) and any(meant[:i] + meant[i + 1 :] == wrote for i in range(len(meant))):
        return "delete"
    if len(wrote) == len(meant):
        diff = [i for i in range(len(wrote)) if wrote[i] != meant[i]]
        if len(diff) == 1:
            return "substitute"
        if (
            len(diff) == 2
            and diff[1] == diff[0] + 1
            and wrote[diff[0]] == meant[diff[1]]
            and wrote[diff[1]] == meant[diff[0]]
        ):
            return "swap"
    return None


def test_each_typo_is_exactly_one_letter_edit(suite):
    typos = [q for q in suite.questions if q.kind == "typo" or q.typo is not None]
    assert typos
    for q in typos:
        assert q.typo is not None, q.id
        assert q.kind == "typo" or "typo" in q.tags, q.id
        wrote, meant = q.typo
        kind = _edit_kind(wrote, meant)
        assert kind is not None, (q.id, wrote, meant)
        assert f"typo:{kind}" in q.tags, (q.id, kind, q.tags)
        assert meant.lower() not in re.findall(r"[\w']+", q.question.lower()), q.id  # it replaced the word
        assert sum(wrote in str(v) for v in q.expected.values()) == 1, q.id  # kept in the expected parse


def test_edit_kind_helper():
    assert _edit_kind("tabel", "table") == "swap"
    assert _edit_kind("vendng", "vending") == "delete"
    assert _edit_kind("soffa", "sofa") == "insert"
    assert _edit_kind("dispensor", "dispenser") == "substitute"
    assert _edit_kind("sofa", "sofa") is None
    assert _edit_kind("sfoaa", "sofa") is None


# ---- the resolver on a hand-made world ---------------------------------------------------------

#: an L-shaped room (area centroid differs from the vertex mean), a square room, a sign, objects
FIXTURE = {
    "rooms": [
        {
            "name": "Hall",
            "polygon": [[0, 0], [20, 0], [20, 10], [10, 10], [10, 20], [0, 20]],
            "type": "lounge",
        },
        {"name": "Shed", "polygon": [[30, 0], [40, 0], [40, 10], [30, 10]], "type": "storage"},
    ],
    "objects": [
        {"id": "sofa-001", "kind": "sofa", "color": "red", "x": 2.0, "y": 2.0, "room": "Hall"},
        {"id": "sofa-002", "kind": "sofa", "color": "blue", "x": 18.0, "y": 2.0, "room": "Hall"},
        {"id": "bin-001", "kind": "trash bin", "color": "grey", "x": 5.0, "y": 15.0, "room": "Hall"},
        {"id": "bin-002", "kind": "trash bin", "color": "grey", "x": 35.0, "y": 5.0, "room": "Shed"},
        {
            "id": "car-001",
            "kind": "car",
            "color": "red",
            "x": 38.0,
            "y": 8.0,
            "room": "Shed",
            "text": "1AB23",
        },
    ],
    "signs": [
        {"text": "Shed", "x": 30.0, "y": 5.0},
        {"text": "Exit", "x": 0, "y": 1},
        {"text": "Exit", "x": 1, "y": 0},
    ],
}


def test_resolver_rules():
    assert resolve_truth({"refs": ["sofa-002"], "rule": "object"}, FIXTURE) == [(18.0, 2.0)]
    # L-shape: area 300; (2 squares of 100 at (5, 5)... ) -> centroid (8.33, 8.33), not the vertex mean
    ((cx, cy),) = resolve_truth({"refs": ["Hall"], "rule": "room_centroid"}, FIXTURE)
    assert cx == pytest.approx(25 / 3) and cy == pytest.approx(25 / 3)
    assert resolve_truth({"refs": ["sofa-001", "sofa-002", "bin-001"], "rule": "centroid"}, FIXTURE) == [
        pytest.approx((25 / 3, 19 / 3))
    ]
    assert resolve_truth({"refs": ["bin-001", "Shed"], "rule": "any_of"}, FIXTURE) == [
        (5.0, 15.0),
        (35.0, 5.0),
    ]
    assert resolve_truth({"refs": ["sign:Shed"], "rule": "object"}, FIXTURE) == [(30.0, 5.0)]


@pytest.mark.parametrize(
    ("truth", "message"),
    [
        ({"refs": ["sofa-009"], "rule": "object"}, "'sofa-009' is not an object id"),
        ({"refs": ["sign:Exit"], "rule": "object"}, "'sign:Exit' is not"),  # two signs read Exit
        ({"refs": ["Hall"], "rule": "object"}, "takes object ids"),
        ({"refs": ["sofa-001"], "rule": "room_centroid"}, "takes a room name"),
    ],
)
def test_resolver_fails_loudly_on_bad_refs(truth, message):
    with pytest.raises(SuiteError, match=message):
        resolve_truth(truth, FIXTURE, "q1")


@pytest.mark.parametrize(
    ("basis", "refs"),
    [
        ({"unique": "blue sofa"}, ["sofa-002"]),
        ({"unique": "car", "text": "1AB23"}, ["car-001"]),
        ({"nearest": "trash bin", "from": [6, 12]}, ["bin-001"]),
        ({"nearest": "sofa", "from": "sign:Shed"}, ["sofa-002"]),
        ({"route": "sofa", "from": [15, 0], "to": "Shed"}, ["sofa-002"]),
        ({"direction": "west", "of": [10, 2], "item": "sofa"}, ["sofa-001"]),
        ({"only_room_with": ["sofa", "trash bin"]}, ["Hall"]),
        ({"seen_together": ["red sofa", "blue sofa", "trash bin"]}, ["sofa-001", "sofa-002", "bin-001"]),
        ({"all": ["trash bin"], "room_types": ["storage"]}, ["bin-001", "bin-002", "Shed"]),
    ],
)
def test_basis_that_holds(basis, refs):
    rule = "any_of" if "all" in basis else "centroid" if "seen_together" in basis else "object"
    rule = "room_centroid" if "only_room_with" in basis else rule
    resolve_truth({"refs": refs, "rule": rule, "basis": basis}, FIXTURE, "q1")


@pytest.mark.parametrize(
    ("basis", "refs", "message"),
    [
        ({"unique": "sofa"}, ["sofa-001"], "2 objects match"),
        ({"nearest": "sofa", "from": [10, 2]}, ["sofa-001"], "no clear winner"),  # 8 m each way
        ({"nearest": "trash bin", "from": [6, 12]}, ["bin-002"], "gives \\['bin-001'\\]"),
        ({"direction": "north", "of": [10, 12], "item": "sofa"}, ["sofa-001"], "no clear winner"),
        ({"only_room_with": ["trash bin"]}, ["sofa-001"], "not one"),
        ({"seen_together": ["sofa", "trash bin"]}, ["sofa-001", "bin-001"], "holds 2 of 'sofa'"),
        ({"all": ["trash bin"]}, ["bin-001"], "gives"),
        ({"teleport": "sofa"}, ["sofa-001"], "unknown basis"),
    ],
)
def test_basis_that_does_not_hold(basis, refs, message):
    with pytest.raises(BasisError, match=message):
        resolve_truth(
            {"refs": refs, "rule": "object" if len(refs) == 1 else "any_of", "basis": basis}, FIXTURE, "q1"
        )


# ---- reading the file and scoring -------------------------------------------------------------


def _write(tmp_path: Path, questions: list[dict], version: int = 1) -> Path:
    path = tmp_path / "suite.json"
    data = {"version": version, "worlds": {"w": {"size": "small", "seed": 0}}, "questions": questions}
    path.write_text(json.dumps(data))
    return path


def _q(qid: str = "q1", **over) -> dict:
    q = {
        "id": qid,
        "world": "w",
        "kind": "padding",
        "tags": [],
        "question": "Where's the blue sofa, please?",
        "truth": {"refs": ["sofa-002"], "rule": "object", "basis": {"unique": "blue sofa"}},
        "expected": dict.fromkeys(EXPECTED_KEYS) | {"target": "blue sofa", "nearest": False},
    }
    return q | over


def test_suite_cases_on_fixture(tmp_path):
    suite = load_suite(
        _write(tmp_path, [_q(), _q("q2", world="w", truth={"refs": ["Shed"], "rule": "room_centroid"})])
    )
    cases = suite_cases(suite, "w", FIXTURE)
    assert [c.id for c in cases] == ["q1", "q2"]
    assert cases[0].truth == (18.0, 2.0) and cases[0].category == "padding" and cases[0].sequence == "w"
    assert cases[1].truth == (35.0, 5.0)


@pytest.mark.parametrize(
    ("questions", "version", "message"),
    [
        ([_q(), _q()], 1, "used twice"),
        ([_q()], 2, "version"),
        ([_q(world="elsewhere")], 1, "not listed"),
        ([_q(expected={"target": "sofa"})], 1, "exactly the keys"),
        ([_q(truth={"refs": ["a", "b"], "rule": "object"})], 1, "exactly one ref"),
        ([_q(truth={"refs": ["a"], "rule": "nearest"})], 1, "rule, one of"),
        ([_q(typo=["sfoa", "sofa"])], 1, "not in the question"),
    ],
)
def test_malformed_suites_are_refused(tmp_path, questions, version, message):
    with pytest.raises(SuiteError, match=message):
        load_suite(_write(tmp_path, questions, version))


def test_rescore_takes_the_nearest_accepted_answer():
    case = Case("q", "need", "thirsty", (0.0, 0.0), meta={"candidates": [[0.0, 0.0], [100.0, 0.0]]})
    row = {"answer": [90.0, 0.0], "error": 90.0, "success@15": False, "success@5": False}
    scored = rescore(row, case)
    assert scored["error"] == pytest.approx(10.0) and scored["truth"] == [100.0, 0.0]
    assert scored["success@15"] and not scored["success@5"]
    unanswered = rescore({**row, "answer": None}, case)
    assert unanswered["error"] is None and not unanswered["success@15"]


#: secondary tags: other kinds a question also exercises, and a few finer features
EXTRA_TAGS = {
    "past",
    "label",
    "sign",
    "object_landmark",
    "room",
    "direction",
    "2d",
    "where_am_i",
    "position_context",
    "imperative",
    "typo:insert",
    "typo:delete",
    "typo:substitute",
    "typo:swap",
    "near_miss",
}


def test_tags_come_from_the_documented_vocabulary(suite):
    tags = Counter(t for q in suite.questions for t in q.tags)
    assert set(tags) <= set(KINDS) | EXTRA_TAGS, set(tags) - set(KINDS) - EXTRA_TAGS
    assert all(q.kind not in q.tags for q in suite.questions), "a primary kind repeated as a tag"


@pytest.mark.parametrize("name", [f"dev_fresh{n}.json" for n in ("", "2", "3", "4", "5", "6", "7")])
def test_the_fresh_dev_sets_load_and_every_truth_holds_in_its_world(name):
    """The blind dev sets beside the suite (tuning data, like the dev half): valid files whose
    truths resolve and whose bases hold in their worlds."""
    fresh = load_suite(HERE / name)
    assert fresh.kinds().get("absent", 0) >= 10
    for world_name, spec in fresh.worlds.items():
        world = json.loads(json.dumps(generate_world(spec["size"], spec["seed"]).to_json()))
        cases = suite_cases(fresh, world_name, world)
        assert len(cases) == sum(q.world == world_name for q in fresh.questions)
