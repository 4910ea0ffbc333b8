"""Tool arguments checked in the service's own words.

The SDK validates a call against the tool's input schema and would send pydantic's own text (with
a link to its docs) for a bad argument, and it drops an argument no tool parameter names, so a
typo (or ``at`` where a tool took ``x``/``y``) was silently ignored. :class:`CheckedMCPServer`
refuses an unknown argument by name, listing the ones the tool takes, and words a failed schema
check as ``field: what is wrong`` (no input value, no link); the tools' own checks (an empty
question, as :func:`metamemory.serve.service.check_question` words it) run in their bodies.
"""

from __future__ import annotations

from typing import Any

from mcp.server.mcpserver import MCPServer
from mcp.server.mcpserver.exceptions import ToolError
from pydantic import ValidationError


def unknown_arguments(arguments: dict[str, Any], schema: dict[str, Any] | None) -> str | None:
    """Why ``arguments`` name a parameter the tool does not take (None when they do not)."""
    if not schema:
        return None
    known = list(schema.get("properties", {}))
    unknown = sorted(set(arguments) - set(known))
    if not unknown:
        return None
    takes = ", ".join(known) if known else "no arguments"
    return f"unknown argument(s) {', '.join(repr(u) for u in unknown)}: this tool takes {takes}"


def validation_message(exc: ValidationError) -> str:
    """A failed schema check as ``field: what is wrong; ...`` (pydantic's messages, not its dump)."""
    parts = []
    for err in exc.errors(include_url=False, include_input=False):
        field = ".".join(str(p) for p in err["loc"]) or "arguments"
        parts.append(f"{field}: {err['msg']}")
    return "; ".join(parts) or "the arguments do not fit the tool's input schema"


class CheckedMCPServer(MCPServer):
    """An MCP server whose tools refuse unknown arguments and report bad ones in plain words."""

    async def call_tool(self, name: str, arguments: dict[str, Any], context: Any = None) -> Any:
        why = unknown_arguments(arguments, self._tool_input_schema(name))
        if why is not None:
            raise ToolError(f"{name}: {why}")
        try:
            return await super().call_tool(name, arguments, context)
        except ToolError as exc:
            if isinstance(exc.__cause__, ValidationError):
                raise ToolError(f"{name}: {validation_message(exc.__cause__)}") from exc.__cause__
            raise
