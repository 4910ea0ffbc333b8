"""Writing rows to a Milvus collection in column batches: inserts for ids it does not hold yet,
upserts for the rest.

pymilvus converts a row-based write (``MilvusClient.upsert``) field by field and row by row in
Python, about 3 s of CPU per 10k rows of 384-d here; the same rows as columns (the ORM
``Collection``, on this store's own connection alias) take about 0.4 s. And an upsert looks every
id up before it writes, which slows as the collection grows (Milvus Lite 2.5.1, 384-d, BM25 text
collection beside it: 3.2k rows/s for the first 20k, 1.7k/s by 80k; 1000 rows at 100k: 430 ms
upserted, 183-225 ms inserted), while an insert stays flat. So a store that knows which ids are
new (a Lite file: one writing process, the file lock sees to that) inserts those.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .connection import Connection


class ColumnWriter:
    """Column-batch inserts and upserts on the collections of one :class:`Connection`."""

    def __init__(self, conn: Connection) -> None:
        self._conn = conn
        self._collections: dict[str, tuple[Any, list[str]]] = {}

    def write(self, op: str, collection: str, rows: list[dict[str, Any]]) -> None:
        """``op`` ("insert" or "upsert") ``rows`` (dicts holding every field the collection's
        schema has, but those a function fills) into ``collection``, in one call."""
        if not rows:
            return
        handle, fields = self._collection(collection)
        columns = [
            np.stack([r[f] for r in rows]) if f == "embedding" else [r[f] for r in rows] for f in fields
        ]
        self._conn.call(op, getattr(handle, op), columns)

    def _collection(self, name: str) -> tuple[Any, list[str]]:
        found = self._collections.get(name)
        if found is None:
            from pymilvus import Collection

            handle = self._conn.call("describe_collection", Collection, name, using=self._conn.alias)
            fields = [f.name for f in handle.schema.fields if not getattr(f, "is_function_output", False)]
            found = self._collections[name] = (handle, fields)
        return found
