"""The ``MemoryStore`` protocol: what every store (Milvus Lite, Milvus server, ...) offers.

Embeddings are L2-normalised float32 vectors, so similarity is the inner product (higher is
more similar). Time and position are scalar fields queried with exact filters.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from ..types import MemoryRecord, ScoredRecord


@dataclass(frozen=True)
class Filter:
    """Optional restriction of a search: a position box and/or a time window (inclusive).

    ``time_min``/``time_max`` apply to a record's ``time`` (its segment centre).
    """

    x_min: float | None = None
    x_max: float | None = None
    y_min: float | None = None
    y_max: float | None = None
    time_min: float | None = None
    time_max: float | None = None

    @classmethod
    def around(cls, x: float, y: float, radius: float) -> Filter:
        return cls(x - radius, x + radius, y - radius, y + radius)

    def is_empty(self) -> bool:
        return all(v is None for v in vars(self).values())


@runtime_checkable
class MemoryStore(Protocol):
    """Storage of :class:`MemoryRecord` with vector search and exact spatial queries."""

    uri: str
    dimension: int

    def add(self, records: Sequence[MemoryRecord]) -> None:
        """Insert records; an id already stored is replaced (upsert), never duplicated."""

    def get(self, ids: Sequence[str]) -> list[MemoryRecord]:
        """Records with these ids, in the order asked, skipping unknown ids."""

    def has(self, ids: Sequence[str]) -> set[str]:
        """Which of ``ids`` are stored (used to resume a build)."""

    def count(self) -> int: ...

    def search(self, vector: np.ndarray, k: int, filter: Filter | None = None) -> list[ScoredRecord]:
        """Top-``k`` records by inner product with ``vector``, optionally filtered."""

    def within(
        self, x: float, y: float, radius: float, time_min: float | None = None, time_max: float | None = None
    ) -> list[MemoryRecord]:
        """Every record whose planar distance to (x, y) is <= radius (a true radius, exact)."""

    def positions(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """All ids, their (n, 3) positions x, y, z and (n,) times, sorted by time."""

    def delete(self, ids: Iterable[str]) -> None: ...

    def close(self) -> None: ...
