"""Milvus Lite process handling: one server per file per process, the file lock, damage checks.

Milvus Lite runs a server subprocess that holds an exclusive lock on the ``.db`` file, so only one
process can have a memory open at a time. The stores of one process that open the same file share
one server (and the caches in :class:`LiteShare`); the server is released when the last closes.
"""

from __future__ import annotations

import logging
import os
import re
import sqlite3
import threading
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import StoreError
from .cache import RecordCache

log = logging.getLogger(__name__)

_LITE_NAME = re.compile(r"^[A-Za-z0-9.\-_]+$")
#: what an error from a Lite file says when the file is damaged: SQLite's words, and the segment
#: core's when rows it reads back do not parse (seen after 512 random bytes overwrote a file: 3 of
#: 16 trials failed with 'Assert "suc" => failed to parse insert data ... segcore error')
DAMAGED = (
    "malformed",
    "not a database",
    "database corrupt",
    "file is encrypted",
    "failed to parse insert data",
    "invalid sparse row",
)
#: where the native code raised an assert ("at /workspace/milvus-lite/.../segment_c.cpp:303"): no
#: use to whoever reads the reason
_SOURCE_AT = re.compile(r"\s+at\s+/\S+:\d+")


@dataclass
class LiteShare:
    """What the stores of one process share for one Lite file (or one server connection): a use
    count, the caches per collection, the lock that guards them and the writers' lock."""

    users: int = 0
    positions: dict[str, RecordCache] = field(default_factory=dict)
    vectors: dict[str, Any] = field(default_factory=dict)  # collection -> preload.Preload
    lock: Any = field(default_factory=threading.RLock)
    #: held while a store writes: which ids are new is decided and written under it
    write_lock: Any = field(default_factory=threading.Lock)


_LITE_LOCK = threading.Lock()
_LITE: dict[str, LiteShare] = {}


def lite_path(uri: str) -> Path:
    path = Path(os.path.expanduser(str(uri))).absolute().resolve()
    if path.suffix != ".db":
        raise StoreError(
            f"{uri}: a Milvus Lite store is a file ending in .db (or give http(s)://host:port for a server)"
        )
    if not _LITE_NAME.match(path.name) or len(path.name) > 36:
        raise StoreError(
            f"{uri}: Milvus Lite needs a file name of at most 36 letters, digits, '.', '-' or '_'"
        )
    if path.exists() and not path.is_file():
        raise StoreError(f"{path} exists and is not a Milvus Lite file; choose another path")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def open_lite(path: Path) -> LiteShare:
    """Check the file before the first store of this process opens it; count the user."""
    with _LITE_LOCK:
        shared = _LITE.get(str(path))
        if shared is None:
            from milvus_lite.server_manager import server_manager_instance

            if str(path) not in server_manager_instance._servers:  # not served by this process
                if locked_elsewhere(path):
                    raise busy(path)
                check_file(path)
            shared = _LITE[str(path)] = LiteShare()
        shared.users += 1
        return shared


def start_lite_early(uri: str) -> threading.Thread:
    """Start the Milvus Lite server for ``uri`` in a thread while the caller imports pymilvus (~0.3 s):
    the start waits a fixed 0.5 s for the server process. It first runs the checks of
    :func:`open_lite` and starts nothing if one fails or anything else goes wrong: the caller's
    normal path then repeats the step and raises its error."""

    def run() -> None:
        try:
            path = lite_path(uri)
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="pkg_resources is deprecated", category=UserWarning)
                from milvus_lite.server_manager import server_manager_instance
            with _LITE_LOCK:
                if str(path) in _LITE or str(path) in server_manager_instance._servers:
                    return
                if locked_elsewhere(path):
                    return
                check_file(path)
                with quiet_lite_logs():
                    server_manager_instance.start_and_get_uri(str(path))
        except Exception as exc:
            log.debug("early start of Milvus Lite for %s skipped: %s", uri, exc)

    thread = threading.Thread(target=run, name="milvus-lite-start", daemon=True)
    thread.start()
    return thread


def release_lite(path: Path) -> None:
    with _LITE_LOCK:
        shared = _LITE.get(str(path))
        if shared is None:
            return
        shared.users -= 1
        if shared.users > 0:
            return
        del _LITE[str(path)]
    for preload in shared.vectors.values():
        preload.stop()
    from milvus_lite.server_manager import server_manager_instance

    if str(path) in server_manager_instance._servers:  # absent when the server never started
        server_manager_instance.release_server(str(path))


def _lock_file(path: Path) -> Path:
    return path.parent / f".{path.name}.lock"  # where milvus-lite's server takes its lock


def open_here(path: str | Path) -> bool:
    """Whether this process holds the Milvus Lite file at ``path`` open."""
    return str(path) in _LITE


def locked_elsewhere(path: Path) -> bool:
    """Whether another process's Milvus Lite server holds the file's lock.

    Only called while this process has no server on the file: POSIX locks belong to the process,
    so probing a lock this process holds would succeed and closing the probe would release it.
    """
    import fcntl

    lock = _lock_file(path)
    if not lock.exists():
        return False
    try:
        with open(lock, "a") as fh:
            try:
                fcntl.lockf(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return True
            fcntl.lockf(fh, fcntl.LOCK_UN)
    except OSError:
        return False
    return False


def check_file(path: Path) -> None:
    """Refuse a damaged file: Milvus Lite opens some damaged files and silently loads fewer rows."""
    if not path.exists() or path.stat().st_size == 0:
        return
    try:
        con = sqlite3.connect(f"{path.as_uri()}?mode=rw", uri=True)
        try:
            result = con.execute("PRAGMA quick_check").fetchall()
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise damaged(path, str(exc)) from exc
    if result != [("ok",)]:
        raise damaged(path, "; ".join(str(r[0]) for r in result[:3]))


def lite_open_error(path: Path, text: str) -> StoreError:
    if "Open local milvus failed" in text:
        if locked_elsewhere(path):
            return busy(path)
        return StoreError(
            f"Milvus Lite could not open {path} ({text}); if the file is damaged, restore it from a "
            "backup or rebuild the memory (`metamemory build REC --memory MEMDIR --rebuild`)"
        )
    return StoreError(f"cannot open the Milvus Lite file {path}: {text}")


def busy(path: Path) -> StoreError:
    return StoreError(
        f"{path} is open in another process (a running build, ask or eval); Milvus Lite lets one "
        "process at a time use a memory file: wait for that process to finish or stop it. To share "
        "one memory between processes, build it into a Milvus server instead "
        "(`metamemory build ... --store-uri http://HOST:19530`)"
    )


def damaged(path: Path, detail: str) -> StoreError:
    """The one-line error of a damaged Lite file (``detail``'s lines joined, native source
    locations dropped)."""
    lines = (" ".join(line.split()).strip("*: ") for line in _SOURCE_AT.sub("", detail).splitlines())
    detail = "; ".join(line for line in lines if line and line != "in database main")
    return StoreError(
        f"the Milvus Lite file {path} is damaged ({detail}); restore it from a backup or delete it "
        "and rebuild the memory (`metamemory build REC --memory MEMDIR --rebuild`)"
    )


class _LiteLogFilter(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return "milvus_lite" not in record.pathname


class quiet_lite_logs:
    """milvus-lite logs its start failures on the root logger; we raise them as StoreErrors."""

    def __enter__(self) -> None:
        self._filter = _LiteLogFilter()
        logging.getLogger().addFilter(self._filter)

    def __exit__(self, *exc: object) -> None:
        logging.getLogger().removeFilter(self._filter)
