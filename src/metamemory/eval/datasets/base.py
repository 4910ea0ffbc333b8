"""What every benchmark reader shares: the :class:`Dataset` it returns, its error, and the checks
of JSON values (numbers, points, time windows, unique ids) with messages that say where."""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ... import jsonio
from ...errors import MetamemoryError
from ...recordings.poses import stamp_scale
from ..base import Case

#: every layout the readers know, for errors that must say what was expected
LAYOUTS = (
    "  sim:        WORLD/questions.json (a list of {id, category, question, answer: [x, y]})\n"
    "  spacelocqa: ROOT/spacelocqa.csv + ROOT/<seq>/spacelocqa_unfilled.json + ROOT/<seq>/odometry.txt\n"
    "  navqa:      human_qa.json / position_human_qa.json ({data: [{id, question, type, answers: "
    "{position}, start_time, end_time}]}), or a folder of <seq>/human_qa.json\n"
    "  cases:      a JSON file written by Dataset.save ({name, format, cases: [...]})"
)


class DatasetError(MetamemoryError):
    """A benchmark file cannot be read: wrong layout, malformed entry, missing column..."""


@dataclass
class Dataset:
    """Cases read from one benchmark, and what the reader had to say about the files."""

    name: str
    format: str
    cases: list[Case]
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.cases)

    def __iter__(self) -> Iterator[Case]:
        return iter(self.cases)

    def categories(self) -> dict[str, int]:
        """How many cases each category holds."""
        return dict(Counter(c.category for c in self.cases))

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "format": self.format,
            "cases": [c.to_json() for c in self.cases],
            "warnings": list(self.warnings),
        }

    def save(self, path: str | Path) -> Path:
        """Write the dataset as JSON; :func:`load_dataset` reads it back (format ``cases``)."""
        path = Path(path)
        path.write_text(json.dumps(self.to_json(), indent=1), encoding="utf-8")
        return path


def read_json(path: Path) -> Any:
    try:
        return jsonio.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise DatasetError(f"{path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: not readable JSON ({exc}); re-download or regenerate the file") from exc


def as_number(value: Any, what: str, where: str) -> float:
    if isinstance(value, bool):  # JSON true/false is not a time or a coordinate
        raise DatasetError(f"{where}: {what} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: {what} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise DatasetError(f"{where}: {what} must be a finite number, got {value!r}")
    return out


def as_point(value: Any, what: str, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise DatasetError(f"{where}: {what} must be a list [x, y] or [x, y, z], got {value!r}")
    return tuple(as_number(v, what, where) for v in value[:3])


def time_window(entry: dict[str, Any], where: str) -> tuple[float, float] | None:
    start, end = entry.get("start_time"), entry.get("end_time")
    if start is None and end is None:
        return None
    if start is None or end is None:
        raise DatasetError(f"{where}: has only one of start_time / end_time; give both or neither")
    s, e = as_number(start, "start_time", where), as_number(end, "end_time", where)
    s, e = s * stamp_scale(s), e * stamp_scale(e)
    if e < s:
        raise DatasetError(f"{where}: end_time {e} is before start_time {s}")
    return (s, e)


def question_entries(data: Any, path: Path) -> list[Any]:
    """The question list of a ``{"data": [...]}`` file (a bare list is accepted too)."""
    if isinstance(data, dict) and isinstance(data.get("data"), list):
        return data["data"]
    if isinstance(data, list):
        return data
    raise DatasetError(f'{path}: expected {{"data": [question, ...]}}, got {type(data).__name__}')


def unique_ids(cases: list[Case], warnings: list[str]) -> None:
    """Make case ids unique (suffix ``#2``, ``#3``), naming every renamed case."""
    seen: Counter[str] = Counter()
    taken = {c.id for c in cases}
    for case in cases:
        seen[case.id] += 1
        if seen[case.id] == 1:
            continue
        n = seen[case.id]
        while f"{case.id}#{n}" in taken:
            n += 1
        new = f"{case.id}#{n}"
        warnings.append(f"duplicate question id {case.id!r} ({case.question[:60]!r}) renamed {new!r}")
        taken.add(new)
        case.id = new
