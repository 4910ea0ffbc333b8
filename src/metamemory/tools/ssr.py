"""Semantic-Similarity Retrieval (SSR): find the memories whose captions best match a target, then
check each one (the VLM looks at its raw image; without a VLM, its caption is matched). Always the
first tool called.

Retrieval is hybrid when the store supports it: dense similarity of the caption embeddings plus
BM25 over the caption text, fused by the store (reciprocal rank); long real captions dilute an
embedding, and rare words ("POLICE", "boats") are what BM25 catches. Older stores without a text
index fall back to dense retrieval and say so (``retrieval: "dense"``).
"""

from __future__ import annotations

import re
from typing import Any

from ..store.base import Filter
from .base import Tool, llm_schema, require_valid
from .context import ToolContext
from .results import Candidate, SsrResult
from .timebounds import PROPERTIES as TIME_PROPERTIES
from .timebounds import bound, call_window

#: how the store fuses the dense and BM25 rankings: "rrf" (reciprocal rank, k=60) was measured
#: against "weighted" and dense alone on the hand-written suite and the simulated benchmark
#: (benchmarks/fusion.py); see the README
FUSION = "rrf"
#: a target of several words is looked for among this many more fused hits, and the hits whose
#: caption says it as written ("a blue locker", not "a grey locker and a blue barrel") come first:
#: neither an embedding nor BM25 sees that the colour is the locker's
PHRASE_POOL = 3

SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "target": {
            "type": "string",
            "minLength": 1,
            "description": "what to look for, with its attributes, e.g. 'black bar stool' or 'vending machine'",
        },
        "k": {"type": "integer", "minimum": 1, "maximum": 50, "description": "how many memories to retrieve"},
        **TIME_PROPERTIES,
    },
    "required": ["target"],
}


def semantic_retrieval(
    ctx: ToolContext, target: str, k: int = 5, check: bool = True, after: Any = None, before: Any = None
) -> SsrResult:
    """Top-``k`` memories for ``target`` (hybrid when the store can), each checked unless ``check``
    is False (a cheap lookup, e.g. to locate a route's start for an LLM's answer); ``after`` /
    ``before`` narrow the question's time window for this call."""
    bounds = {key: v for key, v in (("after", after), ("before", before)) if v is not None}
    require_valid("ssr", SCHEMA, {"target": target, "k": k, **bounds})
    target = target.strip()
    window = call_window(ctx.time_window, after, before)
    search_filter = Filter(time_min=bound(window[0]), time_max=bound(window[1])) if window else None
    vector = ctx.memory.embedder.embed_one(target)
    store = ctx.memory.store
    hybrid = bool(getattr(store, "supports_text", False))
    if hybrid:
        hits = store.hybrid_search(vector, target, k, search_filter, fusion=FUSION)  # type: ignore[attr-defined]
        phrase = _phrase(target)
        if phrase and not all(_says(h.record.caption, phrase) for h in hits):
            pool = store.hybrid_search(vector, target, k * PHRASE_POOL, search_filter, fusion=FUSION)  # type: ignore[attr-defined]
            sayers = [h for h in pool if _says(h.record.caption, phrase)]
            if sayers:  # in the fused order, before the top hits that do not say it
                ids = {h.record.id for h in sayers}
                hits = [*sayers, *(h for h in hits if h.record.id not in ids)][:k]
    else:
        hits = store.search(vector, k, search_filter)
    records = [h.record for h in hits]
    ctx.remember(records)
    checks = ctx.check_all(records, target) if check else [None] * len(records)
    candidates = tuple(
        Candidate.of(
            h.record,
            similarity=_dense(h, hybrid),
            lexical=getattr(h, "lexical", None),
            retrieval=float(h.score),
            check=c,
        )
        for h, c in zip(hits, checks, strict=True)
    )
    return SsrResult(target, candidates, "hybrid" if hybrid else "dense")


def _phrase(target: str) -> str | None:
    """The target's words as a caption would write them, when there are several and it is no name
    (a place's name is looked up by how captions name it, not by word order); else None."""
    if any(w[:1].isupper() for w in target.split()):
        return None
    words = re.findall(r"[a-z0-9]+", target.lower())
    return " ".join(words) if len(words) > 1 else None


def _says(caption: str, phrase: str) -> bool:
    """Does ``caption`` say ``phrase`` word for word (its last word in the plural too)?"""
    text = " " + " ".join(re.findall(r"[a-z0-9]+", caption.lower())) + " "
    return any(f" {form} " in text for form in (phrase, phrase + "s", phrase + "es"))


def _dense(hit: Any, hybrid: bool) -> float | None:
    """The hit's cosine similarity: its own score on a dense search, the store's dense term on a fused one."""
    dense = getattr(hit, "dense", None)
    if dense is not None:
        return float(dense)
    return None if hybrid else float(hit.score)


def ssr_tool(ctx: ToolContext) -> Tool:
    return Tool(
        name="ssr",
        description="Semantic-similarity retrieval: find the memories whose captions best match a target "
        "description; each is checked (against its raw image when a VLM is available, else against its "
        "caption: verified true/false, verified_by image/caption). Returns candidates with positions "
        "(x, y), similarity and time. Always call this first. 'after' / 'before' limit it to memories "
        "recorded in a time span (for 'this morning', 'yesterday', 'before 3 pm').",
        parameters=llm_schema(SCHEMA),  # a smaller k than planners get: each is checked
        fn=lambda **kw: semantic_retrieval(ctx, **kw),
    )
