"""What the rule planner answers: a position, or none with a reason, and what it rests on.

Its own module so that the planner's helpers for one kind of question (:mod:`.local`) build one
without importing the planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..language.parse import ParsedQuestion
    from .change import Standing
    from .relations import Relation


@dataclass
class PlanResult:
    position: tuple[float, float] | None
    evidence_ids: list[str] = field(default_factory=list)
    reasoning: str = ""
    reason: str = ""
    #: landmarks located while answering, by role ("start", "end", "landmark")
    landmarks: dict[str, tuple[float, float]] = field(default_factory=dict)
    parsed: ParsedQuestion | None = None
    #: the next best verified candidates (ids, best first) and the spatial relation the question
    #: asked for, so localisation can weigh the things they saw by the same relation
    runners_up: list[str] = field(default_factory=list)
    relation: Relation | None = None
    #: whether the answer's sighting still stands, in a memory of several visits (else None)
    standing: Standing | None = None
