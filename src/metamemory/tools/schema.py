"""Checking arguments against a tool's JSON Schema, for every caller (an LLM, a planner, a test).

A subset of JSON Schema: type, enum, properties, required, additionalProperties, items, and the
bounds minimum / maximum / exclusiveMinimum / exclusiveMaximum, minItems / maxItems,
minLength / maxLength. Non-finite numbers are refused. The first problem is returned as a
sentence that names the field, so a model can correct itself; the values and field names it quotes
are clipped (a model may send megabytes).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ..quoting import clip

_JSON_TYPES: dict[str, Callable[[Any], bool]] = {
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "array": lambda v: isinstance(v, list),
    "object": lambda v: isinstance(v, dict),
    "null": lambda v: v is None,
}


def check_arguments(schema: dict[str, Any], arguments: Any) -> str | None:
    """The first way ``arguments`` break ``schema``, as a sentence; None when they conform."""
    if not isinstance(arguments, dict):
        return f"arguments must be a JSON object, got {type(arguments).__name__}"
    return _check(schema, arguments, "arguments", top=True)


def _bounds(schema: dict[str, Any], value: Any, where: str) -> str | None:
    if isinstance(value, int | float) and not isinstance(value, bool):
        if not math.isfinite(value):
            return f"{where} must be a finite number, got {_show(value)}"
        if "minimum" in schema and value < schema["minimum"]:
            return f"{where} must be >= {schema['minimum']}, got {_show(value)}"
        if "maximum" in schema and value > schema["maximum"]:
            return f"{where} must be <= {schema['maximum']}, got {_show(value)}"
        if "exclusiveMinimum" in schema and value <= schema["exclusiveMinimum"]:
            return f"{where} must be > {schema['exclusiveMinimum']}, got {_show(value)}"
        if "exclusiveMaximum" in schema and value >= schema["exclusiveMaximum"]:
            return f"{where} must be < {schema['exclusiveMaximum']}, got {_show(value)}"
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            return f"{where} needs at least {schema['minItems']} item(s), got {len(value)}"
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            return f"{where} takes at most {schema['maxItems']} item(s), got {len(value)}"
    if isinstance(value, str):
        if "minLength" in schema and len(value.strip()) < schema["minLength"]:
            return f"{where} must be a non-empty text of at least {schema['minLength']} character(s)"
        if "maxLength" in schema and len(value) > schema["maxLength"]:
            return f"{where} must be at most {schema['maxLength']} characters, got {len(value)}"
    return None


def _show(value: Any) -> str:
    return clip(repr(value), 200)


def _check(schema: dict[str, Any], value: Any, where: str, top: bool = False) -> str | None:
    types = schema.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else list(types)
        if not any(_JSON_TYPES.get(t, lambda _: True)(value) for t in names):
            return f"{where} must be of type {' or '.join(names)}, got {_show(value)}"
    if "enum" in schema and value not in schema["enum"]:
        return f"{where} must be one of {schema['enum']}, got {_show(value)}"
    problem = _bounds(schema, value, where)
    if problem:
        return problem
    if isinstance(value, dict):
        properties = schema.get("properties", {})
        missing = [k for k in schema.get("required", []) if k not in value]
        if missing:
            return f"{where} lacks required field(s) {missing}"
        # unknown top-level arguments are always refused; nested ones only when the schema says so
        if top or schema.get("additionalProperties") is False:
            unknown = sorted(set(value) - set(properties))
            if unknown:
                return f"{where} has unknown field(s) {clip(unknown, 200)}; allowed: {sorted(properties)}"
        for key, sub in properties.items():
            if key in value:
                problem = _check(sub, value[key], f"{where}.{key}" if not top else key)
                if problem:
                    return problem
    if isinstance(value, list) and isinstance(schema.get("items"), dict):
        for i, item in enumerate(value):
            problem = _check(schema["items"], item, f"{where}[{i}]")
            if problem:
                return problem
    return None
