"""What a question says about time, read once with the rest of the parse (:class:`TimeAsk`).

- the clock it states ("You started moving at T. The current time is T.": :func:`.timeref.stated_times`);
- its time phrases ("this morning", "in the last 10 minutes", "at 3 pm", "the first time"), read
  without a clock (:func:`.timeref.read_times`): the answering step places them once it knows now.
  A position question is narrowed by the phrases of its asking sentence only ("I have a meeting at
  3 pm. Where is the printer?" asks about no time); a time, duration or yes/no question by all;
- an event ("when did I leave the Gym", "how long after I entered the Library"): its object and
  whether its end or start is asked;
- "since when" (a start), "have I been" (the last stretch), "are you / am I" (the present);
- whether it asks about the robot's own stop ("did you stop in front of the building?") and where.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from datetime import datetime
from enum import StrEnum
from typing import Any

from ..chunk import noun_phrase
from ..timeref import Stated, TimePhrases, read_times, stated_times
from ..words import normalise
from .kind import DURATION, POSITION, TIME, Kind, position_form, question_sentence
from .target import event_object

F = re.IGNORECASE

_LEAVE = (
    r"leave|left|exit(?:ed)?|get\s+off(?:\s+of)?|got\s+off(?:\s+of)?|(?:go|went|come|came|get|got|step(?:ped)?)\s+out"
    r"(?:\s+of)?|depart(?:ed)?(?:\s+from)?"
)
_ENTER = (
    r"enter(?:ed)?|arrive(?:d)?\s+(?:at|in)|reach(?:ed)?|(?:get|got)\s+(?:to|into|in|on(?:to)?)|"
    r"(?:go|went|come|came|step(?:ped)?|walk(?:ed)?|drive|drove)\s+in(?:to)?"
)
_EVENT = re.compile(
    rf"\bwhere\s+(?:did|do|does|have|has|had)\s+(?:i|you|we)\s+(?:first\s+|last\s+|just\s+|finally\s+)?"
    rf"(?:(?P<leave>{_LEAVE})|(?P<enter>{_ENTER}))\s+(?P<object>[^?.!]+)",
    F,
)
_SINCE_WHEN = re.compile(r"\bsince\s+when\b", F)
_PERFECT = re.compile(r"\bhave\s+(?:i|you|we)\s+been\b", F)
_PRESENT_SELF = re.compile(r"^\s*(?:are\s+(?:you|we)|am\s+i)\b", F)

_SUBJECT = r"(?:i|you|we|the\s+robot)"
_STOP_VERB = (
    r"(?:stop(?:ped|ping)?|paus(?:e|ed|ing)|halt(?:ed|ing)?|wait(?:ed|ing)?|(?:stand|stood|standing)\s+still|"
    r"(?:come|came|coming)\s+to\s+a\s+(?:stop|halt))"
)
_ASKS_STOP = re.compile(
    rf"\b(?:did|do|does|have|has|had|were|was|are|am|is)\s+{_SUBJECT}\s+(?:ever\s+|just\s+|already\s+|been\s+)?"
    rf"{_STOP_VERB}\b",
    F,
)
_STOP_PLACE = re.compile(
    rf"{_STOP_VERB}\s+(?:right\s+|anywhere\s+)?(?:in\s+front\s+of|at|near|by|next\s+to|beside|outside|inside|in|on)"
    r"\s+(?P<place>[^?.!,;]+)",
    F,
)


class Boundary(StrEnum):
    """Which end of a sighting's run an event asks for."""

    START = "start"
    END = "end"


@dataclass(frozen=True)
class Event:
    """"when did I leave / enter X": ``thing`` (X, its noun phrase) and which end of its run is asked."""

    thing: str
    boundary: Boundary


@dataclass(frozen=True)
class Stop:
    """The question asks whether the robot stopped; ``place`` is where, if it names one."""

    place: str | None = None


