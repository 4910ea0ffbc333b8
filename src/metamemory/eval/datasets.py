"""Benchmark readers: turn question files into :class:`~metamemory.eval.base.Case` lists.

Layouts (:func:`load_dataset` detects them from the path):

``sim``
    ``WORLD/questions.json`` written by :mod:`metamemory.sim.questions`: a list of
    ``{"id", "category", "question", "answer": [x, y], "template"?, "refs"?}``.
``spacelocqa``
    The SpaceLocQA release: ``ROOT/spacelocqa.csv`` (one row per question: ``UUID, Seq ID, Question,
    Timestamp with answer, Type, ...``) and per sequence ``ROOT/<seq>/spacelocqa_unfilled.json``
    (``{"data": [{"id", "category", "start_time", "end_time", ...}]}``), ``ROOT/<seq>/odometry.txt``
    and ``ROOT/<seq>/camera/<timestamp>.png``. The ground truth is the mean position of the 3-s
    segment holding the answer timestamp, computed here from the poses.
``navqa``
    Filled question files (ReMEmbR's NaVQA ``human_qa.json``, also SpaceLocQA's
    ``position_human_qa.json``): ``{"data": [{"id", "question", "type", "answers": {"position":
    [x, y, z]}, "start_time", "end_time", ...}]}``; only position questions are kept.
``cases``
    A :class:`Dataset` saved by :meth:`Dataset.save` (round trip).

Nothing is dropped silently: every question left out, and every id joined only after
normalising its spelling, is named in :attr:`Dataset.warnings`.
"""

from __future__ import annotations

import csv
import json
import math
import re
import warnings as pywarnings
from collections import Counter, defaultdict
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MetamemoryError, RecordingError
from ..recordings.poses import POSE_TOLERANCE, PoseTrack, read_pose_text, stamp_scale
from .base import Case

CATEGORIES = ("basic", "local", "global")
FORMATS = ("sim", "spacelocqa", "navqa", "cases")
SIM_FILE = "questions.json"
SPACELOCQA_CSV = "spacelocqa.csv"
SPACELOCQA_JSON = "spacelocqa_unfilled.json"
NAVQA_FILES = ("human_qa.json", "position_human_qa.json")
SEGMENT_SECONDS = 3.0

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


# ---------------------------------------------------------------------------------------------
# entry points


