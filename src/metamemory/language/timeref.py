"""Time references in questions: the asker's "now", and phrases that limit when something was seen.

Pure functions on :class:`datetime.datetime`; no memory, no model. Unix seconds are what a
memory stores (``MemoryRecord.time``), so windows come out as unix seconds.

Time zones: a time that carries a zone keeps it. A naive time (``--now 2026-12-15T17:00``, a clock
time in a question) is wall-clock time in the zone of ``now``, and a naive ``now`` is UTC. ISO
strings written for answers are zone-aware, in the zone of ``now`` (UTC unless ``--now`` gave one).

A question may state its own clock, as the NaVQA questions do: "You started moving at 2023-01-16
10:55:32. The current time is 2023-01-16 11:03:02 ..." (:func:`stated_times`). Those wall-clock
times name no zone; :func:`fit_zone` picks the UTC offset that puts them inside the memory's span.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import UTC, date, datetime, time, timedelta, timezone, tzinfo
from typing import Any

from ..clock import parse_time
from ..errors import MetamemoryError

F = re.IGNORECASE

#: "at 10:00" means within this many seconds of it; "around/about 10:00" within ``APPROX_S``
AT_S = 15 * 60.0
APPROX_S = 30 * 60.0
#: parts of a day, as (start hour, end hour) wall-clock; the end may pass midnight (> 24)
DAY_PARTS = {"morning": (5, 12), "afternoon": (12, 18), "evening": (18, 24), "night": (18, 30)}

_ISO = r"\d{4}-\d{2}-\d{2}(?:[ T]\d{1,2}:\d{2}(?::\d{2}(?:\.\d+)?)?)?(?:Z|[+-]\d{2}:?\d{2})?"
_STARTED = re.compile(rf"\byou\s+started\s+moving\s+at\s+(?P<t>{_ISO})\s*[.,;]?\s*", F)
_CURRENT = re.compile(rf"\b(?:the\s+)?current\s+time\s+is\s+(?P<t>{_ISO})\s*(?:[.,;]\s*|and\s+)?", F)
_NUMBERS = {
    "a": 1, "an": 1, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7,
    "eight": 8, "nine": 9, "ten": 10, "fifteen": 15, "twenty": 20, "thirty": 30, "forty": 40,
    "forty-five": 45, "fifty": 50, "sixty": 60, "few": 3, "a few": 3, "couple of": 2, "a couple of": 2,
}  # fmt: skip
_UNITS = {
    "second": 1.0,
    "sec": 1.0,
    "minute": 60.0,
    "min": 60.0,
    "hour": 3600.0,
    "hr": 3600.0,
    "day": 86400.0,
}
_NUM = r"(?P<n>\d+(?:\.\d+)?|a\s+few|a\s+couple\s+of|couple\s+of|few|forty-five|[a-z]+)"
_UNIT = r"(?P<unit>seconds?|secs?|minutes?|mins?|hours?|hrs?|days?)"
_CLOCK = r"(?P<h>\d{1,2})(?::(?P<m>\d{2}))?\s*(?P<ap>a\.?m\.?|p\.?m\.?|o'?clock)?(?![\w:])"


def parse_now(value: str | float | int | datetime) -> datetime:
    """``--now`` as a zone-aware datetime: ISO 8601 with or without a zone (naive is UTC; a zone
    name may follow in brackets or after a space, ``2026-12-15T17:00[Europe/Paris]``), or unix
    seconds (:func:`metamemory.clock.parse_time`). Raises MetamemoryError naming ``--now`` for
    anything else."""
    if isinstance(value, datetime):
        return value if value.tzinfo is not None else value.replace(tzinfo=UTC)
    if isinstance(value, int | float) and not isinstance(value, bool):
        return datetime.fromtimestamp(float(value), UTC)
    try:
        return parse_time(str(value))
    except ValueError as exc:
        raise MetamemoryError(
            f"--now {value!r} is not a time: give ISO 8601 (2026-12-15T17:00, 2026-12-15T17:00+01:00, "
            f"2026-12-15T17:00[Europe/Paris]) or unix seconds ({exc})"
        ) from None


def iso(unix: float, zone: tzinfo | None = None) -> str:
    """Unix seconds as a zone-aware ISO 8601 string (seconds precision), in ``zone`` (UTC by default)."""
    return datetime.fromtimestamp(round(float(unix)), zone or UTC).isoformat()


@dataclass(frozen=True)
class Stated:
    """The clock a question states: when the asker "started moving" and "the current time" (naive
    or aware, as written), and the question without those clauses."""

    started: datetime | None
    current: datetime | None
    text: str


def stated_times(text: str) -> Stated:
    """Cut "You started moving at T." and "The current time is T" out of ``text``."""
    times: dict[str, datetime | None] = {"started": None, "current": None}
    for name, rule in (("started", _STARTED), ("current", _CURRENT)):
        m = rule.search(text)
        if m:
            try:
                times[name] = datetime.fromisoformat(m.group("t").replace(" ", "T", 1))
            except ValueError:
                continue
            text = text[: m.start()] + text[m.end() :]
    return Stated(times["started"], times["current"], re.sub(r"[ \t]+", " ", text).strip())


#: a stated time this far (s) outside the memory still reads it in a whole-hour zone, rather than a
#: rare quarter-hour one that happens to put it inside
ZONE_SLACK_S = 120.0


def fit_zone(naive: datetime, span: tuple[float, float] | None, at_end: bool = True) -> tzinfo:
    """The UTC offset that reads wall-clock ``naive`` inside ``span`` (unix seconds). Whole hours
    (nearly every zone) that put it inside or within :data:`ZONE_SLACK_S` of it (the asker's "current
    time" may come a little after the last memory) first, the one nearest the span's end
    (``at_end``: a "current time") or start among them; else the quarter hour (up to 14 h) that puts
    it inside; else the whole hour that comes nearest. UTC without a span, or when nothing comes within a
    day. A stated clock is thus read the way the memory was recorded."""
    if naive.tzinfo is not None:
        return naive.tzinfo
    if span is None:
        return UTC
    lo, hi = span

    def unix(quarter: int) -> float:
        return naive.replace(tzinfo=timezone(timedelta(minutes=15 * quarter))).timestamp()

    def outside(quarter: int) -> float:
        return max(lo - unix(quarter), 0.0, unix(quarter) - hi)

    anchor = hi if at_end else lo
    whole = [q for q in range(-48, 57, 4) if outside(q) <= ZONE_SLACK_S]
    inside = [q for q in range(-48, 57) if outside(q) == 0.0]
    if whole:  # a "current time" a little after the last memory is still read in a whole-hour zone
        best = min(whole, key=lambda q: (outside(q), abs(anchor - unix(q))))
    elif inside:
        best = min(inside, key=lambda q: abs(anchor - unix(q)))
    else:
        best = min(range(-48, 57, 4), key=outside)
        if outside(best) > 86400.0:
            return UTC
    return UTC if best == 0 else timezone(timedelta(minutes=15 * best))


@dataclass(frozen=True)
class TimeRef:
    """What a question says about when: ``window`` (unix seconds, inclusive; None: no limit),
    ``order`` ("first", "last" or None), the phrases recognised, and the text without them."""

    window: tuple[float, float] | None = None
    order: str | None = None
    phrases: tuple[str, ...] = ()
    text: str = ""
    #: the question asks about the present ("right now", "currently", "now")
    present: bool = False


def _amount(n: str) -> float | None:
    n = re.sub(r"\s+", " ", n.lower())
    if re.fullmatch(r"\d+(?:\.\d+)?", n):
        return float(n)
    return float(_NUMBERS[n]) if n in _NUMBERS else None


def _seconds(n: str, unit: str) -> float | None:
    amount = _amount(n)
    u = unit.lower().rstrip("s") or unit.lower()
    return None if amount is None else amount * _UNITS.get(u, _UNITS.get(u[:3], 60.0))


def _clock(h: str, m: str | None, ap: str | None) -> time | None:
    hour, minute = int(h), int(m or 0)
    ap = (ap or "").lower().replace(".", "")
    if ap == "pm" and hour < 12:
        hour += 12
    elif ap == "am" and hour == 12:
        hour = 0
    if hour > 23 or minute > 59:
        return None
    return time(hour, minute)


class _Window:
    """The intersection of the windows the phrases give (unix seconds)."""

    def __init__(self) -> None:
        self.lo = float("-inf")
        self.hi = float("inf")

    def limit(self, lo: float | None = None, hi: float | None = None) -> None:
        if lo is not None:
            self.lo = max(self.lo, lo)
        if hi is not None:
            self.hi = min(self.hi, hi)

    def get(self) -> tuple[float, float] | None:
        return None if self.lo == float("-inf") and self.hi == float("inf") else (self.lo, self.hi)


def _at(now: datetime, day: date | None, clock: time) -> datetime:
    """``clock`` on ``day``; without a day, its latest occurrence not after ``now``."""
    when = datetime.combine(day or now.date(), clock, now.tzinfo)
    if day is None and when > now:
        when -= timedelta(days=1)
    return when


def _midnight(day: date, now: datetime) -> datetime:
    return datetime.combine(day, time(0), now.tzinfo)


_DATE = re.compile(rf"\b(?:on|at|of)\s+(?P<t>{_ISO})(?![\d:])", F)
_LAST_SPAN = re.compile(
    rf"\b(?:in|during|within|over|for)\s+the\s+(?:last|past|previous)\s+(?:{_NUM}\s+)?{_UNIT}", F
)
_AGO = re.compile(rf"\b(?:about\s+|around\s+|roughly\s+)?{_NUM}\s+{_UNIT}\s+ago\b", F)
_DAY_PART = re.compile(
    r"\b(?:(?P<day>yesterday|this|last|tonight)(?:\s+(?P<part>morning|afternoon|evening|night))?"
    r"|(?P<today>earlier\s+today|today))\b",
    F,
)
_BETWEEN = re.compile(
    rf"\bbetween\s+{_CLOCK}\s+and\s+(?P<h2>\d{{1,2}})(?::(?P<m2>\d{{2}}))?\s*(?P<ap2>[ap]\.?m\.?)?(?![\w:])",
    F,
)
_REL_CLOCK = re.compile(rf"\b(?P<rel>before|after|since|until|till|by|at|around|about)\s+{_CLOCK}", F)
_PRESENT = re.compile(r"\b(?:right\s+now|currently|at\s+the\s+moment|at\s+present|now)\b", F)
_ORDER_TIME = re.compile(r"\b(?:for\s+the\s+|the\s+)?(?P<o>first|last)\s+time\b", F)
_LAST = re.compile(r"\b(?:last|latest|most\s+recent(?:ly)?|lately)\b", F)
_FIRST = re.compile(r"\b(?:first(?!\s+aid)|earliest|initially)\b", F)


@dataclass(frozen=True)
class TimePhrase:
    """One time phrase a question holds, read without a clock: which rule read it (``rule``), its
    words (``words``) and the parts the rule names (``parts``: hours, minutes, units ...)."""

    rule: str
    words: str
    parts: tuple[tuple[str, str | None], ...]

    def part(self, name: str) -> str | None:
        return dict(self.parts).get(name)


@dataclass(frozen=True)
class TimePhrases:
    """A text's time phrases, read once (:func:`read_times`); :meth:`resolve` turns them into a
    window for a given now. ``text`` is the text without them; ``order`` and ``present`` need no
    clock."""

    phrases: tuple[TimePhrase, ...] = ()
    text: str = ""
    order: str | None = None
    present: bool = False

    @property
    def windowed(self) -> bool:
        """Whether a phrase limits the window (the present and an order do not)."""
        return any(p.rule not in ("present", "order") for p in self.phrases)

    def resolve(self, now: datetime) -> TimeRef:
        """The window these phrases give relative to ``now`` (zone-aware; naive is UTC)."""
        if now.tzinfo is None:
            now = now.replace(tzinfo=UTC)
        win = _Window()
        named: list[date] = []
        for p in self.phrases:
            _RESOLVERS.get(p.rule, _no_window)(p, now, win, named)
        return TimeRef(win.get(), self.order, tuple(p.words for p in self.phrases), self.text, self.present)


def _no_window(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    return None


def _on_date(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    written = p.part("t") or ""
    stamp = datetime.fromisoformat(written.replace(" ", "T", 1))
    stamp = stamp if stamp.tzinfo is not None else stamp.replace(tzinfo=now.tzinfo)
    if len(written) <= 10:  # a whole day
        win.limit(stamp.timestamp(), (stamp + timedelta(days=1)).timestamp())
    else:
        win.limit(stamp.timestamp() - AT_S, stamp.timestamp() + AT_S)


def _last_span(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    seconds = _seconds(p.part("n") or "1", p.part("unit") or "")
    if seconds is not None:
        win.limit(now.timestamp() - seconds, now.timestamp())


def _ago(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    seconds = _seconds(p.part("n") or "", p.part("unit") or "")
    if seconds is not None:
        t, tol = now.timestamp() - seconds, max(60.0, 0.25 * seconds)
        win.limit(t - tol, t + tol)


def _day_part(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    word, part = (p.part("day") or "").lower(), (p.part("part") or "").lower()
    if p.part("today"):
        win.limit(_midnight(now.date(), now).timestamp(), now.timestamp())
        named.append(now.date())
    elif word == "tonight" or (word and part):
        day = now.date() - timedelta(days=1) if word in ("yesterday", "last") else now.date()
        h0, h1 = DAY_PARTS[part or "night"]
        start = _midnight(day, now)
        win.limit((start + timedelta(hours=h0)).timestamp(), (start + timedelta(hours=h1)).timestamp())
        named.append(day)
    elif word == "yesterday":
        day = now.date() - timedelta(days=1)
        win.limit(_midnight(day, now).timestamp(), (_midnight(day, now) + timedelta(days=1)).timestamp())
        named.append(day)


def _between(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    c1 = _clock(p.part("h") or "", p.part("m"), p.part("ap") or p.part("ap2"))
    c2 = _clock(p.part("h2") or "", p.part("m2"), p.part("ap2"))
    if c1 is None or c2 is None:
        return
    a = _at(now, named[0] if named else None, c1)
    b = datetime.combine(a.date(), c2, now.tzinfo)
    win.limit(a.timestamp(), (b if b >= a else b + timedelta(days=1)).timestamp())


def _rel_clock(p: TimePhrase, now: datetime, win: _Window, named: list[date]) -> None:
    marker = (p.part("ap") or "").lower()
    c = _clock(p.part("h") or "", p.part("m"), None if marker.startswith("o") else marker)
    if c is None:
        return
    t = _at(now, named[0] if named else None, c).timestamp()
    rel = (p.part("rel") or "").lower()
    if rel in ("before", "until", "till", "by"):
        win.limit(hi=t)
    elif rel in ("after", "since"):
        win.limit(lo=t)
    else:
        tol = AT_S if rel == "at" else APPROX_S
        win.limit(t - tol, t + tol)


_RESOLVERS = {
    "date": _on_date, "last_span": _last_span, "ago": _ago, "day_part": _day_part,
    "between": _between, "rel_clock": _rel_clock,
}  # fmt: skip


def _is_date(written: str) -> bool:
    """Whether ``written`` is a real date (and time): "2026-13-45" is none."""
    try:
        datetime.fromisoformat(written.replace(" ", "T", 1))
    except ValueError:
        return False
    return True


def _is_clock(h: str | None, m: str | None, ap: str | None) -> bool:
    return h is not None and _clock(h, m, ap) is not None


#: each rule, in the order it reads, and whether a match of it is a time phrase (no clock needed)
_READERS: tuple[tuple[str, re.Pattern[str], Any], ...] = (
    ("date", _DATE, lambda g: _is_date(g["t"])),
    ("last_span", _LAST_SPAN, lambda g: _seconds(g["n"] or "1", g["unit"]) is not None),
    ("ago", _AGO, lambda g: _seconds(g["n"], g["unit"]) is not None),
    # a bare "this" / "last" is no time phrase
    ("day_part", _DAY_PART, lambda g: bool(g["today"] or (g["day"] or "").lower() == "tonight"
                                          or (g["day"] and g["part"]) or (g["day"] or "").lower() == "yesterday")),
    ("between", _BETWEEN, lambda g: bool(g["m"] or g["ap"] or g["m2"] or g["ap2"])
        and _is_clock(g["h"], g["m"], g["ap"] or g["ap2"]) and _is_clock(g["h2"], g["m2"], g["ap2"])),
    # "at 10" alone is not a clock time
    ("rel_clock", _REL_CLOCK, lambda g: bool(g["m"] or g["ap"]) and _is_clock(
        g["h"], g["m"], None if (g["ap"] or "").lower().startswith("o") else g["ap"])),
    ("present", _PRESENT, lambda g: True),
    ("order", _ORDER_TIME, lambda g: True),
)  # fmt: skip


def read_times(text: str) -> TimePhrases:
    """The time phrases of ``text``, read without a clock (:meth:`TimePhrases.resolve` places them):

    - dates: "on 2026-12-15", "at 2026-12-15 10:30";
    - spans back from now: "in the last 10 minutes", "in the past hour", "within the last two
      hours"; "5 minutes ago" (within a quarter of the span, at least a minute, of that instant);
    - parts of days: "this morning", "yesterday afternoon", "last night", "tonight", "today",
      "earlier today", "yesterday";
    - clock times, on the day named, else at their latest occurrence not after now: "at 10:00",
      "at 3 pm" (15 minutes either side), "around 15:30" (30 minutes), "before 3 pm", "after 10 am",
      "since 9:30", "until 11:00", "between 10 and 11 am". A bare number ("at 10") is no clock time;
    - the present: "right now", "currently", "now";
    - order: "the first time", "first", "earliest" -> first; "the last time", "last", "latest",
      "most recently" -> last.
    """
    found: list[TimePhrase] = []
    order: str | None = None
    for name, rule, accepts in _READERS:
        cut: list[tuple[int, int]] = []
        for m in rule.finditer(text):
            groups = m.groupdict()
            if not accepts(groups):
                continue
            found.append(TimePhrase(name, re.sub(r"\s+", " ", m.group(0).strip()), tuple(groups.items())))
            cut.append(m.span())
            if name == "order":
                order = groups["o"].lower()
        for a, b in reversed(cut):
            text = text[:a] + " " + text[b:]
    if order is None:
        order = "last" if _LAST.search(text) else "first" if _FIRST.search(text) else None
    clean = re.sub(r"\s+([?.!,;])", r"\1", re.sub(r"[ \t]+", " ", text)).strip()
    return TimePhrases(tuple(found), clean, order, any(p.rule == "present" for p in found))


def time_reference(text: str, now: datetime) -> TimeRef:
    """The window and order the time phrases of ``text`` give relative to ``now`` (zone-aware):
    :func:`read_times`, then :meth:`TimePhrases.resolve`."""
    return read_times(text).resolve(now)


def mentions_time(text: str) -> bool:
    """Does ``text`` hold a phrase :func:`time_reference` turns into a window?"""
    return read_times(text).windowed
