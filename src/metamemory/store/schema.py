"""The Milvus collections of a memory: their schemas, their indexes, and checking existing ones.

``memories`` (the main collection): ``id`` (VARCHAR primary key), ``embedding`` (FLOAT_VECTOR, FLAT
index, inner product: embeddings are L2-normalised, and IP skips the per-query renormalisation
COSINE does), the caption, time, start/end time, x, y, z and yaw as DOUBLE scalars queried by
exact filters, the image path, recording id and segment index. Its schema has not changed since
the first release.

``memories_text`` (since hybrid retrieval): ``id``, the caption analysed by Milvus' ``standard``
analyser, a BM25 function that fills ``sparse`` (SPARSE_FLOAT_VECTOR, ``SPARSE_INVERTED_INDEX``/BM25)
from it, and x, y, time for filters. It is a collection of its own because the sparse field in the
main collection slowed every dense search, get and range query there by 10-15 % (Milvus Lite 2.5.1,
100k records, measured here). A memory built before has none: it opens and searches as before and
reports no text search (``supports_text`` False).

Collection names: a Lite file holds one memory, in ``memories`` (and ``memories_text``). A Milvus
server holds many: each memory directory built into one records a collection name of its own in
``memory.json`` (:func:`memory_collection`, e.g. ``memories_kitchen_0f3a9c2b71d4``), so memories
on one server never see, count or delete each other's records. A server memory written before
that uses ``memories``.
"""

from __future__ import annotations

import logging
import re
import secrets
import time
import warnings
from collections.abc import Callable
from typing import Any

from ..errors import MemoryMismatchError, StoreError
from .rows import (
    FIELDS,
    MAX_CAPTION_BYTES,
    MAX_ID_BYTES,
    MAX_IMAGE_PATH_BYTES,
    MAX_RECORDING_ID_BYTES,
    SCALARS,
)

TEXT_FIELD = "sparse"
TEXT_FIELDS = ("id", "caption", "x", "y", "time")  # what the text collection holds of a record
BM25_FUNCTION = "caption_bm25"
MAIN_INDEXES = {"embedding": ("FLAT", "IP")}
TEXT_INDEXES = {TEXT_FIELD: ("SPARSE_INVERTED_INDEX", "BM25")}

Call = Callable[..., Any]


DEFAULT_COLLECTION = "memories"
TEXT_SUFFIX = "_text"
# Milvus' rule for collection names (letters, digits, underscores; no digit first; 255 at most),
# leaving room for the text collection's suffix
_COLLECTION_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
MAX_COLLECTION_NAME = 255 - len(TEXT_SUFFIX)


def text_collection(collection: str) -> str:
    return f"{collection}{TEXT_SUFFIX}"


def check_collection_name(name: str) -> str:
    """``name`` if Milvus accepts it and its text collection as collection names; else StoreError."""
    if not isinstance(name, str) or not _COLLECTION_NAME.fullmatch(name) or len(name) > MAX_COLLECTION_NAME:
        raise StoreError(
            f"{name!r} is not a usable Milvus collection name: letters, digits and underscores, not "
            f"starting with a digit, at most {MAX_COLLECTION_NAME} characters"
        )
    return name


def memory_collection(hint: str = "") -> str:
    """A new collection name for one memory on a Milvus server: ``memories_<hint>_<12 hex>``, the
    hint (a memory directory's name) reduced to lower-case letters, digits and underscores, for
    the people who list the server's collections; the random part keeps two memories apart."""
    slug = re.sub(r"[^a-z0-9]+", "_", str(hint).lower()).strip("_")[:40]
    return "_".join(p for p in (DEFAULT_COLLECTION, slug, secrets.token_hex(6)) if p)


