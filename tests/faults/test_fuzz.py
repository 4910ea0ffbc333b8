"""Property-based fuzzing (Hypothesis, bounded and seeded by Hypothesis' own derandomised runs):
the value validator, the captions reader, the pose readers, the frame spool's poses and the
question parser never let an exception other than their own refusal escape, and nothing they
accept holds a non-finite or out-of-bound value."""

from __future__ import annotations

import json
import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from metamemory.errors import MetamemoryError, RecordingError  # noqa: E402
from metamemory.validate import (  # noqa: E402
    MAX_CAPTION_CHARS,
    MAX_TIME,
    MIN_TIME,
    InvalidValueError,
    check_caption,
    check_coordinate,
    check_position,
    check_time,
    world_bound,
)

FAST = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

#: any JSON-ish scalar a hostile or careless file may hold where a number belongs
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4), max_leaves=12)
near_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([1e308, -1e308, 1e15, 1.7e9, 0.0, 5e5, -2e6]),
)


@FAST
@given(scalars)
def test_the_validator_accepts_only_bounded_finite_numbers(value) -> None:
    for check, low, high in (
        (check_coordinate, -world_bound(), world_bound()),
        (check_time, MIN_TIME, MAX_TIME),
    ):
        try:
            out = check(value, "fuzz")
        except InvalidValueError as exc:
            assert "fuzz" in str(exc)
        else:
            assert isinstance(out, float) and math.isfinite(out) and low <= out <= high


@FAST
@given(values)
def test_check_position_and_caption_refuse_by_name(value) -> None:
    try:
        xyz = check_position(value, "p")
    except InvalidValueError:
        pass
    else:
        assert len(xyz) == 3 and all(math.isfinite(v) and abs(v) <= world_bound() for v in xyz)
    try:
        text, cut = check_caption(value, "c")
    except InvalidValueError:
        pass
    else:
        assert text.strip() == text and 0 < len(text) <= MAX_CAPTION_CHARS and isinstance(cut, bool)


entries = st.fixed_dictionaries(
    {"caption": st.one_of(st.text(max_size=30), scalars), "time": near_numbers, "position": st.lists(near_numbers, min_size=0, max_size=4)},
    optional={"start_time": near_numbers, "end_time": near_numbers, "yaw": near_numbers},
)
documents = st.one_of(st.lists(st.one_of(entries, values), max_size=6), values)


@FAST
@given(documents)
def test_the_captions_reader_refuses_or_yields_only_storable_segments(tmp_path_factory, doc) -> None:
    from metamemory.recordings.captions import CaptionsRecording

    path = tmp_path_factory.mktemp("cap") / "c.json"
    path.write_text(json.dumps(doc, default=str))  # NaN/Infinity literals included: json writes them
    try:
        rec = CaptionsRecording(path)
    except RecordingError:
        return
    for s in rec.segments():
        assert all(math.isfinite(v) and abs(v) <= world_bound() for v in s.position)
        assert MIN_TIME <= s.start_time <= s.end_time <= MAX_TIME and math.isfinite(s.yaw)
        assert s.caption and len(s.caption) <= MAX_CAPTION_CHARS


lines = st.lists(
    st.lists(st.one_of(near_numbers.map(repr), st.text(alphabet="0123456789.-e+nainf", max_size=6)), max_size=9).map(" ".join),
    max_size=6,
).map("\n".join)


@FAST
@given(lines)
def test_the_pose_text_reader_refuses_by_name(tmp_path_factory, text) -> None:
    from metamemory.recordings.poses import read_pose_text

    path = tmp_path_factory.mktemp("odo") / "odometry.txt"
    path.write_text(text)
    try:
        track = read_pose_text(path)
    except RecordingError:
        return
    import numpy as np

    assert np.isfinite(track.times).all() and np.isfinite(track.xyz).all() and np.isfinite(track.yaw).all()


@FAST
@given(st.one_of(st.lists(st.one_of(st.fixed_dictionaries({"time": near_numbers, "position": st.lists(near_numbers, max_size=4)}), values), max_size=4).map(json.dumps), st.text(max_size=40)))
def test_the_frame_spool_poses_refuse_or_hold_bounded_values(raw) -> None:
    from metamemory.serve.errors import InvalidRequestError
    from metamemory.serve.frames import poses_text

    try:
        out = poses_text(raw)
    except InvalidRequestError:
        return
    if raw.lstrip()[:1] in ("[", "{"):  # JSON poses were converted: every number checked
        for row in out.split("\n"):
            if row:
                t, *xyz = (float(v) for v in row.split())
                assert MIN_TIME <= t <= MAX_TIME and all(abs(v) <= world_bound() for v in xyz[:3])


questions = st.one_of(
    st.text(max_size=80),
    st.builds(
        lambda lead, a, b, tail: f"{lead} [{a}, {b}] {tail}",
        st.sampled_from(["I am at", "where is the door from", "at", "coordinates", "x=", ""]),
        near_numbers.map(str),
        near_numbers.map(str),
        st.sampled_from(["where is the red door?", "how far is the gym", "", "?"]),
    ),
)


@settings(FAST, max_examples=80)
@given(questions)
def test_the_question_parser_never_raises_anything_but_its_own_error(text) -> None:
    from metamemory.language.parse import parse_question

    try:
        parsed = parse_question(text)
    except MetamemoryError:
        return
    if parsed.at is not None:
        assert all(math.isfinite(v) for v in parsed.at)
