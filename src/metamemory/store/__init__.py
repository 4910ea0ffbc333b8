"""Memory stores. :func:`open_store` picks the implementation from the URI."""

from __future__ import annotations

from .base import Filter, MemoryStore, text_search_status

MEMORY_URI = "memory://"


def open_store(uri: str, dimension: int, collection: str | None = None) -> MemoryStore:
    """Open the store at ``uri``: a Milvus Lite file path, ``http(s)://host:port`` for a Milvus
    server, or ``memory://`` for a new, empty in-process store (lost when closed; for tests and
    small embedded uses). ``collection`` names the Milvus collection (default ``memories``; each
    memory on a shared server has its own); the in-process store has none."""
    if str(uri).lower().startswith(MEMORY_URI):
        from .in_memory import InMemoryStore

        return InMemoryStore(dimension, uri=str(uri))
    from .milvus import MilvusStore

    if collection is None:
        return MilvusStore(uri, dimension)
    return MilvusStore(uri, dimension, collection)


__all__ = ["MEMORY_URI", "Filter", "MemoryStore", "open_store", "text_search_status"]
