"""An in-process cache of records' ids, positions and times, and optionally their embeddings.

Any store can keep one: the Milvus store caches positions for exact ``within`` queries and (for a
Lite file) the embeddings for an exact numpy scan; the in-memory store keeps everything in one.
Arrays are time-sorted (then by id). New records that sort after every cached one (a robot's
writes: its clock goes forward) are appended to the arrays and the embedding matrix in place (the
matrix has spare rows, grown by half when full), so a write does not cost a rebuild; any other
change (a replaced or removed record, one older than the newest) drops them, and they are rebuilt
lazily, so a burst of such writes costs one rebuild at the next query.

Search results are remembered (:meth:`RecordCache.recall` / :meth:`RecordCache.keep`): the
:data:`MEMO_SIZE` latest exact scans (:meth:`RecordCache.top_k`, keyed by the query's bytes, k and
the filter), and what a store files with them (the Milvus store: its BM25 hits). Every write
(:meth:`RecordCache.put`, :meth:`RecordCache.remove`) moves :attr:`RecordCache.version` on and
forgets them all, and a result computed before a write is never kept after it, so a remembered
result is always one the current records give.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..types import MemoryRecord
from .base import Filter
from .filters import filter_mask
from .rows import to_record
from .spatial import PointIndex

#: search results remembered per cache (entries; each a short list of (id, score))
MEMO_SIZE = 512


class RecordCache:
    """ids -> (x, y, z, time), plus the unit embedding of each record when ``dimension`` is given,
    plus (with ``whole``) the rest of each record, so that :meth:`records` needs no store."""

    def __init__(self, dimension: int | None = None, whole: bool = False) -> None:
        self.dimension = dimension
        self.rows: dict[str, tuple[float, float, float, float]] = {}
        self._vectors: dict[str, np.ndarray] | None = {} if dimension else None
        self._rest: dict[str, dict[str, Any]] | None = {} if whole and dimension else None
        self._arrays: tuple[list[str], np.ndarray, np.ndarray] | None = None
        self._matrix: np.ndarray | None = None
        self._buffer: np.ndarray | None = None  # the matrix's storage: its first len(rows) rows
        self._index: PointIndex | None = None  # over the positions of arrays(), for within()
        #: moves on at every write; remembered results are valid only for the version they were made at
        self.version = 0
        self._memo: OrderedDict[Hashable, Any] = OrderedDict()
        self._memo_lock = threading.Lock()

    def __len__(self) -> int:
        return len(self.rows)

    def put(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Insert or replace rows with keys id, x, y, z, time (and embedding, for a vector cache)."""
        self._forget()
        added: list[str] = []
        replaced = False
        for r in rows:
            rid = r["id"]
            replaced = replaced or rid in self.rows
            self.rows[rid] = (float(r["x"]), float(r["y"]), float(r["z"]), float(r["time"]))
            if self._vectors is not None:
                self._vectors[rid] = np.asarray(r["embedding"], dtype=np.float32)
            if self._rest is not None:
                self._rest[rid] = {k: v for k, v in r.items() if k != "embedding"}
            added.append(rid)
        if replaced or not self._appended(added):
            self._changed()

    def remove(self, ids: Iterable[str]) -> None:
        self._forget()
        for i in ids:
            self.rows.pop(i, None)
            if self._vectors is not None:
                self._vectors.pop(i, None)
            if self._rest is not None:
                self._rest.pop(i, None)
        self._changed()

    # ---- remembered results -------------------------------------------------------------------

    def _forget(self) -> None:
        with self._memo_lock:
            self.version += 1
            self._memo.clear()

    def recall(self, key: Hashable) -> Any | None:
        """A result :meth:`keep` filed under ``key`` since the last write, else None."""
        with self._memo_lock:
            value = self._memo.get(key)
            if value is not None:
                self._memo.move_to_end(key)
            return value

    def keep(self, key: Hashable, version: int, value: Any) -> None:
        """File ``value`` (immutable, or never changed by anyone) under ``key``, if no write came
        since ``version`` (read :attr:`version` before computing it)."""
        with self._memo_lock:
            if version != self.version:
                return
            self._memo[key] = value
            self._memo.move_to_end(key)
            while len(self._memo) > MEMO_SIZE:
                self._memo.popitem(last=False)

    def column(self, name: str, ids: Sequence[str]) -> list[Any]:
        """One field of the cached whole records with these ids (all of them must be cached)."""
        if self._rest is None:
            raise TypeError("this cache holds no whole records")
        return [self._rest[i][name] for i in ids]

    def records(self, ids: Sequence[str]) -> list[MemoryRecord]:
        """The cached records with these ids (embeddings copied), in the order asked, skipping
        unknown ids (only for a cache of whole records)."""
        if self._rest is None or self._vectors is None:
            raise TypeError("this cache holds no whole records")
        out = []
        for i in ids:
            rest = self._rest.get(i)
            if rest is not None:
                out.append(to_record({**rest, "embedding": self._vectors[i].copy()}))
        return out

    def _changed(self) -> None:
        self._arrays = self._matrix = self._index = None

    def _appended(self, added: list[str]) -> bool:
        """Extend the built arrays (and matrix) by the new ids ``added`` when they all sort after
        the last cached record; False when they do not (the caller drops the arrays instead)."""
        if not added:
            return True
        if self._arrays is None:  # nothing built: the next query builds it all
            self._matrix = self._index = None
            return True
        ids, xyz, times = self._arrays
        new = sorted(added, key=lambda i: (self.rows[i][3], i))
        if ids and (self.rows[new[0]][3], new[0]) <= (float(times[-1]), ids[-1]):
            return False
        vals = np.array([self.rows[i] for i in new], dtype=np.float64).reshape(len(new), 4)
        xyz2 = np.concatenate([xyz, vals[:, :3]])
        times2 = np.concatenate([times, vals[:, 3]])
        xyz2.flags.writeable = False
        times2.flags.writeable = False
        self._arrays = (ids + new, xyz2, times2)
        if self._index is not None:  # the new rows are its tail until it is rebuilt
            self._index.extend(xyz2)
        if self._matrix is not None:
            self._matrix = self._grown(len(ids), new)
        return True

    def _grown(self, n: int, new: list[str]) -> np.ndarray:
        """The matrix with rows for ``new`` after its ``n`` rows, in its spare rows (a matrix
        handed out earlier is a view of the first ``n`` rows and does not change)."""
        assert self._vectors is not None and self.dimension is not None
        buffer = self._buffer
        if buffer is None or len(buffer) < n + len(new):
            grown = np.empty((max(n + len(new), int(1.5 * n) + 64), self.dimension), dtype=np.float32)
            grown[:n] = self._matrix
            old = self._arrays[0] if self._arrays is not None else []
            for i, rid in enumerate(old[:n]):  # the rows are views of the storage: held once
                self._vectors[rid] = grown[i]
            buffer = self._buffer = grown
        for i, rid in enumerate(new, n):
            buffer[i] = self._vectors[rid]
            self._vectors[rid] = buffer[i]
        matrix = buffer[: n + len(new)]
        matrix.flags.writeable = False
        return matrix

    def arrays(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """ids, (n, 3) positions and (n,) times, sorted by time then id (read-only arrays)."""
        if self._arrays is None:
            n = len(self.rows)
            ids = np.array(list(self.rows), dtype=str) if n else np.zeros(0, dtype=str)
            vals = np.array(list(self.rows.values()), dtype=np.float64).reshape(n, 4)
            order = np.lexsort((ids, vals[:, 3])) if n else np.zeros(0, dtype=np.intp)
            vals = vals[order]
            xyz = np.ascontiguousarray(vals[:, :3])
            times = np.ascontiguousarray(vals[:, 3])
            xyz.flags.writeable = False
            times.flags.writeable = False
            self._arrays = (ids[order].tolist(), xyz, times)
        return self._arrays

    def matrix(self) -> np.ndarray:
        """The (n, dimension) embeddings in the order of :meth:`arrays`."""
        if self._vectors is None or self.dimension is None:
            raise TypeError("this cache holds no embeddings")
        if self._matrix is None:
            ids = self.arrays()[0]
            buffer = np.empty((len(ids) + len(ids) // 4 + 64, self.dimension), dtype=np.float32)
            for i, rid in enumerate(ids):
                buffer[i] = self._vectors[rid]
            # the rows become views of the matrix, so the embeddings are held once
            for i, rid in enumerate(ids):
                self._vectors[rid] = buffer[i]
            self._buffer = buffer
            matrix = buffer[: len(ids)]
            matrix.flags.writeable = False
            self._matrix = matrix
        return self._matrix

    def top_k(self, query: np.ndarray, k: int, flt: Filter | None = None) -> list[tuple[str, float]]:
        """The ``k`` best (id, inner product) by exact scan, best first, ties by id (remembered
        until the next write: a scan of 100k x 384 reads 150 MB)."""
        query = np.asarray(query, dtype=np.float32)
        key = ("top_k", query.tobytes(), int(k), filter_key(flt))
        version = self.version
        found = self.recall(key)
        if found is not None:
            return list(found)
        best = self._top_k(query, k, flt)
        self.keep(key, version, tuple(best))
        return best

    def _top_k(self, query: np.ndarray, k: int, flt: Filter | None) -> list[tuple[str, float]]:
        ids, xyz, times = self.arrays()
        if k <= 0 or not ids:
            return []
        scores = self.matrix() @ np.asarray(query, dtype=np.float32)
        mask = filter_mask(flt, xyz, times)
        if mask is not None:
            scores[~mask] = -np.inf
            k = min(k, int(mask.sum()))
        if k <= 0:
            return []
        if k < len(ids):
            kth = scores[np.argpartition(scores, len(ids) - k)[len(ids) - k]]
            candidates = np.flatnonzero(scores >= kth)  # every record tied with the k-th stays in
        else:
            candidates = np.flatnonzero(scores > -np.inf)
        best = sorted(candidates.tolist(), key=lambda i: (-scores[i], ids[i]))[:k]
        return [(ids[i], float(scores[i])) for i in best]

    def within(
        self, x: float, y: float, radius: float, time_min: float | None, time_max: float | None
    ) -> list[str]:
        """Ids within ``radius`` of (x, y) (exact planar distance), in time order."""
        ids = self.arrays()[0]
        return [ids[i] for i in self._within(x, y, radius, time_min, time_max)]

    def within_vectors(
        self, x: float, y: float, radius: float, time_min: float | None, time_max: float | None
    ) -> tuple[list[str], np.ndarray]:
        """:meth:`within`'s ids and their embeddings, one row each (a new array: the caller's)."""
        ids = self.arrays()[0]
        index = self._within(x, y, radius, time_min, time_max)
        return [ids[i] for i in index], self.matrix()[index]

    def _within(
        self, x: float, y: float, radius: float, time_min: float | None, time_max: float | None
    ) -> np.ndarray:
        """Indices (into :meth:`arrays`) within ``radius`` of (x, y), ascending (time order)."""
        _, xyz, times = self.arrays()
        if self._index is None:
            self._index = PointIndex(xyz)
        cand = self._index.within(x, y, radius)
        keep = np.ones(len(cand), dtype=bool)
        if time_min is not None:
            keep &= times[cand] >= float(time_min)
        if time_max is not None:
            keep &= times[cand] <= float(time_max)
        return cand[keep]


def filter_key(flt: Filter | None) -> Hashable:
    """A hashable key of a search filter (None for none; a filter is a frozen dataclass)."""
    return flt
