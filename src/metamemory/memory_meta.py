"""What a memory directory's ``memory.json`` must hold, checked before anything trusts it.

:func:`read_meta` turns a file that is not UTF-8, not JSON, or JSON of the wrong shape into one
:class:`DamagedMemoryError` that names the file, the field and what to do, never a ``KeyError``
deep inside a command. :func:`check_store_uri` keeps a Milvus Lite file inside the memory
directory: a ``store_uri`` of ``../elsewhere/x.db`` would otherwise make any reader create folders
and an empty database wherever it points. The layout itself is documented in :mod:`.memory_dir`.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from . import jsonio
from .errors import MemoryMismatchError, MetamemoryError

#: 2: tiles have their frames' poses, camera and depth beside them (metamemory.tile_views)
FORMAT_VERSION = 2
#: versions this metamemory opens (a version-1 memory answers with its segments' positions)
READABLE_VERSIONS = (1, 2)
#: URI prefixes that name a store outside the file system: a Milvus server (as the store's
#: connection accepts them) or the in-process store of tests
SERVER_PREFIXES = ("http://", "https://", "tcp://", "grpc://", "unix:")
IN_PROCESS_PREFIX = "memory://"


class DamagedMemoryError(MetamemoryError):
    """A memory directory contradicts itself: memory.json is unreadable or malformed, or its store
    lost memories that memory.json records as stored."""


#: segments a running build has stored so far (memory.json records it after each stored batch, and
#: ``segments_stored`` when the build ends): what a killed build leaves behind
PROGRESS_KEY = "segments_progress"


def progress_count(meta: dict[str, Any]) -> int:
    """Segments builds that did not finish recorded as stored (0 when every build finished)."""
    return sum(int(r.get(PROGRESS_KEY, 0)) for r in meta.get("recordings", {}).values())


def recorded(meta: dict[str, Any]) -> str:
    """What memory.json records of the stored segments, for error messages."""
    stored = sum(int(r.get("segments_stored", 0)) for r in meta.get("recordings", {}).values())
    done = progress_count(meta)
    return f"{stored} stored segments" if stored >= done else f"a build that stopped after storing {done} segments"


def _fix(path: Path) -> str:
    return (
        f"restore {path.name} from a backup, or build a new memory into another --memory "
        f"(or delete {path.parent} and build again)"
    )


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}.get(
        type(value), type(value).__name__
    )


def _bad(path: Path, field: str, wanted: str, value: Any) -> DamagedMemoryError:
    shown = repr(value) if len(repr(value)) <= 60 else _kind(value)
    return DamagedMemoryError(f"{path}: field {field!r} must be {wanted}, got {shown}; {_fix(path)}")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def positive_seconds(value: Any) -> bool:
    """Whether ``value`` is a usable segment length: a finite number above zero."""
    return (
        isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    )


def read_meta(path: Path) -> dict[str, Any]:
    """Read and check ``memory.json``; :class:`DamagedMemoryError` (or, for another format version,
    :class:`MemoryMismatchError`) says what is wrong with it."""
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise DamagedMemoryError(f"{path} is unreadable ({exc}); the memory directory is damaged") from exc
    except UnicodeDecodeError as exc:
        raise DamagedMemoryError(
            f"{path} is not UTF-8 text (byte {exc.start}); the memory directory is damaged: {_fix(path)}"
        ) from exc
    try:
        meta = jsonio.loads(text)
    except json.JSONDecodeError as exc:
        raise DamagedMemoryError(
            f"{path} is unreadable ({exc.msg}); the memory directory is damaged: {_fix(path)}"
        ) from exc
    if not isinstance(meta, dict):
        raise DamagedMemoryError(f"{path}: expected a JSON object, got {_kind(meta)}; {_fix(path)}")
    check_meta(meta, path)
    return meta


def check_meta(meta: dict[str, Any], path: Path) -> None:
    """Check the fields every reader relies on (see the layout in :mod:`.memory_dir`)."""
    if "format_version" not in meta:
        raise DamagedMemoryError(f"{path}: field 'format_version' is missing; {_fix(path)}")
    version = meta["format_version"]
    if not _is_int(version):
        raise _bad(path, "format_version", f"the integer {FORMAT_VERSION}", version)
    if version not in READABLE_VERSIONS:
        raise MemoryMismatchError(
            f"{path.parent} has format version {version}; this metamemory reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}"
        )
    embedder = meta.get("embedder")
    if not isinstance(embedder, dict):
        raise _bad(path, "embedder", 'an object {"name", "dimension"}', embedder)
    if not isinstance(embedder.get("name"), str) or not embedder["name"]:
        raise _bad(
            path, "embedder.name", "a backend name such as 'st:all-MiniLM-L6-v2'", embedder.get("name")
        )
    if not _is_int(embedder.get("dimension")) or embedder["dimension"] <= 0:
        raise _bad(path, "embedder.dimension", "a positive integer", embedder.get("dimension"))
    if not isinstance(meta.get("store_uri"), str) or not meta["store_uri"]:
        raise _bad(
            path,
            "store_uri",
            "a file name inside the memory directory or a server URI",
            meta.get("store_uri"),
        )
    collection = meta.get("store_collection", "memories")  # absent: a Lite file, or an older memory
    if not isinstance(collection, str) or not collection:
        raise _bad(path, "store_collection", "the memory's Milvus collection name", collection)
    recordings = meta.setdefault("recordings", {})
    if not isinstance(recordings, dict):
        raise _bad(path, "recordings", "an object of recording id -> entry", recordings)
    for rid, entry in recordings.items():
        if not isinstance(entry, dict):
            raise _bad(path, f"recordings.{rid}", "an object", entry)
        stored = entry.get("segments_stored", 0)
        if not _is_int(stored) or stored < 0:
            raise _bad(path, f"recordings.{rid}.segments_stored", "a count (an integer >= 0)", stored)
        progress = entry.get(PROGRESS_KEY, 0)
        if not _is_int(progress) or progress < 0:
            raise _bad(path, f"recordings.{rid}.{PROGRESS_KEY}", "a count (an integer >= 0)", progress)
        merged = entry.get("consolidated", 0)
        if not _is_int(merged) or merged < 0:
            raise _bad(path, f"recordings.{rid}.consolidated", "a count (an integer >= 0)", merged)
        if not isinstance(entry.get("path", ""), str):
            raise _bad(path, f"recordings.{rid}.path", "a path", entry.get("path"))
    for key in ("info", "segmenting"):
        if not isinstance(meta.get(key, {}), dict):
            raise _bad(path, key, "an object", meta[key])
    seconds = meta.get("segmenting", {}).get("segment_seconds")
    if seconds is not None and not positive_seconds(seconds):
        raise _bad(path, "segmenting.segment_seconds", "a positive number of seconds", seconds)
    consolidate = meta.get("segmenting", {}).get("consolidate")
    if consolidate is not None and not isinstance(consolidate, bool):
        raise _bad(path, "segmenting.consolidate", "true or false", consolidate)


def check_store_uri(root: Path, uri: str, where: str) -> str:
    """The store ``uri`` as it is opened: a server or in-process URI as given, a file resolved
    inside ``root``. A file anywhere else is refused (``where`` names whose URI it is)."""
    if uri.lower().startswith((*SERVER_PREFIXES, IN_PROCESS_PREFIX)):
        return uri
    if "://" in uri:
        raise MetamemoryError(
            f"{where}: store_uri {uri!r} is neither a file inside the memory directory nor a Milvus "
            f"server URI ({', '.join(SERVER_PREFIXES)})"
        )
    # lexically, so that a symlink placed inside the directory on purpose still works
    inside = os.path.normpath(os.path.abspath(root))
    target = os.path.normpath(os.path.join(inside, os.path.expanduser(uri)))
    if os.path.commonpath([inside, target]) != inside or target == inside:
        raise MetamemoryError(
            f"{where}: store_uri {uri!r} points outside the memory directory {root}; a Milvus Lite file "
            f"must live inside it (e.g. 'milvus.db'); a Milvus server is given as http(s)://HOST:PORT. "
            "Fix store_uri, or move the file into the directory"
        )
    return str(Path(target).resolve())


#: the format ``memory.json`` records for segments posted to a served memory (``POST /v1/segments``)
POSTED_FORMAT = "api"
#: the folder of a memory directory where a served memory spools posted frames, one batch a folder
INBOX_DIR = "inbox"


def posted_recordings(recordings: dict[str, dict[str, Any]], root: Path) -> frozenset[str]:
    """The recordings posted to a served memory (JSON segments, or frames spooled to its inbox):
    sightings nobody walked to on this memory's map, which the map joins to its nearest walked part
    (:func:`metamemory.topomap.graph.bridge_pairs`)."""
    inbox = Path(root) / INBOX_DIR
    return frozenset(
        rid
        for rid, r in recordings.items()
        if r.get("format") == POSTED_FORMAT or Path(str(r.get("path", ""))).parent == inbox
    )
