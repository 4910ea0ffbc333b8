"""The one owner of an opened memory in a server process.

:class:`MemoryService` opens the memory, its embedder and its models once, answers questions in a
bounded worker pool and appends posted segments, all thread-safe, so the HTTP app (:mod:`.app`)
and the MCP server share one instance and never touch the store themselves.

Concurrency, and why it is safe:

- asks run ``workers`` at a time in a thread pool; at most :data:`QUEUE_PER_WORKER` more per worker
  wait, further asks are refused at once with :class:`~.errors.BusyError` (HTTP 503) instead of
  piling up;
- writes (:meth:`MemoryService.add_segments`) are serialised by one lock, so "which ids are stored"
  and "store them" are one step: counts are exact and no id is stored twice. Readers do not take
  it: the stores upsert under their own locks and keep their position caches current, so an ask
  sees the memory before or after a batch;
- the topological map is extended in memory when the stored count changes (:mod:`.livemap`:
  by the new memories only, once for a burst of writes, under a lock so two asks after a write
  extend it once; the map an ask already holds is never mutated) and written to ``topomap.npz``
  every :data:`SAVE_SECONDS` while it changes and at the close (the store is the durable part: a
  start extends an older file from the store);
- the caption word statistics (``tools.context``, keyed by the stored count) are updated by each
  write (:mod:`.wordstats`) rather than recomputed from every caption by the next ask.

Secrets: the settings' API key is registered with :mod:`metamemory.redact` when the settings are
loaded; nothing here returns settings, base URLs or keys, and error texts are scrubbed.
"""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import MetamemoryError
from ..memory_meta import POSTED_FORMAT
from ..redact import scrub
from ..tools.cogmap import answer_map
from . import queries
from .errors import (
    AskFailedError,
    BusyError,
    ClosedError,
    IngestFailedError,
    InvalidRequestError,
    NoImageError,
    NoRouteError,
    NoVLMError,
    UnknownMemoryError,
)
from .ingest import parse_segments

if TYPE_CHECKING:
    from ..backends.base import LLM, VLM
    from ..config import Settings
    from ..memory import Memory

log = logging.getLogger("metamemory.serve")

#: the longest question accepted (a question is a sentence; this bounds prompt size and abuse)
MAX_QUESTION_CHARS = 2000
#: asks that may wait per worker before further asks are refused as busy
QUEUE_PER_WORKER = 8
#: the most ask workers one service runs
MAX_WORKERS = 64
#: seconds the start waits for the store's vectors to load (it serves meanwhile after that)
VECTOR_LOAD_TIMEOUT = 120.0
#: parsed at the start (no model, no store), so that the first question does not load the lexicon
WARM_UP_QUESTION = "I am at [1, 2]. Where is the nearest red chair on the way from the gym to the library?"
#: seconds before a batch whose captioning failed is tried again (doubling, at most 10 minutes)
RETRY_SECONDS = 30.0
#: seconds between writes of the changed topological map and word statistics to the memory folder
SAVE_SECONDS = 10.0


def check_question(question: Any) -> str:
    if not isinstance(question, str) or not question.strip():
        raise InvalidRequestError("field 'question' must be a non-empty text", field="question")
    if len(question) > MAX_QUESTION_CHARS:
        raise InvalidRequestError(
            f"field 'question' is {len(question)} characters; ask in at most {MAX_QUESTION_CHARS}",
            field="question",
        )
    return question


def png_data_url(cognitive_map: Any) -> str | None:
    """A :class:`~metamemory.tools.cogmap.CognitiveMap` as ``data:image/png;base64,...`` (None for None)."""
    if cognitive_map is None:
        return None
    import base64

    return "data:image/png;base64," + base64.b64encode(cognitive_map.png_bytes()).decode("ascii")


