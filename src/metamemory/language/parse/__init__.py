"""The offline planner's question parser (no model): a location question as features.

``parse_question`` is the entry point (see :mod:`.question` for its stages); the stages live in
one module each: ``position`` (stated coordinates), ``local`` (things seen together), ``clauses``
(routes, directions, landmarks, nearest), ``target`` (what is asked for), ``common`` (shared
regex pieces and text helpers), ``kind`` (which kind of answer is asked for), ``when`` (what it
says about time: the stated clock, time phrases read without a clock, an event, a stop),
``mentions`` (the other things it names), ``value`` (the typed :class:`Question` it becomes).
"""

from .common import split_list
from .kind import KINDS, Kind, position_form, question_kind
from .position import extract_position
from .question import parse_question
from .target import TargetKind
from .value import Category, Intent, ParsedQuestion, Question, QuestionError

__all__ = [
    "KINDS",
    "Category",
    "Intent",
    "Kind",
    "Question",
    "TargetKind",
    "ParsedQuestion",
    "QuestionError",
    "extract_position",
    "parse_question",
    "position_form",
    "question_kind",
    "split_list",
]
