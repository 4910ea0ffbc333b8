"""A served memory's topological map, extended in memory as segments arrive and saved lazily.

``MemoryDir.topomap()`` reloads ``topomap.npz``, checks its fingerprint, extends it and writes it
back whenever the stored count changed: ~0.3 s at 100k memories, paid by the first ask after every
write. :class:`LiveTopoMap` holds the map in memory instead and, when the store has grown, extends
a copy by the new memories only (:meth:`~metamemory.topomap.TopoMap.extended`: the map an ask
already holds is never changed), so a burst of writes costs one extension at the next ask. The
file is written by :meth:`save` (the service calls it every few seconds while the map changed, and
at the close): the store write is the durable part of a post; a map file older than the store is
extended from the store at the next start (``TopoMap.load_or_build``), so a kill -9 loses nothing.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from ..types import recording_of

if TYPE_CHECKING:
    from ..topomap import TopoMap

log = logging.getLogger("metamemory.serve")


def recordings_of(ids: list[str]) -> list[str]:
    """Each segment id's recording (segment ids are ``<recording id>-<index>``, as MemoryDir reads them)."""
    return [recording_of(i) for i in ids]


class LiveTopoMap:
    """The topological map of ``memory``'s store, current at each :meth:`current` call.

    ``load`` gives the map the first time (``MemoryDir.topomap``: the cached file, extended or
    rebuilt); later growth is applied here."""

    def __init__(self, memory: Any, load: Any) -> None:
        self._memory = memory
        self._load = load
        self._lock = threading.Lock()
        self._save_lock = threading.Lock()  # one writer of the file at a time
        self._map: TopoMap | None = None
        self._count = -1
        self._known: set[str] = set()
        self._dirty = False
        self.extensions = 0
        self.rebuilds = 0

    def current(self) -> TopoMap:
        """The map over every stored position now."""
        from ..memory_meta import posted_recordings

        with self._lock:
            store = self._memory.store
            count = store.count()
            # a posted recording is entered in memory.json just after its store write
            posted = posted_recordings(self._memory.recordings(), self._memory.root)
            if self._map is not None and count == self._count:
                if self._map.posted != posted:
                    self._map, self._dirty = self._map.with_posted(posted), True
                return self._map
            if self._map is None:
                self._map = self._load()
                self._known = set(self._map.ids)
                self._count = self._map.n
                if self._count == count:
                    self._map = self._map.with_posted(posted)
                    return self._map
            from ..validate import mappable

            ids, xyz, times = mappable(*store.positions())  # a row no map can hold stays out
            self._map = self._grown(self._map, ids, xyz, times, posted)
            self._count = count
            self._dirty = True
            return self._map

    def _grown(
        self, old: TopoMap, ids: list[str], xyz: np.ndarray, times: np.ndarray, posted: frozenset[str]
    ) -> TopoMap:
        from ..topomap import TopoMap

        known = self._known
        new = [k for k, i in enumerate(ids) if i not in known]
        if not new and len(known) == len(ids):  # the same memories (rows left out of the map aside)
            return old.with_posted(posted)
        if new and len(known) + len(new) == len(ids):  # only grown: extend a copy by the new ones
            rows = np.asarray(new, dtype=np.intp)
            new_ids = [ids[k] for k in new]
            grown = old.extended(new_ids, xyz[rows], times[rows], recordings_of(new_ids), posted=posted)
            known.update(new_ids)
            self.extensions += 1
            return grown
        # memories removed or replaced (or none new): built again from the store
        self.rebuilds += 1
        self._known = set(ids)
        return TopoMap.build(ids, xyz, times, recordings_of(ids), posted=posted)

    def save(self, path: Any) -> bool:
        """Write the map to ``path`` if it changed since it was last written; True if written."""
        with self._save_lock:
            with self._lock:
                if not self._dirty or self._map is None:
                    return False
                tm, self._dirty = self._map, False
            try:
                tm.save(path)  # atomic (a temporary file, then a rename)
            except OSError as exc:
                log.warning("cannot write the topological map %s (%s); the next start extends it", path, exc)
                return False
            return True


__all__ = ["LiveTopoMap", "recordings_of"]
