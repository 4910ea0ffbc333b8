"""The asker's stated position, in any common written form.

"I am at [x, y, z]", "at 12, -4", "(12,-4)", "x=12, y=-4", "x: 12 y: -4", "coords: 12.5/-4",
"position 12 -4", a bare "12,-4" ... are all read the same way, structurally rather than as a list
of phrasings:

1. a *run* is two or three numbers separated by commas, slashes, semicolons or spaces, each
   optionally labelled x/y/z ("x=", "x:", "x "), the whole optionally in brackets;
2. a run is *not* a position when it names something else: the word before it is a noun that takes
   a number as a name ("Room 12, 14", "gate 3 4"), a unit or plural noun follows it ("10, 20 metres",
   "seen 2, 3 times", "2, 3 chairs"), it is a date ("16/01/2023", "Jan 12, 2023"), it is quoted
   ('"12 4"'), part of a longer list of numbers, or a thousands separator ("1,000"). Numbers glued to
   letters, colons or hyphens ("3rd", "3D93F", "10:30", "room 4-12", "2023-01-16") never start a run;
3. a run of bare numbers with only spaces between them ("12 -4") needs a cue word before it ("at",
   "position", "coordinates" ...) unless every number has decimals ("GPS says 100.2 25.7"): spaces
   alone separate too many things that are not positions.

A run introduced as the speaker's position ("I am at", "my position is", "standing at",
"coordinates ...", "from", "at") is cut out of the text and reported as stated; any other accepted run
becomes "my position", so that "nearest to [3, 4]" still reads as a clause. z is dropped.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache

from ..words import AUXILIARIES, STOP_WORDS, lemma, wordset
from .common import NUM, F

#: nouns whose number is a name, not a coordinate ("Room 221", "gate 3, 4", "plate 12 34")
NUMBERED = wordset("""room building bldg hall floor level storey story gate door bay platform lot block wing suite
    office lab classroom apartment apt flat unit terminal dock stall section aisle row seat lane zone exit
    entrance locker desk table court field page item step number no version plate sign label code id tag
    model bus route line track""")
#: what a count, a time or a distance is counted in ("10, 20 metres", "at 3, 4 pm", "2, 3 times")
UNITS = wordset("""m meter meters metre metres km kilometer kilometers kilometre kilometres cm mm ft feet foot yd
    yard yards mi mile miles minute minutes min mins second seconds sec secs s hour hours hr hrs h am pm
    o'clock time times degree degrees deg percent people persons""")
MONTHS = wordset("""jan january feb february mar march apr april may jun june jul july aug august sep sept
    september oct october nov november dec december""")
#: words after which bare space-separated numbers read as a position ("at 12 -4", "coordinates 12 -4")
CUES = wordset("""at from position coordinates coordinate coords coord location pose point spot standing located
    start starting""")
#: no map is this large (metres); a value beyond it is a measurement, an id or a typo
MAX_ABS = 1e6

_SEP = r"\s*[,;/]\s*|\s+"


def _element(i: int) -> str:
    """One number of a run, optionally labelled ("x=12"); never glued to letters, ':', '-' or '.'."""
    return (
        rf"(?:(?<!\w)(?P<l{i}>[xyz])\s*[=:]?\s*)?"
        rf"(?<![\w.$#+\-])(?<!\d:)(?P<n{i}>{NUM})(?![\w%]|[.:]\d|[-+]?\d)"
    )


