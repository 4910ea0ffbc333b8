"""Shared test setup: no test may reach a real model endpoint."""

from __future__ import annotations

import os

# The off-switch: OpenAI-compatible backends refuse real requests unless a transport is injected.
os.environ.setdefault("METAMEMORY_BLOCK_REQUESTS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
# ONNX exports of the st embedder go to a folder of this session, never to the user's cache
if "METAMEMORY_CACHE_DIR" not in os.environ:
    import atexit
    import shutil
    import tempfile

    os.environ["METAMEMORY_CACHE_DIR"] = tempfile.mkdtemp(prefix="metamemory-test-cache-")
    atexit.register(shutil.rmtree, os.environ["METAMEMORY_CACHE_DIR"], ignore_errors=True)


from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from recording_fixtures import hand_layout, write_folder_recording  # noqa: E402


@pytest.fixture
def folder_recording(tmp_path: Path) -> Path:
    return write_folder_recording(tmp_path / "rec")


def _hand_memory(root: Path, store_uri: str | None):
    from metamemory.backends.registry import resolve
    from metamemory.memory import Memory
    from metamemory.types import MemoryRecord

    embedder = resolve("embedder", "fake:hash-64")
    memory = Memory.create(root, embedder.name, embedder.dimension, store_uri=store_uri, embedder=embedder)
    layout = hand_layout()
    vectors = embedder.embed([c for _, _, c in layout])
    records = []
    for i, ((x, y, caption), v) in enumerate(zip(layout, vectors, strict=True)):
        rec = "branch" if (x == 50.0 and y < 0) else "main"
        records.append(
            MemoryRecord(
                f"{rec}-{i:06d}",
                caption,
                v,
                1000.0 + 3 * i,
                999.0 + 3 * i,
                1001.0 + 3 * i,
                x,
                y,
                recording_id=rec,
                segment_index=i,
            )
        )
    memory.store.add(records)
    return memory


@pytest.fixture
def hand_memory(tmp_path: Path):
    """A Memory over :func:`hand_layout` (fake hashing embedder) in the in-memory store: tools,
    planner and baselines are tested without Milvus; one recording per branch."""
    memory = _hand_memory(tmp_path / "hand-mem", "memory://")
    yield memory
    memory.close()


@pytest.fixture
def hand_memory_lite(tmp_path: Path):
    """The same memory in a Milvus Lite file, for code that reopens the memory from disk."""
    memory = _hand_memory(tmp_path / "hand-mem", None)
    yield memory
    memory.close()


# ---- an in-memory store -----------------------------------------------------------------------


@pytest.fixture
def in_memory_store():
    """A fresh, empty :class:`~metamemory.store.in_memory.InMemoryStore` of 64-d embeddings (the
    dimension of the ``fake:hash-64`` embedder), with BM25 text search; closed afterwards."""
    from metamemory.store.in_memory import InMemoryStore

    store = InMemoryStore(64)
    yield store
    store.close()
