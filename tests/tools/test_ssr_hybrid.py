"""SSR with hybrid retrieval: BM25 over captions finds what the dense embedding ranks low."""

from __future__ import annotations

import pytest

from metamemory.memory import Memory
from metamemory.tools.context import ToolContext
from metamemory.tools.ssr import semantic_retrieval
from metamemory.types import MemoryRecord

# close in meaning to the query, but none uses its words
FILLER = [
    "Vehicle registration tags on a row of parked cars.",
    "A close view of a car's number tag.",
    "Registration stickers on parked motorbikes.",
    "A sign explains how to register a vehicle.",
    "Parked cars, each with its number tag.",
    "An officer checks a car's registration.",
]
# long, about other things, and the one place where the words are written
LONG = (
    "In the video, you see a wide campus walkway paved with herringbone bricks, lined with trees whose "
    "leaves are turning, modern buildings with large windows, lamp posts, benches, bicycles at racks, "
    "students walking in small groups and a quiet lawn. A scooter with licence plate 3D93F leans on a tree."
)


def _memory(root, captions: list[str], store_uri: str | None) -> Memory:
    from metamemory.backends.registry import resolve

    embedder = resolve("embedder", "st:all-MiniLM-L6-v2")
    mem = Memory.create(root, embedder.name, embedder.dimension, store_uri=store_uri, embedder=embedder)
    vectors = embedder.embed(captions)
    mem.store.add(
        [
            MemoryRecord(f"r-{i:06d}", c, v, float(i), float(i), float(i), float(i), 0.0, recording_id="r", segment_index=i)
            for i, (c, v) in enumerate(zip(captions, vectors, strict=True))
        ]
    )
    return mem


@pytest.fixture
def memory(tmp_path, request):
    mem = _memory(tmp_path / "m", [*FILLER, LONG], request.param)
    yield mem
    mem.close()


@pytest.mark.parametrize("memory", ["memory://", None], indirect=True, ids=["in-memory", "milvus-lite"])
def test_hybrid_retrieval_finds_a_caption_dense_retrieval_ranks_low(memory):
    ctx = ToolContext(memory)
    query = "licence plate 3D93F"
    dense = [h.record.id for h in memory.store.search(memory.embedder.embed_one(query), 7)]
    assert dense.index("r-000006") >= 3  # the long caption is diluted for the embedding
    result = semantic_retrieval(ctx, target=query, k=3)
    assert result.retrieval == "hybrid"
    assert "r-000006" in [c.id for c in result.candidates]
    found = next(c for c in result.candidates if c.id == "r-000006")
    assert found.lexical is not None and found.lexical > 0


# each holds both words of "blue crate", but the colour is another thing's
MIXED = [
    "A storeroom with a grey crate and a blue barrel.",
    "A storeroom with a blue barrel beside a green crate.",
    "A grey crate, a blue barrel and a mop.",
    "A blue barrel and two grey crates by the door.",
]
SAYS_IT = "The camera moves through a long storeroom. I can see three brown cardboard boxes, an orange cone and a blue crate."


def test_a_caption_that_says_the_phrase_comes_before_ones_that_only_hold_its_words(tmp_path):
    mem = _memory(tmp_path / "m", [*MIXED, SAYS_IT], "memory://")
    vector = mem.embedder.embed_one("blue crate")
    fused = [h.record.id for h in mem.store.hybrid_search(vector, "blue crate", 2, None, fusion="rrf")]
    assert "r-000004" not in fused  # the fused ranking alone misses it at k=2
    result = semantic_retrieval(ToolContext(mem), target="blue crate", k=2, check=False)
    assert result.candidates[0].id == "r-000004"
    mem.close()


def test_when_no_caption_says_the_phrase_the_fused_ranking_stands(tmp_path):
    mem = _memory(tmp_path / "m", [*MIXED, SAYS_IT], "memory://")
    vector = mem.embedder.embed_one("green barrel")
    fused = [h.record.id for h in mem.store.hybrid_search(vector, "green barrel", 3, None, fusion="rrf")]
    result = semantic_retrieval(ToolContext(mem), target="green barrel", k=3, check=False)
    assert [c.id for c in result.candidates] == fused
    mem.close()
