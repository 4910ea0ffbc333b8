"""Questions about things a world does not hold: the ``absent`` truth rule (loading, checking against
the world), its case, and how refusals are scored and reported (hand-made worlds and rows only)."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import pytest

from metamemory.eval.base import Case
from metamemory.eval.handwritten import (
    EXPECTED_KEYS,
    SuiteError,
    is_absent,
    load_suite,
    refused,
    rescore,
    resolve_truth,
    suite_cases,
)
from metamemory.eval.rows import ResultRow
from metamemory.eval.truth_checks import BasisError, absent_violations
from metamemory.types import NOT_SEEN, Answer

ROOT = Path(__file__).resolve().parents[2]

#: a lounge with two sofas and a chess table, a shed, a water dispenser, signs
WORLD = {
    "rooms": [
        {"name": "Hall", "polygon": [[0, 0], [20, 0], [20, 20], [0, 20]], "type": "lounge"},
        {"name": "Bike Shed", "polygon": [[30, 0], [40, 0], [40, 10], [30, 10]], "type": "storage"},
    ],
    "objects": [
        {"id": "sofa-001", "kind": "sofa", "color": "red", "x": 2.0, "y": 2.0, "room": "Hall"},
        {"id": "sofa-002", "kind": "sofa", "color": "blue", "x": 18.0, "y": 2.0, "room": "Hall"},
        {"id": "chess-001", "kind": "chess table", "color": "brown", "x": 10.0, "y": 10.0, "room": "Hall"},
        {
            "id": "wd-001",
            "kind": "water dispenser",
            "color": "white",
            "x": 35.0,
            "y": 5.0,
            "room": "Bike Shed",
        },
    ],
    "signs": [{"text": "Bike Shed", "x": 30.0, "y": 5.0}, {"text": "Fire Exit", "x": 0.0, "y": 1.0}],
}


def _absent(*items: str) -> dict:
    return {"refs": [], "rule": "absent", "basis": {"absent": list(items)}}


# ---- checking an absent truth against the world -----------------------------------------------


@pytest.mark.parametrize(
    "item", ["piano", "purple sofa", "green chess table", "canoe", "bicycle rack", "harp"]
)
def test_absent_items_resolve_to_no_point(item):
    assert resolve_truth(_absent(item), WORLD, "question 'q7'") == []
    assert absent_violations(WORLD, item) == []


@pytest.mark.parametrize(
    ("item", "found"),
    [
        ("sofa", "object sofa-001"),  # the kind
        ("red sofa", "object sofa-001"),  # kind and colour
        ("couch", "object sofa-002"),  # a synonym of the kind
        ("table", "object chess-001"),  # the item is part of a kind's name
        ("fountain", "object wd-001"),  # ... of a synonym's ("water fountain")
        ("shed", "room 'Bike Shed'"),  # a room's name
        ("lounge", "room 'Hall' (lounge)"),  # a room's type
        ("exit", "sign 'Fire Exit'"),  # a sign
        ("bikes", "room 'Bike Shed'"),  # plural
    ],
)
def test_an_item_the_world_holds_is_not_absent(item, found):
    with pytest.raises(BasisError, match="q7") as err:
        resolve_truth(_absent(item), WORLD, "question 'q7' (w)")
    assert found in str(err.value)
    assert "not absent" in str(err.value)
    assert any(f.startswith(found) for f in absent_violations(WORLD, item))


def test_every_item_of_the_basis_is_checked():
    with pytest.raises(BasisError, match="'blue sofa'"):
        resolve_truth(_absent("piano", "blue sofa"), WORLD, "q7")


def test_a_world_edited_to_hold_the_item_breaks_the_truth():
    truth = _absent("piano")
    resolve_truth(truth, WORLD, "q7")
    edited = json.loads(json.dumps(WORLD))
    edited["objects"].append(
        {"id": "piano-001", "kind": "piano", "color": "black", "x": 5, "y": 5, "room": "Hall"}
    )
    with pytest.raises(BasisError, match="piano-001"):
        resolve_truth(truth, edited, "q7")


@pytest.mark.parametrize(
    ("truth", "error", "message"),
    [
        ({"refs": ["sofa-001"], "rule": "absent", "basis": {"absent": ["piano"]}}, SuiteError, "no refs"),
        ({"refs": [], "rule": "absent"}, SuiteError, "needs"),
        (
            {"refs": ["sofa-001"], "rule": "object", "basis": {"absent": ["piano"]}},
            SuiteError,
            "rule 'absent'",
        ),
    ],
)
def test_resolver_refuses_malformed_absent_truths(truth, error, message):
    with pytest.raises(error, match=message):
        resolve_truth(truth, WORLD, "q7")


# ---- loading ----------------------------------------------------------------------------------


def _write(tmp_path: Path, questions: list[dict]) -> Path:
    path = tmp_path / "suite.json"
    data = {"version": 1, "worlds": {"w": {"size": "small", "seed": 0}}, "questions": questions}
    path.write_text(json.dumps(data))
    return path


def _q(qid: str = "a1", **over) -> dict:
    q = {
        "id": qid,
        "world": "w",
        "kind": "absent",
        "tags": [],
        "question": "Where's the piano?",
        "truth": _absent("piano"),
        "expected": dict.fromkeys(EXPECTED_KEYS) | {"target": "piano", "nearest": False},
    }
    return q | over


def test_an_absent_question_loads_and_becomes_an_absent_position_case(tmp_path):
    present = _q(
        "p1",
        kind="padding",
        question="Where is the blue sofa, please?",
        truth={"refs": ["sofa-002"], "rule": "object", "basis": {"unique": "blue sofa"}},
    )
    suite = load_suite(_write(tmp_path, [_q(), present]))
    assert suite.kinds() == {"absent": 1, "padding": 1}
    absent, answerable = suite_cases(suite, "w", WORLD)
    assert absent.kind == "position" and absent.category == "absent"
    assert absent.meta["absent"] is True and is_absent(absent)
    assert absent.meta["candidates"] == [] and absent.meta["refs"] == []
    assert all(math.isnan(v) for v in absent.truth)
    assert answerable.meta["absent"] is False and not is_absent(answerable)
    assert answerable.truth == (18.0, 2.0)


def test_suite_cases_stop_on_an_absent_item_the_world_holds(tmp_path):
    suite = load_suite(_write(tmp_path, [_q(truth=_absent("red sofa"))]))
    with pytest.raises(BasisError, match="question 'a1'.*sofa-001"):
        suite_cases(suite, "w", WORLD)


@pytest.mark.parametrize(
    ("question", "message"),
    [
        (_q(truth={"refs": ["sofa-001"], "rule": "absent", "basis": {"absent": ["piano"]}}), "names no refs"),
        (_q(truth={"refs": [], "rule": "absent"}), 'needs "basis"'),
        (_q(truth={"refs": [], "rule": "absent", "basis": {"absent": []}}), 'needs "basis"'),
        (_q(truth={"refs": [], "rule": "absent", "basis": {"absent": [""]}}), 'needs "basis"'),
        (_q(truth={"refs": [], "rule": "object", "basis": {"unique": "sofa"}}), "non-empty list"),
        (_q(kind="padding"), "go together"),
        (_q(truth={"refs": ["sofa-001"], "rule": "object", "basis": {"unique": "red sofa"}}), "go together"),
        (
            _q(kind="padding", truth={"refs": ["sofa-001"], "rule": "object", "basis": {"absent": ["x"]}}),
            "rule 'absent'",
        ),
    ],
)
def test_malformed_absent_questions_are_refused(tmp_path, question, message):
    with pytest.raises(SuiteError, match=message):
        load_suite(_write(tmp_path, [question]))


# ---- scoring refusals -------------------------------------------------------------------------


def _case(absent: bool) -> Case:
    if absent:
        meta = {"absent": True, "candidates": [], "tags": ["near_miss"]}
        return Case(
            "a1", "absent", "Where's the purple sofa?", (math.nan, math.nan), meta=meta, truth_of="object"
        )
    meta = {"absent": False, "candidates": [[18.0, 2.0]], "tags": []}
    return Case("p1", "padding", "Where's the blue sofa?", (18.0, 2.0), meta=meta, truth_of="object")


def _row(answer: list[float] | None, reason: str = "", **over) -> dict:
    return {
        "method": "m",
        "seed": 0,
        "sequence": "w",
        "id": "q",
        "category": "padding",
        "answer": answer,
        "reason": reason,
        "error": None,
        "success@15": False,
        "success@5": False,
    } | over


@pytest.mark.parametrize(
    ("answer", "reason", "expected"),
    [
        (None, NOT_SEEN, True),
        (None, f"{NOT_SEEN}: no memory shows a purple sofa (nearest miss: the red sofa)", True),
        ([1.0, 2.0], NOT_SEEN, False),  # a position is not a refusal, whatever the reason says
        (None, "", False),  # unanswered, not refused
        (None, "no evidence found", False),
        (None, "Not seen", False),  # the contract is the exact lower-case prefix
        (None, "it was not seen", False),
    ],
)
def test_refused(answer, reason, expected):
    assert NOT_SEEN == "not seen"
    assert refused(_row(answer, reason)) is expected


def test_rescore_of_an_absent_row_has_no_error_and_says_whether_it_refused():
    right = rescore(_row(None, NOT_SEEN, error=math.nan), _case(True))
    assert right["absent"] is True and right["refused"] is True
    assert right["error"] is None and right["truth"] is None
    assert right["success@15"] is False and right["success@5"] is False
    assert right["tags"] == ["near_miss"]
    wrong = rescore(_row([18.0, 2.0], "", error=math.nan), _case(True))
    assert wrong["refused"] is False and wrong["error"] is None


def test_rescore_of_an_answerable_row_counts_a_refusal_as_a_miss():
    missed = rescore(_row(None, NOT_SEEN), _case(False))
    assert missed["absent"] is False and missed["refused"] is True
    assert missed["error"] is None and not missed["success@15"]
    hit = rescore(_row([18.5, 2.0]), _case(False))
    assert hit["refused"] is False and hit["success@5"] and hit["error"] == pytest.approx(0.5)


def test_a_result_row_of_an_absent_case_does_not_crash():
    """The runner's row over a NaN truth: a refusal and a (wrong) position both serialise."""
    case = _case(True)
    for answer in (
        Answer(question=case.question, position=None, reason=NOT_SEEN),
        Answer(question=case.question, position=(3.0, 4.0)),
    ):
        row = json.loads(json.dumps(ResultRow.of(answer, case, "m", 0, "w", 0.1).to_json()))
        scored = rescore(row, case)
        assert scored["error"] is None
        assert scored["refused"] is (answer.position is None)


