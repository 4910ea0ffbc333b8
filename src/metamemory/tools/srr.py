"""Spatial-Range Retrieval (SRR): every memory within a true radius of a position, ranked by
caption against the target down to k (by the LLM, or by embedding similarity offline), then
verified by the VLM. For when SSR did not find the target but a likely nearby place is known."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..backends.base import parse_json_object
from ..errors import BackendError
from ..prompts import load_prompt
from ..types import MemoryRecord
from .base import Tool, llm_schema, require_valid
from .context import ToolContext
from .results import Candidate, SrrResult

SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "x": {"type": "number", "description": "centre of the search area, x (m)"},
        "y": {"type": "number", "description": "centre of the search area, y (m)"},
        "radius": {
            "type": "number",
            "exclusiveMinimum": 0,
            "maximum": 10000,
            "description": "search radius in metres: small for small things (3 m for a cup), large for places (50 m)",
        },
        "target": {"type": "string", "minLength": 1, "description": "what to look for in that area"},
        "k": {"type": "integer", "minimum": 1, "maximum": 50, "description": "how many memories to keep"},
    },
    "required": ["x", "y", "radius", "target"],
}

#: at most this many in-range captions are shown to the LLM ranker (pre-ranked by embedding)
LLM_RANK_POOL = 40


def range_retrieval(
    ctx: ToolContext, x: float, y: float, radius: float, target: str, k: int = 5
) -> SrrResult:
    """All memories within ``radius`` of (x, y), the ``k`` best for ``target``, checked."""
    require_valid("srr", SCHEMA, {"x": x, "y": y, "radius": radius, "target": target, "k": k})
    x, y, radius, k = float(x), float(y), float(radius), int(k)
    target = target.strip()
    window = ctx.time_window
    in_range = ctx.memory.store.within(
        x, y, radius, time_min=window[0] if window else None, time_max=window[1] if window else None
    )
    vector = ctx.memory.embedder.embed_one(target)
    sims = np.array([float(np.dot(r.embedding, vector)) for r in in_range]) if in_range else np.zeros(0)
    order = list(np.argsort(-sims, kind="stable"))
    ranking = "embedding"
    if ctx.llm is not None and len(in_range) > k:
        chosen = _rank_with_llm(ctx, [in_range[i] for i in order[:LLM_RANK_POOL]], target, k)
        if chosen is not None:
            by_id = {r.id: i for i, r in enumerate(in_range)}
            picked = set(chosen)
            order = [by_id[c] for c in chosen] + [i for i in order if in_range[i].id not in picked]
            ranking = "llm"
    kept = [in_range[i] for i in order[:k]]
    ctx.remember(kept)
    checks = ctx.check_all(kept, target)
    sim_of = {r.id: float(s) for r, s in zip(in_range, sims, strict=True)}
    candidates = tuple(
        Candidate.of(
            r,
            similarity=sim_of[r.id],
            retrieval=sim_of[r.id],
            check=c,
            distance=float(np.hypot(r.x - x, r.y - y)),
        )
        for r, c in zip(kept, checks, strict=True)
    )
    return SrrResult(target, (x, y), radius, len(in_range), ranking, candidates)


def _rank_with_llm(ctx: ToolContext, records: list[MemoryRecord], target: str, k: int) -> list[str] | None:
    """Ask the LLM which captions best match; None (embedding order kept) if its reply is unusable."""
    assert ctx.llm is not None
    listing = "\n".join(f"{r.id}: {r.caption[:400]}" for r in records)
    prompt = load_prompt("srr_rank").format(target=target, k=k, captions=listing)
    try:
        reply = ctx.llm.chat([{"role": "user", "content": prompt}])
        data = parse_json_object(reply.content or "", ctx.llm.name)
    except BackendError:
        return None
    ids = data.get("ids")
    known = {r.id for r in records}
    if not isinstance(ids, list):
        return None
    chosen = [i for i in dict.fromkeys(str(i) for i in ids) if i in known]
    return chosen[:k] or None


def srr_tool(ctx: ToolContext) -> Tool:
    return Tool(
        name="srr",
        description="Spatial-range retrieval: fetch every memory within `radius` metres of (x, y), keep the "
        "k whose captions best match the target, and check each (raw image with a VLM, else caption). Use "
        "it when SSR did not verify the target but you know a place likely near it.",
        parameters=llm_schema(SCHEMA),  # a smaller k than planners get: each is checked
        fn=lambda **kw: range_retrieval(ctx, **kw),
    )
