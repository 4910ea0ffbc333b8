"""Embodied-RAG baseline (Xie et al., 2024) behind the :class:`~metamemory.eval.base.Answerer` interface.

Embodied-RAG organises the caption memory as a **semantic forest** — memories clustered by position
and meaning into a hierarchy of area summaries (:mod:`.forest`) — and answers by descending it
top-down, then re-ranking the leaves it reached by meaning and distance (:mod:`.retrieval`);
:mod:`.answerer` parses the question and puts the steps together. The LLM variant (``config.llm``)
has the LLM write every summary (``prompts/erag_summarize.txt``) and choose the branches
(``prompts/erag_choose.txt``); the offline variant replaces both by fixed stand-ins.

The question is parsed by :func:`metamemory.language.parse.parse_question` in both variants (query =
target, or the listed things of a local question; reference = stated position, a landmark's or a
route's ends, located by their own descent). The forest is built over the memories inside
``case.time_window`` and cached per (memory root, memory count, time window). Raw images and the
topological map are never used; the answer is the best re-ranked leaf's position.

Offline choices, and why (each follows the published method where it says something):

- *Extractive summaries.* Offline no LLM can write summaries. The earlier stand-in, the 12 content
  words found in most member captions, kept caption boilerplate ("view", "visible", "through",
  "camera") and lost every object seen in few members — exactly what a location question asks for.
  A node's summary is now its distinct member captions, and it is judged by its best-matching
  member: the reading of an LLM summary that, as our prompt asks, keeps every object.
- *Parallel descent, 3 branches per chosen node.* As the authors' released code does
  (``k_branches`` = 3, one traversal per chosen node); the earlier global beam of 3 nodes per level
  kept 3 of ~100 level-1 areas. No backtracking (the method has none).
- *Leaf selection.* Under each chosen level-1 node its 3 best leaves go to the re-rank (the released
  code lets the selection LLM pick leaves the same way); the LLM variant picks leaves by the same
  offline score, saving one LLM call per level-1 node.
- *Caption reading.* Where the method asks an LLM how well a caption fits ("select the most relevant
  locations", scored), offline the score is ``0.5·word coverage + 0.5·embedding cosine``: the same
  word coverage ReMEmbR's offline planner reads captions with, so both baselines read alike.
- *Re-rank* ``0.7·semantic + 0.3·exp(-d / 25 m)``, unchanged (the paper's hybrid re-rank).

Why the earlier offline variant collapsed (31.9 % SR@15 on the simulated benchmark, medium worlds
1-3, 135 questions; its traces classified by ``descend`` replays): of 92 failures, 79 were the
descent pruning every branch that held a caption of the answer within 15 m (68 of them because the
pruned branch's keyword summary lacked the object, 11 with the object in the summary but outranked;
35 pruned at the second level from the top, 35 at the third, 9 at level 1); 7 the re-rank choosing
another leaf; 2 a landmark located wrong; 4 no caption of the object within 15 m of the truth (the
memory, not the method). After: 76.3 %; of 32 failures 25 are re-rank choices (mostly colour-object
binding that word coverage cannot see, and local questions whose room no single caption covers),
3 descents that dropped the nearest instance (the descent does not see positions), 4 the memory.
"""

from __future__ import annotations

from .answerer import EmbodiedRagAnswerer
from .forest import (
    Forest,
    ForestError,
    Node,
    affinity,
    build_forest,
    condensed_distances,
    extractive_summary,
    level_sizes,
    partition,
)
from .retrieval import (
    BRANCHES,
    QueryScores,
    descend,
    reference_distance,
    rerank,
    similarity_chooser,
    summary_chooser,
)

__all__ = [
    "BRANCHES",
    "EmbodiedRagAnswerer",
    "Forest",
    "ForestError",
    "Node",
    "QueryScores",
    "affinity",
    "build_forest",
    "condensed_distances",
    "descend",
    "extractive_summary",
    "level_sizes",
    "partition",
    "reference_distance",
    "rerank",
    "similarity_chooser",
    "summary_chooser",
]