# ---- the report -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("robustness_bench", ROOT / "benchmarks" / "robustness.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["robustness_bench"] = module
    spec.loader.exec_module(module)
    return module


def _scored(method: str, qid: str, world: str, kind: str, answer, reason: str = "", error=None) -> dict:
    absent = kind == "absent"
    ok = error is not None and error <= 15.0
    row = {
        "method": method,
        "seed": 0,
        "sequence": world,
        "id": qid,
        "category": kind,
        "question": qid,
        "answer": answer,
        "reason": reason,
        "error": None if absent else error,
        "seconds": 0.1,
        "success@15": ok and not absent,
        "success@5": ok and not absent and error <= 5.0,
    }
    return row | {"absent": absent, "refused": refused(row), "tags": []}


def _rows() -> list[dict]:
    rows = []
    for m in ("a", "b"):
        # 4 absent questions: "a" refuses 3 of them (one with a position instead), "b" refuses 1
        for i in range(4):
            refuses = i < (3 if m == "a" else 1)
            answer = None if refuses else ([1.0, 1.0] if i == 3 else None)
            rows.append(_scored(m, f"x{i}", "w1", "absent", answer, NOT_SEEN if refuses else ""))
        # 5 answerable: "a" refuses 1 and gets 4 right; "b" gets 5 right
        for i in range(5):
            if m == "a" and i == 0:
                rows.append(_scored(m, f"p{i}", "w1", "padding", None, f"{NOT_SEEN}: nothing like it"))
            else:
                rows.append(_scored(m, f"p{i}", "w1", "padding", [0.0, 0.0], error=1.0))
    return rows


