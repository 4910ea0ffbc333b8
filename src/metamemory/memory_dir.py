"""A memory directory: a self-describing folder holding one semantic-spatial memory (storage).

This module alone owns the folder's layout and its format version; the build pipeline records
recordings through :meth:`MemoryDir.add_recording` / :meth:`MemoryDir.finish_recording`, never by
writing ``memory.json`` itself. It sits below the tools and the agent (which read it through
``tools.context.MemoryView``); the façade that answers questions, :class:`metamemory.memory.Memory`,
is built on top of it.

::

    MEMDIR/
      memory.json     {"format_version", "embedder": {"name", "dimension"}, "store_uri", "recordings",
                       "segmenting": {"segment_seconds", "consolidate"}, "info"}, and for a Milvus server
                       "store_collection": this memory's collection there (one server holds many
                       memories; a server memory written before it was recorded uses "memories")
      milvus.db       the Milvus Lite file (absent when store_uri points at a Milvus server)
      images/         one 2x2 tiled JPEG per segment, <segment id>.jpg
      topomap.npz     the cached topological map over the stored positions (rebuilt when stale)
      caption_words.json  cached caption statistics (tools.context; rebuilt when stale)

Opening a memory with another embedder than the one it was built with fails: the vectors would
be meaningless. One memory holds one segmentation: ``segmenting`` records the segment length its
segments were cut with (a memory written before it was recorded takes the length its recordings
list, or that of the first build that touches it) and whether idle stretches were consolidated
(:mod:`.building.consolidate`; a memory written before that was recorded takes the first build's
choice), and the build refuses another. Each recording's entry counts its ``segments_stored`` and
the idle segments ``consolidated`` away (never captioned nor stored): together they are every
segment its build cut.

What opening a memory checks, and what it does not
--------------------------------------------------

Detected, each as one :class:`DamagedMemoryError` (or :class:`MemoryMismatchError`) saying what to do:

- ``memory.json`` that is not UTF-8, not JSON, or JSON of the wrong shape (:mod:`.memory_meta`);
- a ``store_uri`` that points outside the directory (nothing is created there);
- a store holding *fewer* memories than ``memory.json`` records as stored: a Lite file deleted,
  truncated, replaced by an older copy or emptied, or a server collection dropped. It is checked
  when the store is first opened (one count query); the cure is ``build --rebuild`` or restoring
  the file. More memories than recorded is normal: a build that was killed before it could
  record its progress;
- a Lite file whose SQLite structure is damaged (``PRAGMA quick_check`` in :mod:`.store.lite`).

Not detected: bytes overwritten *inside* the Milvus file's row data (a position, a time or a
caption changed in place) while its SQLite structure stays valid, a store that holds the right
number of *other* memories (e.g. another memory's file copied in), and tile images that were
changed or deleted (a missing image reads as no image). There is no per-segment checksum.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

from .atomic import write_json
from .errors import MemoryMismatchError, MetamemoryError
from .memory_meta import (
    FORMAT_VERSION,
    IN_PROCESS_PREFIX,
    PROGRESS_KEY,
    SERVER_PREFIXES,
    DamagedMemoryError,
    check_store_uri,
    posted_recordings,
    progress_count,
    read_meta,
    recorded,
)
from .types import recording_of
from .validate import mappable

if TYPE_CHECKING:
    from .backends.base import Embedder
    from .store.base import MemoryStore
    from .topomap import TopoMap

META_FILE = "memory.json"
IMAGES_DIR = "images"
DEFAULT_STORE_FILE = "milvus.db"
TOPOMAP_FILE = "topomap.npz"
#: files derived from the stored segments, deleted with them (caption_words.json is
#: tools.context's STATS_FILE, named here because this module owns the layout)
CACHE_FILES = (TOPOMAP_FILE, "caption_words.json")
#: what an atomic write leaves behind when the process dies between writing and renaming
TEMPORARY_FILES = (
    (IMAGES_DIR, ".tile.*.jpg"),
    (IMAGES_DIR, ".views.*.tmp"),
    (".", ".memory.*.json"),
    (".", ".caption_words.*.json"),
    (".", ".topomap.*.tmp"),
)
#: how old a temporary file of a memory on a shared server must be before a build removes it
#: (another build may be writing it; a Lite file's lock rules that out)
SHARED_TEMPORARY_AGE = 600.0

__all__ = [
    "CACHE_FILES",
    "DEFAULT_STORE_FILE",
    "FORMAT_VERSION",
    "IMAGES_DIR",
    "META_FILE",
    "TOPOMAP_FILE",
    "DamagedMemoryError",
    "MemoryDir",
]


class MemoryDir:
    """An opened memory directory: its metadata, its store and (lazily) its embedder."""

    def __init__(self, root: Path, meta: dict[str, Any], embedder: Embedder | None = None) -> None:
        self.root = Path(root)
        self.meta = meta
        self._embedder = embedder
        self._store: MemoryStore | None = None
        self._topomap: TopoMap | None = None
        self._topomap_count = -1

    # ---- creation and opening -------------------------------------------------------------

    @classmethod
    def create(
        cls,
        root: str | os.PathLike[str],
        embedder_name: str,
        dimension: int,
        store_uri: str | None = None,
        embedder: Embedder | None = None,
    ) -> Self:
        """Open ``root`` for writing, creating it if needed. An existing memory must match."""
        root = Path(root)
        if (root / META_FILE).exists():
            memory = cls.open(root, embedder_name=embedder_name, embedder=embedder)
            if memory.dimension != dimension:
                raise MemoryMismatchError(
                    f"{root} holds {memory.dimension}-d embeddings but {embedder_name} gives {dimension}-d"
                )
            return memory
        if root.exists() and not root.is_dir():
            raise MetamemoryError(f"{root} exists and is not a directory; choose another --memory")
        uri = store_uri or DEFAULT_STORE_FILE
        check_store_uri(root, uri, "--store-uri")  # before anything is written
        (root / IMAGES_DIR).mkdir(parents=True, exist_ok=True)
        meta = {
            "format_version": FORMAT_VERSION,
            "embedder": {"name": embedder_name, "dimension": int(dimension)},
            "store_uri": uri,
            "recordings": {},
        }
        if uri.lower().startswith(SERVER_PREFIXES):  # a collection of its own on the shared server
            from .store.schema import memory_collection

            meta["store_collection"] = memory_collection(root.absolute().name)
        memory = cls(root, meta, embedder)
        memory.save_meta()
        return memory

    @classmethod
    def open(
        cls,
        root: str | os.PathLike[str],
        embedder_name: str | None = None,
        embedder: Embedder | None = None,
    ) -> Self:
        """Open an existing memory directory (read it with :attr:`store`)."""
        root = Path(root)
        meta_path = root / META_FILE
        if not meta_path.exists():
            raise MetamemoryError(
                f"{root} is not a metamemory memory (no {META_FILE}); build one with "
                f"`metamemory build RECORDING --memory {root}`"
            )
        meta = read_meta(meta_path)
        check_store_uri(root, meta["store_uri"], str(meta_path))
        built_with = meta["embedder"]["name"]
        wanted = embedder_name or (embedder.name if embedder is not None else None)
        if wanted is not None and wanted != built_with:
            raise MemoryMismatchError(
                f"{root} was built with embedder {built_with!r} ({meta['embedder']['dimension']}-d), "
                f"not {wanted!r}; pass --embedder {built_with} or build a new memory"
            )
        return cls(root, meta, embedder)

    # ---- metadata -------------------------------------------------------------------------

    def save_meta(self) -> None:
        """Write memory.json atomically (a crash never leaves a half-written file)."""
        write_json(self.root / META_FILE, self.meta, prefix=".memory.", indent=2, sort_keys=True)

    @property
    def embedder_name(self) -> str:
        return self.meta["embedder"]["name"]

    @property
    def dimension(self) -> int:
        return int(self.meta["embedder"]["dimension"])

    @property
    def store_uri(self) -> str:
        """A Milvus server URI or ``memory://`` (an in-process store, for tests) as given, or the Lite
        file resolved inside the memory directory (a file anywhere else is refused)."""
        return check_store_uri(self.root, self.meta["store_uri"], str(self.root / META_FILE))

    def _lite_file(self) -> Path | None:
        """The Lite file when the store is one (inside the directory), else None."""
        uri = self.meta["store_uri"]
        if uri.lower().startswith((*SERVER_PREFIXES, IN_PROCESS_PREFIX)):
            return None
        return Path(self.store_uri)

    def image_path(self, relative: str) -> Path | None:
        return (self.root / relative) if relative else None

    # ---- lazily opened parts --------------------------------------------------------------

    @property
    def store(self) -> MemoryStore:
        """The store, opened on first use and checked against what memory.json records."""
        if self._store is None:
            self._check_store_file()
            store = self._open_store()
            try:
                self._check_store_count(store)
            except BaseException:
                store.close()
                raise
            self._store = store
        return self._store

    def _open_store(self) -> MemoryStore:
        from .store import open_store

        if (collection := self.store_collection) is not None:
            return open_store(self.store_uri, self.dimension, collection)
        return open_store(self.store_uri, self.dimension)

    @property
    def store_collection(self) -> str | None:
        """This memory's collection on a Milvus server, or None for the store's default (a Lite
        file, the in-process store, a server memory written before collections were recorded)."""
        return self.meta.get("store_collection")

    def stored_count(self) -> int:
        """How many segments memory.json records as stored (the sum over its recordings)."""
        return sum(int(r.get("segments_stored", 0)) for r in self.recordings().values())

    def consolidated_count(self) -> int:
        """How many idle segments the builds merged away instead of storing (over all recordings)."""
        return sum(int(r.get("consolidated", 0)) for r in self.recordings().values())

    def _damaged_store(self, what: str) -> DamagedMemoryError:
        return DamagedMemoryError(
            f"{self.root}: {META_FILE} records {recorded(self.meta)} but {what}; restore "
            f"the store from a backup, or rebuild the memory: `metamemory build RECORDING --memory "
            f"{self.root} --rebuild` (then build its other recordings again)"
        )

    def _check_store_file(self) -> None:
        # before opening: opening a missing or empty Lite file would quietly create a fresh one
        path = self._lite_file()
        if path is None or max(self.stored_count(), progress_count(self.meta)) == 0:
            return
        if not path.exists():
            raise self._damaged_store(f"the store file {path} is missing")
        if path.is_file() and path.stat().st_size == 0:
            raise self._damaged_store(f"the store file {path} is empty (0 bytes)")

    def _check_store_count(self, store: MemoryStore) -> None:
        expected = self.stored_count()
        if self.meta["store_uri"].lower().startswith(IN_PROCESS_PREFIX):
            return  # an in-process store starts empty by design
        if expected and (count := store.count()) < expected:
            raise self._damaged_store(f"the store {self.store_uri} holds only {count}")
        if progress_count(self.meta) and not store.count():  # a killed build's store, lost
            raise self._damaged_store(f"the store {self.store_uri} is now empty")

    @property
    def embedder(self) -> Embedder:
        if self._embedder is None:
            from .backends.registry import resolve

            self._embedder = resolve("embedder", self.embedder_name)
        return self._embedder

    def topomap(self) -> TopoMap:
        """The topological map over all stored positions: cached in MEMDIR/topomap.npz, reused when
        the memory is unchanged, extended when memories were added, rebuilt otherwise."""
        count = self.store.count()
        if self._topomap is None or count != self._topomap_count:
            from .topomap import TopoMap

            ids, xyz, times = mappable(*self.store.positions())
            recordings, posted = [recording_of(i) for i in ids], posted_recordings(self.recordings(), self.root)
            self._topomap = TopoMap.load_or_build(self.root / TOPOMAP_FILE, ids, xyz, times, recordings, posted=posted)
            self._topomap_count = count
        return self._topomap

    def recording_paths(self) -> dict[str, Path]:
        """Each recording's id and the path it was built from (the sim VLM reads its ground truth there)."""
        return {rid: Path(r["path"]) for rid, r in self.recordings().items() if r.get("path")}

    def last_position(self) -> tuple[float, float] | None:
        """Where the recording ended (the robot's last stored pose), or None for an empty memory."""
        ids, xyz, _ = mappable(*self.store.positions())  # a pose no map holds is no place to start
        return (float(xyz[-1, 0]), float(xyz[-1, 1])) if len(ids) else None

    # ---- recordings -----------------------------------------------------------------------

    def recordings(self) -> dict[str, dict[str, Any]]:
        """Each recording's id and what was recorded of its build (path, format, segmenting, progress)."""
        return dict(self.meta.get("recordings", {}))

    def add_recording(
        self,
        recording_id: str,
        path: str | os.PathLike[str],
        format: str,
        segment_seconds: float,
        **facts: Any,
    ) -> None:
        """Record that ``recording_id`` is being built from ``path`` (saved at once: a crash keeps it).

        What an earlier build recorded of it (its progress, its ``facts``) is kept unless given again.
        """
        entry = self.meta.setdefault("recordings", {}).setdefault(recording_id, {})
        entry.update(path=str(Path(path).resolve()), format=format, segment_seconds=segment_seconds, **facts)
        self.save_meta()

    def update_recording(self, recording_id: str, **facts: Any) -> None:
        """Record facts learnt during the build of ``recording_id`` (e.g. the time its bins start at)."""
        self.meta.setdefault("recordings", {}).setdefault(recording_id, {}).update(facts)
        self.save_meta()

    def finish_recording(self, recording_id: str, segments_stored: int, complete: bool, **facts: Any) -> None:
        """Record how far the build of ``recording_id`` got."""
        entry = self.meta.setdefault("recordings", {}).setdefault(recording_id, {})
        entry.update(facts)
        entry["segments_stored"] = int(segments_stored)
        entry["complete"] = bool(complete)
        entry.pop(PROGRESS_KEY, None)
        self.save_meta()

    @property
    def segment_seconds(self) -> float | None:
        """The segment length this memory's segments were cut with, or None if nothing says yet.

        A memory written before ``segmenting`` was recorded takes it from its recordings when they
        agree (captions recordings are not cut, so they do not count)."""
        recorded = self.meta.get("segmenting", {}).get("segment_seconds")
        if recorded is not None:
            return float(recorded)
        used = {
            float(r["segment_seconds"])
            for r in self.recordings().values()
            if r.get("format") != "captions" and isinstance(r.get("segment_seconds"), int | float)
        }
        return used.pop() if len(used) == 1 else None

    def set_segment_seconds(self, seconds: float) -> None:
        self.meta.setdefault("segmenting", {})["segment_seconds"] = float(seconds)
        self.save_meta()

    @property
    def consolidate(self) -> bool | None:
        """Whether this memory's builds consolidate idle stretches, or None if nothing says yet
        (a new memory, or one written before the choice was recorded)."""
        recorded = self.meta.get("segmenting", {}).get("consolidate")
        return None if recorded is None else bool(recorded)

    def set_consolidate(self, consolidate: bool) -> None:
        self.meta.setdefault("segmenting", {})["consolidate"] = bool(consolidate)
        self.save_meta()

    def info(self) -> dict[str, Any]:
        """Facts kept about how the memory was made (see :meth:`set_info`)."""
        return dict(self.meta.get("info", {}))

    def set_info(self, key: str, value: Any) -> None:
        """Keep a fact about how the memory was made (e.g. the simulated captioner's drop rate)."""
        if key in ("format_version", "embedder", "store_uri", "store_collection", "recordings", "segmenting"):
            raise MetamemoryError(f"{key!r} is part of the memory's layout; it cannot be set as info")
        self.meta.setdefault("info", {})[key] = value
        self.save_meta()

    # ---- maintenance ----------------------------------------------------------------------

    def clear(self) -> None:
        """Delete every stored segment, its tile image and the caches built from them, and forget
        the recordings and the segmenting; the embedder and store_uri stay (``build --rebuild``).

        Works on a damaged store too: a Lite file is deleted rather than opened. The order keeps a
        crash detectable: store first (then memory.json still records segments the store lacks, so
        the next open refuses and asks for --rebuild again), memory.json last."""
        self.close()
        path = self._lite_file()
        if path is not None:
            self._check_not_in_use(path)
            path.unlink(missing_ok=True)
        else:
            store = self._open_store()
            try:
                store.delete(store.positions()[0])
            finally:
                store.close()
        for name in CACHE_FILES:
            (self.root / name).unlink(missing_ok=True)
        images = self.root / IMAGES_DIR
        if images.is_dir():
            for pattern in ("*.jpg", "*.views.json", "*.depth.png"):  # tiles and their views
                for f in images.glob(pattern):
                    f.unlink(missing_ok=True)
        self.remove_temporary_files()
        self._topomap, self._topomap_count = None, -1
        self.meta["recordings"] = {}
        self.meta.pop("segmenting", None)
        self.save_meta()

    def _check_not_in_use(self, path: Path) -> None:
        from .store import lite

        if lite.open_here(path) or (path.exists() and lite.locked_elsewhere(path)):
            raise lite.busy(path)

    def remove_temporary_files(self, min_age: float = 0.0) -> int:
        """Delete what killed atomic writes left behind (``.tile.*.jpg``, ``.memory.*.json``), those
        at least ``min_age`` seconds old; returns how many. Call it only while no other process
        writes this memory (a Lite file's lock guarantees that)."""
        removed = 0
        now = time.time()
        for folder, pattern in TEMPORARY_FILES:
            for f in (self.root / folder).glob(pattern):
                try:
                    if now - f.stat().st_mtime >= min_age:
                        f.unlink()
                        removed += 1
                except FileNotFoundError:
                    pass  # its writer renamed it meanwhile
        return removed

    @property
    def shared(self) -> bool:
        """Whether other processes may write this memory at the same time (a server store)."""
        return self._lite_file() is None and not self.meta["store_uri"].lower().startswith(IN_PROCESS_PREFIX)

    def close(self) -> None:
        if self._store is not None:
            self._store.close()
            self._store = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
