"""ReMEmbR's answerer: the LLM agent over its three retrievals, or the rule planner without an LLM."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...prompts import load_prompt
from ...trace import Trace
from ...types import Answer
from ..common import evidence_of
from .rules import RemembrRules
from .tools import RULE_K, RemembrTools, remembr_tools

if TYPE_CHECKING:
    from ...backends.base import LLM
    from ...memory_dir import MemoryDir
    from ..base import Case, MethodConfig

__all__ = ["RemembrAnswerer"]


class RemembrAnswerer:
    """ReMEmbR: an LLM agent (or its rule planner) over text, position and time retrieval.

    ``config.vlm`` is ignored (ReMEmbR sees captions only); ``config.k`` is the default number of
    memories per retrieval of the rule planner.
    """

    name = "remembr"

    def __init__(self, config: MethodConfig, max_steps: int = 8) -> None:
        self.config = config
        self.max_steps = max_steps

    def answer(self, case: Case, memory: MemoryDir) -> Answer:
        tools = RemembrTools(memory, case.time_window)
        if tools.empty:
            trace = Trace(case.question)
            reason = (
                "no memories inside the question's time window" if case.time_window else "the memory is empty"
            )
            trace.finish("failed", reason)
            return Answer(case.question, None, reason=reason, trace=trace)
        if self.config.llm is None:
            return self._answer_rules(case, tools)
        return self._answer_llm(case, tools, self.config.llm)

    def _answer_rules(self, case: Case, tools: RemembrTools) -> Answer:
        trace = Trace(case.question)
        choice = RemembrRules(tools, trace, k=self.config.k or RULE_K).run(case.question, case.at)
        if choice.record is None:
            trace.finish("failed", choice.reasoning)
            return Answer(case.question, None, reason=choice.reasoning, trace=trace)
        trace.finish("answered")
        return Answer(
            case.question,
            choice.record.position,
            evidence=evidence_of(choice.support),
            reasoning=choice.reasoning,
            trace=trace,
        )

    def _answer_llm(self, case: Case, tools: RemembrTools, llm: LLM) -> Answer:
        from ...agent.loop import run_agent

        context = [
            f"The memories span unix time {float(tools.times.min()):.1f} to {tools.end_time:.1f} "
            f"({(tools.end_time - float(tools.times.min())) / 60.0:.1f} min); 'now' is the end."
        ]
        if case.at is not None:
            context.append(f"The person asking is at ({case.at[0]:.2f}, {case.at[1]:.2f}).")
        result = run_agent(
            case.question,
            llm,
            remembr_tools(tools),
            first_tool="",
            max_steps=self.max_steps,
            context=" ".join(context),
            system_prompt=load_prompt("remembr_system"),
        )
        trace = result.trace
        if result.position is None:
            return Answer(case.question, None, reason=result.reason, trace=trace)
        records = [tools.seen[i] for i in result.evidence_ids if i in tools.seen]
        return Answer(
            case.question,
            result.position,
            evidence=evidence_of(records),
            reasoning=result.reasoning,
            trace=trace,
        )
