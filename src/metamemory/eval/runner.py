"""Run methods over cases and write one JSON line per (method, seed, question).

A run is resumable: rows already in ``results.jsonl`` (same method, seed, dataset, sequence and id)
are kept and not recomputed, so a long evaluation can be interrupted and restarted.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..redact import scrub
from .base import Case, MethodConfig
from .methods import make_method
from .rows import ResultRow

if TYPE_CHECKING:
    from ..backends.base import LLM, VLM
    from ..memory_dir import MemoryDir
    from ..types import Answer

log = logging.getLogger(__name__)

RESULTS_FILE = "results.jsonl"

#: builds the models for one seed over one memory: returns (vlm, llm)
ModelFactory = Callable[[int, "MemoryDir"], tuple["VLM | None", "LLM | None"]]


@dataclass
class Suite:
    """Cases that share one memory (one world / sequence)."""

    name: str
    cases: list[Case]
    memory_dir: Path


def row_key(row: dict[str, Any]) -> tuple[str, int, str, str, str]:
    return (row["method"], int(row["seed"]), row["dataset"], row["sequence"], row["id"])


def load_rows(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    rows = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            log.warning("%s:%d is not valid JSON (an interrupted write?); it will be recomputed", path, n)
    return rows


def run_eval(
    suites: Iterable[Suite],
    methods: list[str],
    seeds: list[int],
    out_dir: Path,
    models: ModelFactory,
    *,
    progress: bool = True,
    results_file: str = RESULTS_FILE,
    depth: bool = True,
) -> list[dict[str, Any]]:
    """Answer every case with every method and seed; return all rows (old and new). ``depth``
    False localises things from bearings only (the memories' depth maps ignored)."""
    from ..memory_dir import MemoryDir

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / results_file
    rows = load_rows(path)
    done = {row_key(r) for r in rows}
    suites = list(suites)
    total = sum(len(s.cases) for s in suites) * len(methods) * len(seeds)
    bar = _bar(total, progress)
    bar.update(len(done))
    with path.open("a", encoding="utf-8") as out:
        for suite in suites:
            with MemoryDir.open(suite.memory_dir) as memory:
                for seed in seeds:
                    vlm, llm = models(seed, memory)
                    for name in methods:
                        method = make_method(name, MethodConfig(vlm=vlm, llm=llm, seed=seed, depth=depth))
                        for case in suite.cases:
                            key = (name, seed, case.dataset, case.sequence or suite.name, case.id)
                            if key in done:
                                continue
                            row = answer_row(method, case, memory, seed, suite.name)
                            out.write(scrub(json.dumps(row, default=_jsonable)) + "\n")
                            out.flush()
                            rows.append(row)
                            done.add(key)
                            bar.update(1)
    bar.close()
    return rows


def answer_case(
    method: Any, case: Case, memory: MemoryDir, seed: int, suite_name: str
) -> tuple[Answer, ResultRow]:
    """Answer ``case`` with ``method``: the answer and its scored row (the one scoring of ``eval``
    and the demo)."""
    t = time.perf_counter()
    answer = method.answer(case, memory)
    return answer, ResultRow.of(answer, case, method.name, seed, suite_name, time.perf_counter() - t)


def answer_row(method: Any, case: Case, memory: MemoryDir, seed: int, suite_name: str) -> dict[str, Any]:
    """Answer ``case`` with ``method`` and return its :class:`~metamemory.eval.rows.ResultRow` as JSON."""
    return answer_case(method, case, memory, seed, suite_name)[1].to_json()


def _jsonable(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    if isinstance(value, tuple | set):
        return list(value)
    return str(value)


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="q", desc="evaluating", dynamic_ncols=True)
