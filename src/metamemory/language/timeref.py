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


def time_reference(text: str, now: datetime) -> TimeRef:
    """The window and order a question's time phrases give, relative to ``now`` (zone-aware):

    - dates: "on 2026-12-15", "at 2026-12-15 10:30";
    - spans back from now: "in the last 10 minutes", "in the past hour", "within the last two
      hours"; "5 minutes ago" (within a quarter of the span, at least a minute, of that instant);
    - parts of days: "this morning", "yesterday afternoon", "last night", "tonight", "today",
      "earlier today", "yesterday";
    - clock times, on the day named, else at their latest occurrence not after ``now``: "at 10:00",
      "at 3 pm" (15 minutes either side), "around 15:30" (30 minutes), "before 3 pm", "after 10 am",
      "since 9:30", "until 11:00", "between 10 and 11 am". A bare number ("at 10") is no clock time;
    - the present: "right now", "currently", "now";
    - order: "the first time", "first", "earliest" -> first; "the last time", "last", "latest",
      "most recently" -> last.
    """
    if now.tzinfo is None:
        now = now.replace(tzinfo=UTC)
    win = _Window()
    phrases: list[str] = []
    state = {"s": text, "present": False, "order": None}

    def apply(rule: re.Pattern[str], use) -> None:
        """Call ``use`` on each match; the matches it accepts (returns True) are cut out."""
        s = state["s"]
        cut: list[tuple[int, int]] = []
        for m in rule.finditer(s):
            if use(m):
                phrases.append(re.sub(r"\s+", " ", m.group(0).strip()))
                cut.append(m.span())
        for a, b in reversed(cut):
            s = s[:a] + " " + s[b:]
        state["s"] = s

    def on_date(m: re.Match[str]) -> bool:
        stamp = datetime.fromisoformat(m.group("t").replace(" ", "T", 1))
        stamp = stamp if stamp.tzinfo is not None else stamp.replace(tzinfo=now.tzinfo)
        if len(m.group("t")) <= 10:  # a whole day
            win.limit(stamp.timestamp(), (stamp + timedelta(days=1)).timestamp())
        else:
            win.limit(stamp.timestamp() - AT_S, stamp.timestamp() + AT_S)
        return True

    def last_span(m: re.Match[str]) -> bool:
        seconds = _seconds(m.group("n") or "1", m.group("unit"))
        if seconds is None:
            return False
        win.limit(now.timestamp() - seconds, now.timestamp())
        return True

    def ago(m: re.Match[str]) -> bool:
        seconds = _seconds(m.group("n"), m.group("unit"))
        if seconds is None:
            return False
        t, tol = now.timestamp() - seconds, max(60.0, 0.25 * seconds)
        win.limit(t - tol, t + tol)
        return True

    named: list[date] = []

    def day_part(m: re.Match[str]) -> bool:
        word, part = (m.group("day") or "").lower(), (m.group("part") or "").lower()
        if m.group("today"):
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
        else:  # a bare "this" / "last": not a time phrase
            return False
        return True

    def between(m: re.Match[str]) -> bool:
        c1 = _clock(m.group("h"), m.group("m"), m.group("ap") or m.group("ap2"))
        c2 = _clock(m.group("h2"), m.group("m2"), m.group("ap2"))
        if c1 is None or c2 is None or not (m.group("m") or m.group("ap") or m.group("m2") or m.group("ap2")):
            return False
        a = _at(now, named[0] if named else None, c1)
        b = datetime.combine(a.date(), c2, now.tzinfo)
        win.limit(a.timestamp(), (b if b >= a else b + timedelta(days=1)).timestamp())
        return True

    def rel_clock(m: re.Match[str]) -> bool:
        marker = (m.group("ap") or "").lower()
        if not (m.group("m") or marker):
            return False  # "at 10" alone is not a clock time
        c = _clock(m.group("h"), m.group("m"), None if marker.startswith("o") else marker)
        if c is None:
            return False
        t = _at(now, named[0] if named else None, c).timestamp()
        rel = m.group("rel").lower()
        if rel in ("before", "until", "till", "by"):
            win.limit(hi=t)
        elif rel in ("after", "since"):
            win.limit(lo=t)
        else:
            tol = AT_S if rel == "at" else APPROX_S
            win.limit(t - tol, t + tol)
        return True

    def present(m: re.Match[str]) -> bool:
        state["present"] = True
        return True

    def order_time(m: re.Match[str]) -> bool:
        state["order"] = m.group("o").lower()
        return True

    for rule, use in (
        (_DATE, on_date),
        (_LAST_SPAN, last_span),
        (_AGO, ago),
        (_DAY_PART, day_part),
        (_BETWEEN, between),
        (_REL_CLOCK, rel_clock),
        (_PRESENT, present),
        (_ORDER_TIME, order_time),
    ):
        apply(rule, use)
    s = state["s"]
    order = state["order"]
    if order is None:
        order = "last" if _LAST.search(s) else "first" if _FIRST.search(s) else None
    clean = re.sub(r"\s+([?.!,;])", r"\1", re.sub(r"[ \t]+", " ", s)).strip()
    return TimeRef(win.get(), order, tuple(phrases), clean, bool(state["present"]))


def mentions_time(text: str) -> bool:
    """Does ``text`` hold a phrase :func:`time_reference` turns into a window?"""
    probe = time_reference(text, datetime(2000, 1, 1, 12, tzinfo=UTC))
    return probe.window is not None