def test_refusal_table_counts_refusals_per_kind_of_question(bench):
    table = bench.refusal_table(_rows(), ["a", "b"]).splitlines()
    assert table[0].startswith("| method | absent questions | absent refused (%)")
    assert "answerable refused (%)" in table[0]
    assert table[2] == "| a | 4 | 75.0 | 1/4 | 5 | 20.0 |"
    assert table[3] == "| b | 4 | 25.0 | 1/4 | 5 | 0.0 |"


def test_pass_rates_leave_absent_questions_out(bench):
    rows = _rows()
    answerable = [r for r in rows if not r["absent"]]
    parts = "\n".join(bench.split_sections(rows, ["a", "b"]))
    assert "5 answerable questions and 4 about absent things" in parts
    # the tables equal those of the answerable rows alone: the absent rows change nothing
    for table in (
        bench.overall_table(answerable, ["a", "b"]),
        bench.kind_table(answerable, "a", ["padding"]),
    ):
        assert table in parts
    assert "| a | 80.0 |" in bench.overall_table(answerable, ["a", "b"])
    assert "| absent |" not in parts
    assert "| a | 4 | 75.0 |" in parts


def test_a_report_of_both_splits_has_a_section_each(bench, tmp_path):
    rows = _rows() + [{**r, "sequence": "w2", "id": "t" + r["id"]} for r in _rows() if r["method"] == "a"]
    split_of = {(r["sequence"], r["id"]): "dev" if r["sequence"] == "w1" else "test" for r in rows}
    text = bench.write_report(
        rows, tmp_path, ["a", "b"], "python benchmarks/robustness.py", 1.0, split_of
    ).read_text()
    assert text.index("## Split: dev") < text.index("## Split: test")
    assert text.count("### Pass rate (%) within 15 m, by kind") == 2
    assert text.count("### Refusals") == 2
    single = bench.write_report(_rows(), tmp_path, ["a"], "cmd", 1.0, {}).read_text()
    assert "## Split" not in single and "## Pass rate (%) within 15 m, by kind" in single
    failures = bench.write_failures(_rows(), tmp_path, ["a"]).read_text()
    assert "| 0 | p0 | padding | p0 | refused |" in failures
    assert "| 0 | x3 | x3 | (1.0, 1.0) |  |" in failures  # an absent thing answered with a position


