"""A connection to one metamemory collection on Milvus (a Lite file or a server).

It opens the file or server, creates or checks the collection (:mod:`.schema`), runs pymilvus
calls with their failures raised as :class:`StoreError` that names the store (and as "damaged"
for a Lite file whose SQLite is), and closes. The store semantics live in :mod:`.milvus`.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

from ..errors import StoreError
from . import lite
from .base import Filter
from .filters import milvus_expr
from .rows import FIELDS
from .schema import (
    MAIN_INDEXES,
    TEXT_FIELD,
    TEXT_INDEXES,
    check_collection,
    check_collection_name,
    check_text_collection,
    create_collection,
    create_text_collection,
    ensure_indexes,
    import_pymilvus,
    message,
    text_collection,
)

log = logging.getLogger(__name__)

T = TypeVar("T")

SERVER_SCHEMES = ("http://", "https://", "tcp://", "grpc://", "unix:")
ITER_BATCH = 8192
MAX_TOP_K = 16384  # Milvus' limit on a search's top-k
# Milvus Lite answers a query returning vectors in time that grows faster than linearly with
# the number of rows (1000 rows: 80 us/row, 4000 rows: 320 us/row, measured here); batches of a
# few hundred stay near the linear cost.
GET_BATCH = 256


def pairs(hits: list[dict[str, Any]]) -> list[tuple[str, float]]:
    return [(h["id"], float(h["distance"])) for h in hits]


class Connection:
    """The client, the collection and, for a Lite file, this process's share of its server."""

    def __init__(
        self, uri: str, dimension: int, collection: str, connect_timeout: float, text_index: bool = True
    ) -> None:
        self.dimension = dimension
        self.collection = check_collection_name(collection)
        self.text_collection = text_collection(collection)
        self.lite = not str(uri).lower().startswith(SERVER_SCHEMES)
        self.supports_text = False
        self.wrote = False
        self._closed = False
        starting = lite.start_lite_early(uri) if self.lite else None
        pymilvus = import_pymilvus(lite=self.lite)
        self._MilvusException = pymilvus.MilvusException
        self.path: Path | None = lite.lite_path(uri) if self.lite else None
        self.uri = str(self.path or uri)
        if starting is not None:
            starting.join()
        self.shared = lite.open_lite(self.path) if self.path else lite.LiteShare()
        self.client = self._connect(pymilvus, connect_timeout)
        try:
            self._ensure_collection(pymilvus, text_index)
        except BaseException:
            self.close()
            raise

    def _connect(self, pymilvus: Any, timeout: float) -> Any:
        token = os.environ.get("MILVUS_TOKEN", "") if not self.lite else ""
        alias = f"metamemory-{uuid.uuid4().hex}"  # pymilvus shares (and closes) connections per URI
        self.alias = alias  # also for the ORM's column writes (.bulk)
        try:
            with lite.quiet_lite_logs():
                return pymilvus.MilvusClient(uri=self.uri, token=token, alias=alias, timeout=timeout)
        except BaseException as exc:
            if self.path is not None:
                lite.release_lite(self.path)
                if isinstance(exc, pymilvus.MilvusException):
                    raise lite.lite_open_error(self.path, message(exc)) from exc
            elif isinstance(exc, pymilvus.MilvusException):
                raise StoreError(
                    f"cannot reach the Milvus server at {self.uri}: {message(exc)}; check that it is "
                    "running, that the URI is right and, if it needs one, that MILVUS_TOKEN is set"
                ) from exc
            raise

    def _ensure_collection(self, pymilvus: Any, text_index: bool) -> None:
        c = self.client
        main, text = self.collection, self.text_collection
        has_main = self.call("has_collection", c.has_collection, main)
        has_text = self.call("has_collection", c.has_collection, text)
        if not has_main:
            # the text collection first: a crash between the two leaves a memory that reopens
            # with text search, never one that silently lacks it
            if text_index and not has_text:
                create_text_collection(self.call, c, pymilvus, text)
                has_text = True
            create_collection(self.call, c, pymilvus, main, self.dimension)
        else:
            info = self.call("describe_collection", c.describe_collection, main)
            check_collection(info, pymilvus, f"collection {main!r} in {self.uri}", self.dimension)
            ensure_indexes(self.call, c, main, MAIN_INDEXES)
        if has_text:
            info = self.call("describe_collection", c.describe_collection, text)
            check_text_collection(info, pymilvus, f"collection {text!r} in {self.uri}")
            ensure_indexes(self.call, c, text, TEXT_INDEXES)
        self.supports_text = has_text
        if not self.lite:
            for name in (main, text) if has_text else (main,):
                state = self.call("get_load_state", c.get_load_state, name)
                if getattr(state.get("state"), "name", "") == "NotLoad":
                    self.call("load_collection", c.load_collection, name)

    def check_open(self) -> None:
        if self._closed:
            raise StoreError(f"the store {self.uri} is closed; open the memory again")

    def call(self, op: str, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """Run a pymilvus call, turning its failures into a StoreError that names the store."""
        try:
            return fn(*args, **kwargs)
        except self._MilvusException as exc:
            text = message(exc)
            if self.path is not None and any(s in text.lower() for s in lite.DAMAGED):
                raise lite.damaged(self.path, text) from exc
            raise StoreError(
                f"Milvus {op} on {self.uri} (collection {self.collection!r}) failed: {text}"
            ) from exc

    def query(self, expr: str, fields: list[str]) -> list[dict[str, Any]]:
        return self.call("query", self.client.query, self.collection, filter=expr, output_fields=fields)

    def search(
        self,
        data: list[Any],
        field: str,
        metric: str,
        k: int,
        expr: str,
        fields: list[str],
        text: bool = False,
    ) -> list[dict[str, Any]]:
        """The hits of one search (``data`` holds a vector, or with ``text`` a text for the text
        collection)."""
        hits = self.call(
            "search",
            self.client.search,
            self.text_collection if text else self.collection,
            data=data,
            limit=k,
            filter=expr,
            output_fields=fields,
            anns_field=field,
            search_params={"metric_type": metric},
        )
        return list(hits[0])

    def hits(self, data: list[Any], k: int, flt: Filter | None, full: bool, text: bool = False) -> list[Any]:
        """Dense (or with ``text``, BM25) search hits: (id, score) pairs, or with ``full`` the hits
        with their entities (dense only)."""
        k = int(k)
        if k > MAX_TOP_K:
            raise StoreError(f"search k={k} is above Milvus' limit of {MAX_TOP_K}")
        expr = milvus_expr(flt)
        if k <= 0 or expr is None:
            return []
        # Big result sets fetch their vectors in batches (see GET_BATCH).
        fields = list(FIELDS) if full and k <= GET_BATCH else ["id"]
        field, metric = (TEXT_FIELD, "BM25") if text else ("embedding", "IP")
        try:
            hits = self.search(data, field, metric, k, expr, fields, text=text)
        except StoreError as exc:
            # Milvus Lite fails BM25 on a collection with no words at all (empty, or only empty
            # captions: its average length is 0); nothing can match there
            if text and "NaN or Inf" in str(exc):
                return []
            raise
        return hits if full else pairs(hits)

    def iterate(self, expr: str, fields: list[str], batch_size: int = ITER_BATCH) -> Iterator[dict[str, Any]]:
        it = self.call(
            "query_iterator",
            self.client.query_iterator,
            self.collection,
            batch_size=batch_size,
            filter=expr,
            output_fields=fields,
        )
        try:
            while True:
                batch = self.call("query_iterator", it.next)
                if not batch:
                    return
                yield from batch
        finally:
            it.close()

    def close(self) -> None:
        """Flush if written, close the client; a Lite file is unlocked once its last store closes."""
        if self._closed:
            return
        self._closed = True
        client = getattr(self, "client", None)
        try:
            if client is not None and self.wrote:
                # Seals growing segments on a server; data is durable before this either way.
                client.flush(self.collection)
                if self.supports_text:
                    client.flush(self.text_collection)
        except Exception as exc:
            log.warning("flush of %s on close failed: %s", self.uri, exc)
        finally:
            if client is not None:
                client.close()
            if self.path is not None:
                lite.release_lite(self.path)
