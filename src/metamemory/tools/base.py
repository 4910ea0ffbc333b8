"""A tool is a typed function with a JSON schema the LLM sees.

``Tool.parameters`` is a JSON Schema object; ``Tool.run(**arguments)`` checks the arguments against
it (bounds included, see :mod:`.schema`) and returns the tool's typed result (``SsrResult``,
``SrrResult``, ``MiResult``; anything with ``to_json()``). The tool functions check their own
arguments too (:func:`require_valid`), so a planner calling them directly is held to the same
schema as an LLM. Errors caused by the caller's arguments raise :class:`ToolError`: the agent hands
them back to the model as an observation. Any other exception is a bug and propagates.

The tools an LLM is given allow a smaller ``k`` than the functions do (:func:`llm_schema`): with a
real VLM every retrieved memory is one paid image check, and a model asking for k=50 at every step
multiplies the cost of a question; planners calling the functions keep the wider bound.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from ..errors import MetamemoryError
from .schema import check_arguments

#: the most memories an LLM may ask one retrieval for (each is checked, by a VLM when there is one)
LLM_MAX_K = 20


def llm_schema(schema: dict[str, Any], max_k: int = LLM_MAX_K) -> dict[str, Any]:
    """``schema`` as an LLM sees it: ``k`` at most ``max_k``, so a larger one is refused with a
    message naming the bound, which the model sees and can correct."""
    out = copy.deepcopy(schema)
    k = out.get("properties", {}).get("k")
    if isinstance(k, dict):
        k["maximum"] = min(int(k.get("maximum", max_k)), max_k)
    return out


class ToolError(MetamemoryError):
    """The tool was called with arguments it cannot act on; the message is shown to the model."""


class Observation(Protocol):
    def to_json(self) -> dict[str, Any]: ...


def require_valid(tool: str, schema: dict[str, Any], arguments: dict[str, Any]) -> None:
    """Raise :class:`ToolError` naming the field when ``arguments`` break ``schema``."""
    problem = check_arguments(schema, {k: v for k, v in arguments.items() if v is not None})
    if problem:
        raise ToolError(f"{tool}: {problem}")


@dataclass
class Tool:
    name: str
    description: str
    parameters: dict[str, Any]
    fn: Callable[..., Observation]

    def run(self, **arguments: Any) -> Observation:
        require_valid(self.name, self.parameters, arguments)
        return self.fn(**arguments)

    def openai_schema(self) -> dict[str, Any]:
        """The tool in the OpenAI chat-completions ``tools`` format."""
        return {
            "type": "function",
            "function": {"name": self.name, "description": self.description, "parameters": self.parameters},
        }
