"""A tool is a typed function with a JSON schema the LLM sees.

``Tool.parameters`` is a JSON Schema object (``{"type": "object", "properties": ..., "required": ...}``);
``Tool.run(**arguments)`` returns a JSON-serialisable dict (the observation). Errors caused by the
caller's arguments (an unknown memory id, a negative radius) raise :class:`ToolError`: the agent
hands them back to the model as an observation. Any other exception is a bug and propagates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import MetamemoryError


class ToolError(MetamemoryError):
    """The tool was called with arguments it cannot act on; the message is shown to the model."""


@dataclass
class Tool:
    name: str
    description: str
    parameters: dict[str, Any]
    fn: Callable[..., dict[str, Any]]

    def run(self, **arguments: Any) -> dict[str, Any]:
        missing = [k for k in self.parameters.get("required", []) if k not in arguments]
        if missing:
            raise ToolError(f"{self.name}: missing required argument(s) {missing}")
        unknown = set(arguments) - set(self.parameters.get("properties", {}))
        if unknown:
            raise ToolError(f"{self.name}: unknown argument(s) {sorted(unknown)}")
        return self.fn(**arguments)

    def openai_schema(self) -> dict[str, Any]:
        """The tool in the OpenAI chat-completions ``tools`` format."""
        return {
            "type": "function",
            "function": {"name": self.name, "description": self.description, "parameters": self.parameters},
        }
