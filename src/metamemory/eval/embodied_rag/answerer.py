"""Embodied-RAG's answerer: parse the question, descend the forest for the target (and for any
landmark that gives the re-rank its reference point), answer with the best re-ranked leaf."""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import TYPE_CHECKING, Any

from ...backends.base import parse_json_object
from ...errors import MalformedReplyError, MetamemoryError
from ...language.parse import parse_question
from ...prompts import load_prompt
from ...trace import Trace
from ...types import Answer, MemoryRecord
from ..common import all_records, embeddings_of, evidence_of
from .forest import Forest, ForestError, Node, Summarizer, build_forest, extractive_summary
from .retrieval import (
    BRANCHES,
    RERANK_SEMANTIC,
    RERANK_SPATIAL,
    Chooser,
    QueryScores,
    Reference,
    descend,
    rerank,
    similarity_chooser,
    summary_chooser,
)

if TYPE_CHECKING:
    from ...backends.base import LLM
    from ...memory_dir import MemoryDir
    from ..base import Case, MethodConfig

__all__ = ["EmbodiedRagAnswerer"]

#: captions (or child summaries) shown to the LLM per summary, evenly sampled
SUMMARY_ITEMS = 24
FOREST_CACHE = 4
#: characters of a node's summary or best caption quoted in the trace
TRACE_TEXT = 160

Ranked = list[tuple[int, float, float, float]]


