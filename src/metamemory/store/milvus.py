"""The Milvus store: one code path for a Milvus Lite file and a Milvus server.

``uri`` picks the deployment: a path ending in ``.db`` opens a **Milvus Lite** file (:mod:`.lite`:
one process at a time; a file name of at most 36 of ``[A-Za-z0-9._-]``); ``http(s)://host:port``
(or ``tcp://``, ``grpc://``) a **Milvus server**, with the token, if it needs one, from the
environment variable ``MILVUS_TOKEN`` (``user:password`` or an API key). The collections are
described in :mod:`.schema`; text search is Milvus' BM25 full-text search; a hybrid search fuses the
dense and the BM25 ranking in process (:mod:`.fusion`).

For a Lite file (``cache`` on), the ids, positions and times of all records are cached in the
process at the first :meth:`~MilvusStore.positions` / :meth:`~MilvusStore.within` call and kept
current by :meth:`~MilvusStore.add` and :meth:`~MilvusStore.delete` (the file lock guarantees no
other process writes); ``within`` selects ids with a KD-tree (:mod:`.spatial`) and fetches only
the hits. Writes go in column batches, and a Lite file inserts the ids it does not hold yet rather
than upserting them (:mod:`.bulk`). The first
hybrid search starts loading whole records into memory in the background (:mod:`.preload`; the
embeddings are 4 bytes x dimension per record, 146 MiB for 100k x 384, and the captions and other
fields come on top; 7-10 s for 100k here; not above VECTOR_CACHE_MAX_BYTES of embeddings). Once
loaded, the dense part of a hybrid search is an exact numpy scan (100k x 384: ~10 ms against
Milvus Lite's ~20 ms) and the winners' records come from memory, so the BM25 search is its only
Milvus call, and its hits are remembered until the next write (the cache's ``recall``/``keep``),
as are the dense scans. For a server, where other clients may write, nothing is cached.

Ids may not contain quotes, backslashes or control characters: Milvus Lite 2.5 builds SQL and
filter expressions from them without escaping.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from ..errors import StoreError
from ..types import MemoryRecord, ScoredRecord
from .base import Filter
from .bulk import ColumnWriter
from .cache import RecordCache, filter_key
from .connection import GET_BATCH, MAX_TOP_K, Connection, pairs
from .filters import box_expr, check_within, id_expr
from .fusion import as_dense, check_fusion, hybrid
from .preload import Preload
from .rows import (
    FIELDS,
    batched,
    check_id,
    check_query,
    chunks,
    latest_by_id,
    row_batches,
    to_record,
    to_row,
    unique,
)
from .schema import DEFAULT_COLLECTION, TEXT_FIELDS

log = logging.getLogger(__name__)

CACHE_FIELDS = ["id", "x", "y", "z", "time"]
# the process cache of whole records (for hybrid searches) is for memories whose embeddings fit in
# this; 512 MiB is 350k records of 384-d (whose captions add about as much again)
VECTOR_CACHE_MAX_BYTES = 512 << 20
HAS_BATCH = 1000
NO_TEXT = (
    "memory built before hybrid retrieval: it has no text index; build the recording again into a "
    "new memory directory to enable text search"
)


class MilvusStore:
    """:class:`~metamemory.store.base.MemoryStore` on Milvus Lite (a ``.db`` path) or a Milvus server.

    ``cache`` keeps the ids, positions and times in the process and ``vector_cache`` the embeddings
    (default: on for a Lite file, off for a server, whose data other clients may change).
    ``text_index`` False creates a new collection without the BM25 index (dense only, the schema
    before hybrid retrieval; an existing collection keeps what it has). ``connect_timeout`` bounds
    the wait for a server (seconds). ``collection`` names the main collection (the text one is
    ``<collection>_text``); memories sharing a server each need their own (see :mod:`.schema`).
    """

    text_engine = "Milvus full-text"

    def __init__(
        self,
        uri: str,
        dimension: int,
        collection: str = DEFAULT_COLLECTION,
        *,
        cache: bool | None = None,
        vector_cache: bool | None = None,
        text_index: bool = True,
        connect_timeout: float = 10.0,
    ) -> None:
        if int(dimension) <= 0:
            raise StoreError(f"the embedding dimension must be positive, got {dimension}")
        self.dimension = int(dimension)
        self.collection = collection
        self._pool: ThreadPoolExecutor | None = None
        self._preload: Preload | None = None  # the one this store started (it reads with our client)
        self._conn = Connection(uri, self.dimension, collection, float(connect_timeout), text_index)
        self.uri = self._conn.uri
        self.supports_text = self._conn.supports_text
        self._shared = self._conn.shared
        self._lock = self._shared.lock
        self._cache_on = self._conn.lite if cache is None else bool(cache)
        self._vectors_on = self._cache_on if vector_cache is None else bool(vector_cache)
        self._probe = np.eye(1, self.dimension, dtype=np.float32)[0]  # any vector, for get()
        self._writer = ColumnWriter(self._conn)

    # ---- writing ---------------------------------------------------------------------------

    def add(self, records: Sequence[MemoryRecord]) -> None:
        """Upsert ``records`` (an id already stored is replaced). Durable once this returns.

        Written in column batches (:mod:`.bulk`); for a Lite file, the ids not stored yet are
        inserted, which keeps a bulk fill at its first speed as the memory grows (an upsert looks
        every id up). A server's records are always upserted: other clients may write."""
        self._conn.check_open()
        rows = latest_by_id([to_row(r, self.dimension) for r in records], key=lambda row: row["id"])
        if not rows:
            return
        with self._shared.write_lock:  # no other store of this process writes between has() and insert
            self._write(rows)
        self._conn.wrote = True
        with self._lock:
            if (positions := self._shared.positions.get(self.collection)) is not None:
                positions.put(rows)
            if (preload := self._shared.vectors.get(self.collection)) is not None:
                preload.written(rows)

    def _write(self, rows: list[dict[str, Any]]) -> None:
        ids = [row["id"] for row in rows]
        new = set(ids) - self.has(ids) if self._conn.lite else set()
        if self.supports_text:  # first: a record in the main collection always has its text row
            # a text row may be left over by a write killed before its main row
            fresh = new - self._text_has([i for i in ids if i in new])
            text_rows = [{f: row[f] for f in TEXT_FIELDS} for row in rows]
            self._write_split(self._conn.text_collection, text_rows, fresh)
        self._write_split(self.collection, rows, new)

    def _write_split(self, collection: str, rows: list[dict[str, Any]], new: set[str]) -> None:
        """Insert the rows whose id is in ``new``, upsert the others."""
        inserted = [r for r in rows if r["id"] in new]
        upserted = [r for r in rows if r["id"] not in new]
        for op, part in (("insert", inserted), ("upsert", upserted)):
            for batch in row_batches(part):
                self._writer.write(op, collection, batch)

    def _text_has(self, ids: list[str]) -> set[str]:
        out: set[str] = set()
        for chunk in chunks(ids, HAS_BATCH):
            name = self._conn.text_collection
            rows = self._conn.call("query", self._conn.client.query, name, filter=id_expr(chunk), output_fields=["id"])
            out.update(row["id"] for row in rows)
        return out

    def delete(self, ids: Iterable[str]) -> None:
        self._conn.check_open()
        wanted = unique([check_id(i) for i in ids])
        collections = [self.collection] + ([self._conn.text_collection] if self.supports_text else [])
        for name in collections:  # main first: a text row left behind matches nothing in get()
            for chunk in chunks(wanted, HAS_BATCH):
                self._conn.call("delete", self._conn.client.delete, name, filter=id_expr(chunk))
        if not wanted:
            return
        self._conn.wrote = True
        with self._lock:
            if (positions := self._shared.positions.get(self.collection)) is not None:
                positions.remove(wanted)
            if (preload := self._shared.vectors.get(self.collection)) is not None:
                preload.deleted(wanted)

    # ---- reading ---------------------------------------------------------------------------

    def get(self, ids: Sequence[str]) -> list[MemoryRecord]:
        """Records with these ids, in the order asked, skipping unknown ids.

        Served from the in-process cache of whole records once it is loaded (the writes made
        since are in it too); else read by a search restricted to the ids (its scores unused), which
        Milvus Lite answers about twice as fast as a query (10 scattered ids of 100k: 4.5 vs 8.5 ms).
        """
        self._conn.check_open()
        ids = [check_id(i) for i in ids]
        preload = self._loaded_records()
        if preload is not None:  # SRR's within() gets hundreds at a time: no gRPC round trip
            with self._lock:
                return preload.cache.records(ids)
        found: dict[str, MemoryRecord] = {}
        for chunk in chunks(unique(ids), GET_BATCH):
            hits = self._conn.search(
                [self._probe], "embedding", "IP", len(chunk), id_expr(chunk), list(FIELDS)
            )
            found.update((h["id"], to_record(h["entity"])) for h in hits)
        return [found[i] for i in ids if i in found]

    def has(self, ids: Sequence[str]) -> set[str]:
        self._conn.check_open()
        ids = unique([check_id(i) for i in ids])
        with self._lock:
            positions = self._shared.positions.get(self.collection) if self._cache_on else None
            if positions is not None:
                return {i for i in ids if i in positions.rows}
        out: set[str] = set()
        for chunk in chunks(ids, HAS_BATCH):
            out.update(row["id"] for row in self._conn.query(id_expr(chunk), ["id"]))
        return out

    def count(self) -> int:
        self._conn.check_open()
        with self._lock:
            positions = self._shared.positions.get(self.collection) if self._cache_on else None
            if positions is not None:
                return len(positions)
        rows = self._conn.query("", ["count(*)"])
        return int(rows[0]["count(*)"]) if rows else 0

    def search(self, vector: np.ndarray, k: int, filter: Filter | None = None) -> list[ScoredRecord]:
        """Top-``k`` by inner product with ``vector`` (a unit vector), best first, optionally filtered."""
        self._conn.check_open()
        query = check_query(vector, self.dimension)
        return self._records(self._conn.hits([query], k, filter, full=True), k)

    def search_text(self, text: str, k: int, filter: Filter | None = None) -> list[ScoredRecord]:
        """Top-``k`` by BM25 score of the captions against ``text``, best first, optionally filtered."""
        self._conn.check_open()
        if not self.supports_text:
            raise StoreError(f"text search is unavailable for {self.uri}: {NO_TEXT}")
        hits = self._conn.hits([str(text)], k, filter, full=False, text=True)
        records = {r.id: r for r in self.get([i for i, _ in hits])}
        return [ScoredRecord(records[i], s) for i, s in hits if i in records]

    def hybrid_search(
        self,
        vector: np.ndarray,
        text: str,
        k: int,
        filter: Filter | None = None,
        *,
        fusion: str = "rrf",
        dense_weight: float = 0.5,
    ) -> list[ScoredRecord]:
        """Top-``k`` by dense similarity and BM25 fused (see :mod:`.fusion`); dense alone when the
        memory has no text index or ``text`` is blank (scores are then similarities)."""
        self._conn.check_open()
        check_fusion(fusion, dense_weight)
        query = check_query(vector, self.dimension)
        if not self.supports_text or not str(text).strip():
            return as_dense(self.search(query, k, filter))
        if int(k) > MAX_TOP_K // 2:
            raise StoreError(f"hybrid search k={k} is above the limit of {MAX_TOP_K // 2}")
        entities: dict[str, MemoryRecord] = {}  # records a leg returned with its hits
        preload = self._vectors()
        cached = preload is not None and preload.ready

        def legs(depth: int) -> tuple[list[tuple[str, float]], list[tuple[str, float]]]:
            if cached:
                # numpy, then BM25: a second thread would contend with numpy for the GIL and cost
                # more than it saves (measured)
                assert preload is not None
                key = ("bm25", str(text), depth, filter_key(filter))
                with self._lock:
                    dense = preload.cache.top_k(query, depth, filter)
                    version = preload.cache.version  # any write moves it on (add, delete)
                    lexical = preload.cache.recall(key)
                if lexical is None:  # remembered until the next write: this process alone writes
                    lexical = self._conn.hits([str(text)], depth, filter, full=False, text=True)
                    preload.cache.keep(key, version, tuple(lexical))
                lexical = list(lexical)
                with self._lock:  # the winners come from the cache of whole records
                    ids = {i for i, _ in dense} | {i for i, _ in lexical}
                    entities.update((r.id, r) for r in preload.cache.records(list(ids)))
                return dense, lexical
            # both on Milvus (while the vector cache loads, and on a server): side by side, as
            # both mostly wait on Milvus
            if self._pool is None:
                self._pool = ThreadPoolExecutor(1, thread_name_prefix="metamemory-bm25")
            lexical = self._pool.submit(self._conn.hits, [str(text)], depth, filter, False, True)
            hits = self._conn.hits([query], depth, filter, full=depth <= GET_BATCH)
            if depth > GET_BATCH:
                return hits, lexical.result()
            entities.update((h["id"], to_record(h["entity"])) for h in hits)
            return pairs(hits), lexical.result()

        def fetch(ids: list[str]) -> list[MemoryRecord]:
            fetched = {r.id: r for r in self.get([i for i in ids if i not in entities])}
            return [r for i in ids if (r := entities.get(i) or fetched.get(i)) is not None]

        return hybrid(query, int(k), fusion, dense_weight, legs, fetch)

    def captions(self) -> tuple[list[str], list[str]]:
        """Every id and caption, in time order (then id): from the in-process cache of whole
        records once it is loaded (the writes made since are in it), else read in batches."""
        self._conn.check_open()
        preload = self._loaded_records()
        if preload is not None:  # 100k captions: ~0.1 s here against ~0.7 s from Milvus
            with self._lock:
                ids = list(preload.cache.arrays()[0])
                return ids, preload.cache.column("caption", ids)
        rows = sorted(self._conn.iterate("", ["id", "caption", "time"]), key=lambda r: (r["time"], r["id"]))
        return [r["id"] for r in rows], [r["caption"] for r in rows]

    def within(
        self, x: float, y: float, radius: float, time_min: float | None = None, time_max: float | None = None
    ) -> list[MemoryRecord]:
        """Every record whose planar distance to (x, y) is <= ``radius`` (exact), ordered by time."""
        self._conn.check_open()
        x, y, radius = check_within(x, y, radius, time_min, time_max)
        if self._cache_on:
            with self._lock:
                hits = self._positions().within(x, y, radius, time_min, time_max)
        else:
            box = RecordCache()
            box.put(self._conn.iterate(box_expr(x, y, radius, time_min, time_max), CACHE_FIELDS))
            hits = box.within(x, y, radius, time_min, time_max)
        return self.get(hits)

    def within_vectors(
        self, x: float, y: float, radius: float, time_min: float | None = None, time_max: float | None = None
    ) -> tuple[list[str], np.ndarray] | None:
        """:meth:`within`'s ids (in its order) and their embeddings ((n, dimension), one row each),
        without building whole records: from the in-process cache of whole records once it is
        loaded, else None (then call :meth:`within`). SRR ranks hundreds of in-range memories by
        their embeddings and needs the records of only the few it keeps."""
        self._conn.check_open()
        x, y, radius = check_within(x, y, radius, time_min, time_max)
        preload = self._loaded_records()
        if preload is None:
            return None
        with self._lock:
            return preload.cache.within_vectors(x, y, radius, time_min, time_max)

    def positions(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """All ids, their (n, 3) positions and (n,) times, sorted by time (then id)."""
        self._conn.check_open()
        if self._cache_on:
            with self._lock:  # add() writes the cache under it: arrays() built mid-write mixed rows
                ids, xyz, times = self._positions().arrays()  # a snapshot: later writes replace it
        else:
            scan = RecordCache()
            scan.put(self._conn.iterate("", CACHE_FIELDS))
            ids, xyz, times = scan.arrays()
        return list(ids), xyz.copy(), times.copy()

    def load_vectors(self, wait: bool = True, timeout: float | None = None) -> bool:
        """Start loading the embeddings into memory (if the vector cache is on); with ``wait``, block
        until done (or ``timeout`` s). True once the dense part of hybrid searches is served from it."""
        self._conn.check_open()
        preload = self._vectors()
        if preload is None:
            return False
        return preload.wait(timeout) if wait else preload.ready

    # ---- closing ---------------------------------------------------------------------------

    def close(self) -> None:
        """Close the connection; a Lite file is unlocked once its last store in this process closes."""
        conn = getattr(self, "_conn", None)
        if conn is None:
            return
        if self._pool is not None:
            self._pool.shutdown(wait=True)
        if self._preload is not None:  # it reads with this store's client
            self._preload.stop()
            with self._lock:
                if self._shared.vectors.get(self.collection) is self._preload:
                    del self._shared.vectors[self.collection]
            self._preload = None
        conn.close()

    def __enter__(self) -> MilvusStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"MilvusStore({self.uri!r}, dimension={self.dimension}, collection={self.collection!r})"

    # ---- internals -------------------------------------------------------------------------

    def _records(self, hits: list[Any], k: int) -> list[ScoredRecord]:
        scores = {h["id"]: float(h["distance"]) for h in hits}
        if int(k) <= GET_BATCH:
            records = [to_record(h["entity"]) for h in hits]
        else:
            records = self.get([h["id"] for h in hits])
        out = [ScoredRecord(r, scores[r.id]) for r in records]
        out.sort(key=lambda s: (-s.score, s.record.id))
        return out

    def _positions(self) -> RecordCache:
        with self._lock:
            positions = self._shared.positions.get(self.collection)
            if positions is None:
                positions = RecordCache()
                positions.put(self._conn.iterate("", CACHE_FIELDS))
                self._shared.positions[self.collection] = positions
            return positions

    def _loaded_records(self) -> Preload | None:
        """The cache of whole records when it is loaded already (never starts loading it)."""
        if not self._vectors_on:
            return None
        preload = self._shared.vectors.get(self.collection)
        return preload if preload is not None and preload.ready else None

    def _vectors(self) -> Preload | None:
        """The cache of whole records of this collection, its loading started on first use; None
        when off, or when the embeddings alone would take more than VECTOR_CACHE_MAX_BYTES."""
        if not self._vectors_on:
            return None
        with self._lock:
            preload = self._shared.vectors.get(self.collection)
            if preload is None:
                if self.count() * self.dimension * 4 > VECTOR_CACHE_MAX_BYTES:
                    self._vectors_on = False
                    log.info("%s: too many records to cache; hybrid searches stay on Milvus", self.uri)
                    return None
                cache = RecordCache(self.dimension, whole=True)
                preload = Preload(cache, self._record_batches, self._lock)
                self._shared.vectors[self.collection] = self._preload = preload
            return None if preload.error is not None else preload

    def _record_batches(self) -> Iterator[list[dict[str, Any]]]:
        return batched(self._conn.iterate("", list(FIELDS), batch_size=GET_BATCH), GET_BATCH)