def test_stale_rows_of_other_worlds_are_kept(bench, tmp_path):
    from metamemory.eval.runner import RESULTS_FILE

    case = Case("q1", "padding", "Where's the blue sofa?", (0.0, 0.0), sequence="w1")
    rows = [
        {"sequence": "w1", "id": "q1", "question": "Where's the blue sofa?"},
        {"sequence": "w1", "id": "q1", "question": "an older wording"},
        {"sequence": "w1", "id": "gone", "question": "removed"},
        {"sequence": "other", "id": "t1", "question": "another split's"},
    ]
    (tmp_path / RESULTS_FILE).write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert bench.drop_stale_rows(tmp_path, {("w1", "q1"): case}) == 2
    kept = [json.loads(line) for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    assert [(r["sequence"], r["id"]) for r in kept] == [("w1", "q1"), ("other", "t1")]


def test_split_and_suite_options(bench, tmp_path):
    assert set(bench.SPLITS) == {"dev", "test"}
    assert bench.SPLITS["dev"].name == "suite.json" and bench.SPLITS["test"].name == "test.json"
    assert all(path.exists() for path in bench.SPLITS.values())
    with pytest.raises(SystemExit):
        bench.main(["--out", str(tmp_path), "--split", "dev", "--suite", str(bench.SPLITS["dev"])])
    with pytest.raises(SystemExit):
        bench.main(["--split", "test"])  # --out is required: nothing is written under results/ by default
