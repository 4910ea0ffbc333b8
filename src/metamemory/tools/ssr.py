"""Semantic-Similarity Retrieval (SSR): embed the target, fetch the top-k memories, let the VLM
check each one's raw image and write a refined caption. Always the first tool called."""

from __future__ import annotations

from typing import Any

from ..store.base import Filter
from .base import Tool, ToolError
from .context import ToolContext

SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "target": {
            "type": "string",
            "description": "what to look for, with its attributes, e.g. 'black bar stool' or 'vending machine'",
        },
        "k": {"type": "integer", "minimum": 1, "maximum": 50, "description": "how many memories to retrieve"},
    },
    "required": ["target"],
}


def semantic_retrieval(ctx: ToolContext, target: str, k: int = 5) -> dict[str, Any]:
    """Top-``k`` memories by caption similarity to ``target``, each verified by the VLM."""
    target = (target or "").strip()
    if not target:
        raise ToolError("ssr: 'target' must be a non-empty description")
    if not 1 <= int(k) <= 50:
        raise ToolError(f"ssr: k must be between 1 and 50, got {k}")
    window = ctx.time_window
    search_filter = Filter(time_min=window[0], time_max=window[1]) if window else None
    vector = ctx.memory.embedder.embed_one(target)
    hits = ctx.memory.store.search(vector, int(k), search_filter)
    records = [h.record for h in hits]
    ctx.remember(records)
    verifications = ctx.verify_all(records, target)
    candidates = [ctx.candidate_json(h.record, h.score, v) for h, v in zip(hits, verifications, strict=True)]
    return {"tool": "ssr", "target": target, "candidates": candidates}


def ssr_tool(ctx: ToolContext) -> Tool:
    return Tool(
        name="ssr",
        description="Semantic-similarity retrieval: find the memories whose captions best match a target "
        "description; each is checked against its raw image (verified true/false) and given a refined "
        "caption. Returns candidates with positions (x, y). Always call this first.",
        parameters=SCHEMA,
        fn=lambda **kw: semantic_retrieval(ctx, **kw),
    )