class MemoryService:
    """The one owner of an opened memory in a server process: models and embedder loaded once,
    asks in a bounded worker pool, thread-safe.

    Build it with :meth:`open` (from a memory directory and settings), or directly from an opened
    :class:`~metamemory.memory.Memory` and its models (tests, embedding in another program); the
    service closes the memory in :meth:`close` only when ``owns_memory``.
    """

    def __init__(
        self,
        memory: Memory,
        *,
        vlm: VLM | None = None,
        llm: LLM | None = None,
        workers: int = 4,
        owns_memory: bool = False,
        caption_worker: bool = True,
    ) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
            raise MetamemoryError(
                f"--workers must be a whole number from 1 to {MAX_WORKERS}, got {workers!r}"
            )
        self._memory = memory
        self.vlm = vlm
        self.llm = llm
        self.workers = workers
        self._owns_memory = owns_memory
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="metamemory-ask")
        self._slots = threading.BoundedSemaphore(workers * (1 + QUEUE_PER_WORKER))
        self._state_lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._running = 0
        self._closed = False
        self._started = time.time()
        self._ingestion: dict[str, Any] = {
            "writing": False,
            "requests": 0,
            "segments_added": 0,
            "segments_already_stored": 0,
            "last_write": None,
            "last_error": None,
        }
        # frames posted as multipart: spooled, then captioned by one background thread
        self._frames: dict[str, Any] = {
            "batches_pending": 0,
            "frames_pending": 0,
            "batches_done": 0,
            "segments_added": 0,
            "segments_already_stored": 0,
            "segments_failed": 0,
            "first_error": None,
            "processing": None,
        }
        self._wake = threading.Condition(self._state_lock)
        self._retry_at: dict[str, float] = {}
        self._worker: threading.Thread | None = None
        from .wordstats import LiveWordStats

        self._words = LiveWordStats(memory)
        self._livemap = self._guard_topomap(memory)
        self._saved = threading.Event()  # set by close(): the saver's last round
        self._saver = threading.Thread(target=self._save_loop, name="metamemory-save", daemon=True)
        self._saver.start()
        if vlm is not None:
            from . import frames

            frames.remove_unacknowledged(memory.root)
            self._count_pending()
            if caption_worker:
                self._worker = threading.Thread(
                    target=self._caption_loop, name="metamemory-caption", daemon=True
                )
                self._worker.start()

    @property
    def opened(self) -> Memory:
        """The opened memory (read it; write only through :meth:`add_segments`)."""
        return self._memory

    @staticmethod
    def _guard_topomap(memory: Memory) -> Any:
        # MemoryDir.topomap() reloads, extends and rewrites its file after every write, and swaps
        # its cached map and count in two steps; the service's map is a LiveTopoMap instead (one
        # lock, extended in memory, saved lazily), on this instance only.
        from .livemap import LiveTopoMap

        live = LiveTopoMap(memory, memory.topomap)
        memory.topomap = live.current  # type: ignore[method-assign]
        return live

    def _save_loop(self) -> None:
        while not self._saved.wait(SAVE_SECONDS):
            self.save()

    def save(self) -> None:
        """Write the topological map and the word statistics to the memory folder if they changed
        (the service does it every :data:`SAVE_SECONDS` and at the close; nothing depends on it but
        the next start's speed)."""
        from ..memory_dir import TOPOMAP_FILE

        try:
            self._livemap.save(self._memory.root / TOPOMAP_FILE)
            self._words.save()
        except MetamemoryError as exc:  # a closed store during shutdown: the next start rebuilds
            log.warning("not saved: %s", scrub(str(exc)))

    @classmethod
    def open(
        cls, memory_dir: str | Path, settings: Settings | None = None, *, workers: int = 4
    ) -> MemoryService:
        """Open the memory at ``memory_dir`` with the models named in ``settings`` (default: the
        config file and environment, :func:`metamemory.config.load_settings`) and load everything
        an ask needs now, so the first request does not pay for it."""
        from ..config import DEFAULT_EMBEDDER, load_settings
        from ..memory import Memory
        from ..models import open_models

        settings = settings if settings is not None else load_settings()
        # the memory's own embedder unless another was asked for (a different one is refused)
        wanted = settings.embedder if settings.embedder != DEFAULT_EMBEDDER else None
        memory = Memory.open(memory_dir, embedder_name=wanted)
        try:
            memory.store  # noqa: B018 - opening checks it against memory.json
            vlm, llm = open_models(memory, settings)
            load = getattr(memory.embedder, "load", None)
            if load is not None:
                load()
            service = cls(memory, vlm=vlm, llm=llm, workers=workers, owns_memory=True)
            service.warm_up()
        except BaseException:
            memory.close()
            raise
        return service

    def warm_up(self) -> None:
        """Import the planner, load the store's vectors, build the topological map and the word
        statistics now, so that no request pays for them."""
        from ..agent import ask as _agent  # noqa: F401 - importing is the point
        from ..language.parse import parse_question
        from ..language.spelling import correct
        from ..tools.caption_words import caption_stats
        from ..topomap import import_dependencies

        import_dependencies()
        try:
            # the embeddings in memory before the first request (a Lite file's vector cache): every
            # ask then takes the same search path, and the first is not the slow one
            load_vectors = getattr(self._memory.store, "load_vectors", None)
            if load_vectors is not None:
                load_vectors(wait=True, timeout=VECTOR_LOAD_TIMEOUT)
            if self._memory.store.count():
                self._memory.topomap().components()
                vocabulary = caption_stats(self._memory).vocabulary
                self._words.before_write([])  # counts the words now, not at the first write
                self._words.after_write(True)
                # the question parser's lexicon and the speller load on first use (~0.3 s)
                parse_question(WARM_UP_QUESTION)
                correct("vendng machne", vocabulary)
        except MetamemoryError as exc:
            log.warning("memory not preloaded (the first asks will load it): %s", scrub(str(exc)))

    # ---- asking ---------------------------------------------------------------------------

    def ask(self, question: str, at: tuple[float, float] | None = None, *, want_map: bool = False) -> dict:
        """Answer ``question`` (from ``at``, else as the question or the last pose says): exactly
        the JSON ``metamemory ask --json`` prints. Raises BusyError when the queue is full and
        AskFailedError (with the answer-shaped failure as ``.result``) when the ask failed."""
        return self.submit_ask(question, at, want_map=want_map).result()

    def submit_ask(
        self, question: str, at: tuple[float, float] | None = None, *, want_map: bool = False
    ) -> Future[dict]:
        """:meth:`ask` without waiting: the future of its result (an async caller awaits it with
        ``asyncio.wrap_future`` and keeps its event loop free). Invalid input and a full queue
        raise here, at once. ``want_map`` adds ``"cognitive_map"``: the last map MI drew for the
        answer as a PNG data URL (what ``ask --map`` writes), or None when MI drew none."""
        question = check_question(question)
        at = queries.check_point(at, "at")
        if self._closed:
            raise ClosedError("the memory service is closed; the server is shutting down")
        if not self._slots.acquire(blocking=False):
            raise BusyError(
                f"all {self.workers} ask workers are busy and {self.workers * QUEUE_PER_WORKER} asks wait; "
                "retry in a moment (or start the server with more --workers)"
            )
        try:
            # (question, at) alone without a map: the signature tests and wrappers patch
            future = self._pool.submit(self._answer, question, at, *((True,) if want_map else ()))
        except RuntimeError as exc:  # the pool was shut down meanwhile
            self._slots.release()
            raise ClosedError("the memory service is closed; the server is shutting down") from exc
        future.add_done_callback(lambda _: self._slots.release())
        return future

    def _answer(self, question: str, at: tuple[float, float] | None, want_map: bool = False) -> dict:
        from ..agent.ask import answer_question
        from ..replies import MAX_MODEL_CALLS, failure_json

        with self._state_lock:
            self._running += 1
        try:
            answer = answer_question(
                self._memory,
                question,
                llm=self.llm,
                vlm=self.vlm,
                at=at,
                max_model_calls=MAX_MODEL_CALLS,
            )
        except MetamemoryError as exc:
            reason = scrub(str(exc))
            error = AskFailedError(reason)
            error.result = failure_json(question, reason)  # type: ignore[attr-defined]
            raise error from None
        finally:
            with self._state_lock:
                self._running -= 1
        # as `ask --json` writes it (numpy numbers become floats), read back as plain JSON values
        result = json.loads(json.dumps(answer.to_json(), default=float))
        if want_map:
            result["cognitive_map"] = png_data_url(answer_map(answer))
        return result

    def route(self, start: tuple[float, float], end: tuple[float, float]) -> dict:
        """The walkable route from ``start`` to ``end``: exactly the JSON ``metamemory route --json`` prints."""
        from ..replies import no_route_message, route_json

        a = queries.check_point(start, "from")
        b = queries.check_point(end, "to")
        if a is None or b is None:
            raise InvalidRequestError(
                "a route needs both 'from' and 'to' as [x, y]", field="from" if a is None else "to"
            )
        if not self._memory.store.count():
            raise NoRouteError("the memory is empty: there is no map to route over yet; post segments first")
        route = self._memory.topomap().shortest_path(a, b)
        if route is None:
            raise NoRouteError(no_route_message(a, b))
        return route_json(route)

    # ---- reading --------------------------------------------------------------------------

    def search(
        self,
        text: str | None = None,
        box: tuple[float, float, float, float] | None = None,
        time_min: float | None = None,
        time_max: float | None = None,
        limit: int = 50,
        offset: int = 0,
    ) -> dict:
        """Memories in ``box`` (min_x, min_y, max_x, max_y) and the time window, in time order, or
        with ``text`` those whose caption matches it, best first: ``{"total", "truncated", "items"}``,
        each item a memory as :meth:`memory` gives it (with a ``score`` for a text match)."""
        return queries.search(self._memory.store, text, box, time_min, time_max, limit, offset)

    def _record(self, memory_id: str) -> Any:
        memory_id = queries.check_id(memory_id)
        found = self._memory.store.get([memory_id])
        if not found:
            raise UnknownMemoryError(
                f"no memory has id {memory_id!r}; list them with GET /v1/memories", field="id"
            )
        return found[0]

    def memory(self, memory_id: str) -> dict:
        """One memory (id, position, times, caption, recording, image URL path); UnknownMemoryError
        (a KeyError) if no memory has this id, InvalidRequestError if it cannot be an id."""
        return queries.memory_json(self._record(memory_id))

    def image_path(self, memory_id: str) -> Path:
        """The tile image of a memory, resolved strictly inside the memory directory (a stored
        path leading out of it, or through a link out of it, is refused)."""
        record = self._record(memory_id)
        if not record.image_path:
            raise NoImageError(f"memory {memory_id!r} has no image (it was captioned elsewhere)", field="id")
        root = self._memory.root.resolve()
        path = (root / record.image_path).resolve()
        if not path.is_relative_to(root) or path == root:
            log.warning(
                "memory %r: its stored image path leads outside the memory directory; refused", memory_id
            )
            raise NoImageError(f"memory {memory_id!r} has no image inside the memory directory", field="id")
        if not path.is_file():
            raise NoImageError(
                f"the image of memory {memory_id!r} is missing from the memory directory", field="id"
            )
        return path

    def status(self) -> dict:
        """What the memory holds and what the service is doing (no settings, URLs or keys)."""
        from ..store.base import text_search_status

        store = self._memory.store
        ids, xyz, times = store.positions()
        with self._state_lock:
            running = self._running
            ingestion = dict(self._ingestion)
            frames = {**self._frames, "captioning": self._worker is not None and self._worker.is_alive()}
        return {
            "memory": self._memory.root.name,
            "count": len(ids),
            "extent": None
            if not len(ids)
            else {
                "x_min": float(xyz[:, 0].min()),
                "y_min": float(xyz[:, 1].min()),
                "x_max": float(xyz[:, 0].max()),
                "y_max": float(xyz[:, 1].max()),
            },
            "time_span": None if not len(ids) else {"start": float(times.min()), "end": float(times.max())},
            "recordings": len(self._memory.recordings()),
            "embedder": {"name": self._memory.embedder_name, "dimension": self._memory.dimension},
            "text_search": text_search_status(store),
            "models": {
                "vlm": getattr(self.vlm, "name", None),
                "llm": getattr(self.llm, "name", None),
                "planner": "llm" if self.llm is not None else "rules",
            },
            "asks": {
                "workers": self.workers,
                "running": running,
                "queue_limit": self.workers * QUEUE_PER_WORKER,
            },
            "ingestion": ingestion,
            "frames": frames,
            "uptime_s": round(time.time() - self._started, 1),
        }

    def recording(self, recording_id: str) -> dict:
        """Where a recording's bins start and how the memory segments (:func:`.live.recording_state`)."""
        from ..recordings.poses import slug
        from .live import recording_state

        return recording_state(self._memory, slug(recording_id))

    # ---- writing --------------------------------------------------------------------------

    def add_segments(self, entries: list[dict]) -> dict:
        """Append captions-file-shaped entries (see :mod:`.ingest`): validated first (one bad
        entry refuses them all, naming it), embedded, stored and recorded in memory.json before
        this returns. Entries already stored (same content, same id) are not stored again.

        Returns ``{"added": [ids], "already_stored": [ids], "count": stored count}``."""
        if self._closed:
            raise ClosedError("the memory service is closed; the server is shutting down")
        segments = parse_segments(entries)
        with self._write_lock:
            with self._state_lock:
                self._ingestion["writing"] = True
            try:
                added, already = self._store(segments)
            except MetamemoryError as exc:
                reason = scrub(str(exc))
                with self._state_lock:
                    self._ingestion["last_error"] = reason
                raise IngestFailedError(
                    f"the segments were not stored ({reason}); nothing was acknowledged, post them again"
                ) from None
            finally:
                with self._state_lock:
                    self._ingestion["writing"] = False
            count = self._memory.store.count()
        with self._state_lock:
            self._ingestion["requests"] += 1
            self._ingestion["segments_added"] += len(added)
            self._ingestion["segments_already_stored"] += len(already)
            self._ingestion["last_write"] = time.time()
        return {"added": added, "already_stored": already, "count": count}

    def _store(self, segments: list[Any]) -> tuple[list[str], list[str]]:
        from ..types import MemoryRecord

        store = self._memory.store
        stored = store.has([s.id for s in segments])
        new = [s for s in segments if s.id not in stored]
        if new:
            vectors = self._memory.embedder.embed([s.caption for s in new])
            recordings = self._memory.recordings()
            next_index: dict[str, int] = {}
            records = []
            for s, v in zip(new, vectors, strict=True):
                index = next_index.get(
                    s.recording_id, int(recordings.get(s.recording_id, {}).get("segments_stored", 0))
                )
                next_index[s.recording_id] = index + 1
                x, y, z = s.position
                records.append(
                    MemoryRecord(
                        s.id,
                        s.caption,
                        v,
                        s.time,
                        s.start_time,
                        s.end_time,
                        x,
                        y,
                        z,
                        s.yaw,
                        recording_id=s.recording_id,
                        segment_index=index,
                    )
                )
            # the word statistics the asks will read once the count moves, filed first
            self._words.before_write([r.caption for r in records])
            stored_ok = False
            try:
                store.add(records)  # durable once it returns (the stores' contract)
                stored_ok = True
            finally:
                self._words.after_write(stored_ok)
            flush = getattr(store, "flush", None)
            if callable(flush):
                flush()
            # after the store: memory.json never records more than the store holds
            for rid, index in next_index.items():
                self._memory.finish_recording(rid, index, True, format=POSTED_FORMAT)
        return [s.id for s in new], [s.id for s in segments if s.id in stored]

    # ---- frames: spooled, captioned in the background -------------------------------------

    def add_frames(
        self, poses: str, images: list[tuple[str, str | None, bytes]], segment: str | None = None
    ) -> dict:
        """Spool an upload of frames and poses (see :mod:`.frames`) durably and return at once;
        the caption worker segments, tiles, captions, embeds and stores it later. ``images`` are
        ``(part name, file name, bytes)``; ``segment`` the text of a ``segment`` part (one segment
        its sender cut, see :mod:`.live`). Returns ``{"batch", "frames", "queued", "pending"}``."""
        from . import frames, live

        if self._closed:
            raise ClosedError("the memory service is closed; the server is shutting down")
        if self.vlm is None:
            raise NoVLMError(
                "this server has no VLM to caption frames: start it with --vlm (e.g. metamemory serve "
                "--vlm openai:gpt-4o), or post captioned segments as JSON",
                field="frames",
            )
        if not images:
            raise InvalidRequestError(
                "no frames given: add image parts named by their unix timestamp (e.g. 1700000000.25.png)",
                field="frames",
            )
        if len(images) > frames.MAX_FRAMES_PER_UPLOAD:
            raise InvalidRequestError(
                f"{len(images)} frames in one upload; send at most {frames.MAX_FRAMES_PER_UPLOAD}",
                field="frames",
            )
        odometry = frames.poses_text(poses)
        checked = [frames.check_frame(name, filename, data, i) for i, (name, filename, data) in enumerate(images)]
        cut = None if segment is None else frames.check_segment(segment, checked)
        if cut is not None:
            live.check_origin(self._memory, cut)
        upload = frames.Upload(odometry, checked, cut)
        batch, new = frames.spool(self._memory.root, upload)  # durable before the reply
        with self._wake:
            self._count_pending()
            self._wake.notify_all()
            pending = self._frames["batches_pending"]
        return {"batch": batch, "frames": len(checked), "queued": new, "pending": pending}

    def _count_pending(self) -> None:
        from . import frames

        found = frames.pending(self._memory.root)
        self._frames["batches_pending"] = len(found)
        self._frames["frames_pending"] = sum(n for _, n in found)

    def wait_for_frames(self, timeout: float) -> bool:
        """Wait until no spooled batch is left to caption (tests, shutdown scripts); False on timeout."""
        deadline = time.monotonic() + timeout
        with self._wake:
            while self._frames["batches_pending"] or self._frames["processing"]:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._wake.wait(min(left, 0.5))
        return True

    def _next_batch(self) -> str | None:
        from . import frames

        now = time.monotonic()
        for batch, _ in frames.pending(self._memory.root):
            if self._retry_at.get(batch, 0.0) <= now:
                return batch
        return None

    def _caption_loop(self) -> None:
        while True:
            with self._wake:
                if self._closed:
                    return
                try:
                    batch = self._next_batch()
                except OSError as exc:
                    log.warning("cannot read the frame inbox: %s", exc)
                    batch = None
                if batch is None:
                    self._wake.wait(timeout=5.0)
                    continue
                self._frames["processing"] = batch
            try:
                self._caption_batch(batch)
            except Exception as exc:  # a bug or a broken store: keep the batch, say so, retry later
                log.error("captioning %s failed: %s", batch, scrub(str(exc)))
                self._note_failure(batch, f"{batch}: {exc}", 0)
            finally:
                with self._wake:
                    self._frames["processing"] = None
                    with contextlib.suppress(OSError):
                        self._count_pending()
                    self._wake.notify_all()

    def _note_failure(self, batch: str, error: str, count: int) -> None:
        with self._state_lock:
            self._frames["segments_failed"] += count
            if not self._frames["first_error"]:
                self._frames["first_error"] = scrub(" ".join(error.split()))[:300]
            tries = self._retry_at.get(f"{batch}#tries", 0) + 1
            self._retry_at[f"{batch}#tries"] = tries
            self._retry_at[batch] = time.monotonic() + min(600.0, RETRY_SECONDS * 2 ** (tries - 1))

    def _caption_batch(self, batch: str) -> None:
        """Build one spooled batch into the memory with the build pipeline (its segmenting, tiling,
        captioning, embedding, storing and failure counting), then delete it from the spool."""
        from ..building.pipeline import build_memory
        from . import frames, live

        folder = self._memory.root / frames.INBOX_DIR / batch
        with self._write_lock:
            if self._closed:
                return
            recording = live.batch_recording(folder)
            stats = build_memory(
                recording, self._memory, self.vlm, self._memory.embedder, progress=False, concurrency=2
            )
        if not stats.complete:
            log.warning("frames %s: %s", batch, scrub(stats.failure_message(batch)))
            self._note_failure(batch, stats.first_error or "incomplete", stats.failed)
            with self._state_lock:
                self._frames["segments_added"] += stats.added
            return
        frames.remove_batch(self._memory.root, batch)
        with self._state_lock:
            self._frames["batches_done"] += 1
            self._frames["segments_added"] += stats.added
            self._frames["segments_already_stored"] += stats.already_stored
        log.info("frames %s: %d segments stored (%d already)", batch, stats.added, stats.already_stored)

    # ---- lifetime -------------------------------------------------------------------------

    def close(self) -> None:
        """Finish the asks in flight, refuse new ones, let the caption worker finish the batch it
        is on (the rest stays spooled for the next start), and close the memory if this service
        opened it."""
        if self._closed:
            return
        with self._wake:
            self._closed = True
            self._wake.notify_all()
        self._pool.shutdown(wait=True, cancel_futures=True)
        if self._worker is not None:
            self._worker.join()
        self._saved.set()
        self._saver.join()
        with self._write_lock:  # a write in progress completes first
            self.save()
            if self._owns_memory:
                self._memory.close()

    def __enter__(self) -> MemoryService:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["MAX_QUESTION_CHARS", "QUEUE_PER_WORKER", "MemoryService", "check_question"]