_RUN = re.compile(
    rf"(?P<open>[\[(]\s*)?{_element(1)}(?P<s1>{_SEP}){_element(2)}"
    rf"(?:(?P<s2>{_SEP}){_element(3)})?(?P<close>\s*[\])])?",
    F,
)
_SPEAKER = r"(?:i\s+am|i'm|im|we\s+are|we're|you\s+are|you're)"
_NOUN = r"(?:position|location|coordinates?|coords?|pose|point|spot)"
_OF_NOUN = rf"(?:(?:the\s+)?{_NOUN}\s*(?:of\s+)?[:=]?\s*)?"
#: what introduces the speaker's position, read backwards from the run (anchored at its start)
_LEAD = re.compile(
    rf"(?:\b{_SPEAKER}\s+(?:(?:currently|now|right\s+now|just|still)\s+)?"
    rf"(?:(?:located|standing|positioned|sitting|waiting|parked|stationed)\s+)?(?:right\s+)?"
    rf"(?:at|in|on|by)\s+{_OF_NOUN}"
    rf"|\b(?:my|our)\s+(?:(?:current|present|own)\s+)?{_NOUN}\s*(?:is|are|:|=)?\s*[:=]?\s*(?:at\s+)?"
    rf"|(?<!\bto )(?<!\bnear )(?<!\bof )(?<!\bthe )\b(?:(?:current|present)\s+)?"
    r"(?:position|location|coordinates?|coords?|pose)\s*(?:is|are)?\s*[:=]?\s*"
    rf"|\b(?:standing|located|positioned|parked|waiting|sitting)\s+(?:right\s+)?(?:at|on|in|by)\s+{_OF_NOUN}"
    rf"|\b(?:(?:starting|start|starts)\s+)?(?:from|at)\s+{_OF_NOUN})$",
    F,
)
#: "[25.0, 5.0, 0.5] is where I am": the speaker's position named after the run
_AFTER = re.compile(
    r"^\s+(?:is\s+)?(?:where\s+(?:i|we)\s+(?:am|are)|my\s+(?:current\s+)?(?:position|location))", F
)
#: cut with a stated position: "I am at [1, 2] now"
_NOW = re.compile(r"^\s+(?:now|currently|right\s+now)\b", F)
#: a cue noun just before a run that is not the speaker's ("nearest to point 3 4"): replaced with it
_CUE_NOUN = re.compile(rf"(?:\b(?:the|a)\s+)?\b{_NOUN}\s*[:=]?\s*$", F)
_WORD_AFTER = re.compile(r"^\s*(a\.m\.|p\.m\.|[a-z]+(?:'[a-z]+)?)", F)
_WORD_BEFORE = re.compile(r"([a-z]+)\.?\s*[#:]?\s*$", F)
_QUOTED = re.compile(r"\"[^\"]*\"|(?<!\w)'[^']*'(?!\w)")
_LIST_BEFORE = re.compile(rf"{NUM}\s*[,;/]\s*$")
_LIST_AFTER = re.compile(rf"^(?:\s*[,;/]\s*|\s*,?\s*(?:and|or)\s+){NUM}", F)


@dataclass(frozen=True)
class _Run:
    """Two or three numbers that may be a position, where they are and how they were written."""

    start: int
    end: int
    numbers: tuple[str, ...]
    labels: tuple[str, ...]
    separators: tuple[str, ...]
    bracketed: bool

    @property
    def values(self) -> tuple[float, ...]:
        return tuple(float(n) for n in self.numbers)

    @property
    def xy(self) -> tuple[float, float]:
        return self.values[0], self.values[1]


def _runs(m: re.Match[str]) -> list[_Run]:
    """The run a match found and, for three numbers, its first two (the third may be a count)."""
    count = 3 if m.group("n3") is not None else 2
    out = []
    for k in range(count, 1, -1):
        whole = k == count and m.group("open") is not None and m.group("close") is not None
        first = m.start("l1") if m.group("l1") is not None else m.start("n1")
        out.append(
            _Run(
                start=m.start() if whole else first,
                end=m.end() if whole else m.end(f"n{k}"),
                numbers=tuple(m.group(f"n{i}") for i in range(1, k + 1)),
                labels=tuple((m.group(f"l{i}") or "").lower() for i in range(1, k + 1)),
                separators=tuple(m.group(f"s{i}") for i in range(1, k)),
                bracketed=whole,
            )
        )
    return out


@lru_cache(maxsize=4096)
def _counted(word: str) -> bool:
    """Is ``word`` what numbers before it count or measure: a unit, or any plural noun ("chairs")?"""
    from lemminflect import getAllLemmas

    w = word.lower()
    if w in UNITS:
        return True
    if w in STOP_WORDS or w in AUXILIARIES:
        return False
    found = getAllLemmas(w)
    return "AUX" not in found and any(base != w for base in found.get("NOUN", ()))


def _is_date(run: _Run, before: str) -> bool:
    """'16/01/2023', '2023/1/16', '12/4/23', 'Jan 12, 2023': slashed days, months (and a year), or
    numbers after a month's name. '2000/1500' has no day or month in it and stays a position."""
    if before in MONTHS:
        return True
    values = run.values
    if any(run.labels) or not all(
        s.strip() == "/" and v.is_integer() and v >= 0
        for s, v in zip(("/", *run.separators), values, strict=True)
    ):
        return False
    days = [v for v in values if not 1900 <= v <= 2100]
    return all(v <= 31 for v in days) and (len(values) == 3 or len(days) < len(values))


