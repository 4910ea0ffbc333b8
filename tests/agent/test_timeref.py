"""Time references: --now, the clock a question states, and phrases turned into windows."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone

import pytest

from metamemory.errors import MetamemoryError
from metamemory.language.timeref import fit_zone, iso, parse_now, read_times, stated_times, time_reference

NOW = datetime(2026, 12, 15, 17, 0, tzinfo=UTC)
PARIS_WINTER = timezone(timedelta(hours=1))


def _at(hour: int, minute: int = 0, day: int = 15, zone=UTC) -> float:
    return datetime(2026, 12, day, hour, minute, tzinfo=zone).timestamp()


@pytest.mark.parametrize(
    "text,expected",
    [
        ("2026-12-15T17:00", datetime(2026, 12, 15, 17, tzinfo=UTC)),  # naive: UTC
        ("2026-12-15T17:00Z", datetime(2026, 12, 15, 17, tzinfo=UTC)),
        ("2026-12-15T17:00+01:00", datetime(2026, 12, 15, 16, tzinfo=UTC)),
        ("2026-12-15T17:00[Europe/Paris]", datetime(2026, 12, 15, 16, tzinfo=UTC)),
        ("2026-12-15 17:00 Europe/Paris", datetime(2026, 12, 15, 16, tzinfo=UTC)),
        (str(_at(17)), datetime(2026, 12, 15, 17, tzinfo=UTC)),
    ],
)
def test_now_parses_iso_with_or_without_a_zone_and_unix_seconds(text, expected):
    now = parse_now(text)
    assert now.tzinfo is not None
    assert now == expected


def test_now_keeps_its_zone_for_the_answers_it_writes():
    now = parse_now("2026-12-15T17:00+01:00")
    assert iso(now.timestamp(), now.tzinfo) == "2026-12-15T17:00:00+01:00"
    assert iso(now.timestamp()) == "2026-12-15T16:00:00+00:00"


@pytest.mark.parametrize("bad", ["yesterday", "2026-13-01T10:00", "17h", "2026-12-15T17:00[Mars/Base]", ""])
def test_a_bad_now_names_the_flag(bad):
    with pytest.raises(MetamemoryError, match="--now"):
        parse_now(bad)


@pytest.mark.parametrize(
    "phrase,window",
    [
        ("this morning", (_at(5), _at(12))),
        ("this afternoon", (_at(12), _at(18))),
        ("yesterday", (_at(0, day=14), _at(0))),
        ("yesterday afternoon", (_at(12, day=14), _at(18, day=14))),
        ("last night", (_at(18, day=14), _at(6))),
        ("today", (_at(0), NOW.timestamp())),
        ("in the last 10 minutes", (NOW.timestamp() - 600, NOW.timestamp())),
        ("in the past hour", (NOW.timestamp() - 3600, NOW.timestamp())),
        ("within the last two hours", (NOW.timestamp() - 7200, NOW.timestamp())),
        ("at 10:00", (_at(9, 45), _at(10, 15))),
        ("around 3 pm", (_at(14, 30), _at(15, 30))),
        ("before 3 pm", (float("-inf"), _at(15))),
        ("since 9:30 am", (_at(9, 30), float("inf"))),
        ("between 10 and 11 am", (_at(10), _at(11))),
        ("on 2026-12-14", (_at(0, day=14), _at(0))),
    ],
)
def test_phrases_give_windows_relative_to_now(phrase, window):
    ref = time_reference(f"Where was the red toolbox {phrase}?", NOW)
    assert ref.window == pytest.approx(window)
    assert ref.text == "Where was the red toolbox?"  # the phrase is cut out for the target parser
    assert ref.phrases == (phrase,)


def test_clock_times_name_their_latest_occurrence_or_the_day_named():
    # at 09:00, "at 10:00" was yesterday's; "yesterday at 8 am" is yesterday's 08:00
    early = datetime(2026, 12, 15, 9, 0, tzinfo=UTC)
    assert time_reference("at 10:00", early).window == pytest.approx(
        (_at(9, 45, day=14), _at(10, 15, day=14))
    )
    assert time_reference("yesterday at 8 am", NOW).window == pytest.approx(
        (_at(7, 45, day=14), _at(8, 15, day=14))
    )


def test_a_zone_on_now_makes_phrases_local():
    now = NOW.astimezone(PARIS_WINTER)  # 18:00 in Paris
    assert time_reference("this morning", now).window == pytest.approx(
        (_at(5, zone=PARIS_WINTER), _at(12, zone=PARIS_WINTER))
    )


def test_minutes_ago_is_an_instant_with_a_tolerance():
    lo, hi = time_reference("Where was it 20 minutes ago?", NOW).window
    instant = NOW.timestamp() - 1200
    assert lo < instant < hi and hi - lo == pytest.approx(2 * 300)  # a quarter of the span each side


@pytest.mark.parametrize(
    "question,order",
    [
        ("When did I last see the cat?", "last"),
        ("When did I see the cat for the first time?", "first"),
        ("When was the last time I saw the cat?", "last"),
        ("When did I first enter the building?", "first"),
        ("When did I see the first aid kit?", None),  # a name, not an order
        ("Did I see a cat in the last 10 minutes?", None),  # a span, not an order
        ("When did I see the cat last night?", None),
    ],
)
def test_order_words(question, order):
    assert time_reference(question, NOW).order == order


def test_present_and_bare_numbers():
    assert time_reference("Are you stopped in a loading zone right now?", NOW).present
    ref = time_reference("Where is room 10 at 10?", NOW)  # no am/pm, no minutes: no clock time
    assert ref.window is None and ref.text == "Where is room 10 at 10?"


def test_the_stated_clock_is_cut_out():
    q = (
        "You started moving at 2023-01-16 10:55:32. The current time is 2023-01-16 11:03:02 and you are "
        "located at [1.42, 2.28, -0.17]. \n When did you leave the building?"
    )
    stated = stated_times(q)
    assert stated.started == datetime(2023, 1, 16, 10, 55, 32)
    assert stated.current == datetime(2023, 1, 16, 11, 3, 2)
    assert "2023" not in stated.text and "[1.42, 2.28, -0.17]" in stated.text
    assert stated.text.endswith("When did you leave the building?")


def test_a_naive_stated_clock_is_read_in_the_offset_of_the_memory():
    wall = datetime(2023, 1, 16, 11, 3, 2)
    truth = wall.replace(tzinfo=timezone(timedelta(hours=-5))).timestamp()
    zone = fit_zone(wall, (truth - 500.0, truth + 10.0))
    assert wall.replace(tzinfo=zone).timestamp() == truth
    assert fit_zone(wall, None) is UTC
    assert fit_zone(wall, (0.0, 10.0)) is UTC  # no offset comes near: UTC
    # a quarter-hour zone only when no whole hour fits
    nepal = timezone(timedelta(hours=5, minutes=45))
    t = wall.replace(tzinfo=nepal).timestamp()
    assert wall.replace(tzinfo=fit_zone(wall, (t - 60.0, t + 60.0))).timestamp() == t
    # "the current time" 20 s after the last memory: still the whole hour, not the quarter hour
    # (-04:45) that happens to put it inside
    assert fit_zone(wall, (truth - 1300.0, truth - 20.0)) == timezone(timedelta(hours=-5))


def test_phrases_are_read_without_a_clock_and_placed_with_one():
    read = read_times("Where was the bin between 10 and 11 am yesterday?")
    assert [p.rule for p in read.phrases] == ["day_part", "between"] and read.windowed
    assert read.text == "Where was the bin?"
    assert read.resolve(NOW) == time_reference("Where was the bin between 10 and 11 am yesterday?", NOW)
    assert not read_times("Is the bin here right now?").windowed  # the present is no window


def test_an_impossible_date_is_no_time_phrase():
    ref = time_reference("Where was the bin on 2026-13-45?", NOW)
    assert ref.window is None and "2026-13-45" in ref.text