class EmbodiedRagAnswerer:
    """Embodied-RAG: semantic-forest retrieval; LLM-written summaries and branch choices with ``config.llm``.

    ``branches`` children are kept per chosen node (3 in Embodied-RAG). ``config.vlm`` is ignored.
    """

    name = "embodied-rag"

    def __init__(self, config: MethodConfig, branches: int = BRANCHES) -> None:
        if branches < 1:
            raise MetamemoryError(f"embodied-rag: branches must be >= 1, got {branches}")
        self.config = config
        self.branches = branches
        self._forests: OrderedDict[tuple[Any, ...], Forest] = OrderedDict()

    # ---- forest, cached ----------------------------------------------------------------------

    def forest(self, memory: MemoryDir, time_window: tuple[float, float] | None = None) -> Forest:
        """The semantic forest of ``memory``'s memories inside ``time_window`` (built once, cached)."""
        key = (str(memory.root.resolve()), memory.store.count(), time_window)
        if key in self._forests:
            self._forests.move_to_end(key)
            return self._forests[key]
        records = all_records(memory, time_window)
        if not records:
            what = "inside the time window" if time_window else "in the memory"
            raise ForestError(f"{memory.root}: no memories {what}; nothing to build a semantic forest from")
        llm = self.config.llm
        embeddings = embeddings_of(records, memory)
        if llm is None:
            forest = build_forest(records, embeddings)
        else:
            before = llm.usage.snapshot()
            forest = build_forest(records, embeddings, memory.embedder.embed, self._llm_summarizer(llm))
            after = llm.usage.snapshot()  # the one-off cost of the LLM summaries
            for name in ("prompt_tokens", "completion_tokens"):
                forest.stats[f"summary_{name}"] = int(after[name] - before[name])
        self._forests[key] = forest
        while len(self._forests) > FOREST_CACHE:
            self._forests.popitem(last=False)
        return forest

    def _llm_summarizer(self, llm: LLM) -> Summarizer:
        template = load_prompt("erag_summarize")

        def summarize(node: Node, texts: list[str]) -> str:
            if len(texts) > SUMMARY_ITEMS:  # evenly spaced sample, deterministic
                step = len(texts) / SUMMARY_ITEMS
                texts = [texts[int(i * step)] for i in range(SUMMARY_ITEMS)]
            items = "\n".join(f"- {t.strip()[:300]}" for t in texts)
            reply = llm.chat([{"role": "user", "content": template.replace("{items}", items)}])
            text = (reply.content or "").strip()
            # an empty reply must not leave a node unfindable: fall back to the texts themselves
            return text or extractive_summary(texts)

        return summarize

    def _llm_chooser(self, llm: LLM, question: str, query: str, fallback: Chooser, trace: Trace) -> Chooser:
        template = load_prompt("erag_choose")

        def choose(options: list[Node], k: int) -> list[Node]:
            listing = "\n".join(f"{n.id}: {n.summary}" for n in options)
            prompt = (
                template.replace("{question}", question)
                .replace("{query}", query)
                .replace("{options}", listing)
                .replace("{k}", str(k))
            )
            t = time.perf_counter()
            reply = llm.chat([{"role": "user", "content": prompt}])
            trace.record_model_call(
                "llm",
                reply.prompt_tokens,
                reply.completion_tokens,
                time.perf_counter() - t,
                content=reply.content or "",
            )
            by_id = {n.id: n for n in options}
            try:
                ids = parse_json_object(reply.content or "", llm.name).get("choices")
                chosen = [by_id[i] for i in dict.fromkeys(ids) if isinstance(i, str) and i in by_id][:k]
            except (MalformedReplyError, TypeError):
                chosen = []
            if not chosen:
                trace.note("note", "the LLM chose no valid area; falling back to summary similarity")
                return fallback(options, k)
            return chosen

        return choose

    # ---- answering --------------------------------------------------------------------------

    def answer(self, case: Case, memory: MemoryDir) -> Answer:
        trace = Trace(case.question)
        try:
            forest = self.forest(memory, case.time_window)
        except ForestError as exc:
            trace.finish("failed", str(exc))
            return Answer(case.question, None, reason=str(exc), trace=trace)
        trace.note("note", f"semantic forest: {forest.stats}")

        pq = parse_question(case.question)
        at = case.at if case.at is not None else pq.at
        trace.note("note", f"parsed: {pq.to_json()}; reference position: {at}")
        # a multi-thing question is matched thing by thing (see .retrieval)
        parts = list(pq.things) if pq.intent in {"which_place", "where_am_i"} and pq.things else []
        parts = parts or [pq.query or pq.target or case.question]

        def retrieve(text: str, reference: Reference | None = None) -> Ranked:
            return self._retrieve(forest, memory, case.question, [text], trace, reference)

        support: list[MemoryRecord] = []
        reference: Reference | None = None
        if pq.intent == "on_route" and (pq.start or pq.end):
            ends: list[tuple[float, float]] = []
            for name in (pq.start, pq.end):
                ranked = retrieve(name) if name else None
                if ranked:
                    support.append(forest.records[ranked[0][0]])
                    ends.append(support[-1].position)
            if at is not None and (not pq.start or len(ends) < 2):
                ends.insert(0, at)
            if ends:
                reference = (ends[0], ends[-1])
        elif pq.landmark:
            ranked = retrieve(pq.landmark)
            if ranked:
                support.append(forest.records[ranked[0][0]])
                reference = support[-1].position
        if reference is None and at is not None:
            reference = at

        query = ", ".join(parts)
        ranked = self._retrieve(forest, memory, case.question, parts, trace, reference)
        if not ranked:
            trace.finish("failed", "the descent reached no memory")
            return Answer(case.question, None, reason="the descent reached no memory", trace=trace)
        index, score, sem, spatial = ranked[0]
        best = forest.records[index]
        weights = (
            f"{RERANK_SEMANTIC}·semantic {sem:.3f} + {RERANK_SPATIAL}·spatial {spatial:.3f}"
            if reference is not None
            else f"semantic {sem:.3f} (no reference point)"
        )
        trace.finish("answered")
        return Answer(
            case.question,
            best.position,
            evidence=evidence_of([best, *support]),
            reasoning=f"best leaf for '{query}' after the forest descent: score {score:.3f} = {weights}",
            trace=trace,
        )

    def _retrieve(
        self,
        forest: Forest,
        memory: MemoryDir,
        question: str,
        parts: list[str],
        trace: Trace,
        reference: Reference | None,
    ) -> Ranked:
        t = time.perf_counter()
        query = ", ".join(parts)
        scores = QueryScores(forest, parts, memory.embedder.embed(parts))
        llm = self.config.llm
        if llm is None:
            choose = similarity_chooser(scores)

            def describe(n: Node) -> dict[str, Any]:
                best = forest.records[scores.best_member(n)].caption
                return {"score": round(scores.node(n), 4), "best": best[:TRACE_TEXT]}
        else:
            fallback = summary_chooser(memory.embedder.embed_one(query))
            choose = self._llm_chooser(llm, question, query, fallback, trace)

            def describe(n: Node) -> dict[str, Any]:
                return {"summary": n.summary[:TRACE_TEXT]}

        leaves, path = descend(forest, choose, self.branches, scores.leaf, describe)
        ranked = rerank(forest, leaves, scores.leaf, reference)
        top = [
            {
                "id": forest.records[i].id,
                "x": round(forest.records[i].x, 3),
                "y": round(forest.records[i].y, 3),
                "score": round(s, 4),
                "semantic": round(sem, 4),
                "spatial": round(sp, 4),
                "caption": forest.records[i].caption,
            }
            for i, s, sem, sp in ranked[:5]
        ]
        trace.record_tool(
            "forest_retrieval",
            {"query": query, "branches": self.branches, "reference": reference},
            {"path": path, "leaves": len(leaves), "top": top},
            seconds=time.perf_counter() - t,
        )
        return ranked