def _excluded(run: _Run, text: str, quoted: list[tuple[int, int]]) -> bool:
    """Does the run name something other than a position (see the module docs, rule 2)?"""
    head, tail = text[: run.start], text[run.end :]
    word = _WORD_BEFORE.search(head)
    before = word.group(1).lower() if word else ""
    return (
        any(not math.isfinite(v) or abs(v) > MAX_ABS for v in run.values)
        or before in NUMBERED
        or lemma(before) in NUMBERED
        or _measured(tail)
        or _is_date(run, before)
        or any(a <= run.start and run.end <= b for a, b in quoted)
        or (not run.bracketed and _in_list(head, tail))
        or _thousands(run)
        or not _labels_ok(run.labels)
    )


def _measured(tail: str) -> bool:
    """Is the number before ``tail`` a count or a measure ("... 3 times", "... 20 metres")?"""
    after = _WORD_AFTER.match(tail)
    return after is not None and _counted(after.group(1).replace(".", ""))


def _in_list(head: str, tail: str) -> bool:
    """Is the run part of a longer list of numbers ("1, 2, 3, 4", "1, 2 and 3")?

    A number after it that counts something of its own ("at 12, -4, 5 minutes ago") is no list.
    """
    more = _LIST_AFTER.match(tail)
    return _LIST_BEFORE.search(head) is not None or (more is not None and not _measured(tail[more.end() :]))


def _thousands(run: _Run) -> bool:
    """'1,000' is one number written with a thousands separator, not the position (1, 0)."""
    return re.fullmatch(r"\d{1,3}", run.numbers[0]) is not None and all(
        s == "," and re.fullmatch(r"\d{3}", n) is not None
        for s, n in zip(run.separators, run.numbers[1:], strict=True)
    )


def _labels_ok(labels: tuple[str, ...]) -> bool:
    """Labels, when given, are given for every number and in order: x, y (, z)."""
    return not any(labels) or labels == ("x", "y", "z")[: len(labels)]


def _cued(run: _Run, head: str) -> bool:
    """Does a run need no cue (brackets, labels, a comma or slash), or is one there ("at 12 -4")?"""
    if run.bracketed or any(run.labels) or any(s.strip() for s in run.separators):
        return True
    if all("." in n for n in run.numbers):  # "my GPS says 100.2 25.7": decimals count and name nothing
        return True
    word = _WORD_BEFORE.search(head)
    return (word is not None and word.group(1).lower() in CUES) or _LEAD.search(head) is not None


def _find(text: str, quoted: list[tuple[int, int]]) -> list[_Run]:
    """Every run in ``text`` that reads as a position, left to right."""
    found: list[_Run] = []
    pos = 0
    while (m := _RUN.search(text, pos)) is not None:
        run = next(
            (r for r in _runs(m) if not _excluded(r, text, quoted) and _cued(r, text[: r.start])), None
        )
        if run is not None:
            found.append(run)
            pos = run.end
        else:  # "Room 221 12, -4": the second number may start a position of its own
            pos = m.start("l2") if m.group("l2") is not None else m.start("n2")
    return found


def _splice(text: str, start: int, end: int, insert: str = "") -> str:
    """``text`` with [start, end) replaced, without the doubled or stranded spaces a cut leaves."""
    pieces = [p for p in (text[:start].rstrip(" "), insert, text[end:].lstrip(" ")) if p]
    out = ""
    for p in pieces:
        out += p if not out or p[0] in ",.;:?!" else " " + p
    return out.strip()


def _stated(run: _Run, text: str) -> tuple[int, int] | None:
    """The span to cut when ``run`` is introduced as the speaker's position, else None."""
    lead = _LEAD.search(text[: run.start])
    tail = text[run.end :]
    named_after = _AFTER.match(tail)
    if lead is None and named_after is None:
        return None
    after = named_after or _NOW.match(tail)
    return (lead.start() if lead is not None else run.start), run.end + (after.end() if after else 0)


def extract_position(text: str) -> tuple[tuple[float, float] | None, str, bool]:
    """(position, text without it, whether it was introduced as the speaker's position).

    A stated position is cut out with what introduces it ("I am at [x, y, z]"); one that is not
    becomes "my position", so that "nearest to [3, 4]" still reads as a clause. z is dropped. The
    first stated position wins over an earlier one that is not.
    """
    runs = _find(text, [m.span() for m in _QUOTED.finditer(text)])
    for run in runs:
        span = _stated(run, text)
        if span is not None:
            return run.xy, _splice(text, *span), True
    if runs:
        run = runs[0]
        cue = _CUE_NOUN.search(text[: run.start])
        return run.xy, _splice(text, cue.start() if cue else run.start, run.end, "my position"), False
    return None, text, False
