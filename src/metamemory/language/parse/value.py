"""The typed value a question parses into (:class:`Question`, built by :func:`.question.parse_question`)
and its enums: one home for what every answering step reads."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum, StrEnum
from typing import Any

from ...errors import MetamemoryError
from .kind import POSITION, Kind
from .target import TargetKind
from .when import TimeAsk


class QuestionError(MetamemoryError):
    """The question cannot be parsed at all (it is empty or not text)."""


class Category(StrEnum):
    """What a question is about: one thing (basic), a thing in relation to others (global), or the
    place the asker is or things are seen together (local)."""

    BASIC = "basic"
    GLOBAL = "global"
    LOCAL = "local"


class Intent(StrEnum):
    """The relation a question asks for, summarised (reports and the baselines read it)."""

    FIND = "find"
    NEAREST = "nearest"
    ON_ROUTE = "on_route"
    NEAR_LANDMARK = "near_landmark"
    DIRECTION = "direction"
    WHICH_PLACE = "which_place"
    WHERE_AM_I = "where_am_i"


#: a feature's place in the question: (start, end) character offsets into ``Question.normalised``
Span = tuple[int, int]


@dataclass(frozen=True)
class Question:
    """A question, parsed once (:func:`parse_question`): the one value every answering step reads.

    Each feature it found has a ``confidence`` (0..1) and, where its words stand in the question as
    written, a ``span`` (offsets into :attr:`normalised`); a target made of the parse's own words
    ("place to sit") has none."""

    text: str
    category: Category
    intent: Intent
    target: str | None
    at: tuple[float, float] | None = None
    start: str | None = None
    end: str | None = None
    landmark: str | None = None
    direction: str | None = None
    things: list[str] = field(default_factory=list)
    #: the question asks for the nearest one ("nearest", "closest", "nearby", "on my way")
    nearest: bool = False
    #: what the asker needs to do, when the question states a need ("sit down", "get water")
    need: str | None = None
    #: things that meet the need (bench, chair, sofa ...), searched beside the target
    alternatives: list[str] = field(default_factory=list)
    #: retrieval text: the target with the words that say where or which it is
    query: str = ""
    #: how sure the parse is of each feature it set (0..1)
    confidence: dict[str, float] = field(default_factory=dict)
    #: the kind of answer asked for (:class:`.kind.Kind`)
    kind: Kind = POSITION
    #: what the target is: a thing, a need met by things, or an event (:class:`.target.TargetKind`)
    target_kind: TargetKind = TargetKind.FIND
    #: the things the question sentence names, by its structure (:func:`.target.structural_targets`):
    #: the candidates the memory grounds the target among (:meth:`RulePlanner.ground`)
    phrases: list[str] = field(default_factory=list)
    #: the things the question's other sentences name (its context: "My study buddy said 'the red
    #: sofa'"), the candidates grounding falls back to after :attr:`phrases`
    mentions: list[str] = field(default_factory=list)
    #: the question asks where a thing used to be ("Where was the toolbox before?")
    before: bool = False
    #: the question as the parser read it (quotes, contractions, spacing normalised)
    normalised: str = ""
    #: where each feature stands in :attr:`normalised` (features whose words are not there: absent)
    spans: dict[str, Span] = field(default_factory=dict)
    #: what it says about time: stated clock, time phrases, event, stop (:class:`.when.TimeAsk`)
    time: TimeAsk = field(default_factory=TimeAsk)

    def summary(self) -> str:
        """The parse in one sentence, as a hint for a model that reads the question itself."""
        named = {
            "target": self.target,
            "stated position": list(self.at) if self.at is not None else None,
            "landmark": self.landmark,
            "route": [self.start, self.end] if self.end else None,
            "direction": self.direction,
            "nearest": self.nearest or None,
            "need": self.need,
            "things seen together": self.things or None,
        }
        shown = "; ".join(f"{k}: {v}" for k, v in named.items() if v)
        return f"An offline parse of the question reads: {shown}." if shown else ""

    def to_json(self) -> dict[str, Any]:
        d = {k: v.value if isinstance(v, Enum) else v for k, v in asdict(self).items()}
        d["at"] = list(self.at) if self.at is not None else None
        d["spans"] = {k: list(v) for k, v in self.spans.items()}
        d["time"] = self.time.to_json()
        return d


#: the former name of :class:`Question`
ParsedQuestion = Question