def import_pymilvus(lite: bool) -> Any:
    hint = "the Milvus store needs pymilvus and milvus-lite: pip install 'metamemory[milvus]'"
    try:
        with warnings.catch_warnings():
            # milvus-lite 2.5 imports pkg_resources, which warns that it is deprecated
            warnings.filterwarnings("ignore", message="pkg_resources is deprecated", category=UserWarning)
            import pymilvus

            if lite:
                import milvus_lite  # noqa: F401
    except ImportError as exc:
        raise StoreError(f"{hint} ({exc})") from exc
    # Every pymilvus failure is raised as a StoreError carrying its message; pymilvus' own log
    # handlers would print each one a second time.
    for name in ("pymilvus", "pymilvus.milvus_client"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return pymilvus


def message(exc: Exception) -> str:
    return str(getattr(exc, "message", None) or exc)


def create_collection(call: Call, client: Any, pymilvus: Any, collection: str, dimension: int) -> None:
    """A new main collection, indexed and loaded."""
    DataType = pymilvus.DataType
    schema = pymilvus.MilvusClient.create_schema(auto_id=False, enable_dynamic_field=False)
    schema.add_field("id", DataType.VARCHAR, max_length=MAX_ID_BYTES, is_primary=True)
    schema.add_field("embedding", DataType.FLOAT_VECTOR, dim=dimension)
    schema.add_field("caption", DataType.VARCHAR, max_length=MAX_CAPTION_BYTES)
    for name in SCALARS:
        schema.add_field(name, DataType.DOUBLE)
    schema.add_field("image_path", DataType.VARCHAR, max_length=MAX_IMAGE_PATH_BYTES)
    schema.add_field("recording_id", DataType.VARCHAR, max_length=MAX_RECORDING_ID_BYTES)
    schema.add_field("segment_index", DataType.INT64)
    # a record is visible to the next query once add() returns
    call("create_collection", client.create_collection, collection, schema=schema, consistency_level="Strong")
    ensure_indexes(call, client, collection, MAIN_INDEXES)


def create_text_collection(call: Call, client: Any, pymilvus: Any, name: str) -> None:
    """A new text collection (analysed captions, BM25), indexed and loaded."""
    DataType = pymilvus.DataType
    schema = pymilvus.MilvusClient.create_schema(auto_id=False, enable_dynamic_field=False)
    schema.add_field("id", DataType.VARCHAR, max_length=MAX_ID_BYTES, is_primary=True)
    _add_bm25(schema, pymilvus)
    for field in ("x", "y", "time"):
        schema.add_field(field, DataType.DOUBLE)
    call("create_collection", client.create_collection, name, schema=schema, consistency_level="Strong")
    ensure_indexes(call, client, name, TEXT_INDEXES)


def ensure_indexes(call: Call, client: Any, collection: str, wanted: dict[str, tuple[str, str]]) -> None:
    """Create the missing indexes (a crash right after create_collection leaves none) and load."""
    missing = {
        name: spec
        for name, spec in wanted.items()
        if not call("list_indexes", client.list_indexes, collection, field_name=name)
    }
    if not missing:
        return
    index = client.prepare_index_params()
    for name, (kind, metric) in missing.items():
        index.add_index(field_name=name, index_type=kind, metric_type=metric)
    # pymilvus' synchronous create_index polls every 0.5 s; these indexes are ready at once
    call("create_index", client.create_index, collection, index, sync=False)
    deadline = time.monotonic() + 60.0
    for name in missing:
        while call("describe_index", client.describe_index, collection, name).get("state") != "Finished":
            if time.monotonic() > deadline:
                raise StoreError(f"the {name} index of {collection!r} was not built in 60 s")
            time.sleep(0.01)
    call("load_collection", client.load_collection, collection)


def check_collection(info: dict[str, Any], pymilvus: Any, where: str, dimension: int) -> None:
    """Check an existing main collection's schema (``where`` names it)."""
    fields = {f["name"]: f for f in info.get("fields", [])}
    missing = [name for name in FIELDS if name not in fields]
    if missing:
        raise StoreError(
            f"{where} is not a metamemory collection (no field {', '.join(missing)}); "
            "use another collection or a new memory"
        )
    emb = fields["embedding"]
    if emb.get("type") != pymilvus.DataType.FLOAT_VECTOR:
        raise StoreError(f"{where}: 'embedding' is not a float vector")
    stored = int(emb.get("params", {}).get("dim", -1))
    if stored != dimension:
        raise MemoryMismatchError(
            f"{where} holds {stored}-d embeddings, not {dimension}-d: open it with the embedder it was "
            "built with, or build a new memory"
        )


def check_text_collection(info: dict[str, Any], pymilvus: Any, where: str) -> None:
    """Check an existing text collection (``where`` names it)."""
    fields = {f["name"]: f for f in info.get("fields", [])}
    sparse = fields.get(TEXT_FIELD)
    missing = [name for name in TEXT_FIELDS if name not in fields]
    # Milvus Lite 2.5.1 lists no functions in describe_collection; its output flag marks the field
    filled = bool(sparse) and (
        sparse.get("is_function_output")
        or any(TEXT_FIELD in (f.get("output_field_names") or []) for f in info.get("functions") or [])
    )
    if missing or not filled or sparse.get("type") != pymilvus.DataType.SPARSE_FLOAT_VECTOR:
        raise StoreError(
            f"{where} is not a metamemory text collection; drop it or use another collection name"
        )


def _add_bm25(schema: Any, pymilvus: Any) -> None:
    """The analysed caption and the BM25 function that fills the sparse field from it."""
    analysed = {"max_length": MAX_CAPTION_BYTES, "enable_analyzer": True}
    schema.add_field("caption", pymilvus.DataType.VARCHAR, **analysed)
    schema.add_field(TEXT_FIELD, pymilvus.DataType.SPARSE_FLOAT_VECTOR)
    schema.add_function(
        pymilvus.Function(
            name=BM25_FUNCTION,
            function_type=pymilvus.FunctionType.BM25,
            input_field_names=["caption"],
            output_field_names=[TEXT_FIELD],
        )
    )


def create_one_collection(client: Any, pymilvus: Any, name: str, dimension: int) -> None:
    """id, embedding and analysed caption with its BM25 field in ONE collection: the layout Milvus'
    own ``hybrid_search`` needs. The store does not use it (see above); the benchmarks and tests
    compare the store's fusion and speed against the library's on it."""
    DataType = pymilvus.DataType
    schema = pymilvus.MilvusClient.create_schema(auto_id=False, enable_dynamic_field=False)
    schema.add_field("id", DataType.VARCHAR, max_length=MAX_ID_BYTES, is_primary=True)
    schema.add_field("embedding", DataType.FLOAT_VECTOR, dim=dimension)
    _add_bm25(schema, pymilvus)
    client.create_collection(name, schema=schema, consistency_level="Strong")
    ensure_indexes(lambda _op, fn, *a, **kw: fn(*a, **kw), client, name, {**MAIN_INDEXES, **TEXT_INDEXES})
