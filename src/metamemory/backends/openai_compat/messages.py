"""The chat message format shared by the OpenAI-compatible roles: images as inline JPEG parts,
and reading text and token usage out of replies."""

from __future__ import annotations

import base64
import io
import json
from typing import TYPE_CHECKING, Any

from ...quoting import QUOTE_LIMIT, clip

if TYPE_CHECKING:
    from PIL.Image import Image

JPEG_QUALITY = 85


def image_part(image: Image, quality: int = JPEG_QUALITY) -> dict[str, Any]:
    """A chat content part carrying ``image`` as an inline JPEG data URL."""
    buffer = io.BytesIO()
    image.convert("RGB").save(buffer, format="JPEG", quality=quality)
    encoded = base64.b64encode(buffer.getvalue()).decode("ascii")
    return {"type": "image_url", "image_url": {"url": f"data:image/jpeg;base64,{encoded}"}}


def short(data: Any, limit: int = QUOTE_LIMIT) -> str:
    """A reply (or part of one) as at most ``limit`` characters of JSON, for error messages."""
    try:
        text = data if isinstance(data, str) else json.dumps(data)
    except (TypeError, ValueError):
        text = repr(data)
    return clip(text, limit)


def _tokens(value: Any) -> int | None:
    """A token count as the server sent it, if it is a plain non-negative integer; else unknown."""
    if isinstance(value, int) and not isinstance(value, bool) and value >= 0:
        return value
    return None


def usage_tokens(reply: dict[str, Any]) -> tuple[int, int]:
    """(prompt, completion) tokens a reply's ``usage`` reports; 0 for each it does not report.

    Counts that are not integers (``"12"``, null, an object: servers differ) count as unknown
    rather than failing a reply that is otherwise fine.
    """
    usage = reply.get("usage")
    if not isinstance(usage, dict):
        return 0, 0
    prompt = _tokens(usage.get("prompt_tokens"))
    if not prompt:  # some servers report only a total
        prompt = _tokens(usage.get("total_tokens"))
    return prompt or 0, _tokens(usage.get("completion_tokens")) or 0


def text_of(content: Any) -> str | None:
    """Message content as text: a string, or the text parts of a list of parts."""
    if content is None or isinstance(content, str):
        return content
    if isinstance(content, list):
        return "".join(
            str(p.get("text", "")) for p in content if isinstance(p, dict) and p.get("type") == "text"
        )
    return str(content)


def with_image_parts(message: dict[str, Any]) -> dict[str, Any]:
    """``message`` with every PIL image in its content list replaced by an inline JPEG part."""
    content = message.get("content")
    if not isinstance(content, list) or not any(hasattr(p, "getbbox") for p in content):
        return message
    parts = [image_part(p) if hasattr(p, "getbbox") else p for p in content]
    return {**message, "content": parts}
