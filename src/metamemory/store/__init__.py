"""Memory stores. :func:`open_store` picks the implementation from the URI."""

from __future__ import annotations

from .base import Filter, MemoryStore


def open_store(uri: str, dimension: int) -> MemoryStore:
    """Open the store at ``uri``: a Milvus Lite file path, or ``http(s)://host:port`` for a Milvus server."""
    from .milvus import MilvusStore

    return MilvusStore(uri, dimension)


__all__ = ["Filter", "MemoryStore", "open_store"]
