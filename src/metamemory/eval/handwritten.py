"""Question suites written by hand over simulated worlds, their ground truth resolved from ``world.json``.

A generated question set (:mod:`metamemory.sim.questions`) states its answers as coordinates; a
hand-written suite names *what* the answer is instead, so its truth stays exact and checkable::

    {"version": 1,
     "worlds": {"medium-4": {"size": "medium", "seed": 4}},
     "questions": [{"id": "m4-need-01", "world": "medium-4", "kind": "need", "tags": [],
                    "question": "I'm thirsty, where can I get a drink?",
                    "truth": {"refs": ["water_dispenser-001", "vending_machine-002"], "rule": "any_of"},
                    "expected": {"target": "place to get a drink", "things": null, "start": null,
                                 "end": null, "landmark": null, "at": null, "direction": null,
                                 "nearest": false}}]}

Truth rules (a ref is an object id, a room name or ``sign:TEXT``, the sign reading TEXT):

- ``object``: the one object's position;
- ``room_centroid``: the area centroid of the one room's polygon;
- ``centroid``: the mean position of the listed objects (where one stands to see them all);
- ``any_of``: any listed object or room counts: the error is the distance to the nearest of them;
- ``absent``: the thing asked about is nowhere in the world (``"refs": []``, ``"basis": {"absent":
  [ITEM]}``): no position is right, the one right answer is a refusal. Its case is a "position"
  case marked ``meta["absent"]`` with a NaN truth and no candidates; :func:`rescore` gives its row
  no error and says whether the answer refused (:func:`refused`).

An answer *refuses* when it gives no position and its reason starts with
:data:`metamemory.types.NOT_SEEN` ("not seen"): the answer to a question about an absent thing. The
same refusal on an answerable question is a miss, counted apart from a wrong position.

A truth may carry a ``basis`` saying why its refs are the unique right answer ("the nearest bench
to the Library", "the one room holding a sofa, an ATM and a chess table"); it is re-checked against
the world whenever the truth is resolved (:mod:`metamemory.eval.truth_checks`).

``expected`` is how a parser should read the question (for parser tests); the evaluation does not
use it. A ref that is not in its world is an error, never skipped.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import jsonio
from ..errors import MetamemoryError
from ..types import NOT_SEEN
from .base import Case
from .metrics import planar_error

SUITE_VERSION = 1
RULES = ("object", "any_of", "room_centroid", "centroid", "absent")
#: the rule (and the question kind) of a question about a thing the world does not hold
ABSENT = "absent"
EXPECTED_KEYS = ("target", "things", "start", "end", "landmark", "at", "direction", "nearest")
DIRECTIONS = ("north", "north-east", "east", "south-east", "south", "south-west", "west", "north-west")
DATASET = "handwritten"


class SuiteError(MetamemoryError):
    """A hand-written suite is malformed, or names a ref its world does not have."""


@dataclass
class Question:
    id: str
    world: str
    kind: str
    tags: list[str]
    question: str
    truth: dict[str, Any]
    expected: dict[str, Any]
    #: for a ``typo`` question: (the misspelt word as written, the word meant)
    typo: tuple[str, str] | None = None


@dataclass
class HandSuite:
    """A suite file read and checked for shape (refs are checked against worlds by :func:`suite_cases`)."""

    worlds: dict[str, dict[str, Any]]
    questions: list[Question]

    def kinds(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for q in self.questions:
            counts[q.kind] = counts.get(q.kind, 0) + 1
        return counts


def load_suite(path: str | Path) -> HandSuite:
    """Read ``suite.json`` and check its shape; a :class:`SuiteError` says which entry is wrong."""
    path = Path(path)
    try:
        data = jsonio.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SuiteError(f"{path}: no such suite file") from None
    except json.JSONDecodeError as exc:
        raise SuiteError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict) or data.get("version") != SUITE_VERSION:
        raise SuiteError(f'{path}: expected a suite object with "version": {SUITE_VERSION}')
    worlds = data.get("worlds")
    if not isinstance(worlds, dict) or not worlds:
        raise SuiteError(f'{path}: "worlds" must map world names to {{"size", "seed"}}')
    for name, spec in worlds.items():
        if not (
            isinstance(spec, dict) and isinstance(spec.get("size"), str) and isinstance(spec.get("seed"), int)
        ):
            raise SuiteError(f'{path}: world {name!r} needs "size" (text) and "seed" (integer)')
    entries = data.get("questions")
    if not isinstance(entries, list):
        raise SuiteError(f'{path}: "questions" must be a list')
    questions = [_question(e, i, worlds, path) for i, e in enumerate(entries)]
    seen: set[str] = set()
    for q in questions:
        if q.id in seen:
            raise SuiteError(f"{path}: question id {q.id!r} is used twice; ids must be unique")
        seen.add(q.id)
    return HandSuite(worlds, questions)


def _question(entry: Any, i: int, worlds: dict[str, Any], path: Path) -> Question:
    where = f"{path} (question {i})"
    if not isinstance(entry, dict):
        raise SuiteError(f"{where}: expected an object")
    missing = [k for k in ("id", "world", "kind", "tags", "question", "truth", "expected") if k not in entry]
    if missing:
        raise SuiteError(f"{where}: missing {', '.join(missing)}")
    where = f"{path} (question {entry['id']!r})"
    if entry["world"] not in worlds:
        raise SuiteError(f'{where}: world {entry["world"]!r} is not listed under "worlds"')
    if not isinstance(entry["question"], str) or not entry["question"].strip():
        raise SuiteError(f"{where}: question must be non-empty text")
    if not isinstance(entry["tags"], list) or not all(isinstance(t, str) for t in entry["tags"]):
        raise SuiteError(f"{where}: tags must be a list of strings")
    truth = entry["truth"]
    if not isinstance(truth, dict) or truth.get("rule") not in RULES:
        raise SuiteError(f"{where}: truth needs a rule, one of {', '.join(RULES)}")
    refs = truth.get("refs")
    if truth["rule"] == ABSENT:
        _check_absent(truth, where)
    elif not isinstance(refs, list) or not refs or not all(isinstance(r, str) for r in refs):
        raise SuiteError(f"{where}: truth refs must be a non-empty list of object ids / room names")
    if truth["rule"] in ("object", "room_centroid") and len(refs) != 1:
        raise SuiteError(f"{where}: rule {truth['rule']!r} takes exactly one ref, got {len(refs)}")
    if truth["rule"] == "centroid" and len(refs) < 2:
        raise SuiteError(f"{where}: rule 'centroid' takes two or more object refs")
    if truth.get("basis") is not None and not isinstance(truth["basis"], dict):
        raise SuiteError(f"{where}: truth basis must be an object (see metamemory.eval.truth_checks)")
    if (truth["rule"] == ABSENT) != (entry["kind"] == ABSENT):
        raise SuiteError(f"{where}: the kind 'absent' and the rule 'absent' go together")
    if truth["rule"] != ABSENT and "absent" in (truth.get("basis") or {}):
        raise SuiteError(f"{where}: an 'absent' basis goes with the rule 'absent', not {truth['rule']!r}")
    _check_expected(entry["expected"], where)
    typo = entry.get("typo")
    if typo is not None:
        if not (isinstance(typo, list) and len(typo) == 2 and all(isinstance(t, str) for t in typo)):
            raise SuiteError(f'{where}: typo must be ["misspelt word as written", "word meant"]')
        if typo[0] not in entry["question"]:
            raise SuiteError(f"{where}: the misspelt word {typo[0]!r} is not in the question")
    return Question(
        str(entry["id"]),
        str(entry["world"]),
        str(entry["kind"]),
        list(entry["tags"]),
        entry["question"].strip(),
        truth,
        entry["expected"],
        None if typo is None else (typo[0], typo[1]),
    )


def _check_absent(truth: dict[str, Any], where: str) -> None:
    """An ``absent`` truth: no refs, and a basis naming the absent item(s)."""
    if truth.get("refs") != []:
        raise SuiteError(
            f"{where}: an 'absent' truth names no refs (\"refs\": []), got {truth.get('refs')!r}"
        )
    items = (truth.get("basis") or {}).get("absent") if isinstance(truth.get("basis"), dict) else None
    if not (isinstance(items, list) and items and all(isinstance(i, str) and i.strip() for i in items)):
        raise SuiteError(
            f'{where}: an \'absent\' truth needs "basis": {{"absent": ["kind" or "colour kind", ...]}}'
        )


def _check_expected(expected: Any, where: str) -> None:
    if not isinstance(expected, dict) or set(expected) != set(EXPECTED_KEYS):
        got = sorted(expected) if isinstance(expected, dict) else type(expected).__name__
        raise SuiteError(
            f"{where}: expected must have exactly the keys {', '.join(EXPECTED_KEYS)} (got {got})"
        )
    for key in ("target", "start", "end", "landmark"):
        if expected[key] is not None and not isinstance(expected[key], str):
            raise SuiteError(f"{where}: expected.{key} must be text or null")
    things = expected["things"]
    if things is not None and not (isinstance(things, list) and all(isinstance(t, str) for t in things)):
        raise SuiteError(f"{where}: expected.things must be a list of strings or null")
    at = expected["at"]
    if at is not None and not (
        isinstance(at, list) and len(at) == 2 and all(isinstance(v, int | float) for v in at)
    ):
        raise SuiteError(f"{where}: expected.at must be [x, y] or null")
    if expected["direction"] is not None and expected["direction"] not in DIRECTIONS:
        raise SuiteError(f"{where}: expected.direction must be one of {', '.join(DIRECTIONS)} or null")
    if not isinstance(expected["nearest"], bool):
        raise SuiteError(f"{where}: expected.nearest must be true or false")


# ---------------------------------------------------------------------------------------------
# truth


def ref_points(world: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """Every ref a truth may name in ``world`` (a loaded world.json): object ids, room names (their
    polygon's area centroid) and ``sign:TEXT`` for each sign whose text no other sign has."""
    from ..sim.questions import polygon_centroid

    points = {
        str(r["name"]): polygon_centroid(tuple((float(p[0]), float(p[1])) for p in r["polygon"]))
        for r in world.get("rooms", [])
    }
    points.update({str(o["id"]): (float(o["x"]), float(o["y"])) for o in world.get("objects", [])})
    texts = Counter(str(s["text"]) for s in world.get("signs", []))
    points.update(
        {
            f"sign:{s['text']}": (float(s["x"]), float(s["y"]))
            for s in world.get("signs", [])
            if texts[str(s["text"])] == 1
        }
    )
    return points


def resolve_truth(truth: dict[str, Any], world: dict[str, Any], where: str = "") -> list[tuple[float, float]]:
    """The accepted answer positions: one point, or for ``any_of`` one per ref; none for ``absent``
    (after checking that the world holds nothing the basis names).

    Raises :class:`SuiteError` for a ref the world lacks and
    :class:`~metamemory.eval.truth_checks.BasisError` when the truth's basis does not hold.
    """
    from .truth_checks import check_basis

    points = ref_points(world)
    objects = {str(o["id"]) for o in world.get("objects", [])} | {r for r in points if r.startswith("sign:")}
    rooms = {str(r["name"]) for r in world.get("rooms", [])}
    refs, rule = truth["refs"], truth["rule"]
    if rule == ABSENT:
        if refs:
            raise SuiteError(f"{where}: an 'absent' truth names no refs, got {refs}")
        if "absent" not in (truth.get("basis") or {}):
            raise SuiteError(f'{where}: an \'absent\' truth needs "basis": {{"absent": [...]}}')
        check_basis(truth, world, points, where)
        return []
    if "absent" in (truth.get("basis") or {}):
        raise SuiteError(f"{where}: an 'absent' basis goes with the rule 'absent', not {rule!r}")
    unknown = [r for r in refs if r not in points]
    if unknown:
        raise SuiteError(
            f"{where}: {', '.join(map(repr, unknown))} is not an object id, a room or a (unique) sign of this "
            "world; list them with benchmarks/robustness/author_tools.py WORLD objects / rooms"
        )
    if rule in ("object", "centroid") and not set(refs) <= objects:
        raise SuiteError(f"{where}: rule {rule!r} takes object ids (or signs), got {refs}")
    if rule == "room_centroid" and refs[0] not in rooms:
        raise SuiteError(f"{where}: rule 'room_centroid' takes a room name, got {refs[0]!r}")
    check_basis(truth, world, points, where)
    if rule == "centroid":
        xs, ys = zip(*(points[r] for r in refs), strict=True)
        return [(sum(xs) / len(xs), sum(ys) / len(ys))]
    return [points[r] for r in refs]


def suite_cases(suite: HandSuite, world_name: str, world: dict[str, Any]) -> list[Case]:
    """The suite's questions about ``world_name`` as cases, category = kind.

    ``case.truth`` is the first accepted position; ``meta["candidates"]`` holds them all (see
    :func:`rescore`). A question about an absent thing is a "position" case with ``meta["absent"]``
    True, truth (NaN, NaN) and no candidates.
    """
    cases = []
    for q in suite.questions:
        if q.world != world_name:
            continue
        candidates = resolve_truth(q.truth, world, f"question {q.id!r} ({world_name})")
        absent = q.truth["rule"] == ABSENT
        cases.append(
            Case(
                id=q.id,
                category=q.kind,
                question=q.question,
                truth=(math.nan, math.nan) if absent else candidates[0],
                truth_of="object",
                dataset=DATASET,
                sequence=world_name,
                kind="position",
                meta={
                    "tags": q.tags,
                    "rule": q.truth["rule"],
                    "refs": q.truth["refs"],
                    "candidates": [list(c) for c in candidates],
                    "expected": q.expected,
                    "absent": absent,
                },
            )
        )
    return cases


def is_absent(case_or_row: Case | dict[str, Any]) -> bool:
    """Whether a case (or a row :func:`rescore` scored) asks about a thing its world does not hold."""
    if isinstance(case_or_row, Case):
        return bool(case_or_row.meta.get("absent"))
    return bool(case_or_row.get("absent"))


def refused(row: dict[str, Any]) -> bool:
    """The answer refuses: no position, and a reason starting with :data:`~metamemory.types.NOT_SEEN`."""
    return row.get("answer") is None and str(row.get("reason") or "").startswith(NOT_SEEN)


def rescore(row: dict[str, Any], case: Case) -> dict[str, Any]:
    """``row`` (from :func:`metamemory.eval.runner.run_eval`) scored against the nearest accepted answer.

    Adds ``absent`` and ``refused`` (:func:`refused`). An absent case's row has no error, no truth
    point and fails every distance threshold: it is right only when ``refused``.
    """
    if is_absent(case):
        return {
            **row,
            "truth": None,
            "error": None,
            "success@15": False,
            "success@5": False,
            "tags": case.meta.get("tags", []),
            "absent": True,
            "refused": refused(row),
        }
    candidates = case.meta.get("candidates") or [list(case.truth)]
    errors = [planar_error(row["answer"], c) for c in candidates]
    best = min(range(len(errors)), key=errors.__getitem__)
    error = errors[best]
    return {
        **row,
        "truth": list(candidates[best]),
        "error": None if math.isinf(error) else error,
        "success@15": error <= 15.0,
        "success@5": error <= 5.0,
        "tags": case.meta.get("tags", []),
        "absent": False,
        "refused": refused(row),
    }
