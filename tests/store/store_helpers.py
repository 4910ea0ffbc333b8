"""Records and vectors for the store tests (imported by the test modules of this folder)."""

from __future__ import annotations

import itertools

import numpy as np

from metamemory.types import MemoryRecord

DIM = 8
BACKENDS = ["lite", "server"]  # where a Milvus test runs: a Lite file, or the loopback server
_names = itertools.count()


def fresh_name(prefix: str) -> str:
    """A collection name no other test of the session uses (they share one Lite file per module
    and one server per session)."""
    return f"{prefix}{next(_names)}"


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float32)
    return v / np.linalg.norm(v)


def record(i: int, x: float = 0.0, y: float = 0.0, t: float | None = None, emb=None, **kw) -> MemoryRecord:
    t = float(i) if t is None else t
    if emb is None:
        emb = unit(np.random.default_rng(i).normal(size=DIM))
    return MemoryRecord(
        id=kw.pop("id", f"rec-{i:06d}"),
        caption=kw.pop("caption", f"caption {i}"),
        embedding=emb,
        time=t,
        start_time=t - 1.5,
        end_time=t + 1.5,
        x=x,
        y=y,
        **kw,
    )


def assert_same(a: MemoryRecord, b: MemoryRecord) -> None:
    assert isinstance(b.embedding, np.ndarray) and b.embedding.dtype == np.float32
    np.testing.assert_array_equal(a.embedding, b.embedding)
    for name in vars(a):
        if name != "embedding":
            assert getattr(a, name) == getattr(b, name), name


def old_schema_collection(uri: str, collection: str, dimension: int) -> None:
    """A collection with the schema metamemory wrote before hybrid retrieval (frozen here on purpose:
    no analysed caption, no sparse field, no BM25 function), in a Lite file or on a server."""
    from pymilvus import DataType, MilvusClient

    client = MilvusClient(uri=uri)
    try:
        schema = MilvusClient.create_schema(auto_id=False, enable_dynamic_field=False)
        schema.add_field("id", DataType.VARCHAR, max_length=128, is_primary=True)
        schema.add_field("embedding", DataType.FLOAT_VECTOR, dim=dimension)
        schema.add_field("caption", DataType.VARCHAR, max_length=65535)
        for name in ("time", "start_time", "end_time", "x", "y", "z", "yaw"):
            schema.add_field(name, DataType.DOUBLE)
        schema.add_field("image_path", DataType.VARCHAR, max_length=1024)
        schema.add_field("recording_id", DataType.VARCHAR, max_length=256)
        schema.add_field("segment_index", DataType.INT64)
        client.create_collection(collection, schema=schema, consistency_level="Strong")
        index = client.prepare_index_params()
        index.add_index(field_name="embedding", index_type="FLAT", metric_type="IP")
        client.create_index(collection, index)
        client.load_collection(collection)
    finally:
        client.close()
