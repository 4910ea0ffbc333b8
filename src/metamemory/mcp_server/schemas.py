"""The typed shapes of the tools: bounded argument types and the structured results.

Arguments are ``Annotated`` types, so the SDK turns their descriptions and bounds into each
tool's JSON input schema and validates calls against them before a tool runs. Results are
pydantic models whose fields are what ``metamemory ask --json`` / ``route --json`` and the
service's search and status return; they allow extra keys, so a field the service adds later
passes through instead of failing the call.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..serve import queries as query_limits
from ..serve import service as service_limits

#: the largest |coordinate| accepted, in metres: far beyond any recording, and it keeps NaN,
#: infinities and typos like 1e300 out of the service
COORDINATE_LIMIT = 1_000_000.0
#: most memories one search_memories call returns (an agent pages with offset for more)
MAX_LIMIT = 100
DEFAULT_LIMIT = 20
MAX_OFFSET = 1_000_000
# the service's own limits, one home each (both modules import only the standard library)
MAX_QUESTION_CHARS = service_limits.MAX_QUESTION_CHARS
MAX_TEXT_CHARS = query_limits.MAX_TEXT_CHARS


#: a finite position coordinate in metres, on the memory's map frame
Coordinate = Annotated[float, Field(ge=-COORDINATE_LIMIT, le=COORDINATE_LIMIT, allow_inf_nan=False)]
#: a finite time on the recording's clock, in seconds
Seconds = Annotated[float, Field(allow_inf_nan=False)]


class Box(BaseModel):
    """An axis-aligned rectangle on the map, in metres (inclusive)."""

    model_config = ConfigDict(extra="forbid")

    x_min: Annotated[Coordinate, Field(description="west edge (smallest x), metres")]
    y_min: Annotated[Coordinate, Field(description="south edge (smallest y), metres")]
    x_max: Annotated[Coordinate, Field(description="east edge (largest x), metres")]
    y_max: Annotated[Coordinate, Field(description="north edge (largest y), metres")]

    @model_validator(mode="after")
    def _ordered(self) -> Box:
        if self.x_min > self.x_max or self.y_min > self.y_max:
            raise ValueError("box needs x_min <= x_max and y_min <= y_max")
        return self

    def as_service_box(self) -> tuple[float, float, float, float]:
        """The box as :meth:`MemoryService.search` takes it."""
        return (self.x_min, self.y_min, self.x_max, self.y_max)


# -- results ---------------------------------------------------------------------------------


class _Open(BaseModel):
    # extra keys pass through: the service may add fields without breaking the tools
    model_config = ConfigDict(extra="allow")


class Point(_Open):
    x: float
    y: float


class Evidence(_Open):
    id: str = Field(description="memory id; search_memories items carry the same ids")
    caption: str
    x: float
    y: float
    image_path: str = Field("", description="the memory's tiled image, relative to the memory directory")


class RouteStartInfo(_Open):
    x: float
    y: float
    source: str = Field(description='why the route starts here: "at", "question", "landmark" or "last_pose"')


class AnswerRoute(_Open):
    start: RouteStartInfo | None = None
    waypoints: list[list[float]] = Field(default_factory=list, description="[[x, y], ...] in metres")
    length: float | None = Field(None, description="walking length of the route in metres")


class AskResult(_Open):
    """What ``metamemory ask --json`` prints."""

    question: str
    answer: Point | None = Field(description="the position found, or null with `reason`")
    reason: str | None = Field(None, description='why there is no answer ("not seen": the memory never saw it)')
    not_seen: bool = Field(
        False, description="true when nothing in the memory supports an answer: an answer, not an error"
    )
    reasoning: str = ""
    evidence: list[Evidence] = Field(default_factory=list, description="the memories the answer rests on")
    route: AnswerRoute = Field(
        default_factory=AnswerRoute, description="from where the asker is to the answer"
    )
    trace: dict[str, Any] | None = Field(None, description="what the planner did (only with include_trace)")


class RouteResult(_Open):
    """What ``metamemory route --json`` prints."""

    waypoints: list[list[float]] = Field(description="[[x, y], ...] in metres, start to goal")
    length: float = Field(description="walking length in metres")


class SearchItem(_Open):
    id: str
    caption: str
    x: float
    y: float
    time: float = Field(description="the segment's centre, seconds on the recording's clock")
    score: float | None = Field(None, description="text match score (with `text` only), higher is better")


class SearchResult(_Open):
    total: int = Field(description="how many memories match in all (items is one page of them)")
    truncated: bool = Field(False, description="true when a text search stopped counting matches at its cap")
    items: list[SearchItem] = Field(description="the memories of this page")


class StatusResult(_Open):
    """The service's own report (memory size, extent, time span, embedder, backends, ...)."""

    count: int = Field(description="memories stored")
    extent: dict[str, float] | None = Field(None, description="x_min, y_min, x_max, y_max in metres")
    time_span: dict[str, float] | None = Field(
        None, description="start, end: seconds on the recording's clock"
    )
