"""The paper's metrics: success within a distance threshold (15 m on SpaceLocQA; also 5 m), mean and
median planar error, per category, and success-vs-threshold curves.

Errors are planar (x, y) Euclidean distances in metres; an unanswered question has error ``inf``
(it counts as a failure at every threshold and is left out of the mean/median, which report how
many answers they cover).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np


def planar_error(answer: Sequence[float] | None, truth: Sequence[float]) -> float:
    """Distance in the plane between an answer and the ground truth (``inf`` when unanswered)."""
    if answer is None:
        return math.inf
    return math.hypot(float(answer[0]) - float(truth[0]), float(answer[1]) - float(truth[1]))


def success_rate(errors: Iterable[float], threshold: float) -> float:
    """Fraction of questions answered within ``threshold`` metres (0.0 for no questions)."""
    e = np.asarray(list(errors), dtype=float)
    return float(np.mean(e <= threshold)) if e.size else 0.0


def error_stats(errors: Iterable[float]) -> dict[str, Any]:
    """Mean and median over the answered questions, and how many were answered."""
    e = np.asarray(list(errors), dtype=float)
    answered = e[np.isfinite(e)]
    return {
        "n": int(e.size),
        "answered": int(answered.size),
        "mean_error": float(answered.mean()) if answered.size else None,
        "median_error": float(np.median(answered)) if answered.size else None,
    }


def success_curve(errors: Iterable[float], thresholds: Sequence[float]) -> list[float]:
    e = list(errors)
    return [success_rate(e, t) for t in thresholds]


def summarize(
    rows: Iterable[dict[str, Any]], thresholds: Sequence[float] = (15.0, 5.0)
) -> dict[str, dict[str, Any]]:
    """Per-category (and ``"all"``) success rates at each threshold plus error stats.

    ``rows`` need ``category`` and ``error`` (None: unanswered). The demo's table is this over
    the :class:`~metamemory.eval.rows.ResultRow` lines ``eval`` writes for the same cases, so the
    two agree by construction (``tests/test_demo.py``).
    """
    by_cat: dict[str, list[float]] = {}
    for r in rows:
        error = math.inf if r.get("error") is None else float(r["error"])
        by_cat.setdefault(r["category"], []).append(error)
    by_cat["all"] = [e for errs in by_cat.values() for e in errs]
    out = {}
    for cat, errs in by_cat.items():
        out[cat] = {**error_stats(errs), **{f"success@{t:g}": success_rate(errs, t) for t in thresholds}}
    return out
