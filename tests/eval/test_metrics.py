from __future__ import annotations

import math

import pytest

from metamemory.eval.metrics import error_stats, planar_error, success_curve, success_rate, summarize


def test_planar_error_ignores_z_and_counts_no_answer_as_infinite():
    assert planar_error((3.0, 4.0), (0.0, 0.0, 100.0)) == 5.0
    assert planar_error(None, (0.0, 0.0)) == math.inf


def test_success_rate_is_inclusive_and_counts_unanswered_as_failures():
    errors = [0.0, 5.0, 15.0, 15.01, math.inf]
    assert success_rate(errors, 15.0) == pytest.approx(3 / 5)
    assert success_rate(errors, 5.0) == pytest.approx(2 / 5)
    assert success_rate([], 15.0) == 0.0


def test_error_stats_cover_answered_questions_only():
    stats = error_stats([1.0, 3.0, 8.0, math.inf])
    assert stats == {"n": 4, "answered": 3, "mean_error": 4.0, "median_error": 3.0}
    assert error_stats([math.inf])["mean_error"] is None


def test_success_curve_is_monotone():
    curve = success_curve([1, 2, 10, 20], [0, 1, 5, 15, 30])
    assert curve == [0.0, 0.25, 0.5, 0.75, 1.0]


def test_summarize_per_category_and_overall():
    rows = [
        {"category": "basic", "error": 2.0},
        {"category": "basic", "error": 20.0},
        {"category": "global", "error": 10.0},
    ]
    s = summarize(rows)
    assert s["basic"]["success@15"] == 0.5 and s["basic"]["success@5"] == 0.5
    assert s["global"]["success@15"] == 1.0 and s["global"]["success@5"] == 0.0
    assert s["all"]["n"] == 3 and s["all"]["mean_error"] == pytest.approx(32 / 3)