@dataclass(frozen=True)
class TimeAsk:
    """What a question says about time (see the module docs); every field is read without a clock."""

    stated: Stated = field(default_factory=lambda: Stated(None, None, ""))
    #: the phrases that narrow the window (the asking sentence's, for a position question)
    phrases: TimePhrases = field(default_factory=TimePhrases)
    event: Event | None = None
    #: "since when": the start of the run is asked
    since_when: bool = False
    #: "have I been": the last stretch, when the question names no order
    perfect: bool = False
    #: "are you / am I ...", "right now": the present
    present: bool = False
    stop: Stop | None = None

    def to_json(self) -> dict[str, Any]:
        """The features as JSON values (stated clock times as written, ISO 8601)."""
        def written(t: datetime | None) -> str | None:
            return t.isoformat() if t is not None else None

        return {
            "started": written(self.stated.started),
            "current": written(self.stated.current),
            "phrases": [p.words for p in self.phrases.phrases],
            "order": self.order,
            "event": {"thing": self.event.thing, "boundary": self.event.boundary.value} if self.event else None,
            "since_when": self.since_when,
            "perfect": self.perfect,
            "present": self.present,
            "stop": {"place": self.stop.place} if self.stop else None,
        }

    @property
    def order(self) -> str | None:
        """"first", "last" or None, as the phrases say."""
        return self.phrases.order

    @property
    def boundary(self) -> Boundary | None:
        """Which end of a run a time question asks for: an event's, "since when" the start, else none."""
        if self.event is not None:
            return self.event.boundary
        return Boundary.START if self.since_when else None


def event_of(asked: str) -> Event | None:
    """The event a question asked as "where did I leave / enter X" names (None if it names none):
    X as its noun phrase, the place for "the first building" ("building")."""
    m = _EVENT.search(asked)
    if m is None:
        return None
    named = noun_phrase(m.group("object"))
    thing = named.text if named is not None else m.group("object").strip()
    thing = event_object("in " + thing) or thing
    return Event(thing, Boundary.END if m.group("leave") else Boundary.START)


def stop_of(sentence: str) -> Stop | None:
    """Whether ``sentence`` asks if the robot stopped, and where (the place after the stop verb)."""
    if not _ASKS_STOP.search(sentence):
        return None
    m = _STOP_PLACE.search(sentence)
    place = re.sub(r"^(?:the|a|an|this|that)\s+", "", m.group("place").strip(), flags=F) if m else ""
    return Stop(place or None)


def read_time_ask(stated: Stated, phrases: TimePhrases, asked: str, sentence: str) -> TimeAsk:
    """The time features of a question: its stated clock, the ``phrases`` that narrow it, ``asked``
    (the question in its "where ..." form, for the event) and the asking ``sentence`` (its time
    phrases cut, for a stop)."""
    rest = phrases.text
    return TimeAsk(
        stated=stated,
        phrases=phrases,
        event=event_of(asked),
        since_when=bool(_SINCE_WHEN.search(rest)),
        perfect=bool(_PERFECT.search(rest)),
        present=phrases.present or bool(_PRESENT_SELF.match(rest)),
        stop=stop_of(sentence),
    )


def time_and_body(text: str) -> tuple[Kind, str, TimeAsk]:
    """(the kind the question's leads ask for, the text the parser reads, its time features).

    The stated clock is cut first. A position question is read with the time phrases of its asking
    sentence cut out when they narrow the window ("Where was the toolbox this morning?"; a phrase in
    another sentence stays: "I have a meeting at 3 pm."); a time, duration or yes/no question with
    all of its time phrases cut, a time or duration question with its asking clause in "where ..."
    form (:func:`.kind.position_form`: "When did I last see the red toolbox?" is read as "where did I
    last see the red toolbox?"; the event it names is read from that form for every kind)."""
    stated = stated_times(text)
    kind, sentence = question_sentence(text)
    body = normalise(stated.text)
    if kind == POSITION:
        phrases = read_times(sentence)
        if phrases.windowed and sentence in body:
            body = body.replace(sentence, phrases.text)
        return kind, body, read_time_ask(stated, phrases, body, sentence)
    phrases = read_times(body)
    where = normalise(position_form(phrases.text))
    # "how long was I in the Library?" names its thing once asked as "where was I in the Library?";
    # a yes/no question names it as it stands ("Do you recall seeing a blue backpack?")
    body = where if kind in (TIME, DURATION) else normalise(phrases.text)
    return kind, body, read_time_ask(stated, phrases, where, question_sentence(phrases.text)[1])
