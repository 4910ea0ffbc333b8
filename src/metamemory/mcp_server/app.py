"""The MCP server object: four tools over a memory service, with typed, bounded schemas.

The tools are plain (sync) functions closed over the service; the SDK derives each input schema
from the annotated signature, validates every call against it, and runs the function on a worker
thread, so a slow question never blocks the event loop that serves other calls.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

from mcp.server.mcpserver.exceptions import ToolError
from mcp.types import CallToolResult, TextContent, ToolAnnotations
from pydantic import BaseModel, Field

from ..errors import MetamemoryError
from ..redact import scrub
from ..serve.service import check_question
from .arguments import CheckedMCPServer
from .errors import call_service, client_message
from .protocol import MemoryServiceLike
from .schemas import (
    DEFAULT_LIMIT,
    MAX_LIMIT,
    MAX_OFFSET,
    MAX_QUESTION_CHARS,
    MAX_TEXT_CHARS,
    AskResult,
    Box,
    Coordinate,
    RouteResult,
    SearchResult,
    Seconds,
    StatusResult,
)

INSTRUCTIONS = """\
metamemory: a semantic-spatial memory of one place, built from a robot's (or a camera's) walk
through it: one memory per few seconds of recording, each a caption of what was seen, a position
and a time. Positions are (x, y) in metres in the recording's own map frame; times are seconds
on the recording's clock. Call memory_status first to learn the map's extent and time span. Use
ask for "where is ...?" questions (it returns a position, the evidence and a walking route),
search_memories to look through what was seen (by words, area and time), and route for the
walking path between two points."""

ASK = """\
Answer a natural-language location question about the recorded place, e.g. "Where is the nearest
restroom?" or "Where is the vending machine on the route from the gym to the library?".