def load_dataset(
    path: str | Path,
    format: str | None = None,
    *,
    memory_positions: Mapping[str, Iterable[Any]] | None = None,
) -> Dataset:
    """Read a benchmark into cases; ``format`` is detected from ``path`` when None.

    ``memory_positions`` (SpaceLocQA only) maps a sequence name to its segments, either objects
    with ``start_time, end_time, x, y`` (e.g. the :class:`~metamemory.types.MemoryRecord` s of
    a built memory) or ``(start_time, end_time, x, y)`` tuples; a sequence listed there takes its
    ground truth from those segments instead of its poses.
    """
    path = Path(path)
    fmt = format or detect_format(path)
    if fmt == "sim":
        ds = read_sim(path)
    elif fmt == "spacelocqa":
        return read_spacelocqa(path, memory_positions=memory_positions)
    elif fmt == "navqa":
        ds = read_navqa(path)
    elif fmt == "cases":
        ds = read_cases(path)
    else:
        raise DatasetError(f"unknown dataset format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if memory_positions:
        ds.warnings.append(f"memory_positions ignored: {fmt} files state their ground truth")
    return ds


def detect_format(path: str | Path) -> str:
    """The format of ``path`` by its layout; a :class:`DatasetError` lists the layouts otherwise."""
    path = Path(path)
    if path.is_dir():
        if (path / SPACELOCQA_CSV).is_file():
            return "spacelocqa"
        if (path / SIM_FILE).is_file():
            return "sim"
        if _navqa_files(path):
            return "navqa"
    elif path.is_file():
        if path.name == SPACELOCQA_CSV:
            return "spacelocqa"
        if path.suffix.lower() == ".json":
            if path.name in NAVQA_FILES:
                return "navqa"
            data = _read_json(path)
            if isinstance(data, list):
                return "sim"
            if isinstance(data, dict) and isinstance(data.get("cases"), list):
                return "cases"
            if isinstance(data, dict) and isinstance(data.get("data"), list):
                return "navqa"
    elif not path.exists():
        raise DatasetError(f"{path} does not exist; expected one of these layouts:\n{LAYOUTS}")
    raise DatasetError(
        f"{path}: cannot tell which dataset this is; expected one of these layouts (or pass format=):\n"
        f"{LAYOUTS}"
    )


# ---------------------------------------------------------------------------------------------
# shared helpers


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise DatasetError(f"{path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: not readable JSON ({exc}); re-download or regenerate the file") from exc


def _category(*candidates: Any) -> str | None:
    """The first candidate naming basic/local/global (any case), lowercased."""
    for c in candidates:
        if isinstance(c, str) and c.strip().lower() in CATEGORIES:
            return c.strip().lower()
    return None


def _number(value: Any, what: str, where: str) -> float:
    if isinstance(value, bool):  # JSON true/false is not a time or a coordinate
        raise DatasetError(f"{where}: {what} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: {what} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise DatasetError(f"{where}: {what} must be a finite number, got {value!r}")
    return out


def _point(value: Any, what: str, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise DatasetError(f"{where}: {what} must be a list [x, y] or [x, y, z], got {value!r}")
    return tuple(_number(v, what, where) for v in value[:3])


def _window(entry: dict[str, Any], where: str) -> tuple[float, float] | None:
    start, end = entry.get("start_time"), entry.get("end_time")
    if start is None and end is None:
        return None
    if start is None or end is None:
        raise DatasetError(f"{where}: has only one of start_time / end_time; give both or neither")
    s, e = _number(start, "start_time", where), _number(end, "end_time", where)
    s, e = s * stamp_scale(s), e * stamp_scale(e)
    if e < s:
        raise DatasetError(f"{where}: end_time {e} is before start_time {s}")
    return (s, e)


def _entries(data: Any, path: Path) -> list[Any]:
    """The question list of a ``{"data": [...]}`` file (a bare list is accepted too)."""
    if isinstance(data, dict) and isinstance(data.get("data"), list):
        return data["data"]
    if isinstance(data, list):
        return data
    raise DatasetError(f'{path}: expected {{"data": [question, ...]}}, got {type(data).__name__}')


def _unique_ids(cases: list[Case], warnings: list[str]) -> None:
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


# ---------------------------------------------------------------------------------------------
# sim


def read_sim(path: str | Path) -> Dataset:
    """Read a simulated world's ``questions.json`` (``path``: the file or the world folder)."""
    path = Path(path)
    file = path / SIM_FILE if path.is_dir() else path
    data = _read_json(file)
    if not isinstance(data, list):
        raise DatasetError(f"{file}: expected a list of questions, got {type(data).__name__}")
    sequence = file.parent.name
    cases: list[Case] = []
    warnings: list[str] = []
    for i, entry in enumerate(data):
        where = f"{file} (entry {i})"
        if not isinstance(entry, dict):
            raise DatasetError(f"{where}: expected an object, got {type(entry).__name__}")
        missing = [k for k in ("id", "category", "question", "answer") if k not in entry]
        if missing:
            raise DatasetError(f"{where}: missing {', '.join(missing)}; regenerate with `metamemory sim`")
        where = f"{file} (entry {i}, id {entry['id']!r})"
        category = str(entry["category"]).strip().lower()
        if category not in CATEGORIES:
            warnings.append(f"{where}: category {entry['category']!r} is not basic/local/global")
        question = entry["question"]
        if not isinstance(question, str) or not question.strip():
            raise DatasetError(f"{where}: question must be non-empty text")
        truth = _point(entry["answer"], "answer", where)
        meta = {k: v for k, v in entry.items() if k not in ("id", "category", "question", "answer")}
        cases.append(
            Case(
                id=str(entry["id"]),
                category=category,
                question=question.strip(),
                truth=(truth[0], truth[1]),
                dataset="sim",
                sequence=sequence,
                meta=meta,
            )
        )
    _unique_ids(cases, warnings)
    return Dataset(sequence, "sim", cases, warnings)


# ---------------------------------------------------------------------------------------------
# navqa


def _navqa_files(path: Path) -> list[Path]:
    """The filled question files of a folder: its own, or one per sequence sub-folder."""
    own = [path / n for n in NAVQA_FILES if (path / n).is_file()]
    if own:
        return own[:1]
    found = []
    for sub in sorted(p for p in path.iterdir() if p.is_dir()):
        for cand in (sub, sub / "questions"):
            hit = next((cand / n for n in NAVQA_FILES if (cand / n).is_file()), None)
            if hit is not None:
                found.append(hit)
                break
    return found


def _navqa_sequence(file: Path) -> str:
    parent = file.parent
    return parent.parent.name if parent.name == "questions" else parent.name


def read_navqa(path: str | Path) -> Dataset:
    """Read NaVQA-style filled question files; keep the questions with a position answer.

    ``path`` is a ``human_qa.json`` (or any file of that layout), a folder holding one, or a folder
    of ``<seq>/human_qa.json`` / ``<seq>/questions/position_human_qa.json``. The sequence is the
    folder name; each case may only see memories within ``(start_time, end_time)``.
    """
    path = Path(path)
    files = _navqa_files(path) if path.is_dir() else [path]
    if not files:
        raise DatasetError(f"{path}: no human_qa.json here or in its sub-folders; expected:\n{LAYOUTS}")
    cases: list[Case] = []
    warnings: list[str] = []
    for file in files:
        cases.extend(_read_navqa_file(file, warnings))
    _unique_ids(cases, warnings)
    return Dataset("navqa", "navqa", cases, warnings)


def _read_navqa_file(file: Path, warnings: list[str]) -> list[Case]:
    entries = _entries(_read_json(file), file)
    sequence = _navqa_sequence(file)
    cases: list[Case] = []
    other_types: Counter[str] = Counter()
    for i, entry in enumerate(entries):
        where = f"{file} (entry {i})"
        if not isinstance(entry, dict):
            raise DatasetError(f"{where}: expected an object, got {type(entry).__name__}")
        for key in ("id", "question"):
            if entry.get(key) in (None, ""):
                raise DatasetError(f"{where}: missing {key}")
        where = f"{file} (entry {i}, id {entry['id']!r})"
        qtype = str(entry.get("type", "")).strip()
        answers = entry.get("answers")
        if answers is not None and not isinstance(answers, dict):
            raise DatasetError(f"{where}: answers must be an object, got {type(answers).__name__}")
        position = (answers or {}).get("position")
        if not isinstance(position, list | tuple):
            if "position" in qtype.lower():
                warnings.append(
                    f"{where}: a position question without a position answer ({position!r}); left out"
                )
            else:
                other_types[qtype or "untyped"] += 1
            continue
        truth = _point(position, "answers.position", where)
        window = _window(entry, where)
        meta: dict[str, Any] = {"type": qtype}
        if len(truth) > 2:
            meta["truth_z"] = truth[2]
        for key in ("length_category", "length", "category"):
            if key in entry:
                meta[key] = entry[key]
        cases.append(
            Case(
                id=str(entry["id"]),
                category=_category(entry.get("category"), qtype) or qtype or "position",
                question=str(entry["question"]).strip(),
                truth=(truth[0], truth[1]),
                dataset="navqa",
                sequence=sequence,
                time_window=window,
                meta=meta,
            )
        )
    if other_types:
        listing = ", ".join(f"{n} {t}" for t, n in sorted(other_types.items()))
        warnings.append(
            f"{file}: {sum(other_types.values())} questions are not position questions ({listing}); left out"
        )
    return cases


# ---------------------------------------------------------------------------------------------
# cases (round trip)


def read_cases(path: str | Path) -> Dataset:
    """Read a dataset written by :meth:`Dataset.save`."""
    path = Path(path)
    data = _read_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("cases"), list):
        raise DatasetError(
            f'{path}: expected {{"name", "format", "cases": [...]}} as written by Dataset.save'
        )
    cases = []
    for i, entry in enumerate(data["cases"]):
        try:
            cases.append(Case.from_json(entry))
        except (TypeError, KeyError, IndexError, ValueError) as exc:
            raise DatasetError(f"{path} (case {i}): not a case ({type(exc).__name__}: {exc})") from exc
    return Dataset(
        str(data.get("name", path.stem)),
        str(data.get("format", "cases")),
        cases,
        list(data.get("warnings", [])),
    )


# ---------------------------------------------------------------------------------------------
# spacelocqa: segments and ground truth


@dataclass
class _Segments:
    """Non-empty segments of one sequence, in time order, with their mean positions."""

    starts: np.ndarray
    ends: np.ndarray
    xyz: np.ndarray
    counts: np.ndarray
    index: np.ndarray | None = None  # time-bin index per segment (bins mode)
    t0: float = 0.0
    seconds: float = SEGMENT_SECONDS

    def holding(self, t: float) -> int | None:
        """The segment holding time ``t``: its time bin, or the latest segment begun by ``t``
        when that bin is empty (a gap); None outside the recording."""
        if t < self.starts[0] - POSE_TOLERANCE or t > self.ends[-1] + self.seconds:
            return None
        if self.index is not None:
            b = math.floor((t - self.t0) / self.seconds)
            i = int(np.searchsorted(self.index, b, side="right")) - 1
        else:
            i = int(np.searchsorted(self.starts, t, side="right")) - 1
        return max(i, 0)


def _segments_from_frames(times: np.ndarray, track: PoseTrack, seconds: float, rule: str) -> _Segments:
    """Segment frames as :mod:`metamemory.building.segmenter` does (``rule="bins"``: bins of
    ``seconds`` from the first frame) or as the original Meta-Memory captioning script did
    (``"rolling"``: a segment starts at the first frame more than ``seconds`` after the previous
    segment's start)."""
    xyz, _ = track.interpolate(times)
    if rule == "bins":
        idx = np.floor((times - times[0]) / seconds).astype(np.int64)
    elif rule == "rolling":
        idx = np.empty(len(times), dtype=np.int64)
        k, start = 0, times[0]
        for i, t in enumerate(times):
            if t - start > seconds:
                k, start = k + 1, t
            idx[i] = k
    else:
        raise ValueError(f"segmentation must be 'bins' or 'rolling', got {rule!r}")
    uniq, first, counts = np.unique(idx, return_index=True, return_counts=True)
    sums = np.zeros((len(uniq), 3))
    np.add.at(sums, np.searchsorted(uniq, idx), xyz)
    return _Segments(
        starts=times[first],
        ends=times[first + counts - 1],
        xyz=sums / counts[:, None],
        counts=counts,
        index=uniq if rule == "bins" else None,
        t0=float(times[0]),
        seconds=seconds,
    )


def _segments_from_memory(spans: Iterable[Any], where: str) -> _Segments:
    rows = []
    for i, s in enumerate(spans):
        if hasattr(s, "start_time"):
            vals = (s.start_time, s.end_time, s.x, s.y, getattr(s, "z", 0.0))
        elif isinstance(s, list | tuple) and len(s) >= 4:
            vals = (*s[:4], s[4] if len(s) > 4 else 0.0)
        else:
            raise DatasetError(
                f"{where} (segment {i}): expected (start_time, end_time, x, y) or a memory record"
            )
        rows.append([_number(v, "segment value", f"{where} (segment {i})") for v in vals])
    if not rows:
        raise DatasetError(f"{where}: no segments given")
    arr = np.asarray(sorted(rows), dtype=np.float64)
    return _Segments(starts=arr[:, 0], ends=arr[:, 1], xyz=arr[:, 2:5], counts=np.zeros(len(arr), dtype=int))


def _sequence_segments(seq_dir: Path, seconds: float, rule: str, warnings: list[str]) -> _Segments:
    """Segments of a SpaceLocQA sequence from its frames (``camera/``) and ``odometry.txt``."""
    try:
        track = read_pose_text(seq_dir / "odometry.txt")
        if (seq_dir / "camera").is_dir():
            from ..recordings.folder import FolderRecording

            # the build's own frame list (frames outside the pose range clipped, as with --clip-to-poses)
            with pywarnings.catch_warnings(record=True) as caught:
                pywarnings.simplefilter("always")
                rec = FolderRecording(seq_dir, clip_to_poses=True)
            warnings.extend(str(w.message) for w in caught)
            times = np.asarray([f.timestamp for f in rec.frames()], dtype=np.float64)
        else:
            warnings.append(f"{seq_dir}: no camera/ folder; segments are binned from the pose times instead")
            times = track.times
    except RecordingError as exc:
        raise DatasetError(f"{seq_dir}: cannot compute the ground truth: {exc}") from exc
    return _segments_from_frames(times, track, seconds, rule)


# ---------------------------------------------------------------------------------------------
# spacelocqa: the CSV

#: header spellings per field, after normalising (lowercase, single spaces); first match wins
_CSV_FIELDS: dict[str, tuple[str, ...]] = {
    "id": ("uuid", "id", "question id", "qid"),
    "sequence": ("seq id", "sequence", "sequence id", "seq", "seq_id"),
    "question": ("question", "question text", "text"),
    "answer_time": ("timestamp with answer", "answer time", "answer timestamp", "timestamp", "time"),
    "type": ("type",),
    "category": ("question category", "category"),
}


def _norm_header(name: str) -> str:
    return re.sub(r"\s+", " ", name.replace("_", " ").replace("-", " ")).strip().lower()


def _csv_columns(header: list[str], path: Path) -> dict[str, int]:
    names = [_norm_header(h) for h in header]
    cols: dict[str, int] = {}
    for key, spellings in _CSV_FIELDS.items():
        spellings = tuple(_norm_header(s) for s in spellings)
        # exact name first, then a column that starts with it ("type (binary, position, time, text)")
        hit = next((names.index(s) for s in spellings if s in names), None)
        if hit is None:
            hit = next((i for s in spellings for i, n in enumerate(names) if n.startswith(s + " ")), None)
        if hit is not None and hit not in cols.values():
            cols[key] = hit
    missing = [k for k in ("id", "question") if k not in cols]
    if missing:
        raise DatasetError(
            f"{path}: header {header} has no {' or '.join(missing)} column; expected columns like "
            "UUID, Seq ID, Question, Timestamp with answer, Type"
        )
    return cols


@dataclass
class _Row:
    line: int
    id: str
    sequence: str
    question: str
    answer_time: str
    type: str
    category: str


def _seq_name(value: str) -> str:
    value = value.strip()
    try:
        f = float(value)
    except ValueError:
        return value
    return str(int(f)) if f.is_integer() else value


def _read_csv(path: Path) -> list[_Row]:
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh)
            records = [(reader.line_num, row) for row in reader]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DatasetError(f"{path}: not a readable CSV ({exc})") from exc
    records = [(n, r) for n, r in records if any(c.strip() for c in r)]
    if not records:
        raise DatasetError(
            f"{path}: empty; expected a header row (UUID, Seq ID, Question, ...) and questions"
        )
    cols = _csv_columns(records[0][1], path)

    def cell(row: list[str], key: str) -> str:
        i = cols.get(key)
        return row[i].strip() if i is not None and i < len(row) else ""

    rows = []
    for line, row in records[1:]:
        qid = cell(row, "id")
        seq = _seq_name(cell(row, "sequence")) or qid.split("_", 1)[0]
        rows.append(
            _Row(
                line,
                qid,
                seq,
                cell(row, "question"),
                cell(row, "answer_time"),
                cell(row, "type"),
                cell(row, "category"),
            )
        )
    return rows


def _id_category(qid: str) -> str | None:
    """``"Global"`` of ``"0_Global_x"`` (None for ids without a middle part)."""
    parts = qid.split("_")
    return parts[1] if len(parts) > 2 else None


def normalise_id(qid: str) -> str:
    """The join key of a SpaceLocQA id: sequence and hash, without the category.

    The release spells some ids two ways (``0__cdvsdr43`` in the CSV, ``0_Global_cdvsdr43`` in the
    JSON); both give ``0_cdvsdr43``.
    """
    parts = qid.strip().lower().split("_")
    return f"{parts[0]}_{parts[-1]}" if len(parts) > 1 else parts[0]


# ---------------------------------------------------------------------------------------------
# spacelocqa: reader


def read_spacelocqa(
    root: str | Path,
    *,
    memory_positions: Mapping[str, Iterable[Any]] | None = None,
    segment_seconds: float = SEGMENT_SECONDS,
    segmentation: str = "bins",
) -> Dataset:
    """Read the SpaceLocQA release at ``root`` (the folder of ``spacelocqa.csv``, or that file).

    Questions come from the CSV, joined by id with each sequence's ``spacelocqa_unfilled.json``
    (category and time window); ids that match only after :func:`normalise_id` are joined and
    reported. The truth is the mean (x, y) of the ``segment_seconds`` segment holding the answer
    timestamp (the CSV's "Timestamp with answer"; the JSON window's midpoint, with a warning,
    when neither file gives one), from ``memory_positions`` or the sequence's poses (see
    :func:`load_dataset`). ``segmentation="rolling"`` reproduces the segments of the original
    Meta-Memory scripts instead of this project's time bins.
    """
    root = Path(root)
    if root.is_file():
        root = root.parent
    csv_path = root / SPACELOCQA_CSV
    if not csv_path.is_file():
        raise DatasetError(f"{root}: no {SPACELOCQA_CSV}; expected the SpaceLocQA layout:\n{LAYOUTS}")
    if not segment_seconds > 0:
        raise ValueError(f"segment_seconds must be positive, got {segment_seconds}")
    warnings: list[str] = []
    rows = _read_csv(csv_path)
    by_seq: dict[str, list[_Row]] = defaultdict(list)
    for row in rows:
        where = f"{csv_path} (line {row.line}, id {row.id!r})"
        if not row.id:
            warnings.append(f"{csv_path} (line {row.line}): no id; question {row.question[:60]!r} left out")
        elif not row.question:
            warnings.append(f"{where}: no question text; left out")
        elif row.type and "position" not in row.type.lower():
            warnings.append(f"{where}: a {row.type!r} question, not a position question; left out")
        else:
            by_seq[row.sequence].append(row)
    seq_dirs = {p.name: p for p in root.iterdir() if (p / SPACELOCQA_JSON).is_file()}
    cases: list[Case] = []
    for seq in sorted(
        set(by_seq) | set(seq_dirs), key=lambda s: (not s.isdigit(), int(s) if s.isdigit() else 0, s)
    ):
        seq_rows = by_seq.get(seq, [])
        if seq not in seq_dirs:
            ids = ", ".join(r.id for r in seq_rows)
            warnings.append(
                f"{csv_path}: sequence {seq!r} has {len(seq_rows)} questions but no {root / seq / SPACELOCQA_JSON}; "
                f"left out: {ids}"
            )
            continue
        spans = None if memory_positions is None else memory_positions.get(seq)
        cases.extend(
            _spacelocqa_sequence(
                seq_dirs[seq], seq, seq_rows, csv_path, spans, segment_seconds, segmentation, warnings
            )
        )
    _unique_ids(cases, warnings)
    if not cases:
        raise DatasetError(
            f"{root}: no question could be read; " + ("; ".join(warnings[:5]) or "the CSV lists none")
        )
    return Dataset("spacelocqa", "spacelocqa", cases, warnings)


def _json_entries(path: Path) -> list[tuple[int, dict[str, Any]]]:
    out = []
    for i, entry in enumerate(_entries(_read_json(path), path)):
        if not isinstance(entry, dict) or entry.get("id") in (None, ""):
            raise DatasetError(f"{path} (entry {i}): expected an object with an id, got {entry!r:.80}")
        out.append((i, entry))
    return out


def _join(
    rows: list[_Row],
    entries: list[tuple[int, dict[str, Any]]],
    csv_path: Path,
    json_path: Path,
    warnings: list[str],
) -> list[tuple[_Row, int, dict[str, Any]]]:
    """Pair CSV rows with JSON entries: by exact id, then by :func:`normalise_id`; report the rest."""
    exact: dict[str, tuple[int, dict[str, Any]]] = {}
    for i, e in entries:
        if str(e["id"]) in exact:
            raise DatasetError(f"{json_path} (entry {i}): id {e['id']!r} appears twice")
        exact[str(e["id"])] = (i, e)
    loose: dict[str, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    for i, e in entries:
        loose[normalise_id(str(e["id"]))].append((i, e))
    pairs = []
    used: set[int] = set()
    for row in rows:
        hit = exact.get(row.id)
        if hit is None:
            candidates = loose.get(normalise_id(row.id), [])
            where = f"{csv_path} (line {row.line})"
            if len(candidates) > 1:
                names = ", ".join(repr(e["id"]) for _, e in candidates)
                warnings.append(f"{where}: id {row.id!r} matches several JSON entries ({names}); left out")
                continue
            if not candidates:
                warnings.append(f"{where}: id {row.id!r} has no entry in {json_path}; left out")
                continue
            hit = candidates[0]
            warnings.append(
                f"id mismatch: {where} writes {row.id!r}, {json_path} (entry {hit[0]}) writes "
                f"{hit[1]['id']!r}; joined as the same question"
            )
        pairs.append((row, *hit))
        used.add(hit[0])
    for i, e in entries:
        if i not in used:
            warnings.append(
                f"{json_path} (entry {i}): id {e['id']!r} has no question in {csv_path}; left out"
            )
    return pairs


def _spacelocqa_sequence(
    seq_dir: Path,
    seq: str,
    rows: list[_Row],
    csv_path: Path,
    spans: Iterable[Any] | None,
    seconds: float,
    rule: str,
    warnings: list[str],
) -> list[Case]:
    json_path = seq_dir / SPACELOCQA_JSON
    pairs = _join(rows, _json_entries(json_path), csv_path, json_path, warnings)
    if not pairs:
        return []
    if spans is not None:
        segments = _segments_from_memory(spans, f"memory_positions[{seq!r}]")
        source = "memory"
    elif (seq_dir / "odometry.txt").is_file():
        segments = _sequence_segments(seq_dir, seconds, rule, warnings)
        source = "poses"
    else:
        ids = ", ".join(r.id for r, _, _ in pairs)
        warnings.append(f"{seq_dir}: no odometry.txt, so no ground truth; left out: {ids}")
        return []
    cases = []
    for row, i, entry in pairs:
        where = f"{json_path} (entry {i}, id {entry['id']!r})"
        window = _window(entry, where)
        t, t_source = _answer_time(row, entry, window, csv_path, where, warnings)
        if t is None:
            continue
        k = segments.holding(t)
        if k is None:
            warnings.append(
                f"{csv_path} (line {row.line}, id {row.id!r}): answer time {t:.3f} lies outside sequence {seq} "
                f"({segments.starts[0]:.3f}..{segments.ends[-1]:.3f}); left out"
            )
            continue
        if window is not None and not window[0] - seconds <= t <= window[1] + seconds:
            warnings.append(f"{where}: answer time {t:.3f} lies outside the question's window {window}")
        x, y, z = (float(v) for v in segments.xyz[k])
        category = _category(entry.get("category"), _id_category(str(entry["id"])), row.category)
        if category is None:
            category = str(entry.get("category") or "unknown").strip().lower()
            warnings.append(f"{where}: category {entry.get('category')!r} is not basic/local/global")
        meta: dict[str, Any] = {
            "csv_id": row.id,
            "csv_line": row.line,
            "answer_time": t,
            "answer_time_source": t_source,
            "truth_z": z,
            "truth_source": source,
            "segment": {"start": float(segments.starts[k]), "end": float(segments.ends[k])},
        }
        if source == "poses":
            meta["segment"]["frames"] = int(segments.counts[k])
        cases.append(
            Case(
                id=str(entry["id"]),
                category=category,
                question=row.question,
                truth=(x, y),
                dataset="spacelocqa",
                sequence=seq,
                time_window=window,
                meta=meta,
            )
        )
    return cases


def _answer_time(
    row: _Row,
    entry: dict[str, Any],
    window: tuple[float, float] | None,
    csv_path: Path,
    where: str,
    warnings: list[str],
) -> tuple[float | None, str]:
    """The answer timestamp: the CSV's, else the JSON entry's, else the window midpoint."""
    csv_where = f"{csv_path} (line {row.line}, id {row.id!r})"
    if row.answer_time:
        try:
            t = float(row.answer_time)
        except ValueError:
            warnings.append(f"{csv_where}: answer time {row.answer_time!r} is not a unix timestamp; left out")
            return None, ""
        return t * stamp_scale(t), "csv"
    for key in ("answer_time", "timestamp", "answer_timestamp"):
        if entry.get(key) is not None:
            t = _number(entry[key], key, where)
            return t * stamp_scale(t), "json"
    if window is None:
        warnings.append(f"{csv_where}: no answer time and no start_time/end_time; left out")
        return None, ""
    warnings.append(f"{csv_where}: no answer time; using the midpoint of start_time/end_time")
    return 0.5 * (window[0] + window[1]), "window-midpoint"