Returns `answer` {x, y} (metres, map frame) or null with `reason`; `not_seen` true (reason "not
seen") when the memory holds nothing that supports an answer, with the closest miss in
`reasoning` (an answer: do not retry with the same question); `evidence`:
the memories the answer rests on (id, caption, position); `route`: a walking route to the answer
(`waypoints`, `length` in metres) whose `start.source` says where it starts: "at" (the x, y you
gave), "question" (a position stated in the question), "landmark" (the start of a "from A to B"
question) or "last_pose" (where the recording ended). Give where you are as `at` [x, y], as HTTP
takes it (or `x` and `y`), or not at all; an argument the tool does not take is an error.
Can take seconds, longer when the server uses an LLM planner."""

ROUTE = """\
Shortest walkable route between two points over the places the recording went (its topological
map), as the robot would follow it. Returns `waypoints` [[x, y], ...] and `length` in metres.
Points off the map are joined to the nearest mapped place. Fails with a message when the two
points lie on parts of the map the recording never joined."""

SEARCH = f"""\
Look through the stored memories: each has an id, a caption of what was seen, a position (x, y
in metres) and a time. Without `text`, every memory in the area and time window matches, in time
order; with `text`, only those whose caption matches its words, best match first (a word search
over the captions, not by meaning: for "where is ...?" questions use ask). `box` limits the
area, `time_min`/`time_max` the time window (seconds on the recording's clock; memory_status
gives the span). Returns `total` (all matches) and one page of `items`: at most `limit`
(<= {MAX_LIMIT}) from `offset`; page on with offset += limit."""

STATUS = """\
What the memory holds: the number of memories, the map's extent (metres), the time span of the
recording, the embedder and model backends in use. Call it first to learn the coordinate frame
and time range for ask, route and search_memories."""

_READ_ONLY = ToolAnnotations(read_only_hint=True, idempotent_hint=True, open_world_hint=False)


def build_mcp(service: MemoryServiceLike) -> CheckedMCPServer:
    """An MCP server exposing ``ask``, ``route``, ``search_memories`` and ``memory_status`` over
    ``service``; serve it with :func:`~.transports.run_stdio` or :func:`~.transports.mcp_asgi_app`.
    The server does not own the service: whoever opened it closes it."""
    from .. import __version__

    with _host_owns_logging():
        server = CheckedMCPServer("metamemory", title="metamemory", version=__version__, instructions=INSTRUCTIONS)

    def ask(
        question: Annotated[
            str,
            Field(
                description="the question, in plain language",
                json_schema_extra={"minLength": 1, "maxLength": MAX_QUESTION_CHARS},
            ),
        ],
        at: Annotated[
            list[Coordinate] | None,
            Field(
                description="where the asker is, [x, y] in metres (a z is dropped), as HTTP's `at`",
                min_length=2,
                max_length=3,
            ),
        ] = None,
        x: Annotated[Coordinate | None, Field(description="the same as at[0] (with y)")] = None,
        y: Annotated[Coordinate | None, Field(description="the same as at[1] (with x)")] = None,
        include_trace: Annotated[
            bool, Field(description="also return the planner's full trace (large; for debugging)")
        ] = False,
    ) -> Annotated[CallToolResult, AskResult]:
        try:
            check_question(question)
        except MetamemoryError as exc:  # the service's own words, as HTTP sends them
            raise ToolError(client_message(str(exc))) from None
        if (x is None) != (y is None):
            raise ToolError("give both x and y (where the asker is), or neither; or at: [x, y]")
        if at is not None and x is not None:
            raise ToolError("give where the asker is once: at: [x, y], or x and y")
        where = (at[0], at[1]) if at is not None else None if x is None or y is None else (x, y)
        result = call_service("ask", AskResult, lambda: service.ask(question, at=where))
        if not include_trace:
            result.trace = None  # often tens of kB of tool results: a model should not pay for it by default
        return _tool_result(result)

    def route(
        from_x: Annotated[Coordinate, Field(description="start x, metres")],
        from_y: Annotated[Coordinate, Field(description="start y, metres")],
        to_x: Annotated[Coordinate, Field(description="goal x, metres")],
        to_y: Annotated[Coordinate, Field(description="goal y, metres")],
    ) -> Annotated[CallToolResult, RouteResult]:
        return _tool_result(
            call_service("route", RouteResult, lambda: service.route((from_x, from_y), (to_x, to_y)))
        )

    def search_memories(
        text: Annotated[
            str | None,
            Field(
                description="what to look for, e.g. 'red vending machine'; omit to list by area and time",
                max_length=MAX_TEXT_CHARS,
            ),
        ] = None,
        box: Annotated[Box | None, Field(description="only memories inside this rectangle")] = None,
        time_min: Annotated[Seconds | None, Field(description="only memories at or after this time")] = None,
        time_max: Annotated[Seconds | None, Field(description="only memories at or before this time")] = None,
        limit: Annotated[
            int, Field(description=f"most items to return (1-{MAX_LIMIT})", ge=1, le=MAX_LIMIT)
        ] = DEFAULT_LIMIT,
        offset: Annotated[int, Field(description="items to skip, for paging", ge=0, le=MAX_OFFSET)] = 0,
    ) -> Annotated[CallToolResult, SearchResult]:
        if time_min is not None and time_max is not None and time_min > time_max:
            raise ToolError("time_min is after time_max: swap them or drop one")
        words = text.strip() if text else None
        found = call_service(
            "search_memories",
            SearchResult,
            lambda: service.search(
                text=words or None,
                box=None if box is None else box.as_service_box(),
                time_min=time_min,
                time_max=time_max,
                limit=limit,
                offset=offset,
            ),
        )
        return _tool_result(found)

    def memory_status() -> Annotated[CallToolResult, StatusResult]:
        return _tool_result(call_service("memory_status", StatusResult, service.status))

    server.add_tool(
        ask,
        title="Ask where something is",
        description=ASK,
        annotations=ToolAnnotations(read_only_hint=True, open_world_hint=False),
    )
    server.add_tool(route, title="Walking route", description=ROUTE, annotations=_READ_ONLY)
    server.add_tool(search_memories, title="Search memories", description=SEARCH, annotations=_READ_ONLY)
    server.add_tool(memory_status, title="Memory status", description=STATUS, annotations=_READ_ONLY)
    return server


def _tool_result(result: BaseModel) -> CallToolResult:
    """The result as structured content, and as compact JSON text for hosts that show the model
    only text (the SDK's own text would be indented: a route's waypoints cost five times the tokens).
    Defaults the service did not send are left out: the payload is the service's, checked."""
    text = scrub(json.dumps(result.model_dump(mode="json", exclude_unset=True), separators=(",", ":"), ensure_ascii=False))
    return CallToolResult(
        content=[TextContent(type="text", text=text)],
        structured_content=json.loads(text),  # the scrubbed text's data: no secret leaves either way
    )


@contextmanager
def _host_owns_logging() -> Iterator[None]:
    """Keep ``MCPServer()`` from configuring logging: when the root logger has no handler it calls
    ``logging.basicConfig`` with a Rich handler at INFO, which would take over the logging of the
    application that mounts this server (the CLI configures its own before)."""
    root = logging.getLogger()
    if root.handlers:  # basicConfig is then a no-op
        yield
        return
    placeholder = logging.NullHandler()
    root.addHandler(placeholder)
    try:
        yield
    finally:
        root.removeHandler(placeholder)
