"""The build pipeline: recording -> segments -> (tile, caption, embed) -> store.

Resumable by construction: segment ids derive from the recording id and the segment index, the
pipeline asks the store which ids it already holds and skips them, and each batch is written to
the store only once its tiles are on disk. Killing the build (Ctrl-C or SIGKILL) loses at most the
batch in flight; a re-run finishes the rest with no duplicates (the store upserts by id). What a
build may resume or must refuse (other settings, a recording that grew) is :mod:`.resume`'s.

A build is complete only when every segment it cut was stored. A segment whose caption request
failed (a :class:`~metamemory.errors.MetamemoryError` from the VLM: endpoint down, bad reply), whose
caption came back empty, whose embedding failed or none of whose frames could be decoded is
counted as failed, with the first error kept; the build goes on, stores the rest and records the
recording as incomplete, so a re-run retries just the missing segments. After
:data:`MAX_FAILURES_IN_A_ROW` model failures in a row it stops early (the endpoint is down; no
point sending the rest). Any other exception is a bug: it propagates, and the recording stays
incomplete too.

Idle stretches are consolidated (:mod:`.consolidate`): of a robot standing still only the
stretch's first and last segments are captioned and stored; the segments between are counted as
``consolidated``, done rather than failed (a re-run skips them the same way: the decision is the
recording's, not the store's). A segment stored earlier is never dropped: when a grown recording
turns its old last segment into the middle of a longer stretch, that segment stays as stored.

Model requests run ``concurrency`` at a time in a thread pool; the embedder runs once per batch.
"""

from __future__ import annotations

import itertools
import logging
import time
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from itertools import islice
from typing import TYPE_CHECKING, Any

from ..backends.base import CaptionRequest
from ..errors import MetamemoryError, UnreadableFrameError
from ..memory_dir import IMAGES_DIR, SHARED_TEMPORARY_AGE
from ..memory_meta import PROGRESS_KEY
from ..tile_views import write_views
from ..types import MemoryRecord, Segment
from ..validate import InvalidValueError, check_caption, check_segment
from .consolidate import Decision
from .consolidate import consolidate as consolidation
from .resume import BuildPlan, check_captions_settings, check_origin, named_as_stored, plan_build
from .tiling import load_tile_views, save_jpeg, tile_images

if TYPE_CHECKING:
    from ..backends.base import VLM, Embedder
    from ..memory_dir import MemoryDir
    from ..recordings.base import Recording

log = logging.getLogger(__name__)

#: model failures in a row after which a build stops (the rest would fail the same way)
MAX_FAILURES_IN_A_ROW = 32
#: how much of an error's text a build report quotes
ERROR_CHARS = 200
#: segments per batch by default: of a recording with frames (each captioned by the VLM), and of
#: a captions file (nothing to caption: a batch is one embedding call and one store write, and the
#: store writes 1000 rows a call at about 10 ms a call besides the rows: 32-segment batches
#: filled ~500 segments/s here, 1000-segment batches ~1.3k/s with the row writes of the time); the
#: first batches are smaller (see _batches)
BATCH_SIZE = 32
CAPTIONS_BATCH_SIZE = 1000


class BuildIncompleteError(MetamemoryError):
    """A build stored fewer segments than it cut (the stored ones are kept; a re-run retries)."""


@dataclass
class BuildStats:
    segments_seen: int = 0
    already_stored: int = 0
    added: int = 0
    unreadable_frames: int = 0
    #: segments none of whose frames could be decoded (not stored)
    skipped_segments: int = 0
    #: segments that could not be stored (failed caption, embedding, or no readable frame)
    failed: int = 0
    #: the first failure's text, shortened
    first_error: str = ""
    #: stopped after MAX_FAILURES_IN_A_ROW model failures in a row: the rest was not tried
    stopped_early: bool = False
    seconds: float = 0.0
    interrupted: bool = False
    #: segments stored with depth maps beside their tile (see metamemory.tile_views)
    depth_segments: int = 0
    #: idle segments merged into their stretch's kept last segment: neither captioned nor stored
    consolidated: int = 0
    #: segments (or captions-file entries) whose values no memory can hold: left out, like
    #: unreadable frames (see metamemory.validate); the first reason is kept
    rejected_segments: int = 0
    first_rejection: str = ""
    #: captions cut to metamemory.validate.MAX_CAPTION_CHARS
    captions_cut: int = 0
    timings: dict[str, float] = field(
        default_factory=lambda: {"tile": 0.0, "caption": 0.0, "embed": 0.0, "store": 0.0}
    )

    @property
    def complete(self) -> bool:
        """Every segment of the recording is stored."""
        return not (self.failed or self.stopped_early or self.interrupted)

    def failure_message(self, recording: str) -> str:
        """One line on what failed and what to do (empty for a complete build)."""
        if self.complete or self.interrupted:
            return ""
        tried = self.added + self.already_stored + self.failed
        what = f"{self.failed} of {tried} segments failed"
        if self.stopped_early:
            what += f", then the build stopped after {MAX_FAILURES_IN_A_ROW} failures in a row (the rest was not tried)"
        return (
            f"build of {recording} incomplete: {what}; first error: {self.first_error}. The "
            f"{self.added + self.already_stored} stored segments are kept; fix the cause and re-run the "
            "same command to retry the missing ones"
        )

    def fail(self, count: int, error: str) -> None:
        self.failed += count
        if not self.first_error:
            text = " ".join(error.split())
            self.first_error = text if len(text) <= ERROR_CHARS else text[: ERROR_CHARS - 3] + "..."

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "complete": self.complete}


@dataclass
class _Prepared:
    segment: Segment
    #: where the stored time span starts (before the segment's own start for an idle stretch's end)
    start_time: float
    caption: str
    image_path: str
    unreadable: int
    #: why the segment cannot be stored ("" when it can)
    error: str = ""
    #: the error came from a model (counts towards stopping early)
    model_error: bool = False


def _batches(items: Iterator[Decision], size: int) -> Iterator[list[Decision]]:
    """Batches of ``size``; the first ones smaller (from :data:`BATCH_SIZE`, doubling), so that a
    large batch size still stores (and records) the first segments soon."""
    step = min(size, BATCH_SIZE)
    while batch := list(islice(items, step)):
        yield batch
        step = min(size, 2 * step)


def build_memory(
    recording: Recording,
    memory: MemoryDir,
    vlm: VLM | None,
    embedder: Embedder,
    *,
    seconds: float | None = None,
    concurrency: int = 4,
    batch_size: int | None = None,
    progress: bool | Callable[[int], None] = True,
    rebuild: bool = False,
    depth: bool = True,
    consolidate: bool | None = None,
) -> BuildStats:
    """Build (or resume building) ``memory`` from ``recording``. Returns what was done; check
    ``stats.complete`` (a failed segment does not raise, see the module docstring).

    ``vlm`` may be None only for caption-only recordings (a captions file). ``seconds`` None takes
    the memory's own segment length (3 s for a new memory); another than the memory's raises
    :class:`~.resume.SettingsMismatchError` unless ``rebuild`` (which first deletes every stored
    segment of the memory). ``batch_size`` None takes :data:`BATCH_SIZE` segments a batch, or
    :data:`CAPTIONS_BATCH_SIZE` for a captions file.

    Each tile gets its frames' poses and camera beside it, and with ``depth`` (and a recording
    that has depth) their downsampled depth maps (:mod:`metamemory.tile_views`).

    ``consolidate`` merges idle stretches (:mod:`.consolidate`); None takes the memory's own
    choice (on for a new memory), the other choice raises :class:`~.resume.SettingsMismatchError`
    unless ``rebuild``.
    """
    stats = BuildStats()
    use_depth = bool(depth)
    started = time.perf_counter()
    check_captions_settings(recording, seconds, consolidate)
    if batch_size is None:
        batch_size = CAPTIONS_BATCH_SIZE if recording.format == "captions" else BATCH_SIZE
    # opened first (but for --rebuild, which may clear a damaged one): a store another process
    # owns (a running serve) refuses the build before memory.json records anything of it
    store = None if rebuild else memory.store
    plan = plan_build(recording, memory, seconds, rebuild, consolidate)
    seconds = plan.seconds
    store = memory.store  # opening checks it holds what memory.json records
    # a Lite file is locked by this process now: nobody else is writing temporary files
    memory.remove_temporary_files(min_age=SHARED_TEMPORARY_AGE if memory.shared else 0.0)

    def prepare(decision: Decision) -> _Prepared:
        segment, start = decision.segment, decision.start_time
        if segment.caption is not None:  # caption-only recording: nothing to see or say
            return _Prepared(segment, start, segment.caption, "", 0)
        t = time.perf_counter()
        images, shown, unreadable = load_tile_views(segment.frames)
        if not images:
            return _Prepared(segment, start, "", "", unreadable, error=_unreadable_reason(segment))
        tile = tile_images(images)
        relative = f"{IMAGES_DIR}/{segment.id}.jpg"
        # views first: a tile on disk always has its views (the store row comes last of all)
        if write_views(memory.root, relative, shown, images[0].size, with_depth=use_depth):
            stats.depth_segments += 1
        save_jpeg(tile, memory.root / relative)
        stats.timings["tile"] += time.perf_counter() - t
        if vlm is None:
            raise MetamemoryError(
                f"{recording.path} has frames to caption but no VLM is configured; pass --vlm "
                "(e.g. openai:gpt-4o, ollama:qwen2.5vl:7b, or sim for simulated recordings)"
            )
        t = time.perf_counter()
        try:
            caption = vlm.caption(
                CaptionRequest(
                    image=tile,
                    segment_id=segment.id,
                    start_time=segment.start_time,
                    end_time=segment.end_time,
                    position=segment.position,
                )
            )
        except MetamemoryError as exc:  # the model's failure, not ours: count it, go on
            return _Prepared(
                segment, start, "", relative, unreadable, error=f"{segment.id}: {exc}", model_error=True
            )
        finally:
            stats.timings["caption"] += time.perf_counter() - t
        if not caption or not caption.strip():
            error = f"{segment.id}: {vlm.name} returned an empty caption"
            return _Prepared(segment, start, "", relative, unreadable, error=error, model_error=True)
        caption, cut = check_caption(caption, segment.id)
        stats.captions_cut += cut
        return _Prepared(segment, start, caption, relative, unreadable)

    def admissible(segment: Segment) -> bool:
        """Whether the segment's values can be stored; a rejected one is counted, not stored."""
        try:
            stats.captions_cut += check_segment(segment)
        except InvalidValueError as exc:
            stats.rejected_segments += 1
            stats.first_rejection = stats.first_rejection or str(exc)
            return False
        return True

    stats.rejected_segments = len(recording.rejected)  # left out by the reader itself
    stats.first_rejection = recording.rejected[0] if recording.rejected else ""
    stats.captions_cut = recording.captions_cut
    segments = (s for s in named_as_stored(recording.segments(seconds), plan) if admissible(s))
    first = next(segments, None)
    if first is not None:  # before anything is stored or recorded
        check_origin(plan, recording, memory, first.start_time if recording.origin is None else recording.origin)
        segments = itertools.chain([first], segments)
    decisions = consolidation(segments, plan.consolidate)
    entry = memory.recordings().get(recording.id, {})
    previously = int(entry.get("segments_stored", 0))
    if recording.appends:  # a pass that was killed recorded its progress only
        previously = max(previously, int(entry.get(PROGRESS_KEY, 0)))
    merged_before = int(entry.get("consolidated", 0))
    bar = _progress_bar(recording, seconds, progress)
    in_a_row = 0
    redo_failed = False  # the old version of a segment to redo is still stored
    last_index: int | None = None
    exhausted = False
    pool = ThreadPoolExecutor(max_workers=max(1, concurrency), thread_name_prefix="metamemory-build")
    try:
        for batch in _batches(decisions, batch_size):
            last_index = batch[-1].segment.index
            stats.segments_seen += len(batch)
            stored = store.has([d.segment.id for d in batch])
            # merged away: never captioned; one stored by an earlier build stays (counted stored)
            merged = [d for d in batch if not d.keep and d.segment.id not in stored]
            todo = [d for d in batch if d.keep and (d.segment.id not in stored or _redo(d.segment, plan))]
            stats.consolidated += len(merged)
            stats.already_stored += len(batch) - len(todo) - len(merged)
            prepared = list(pool.map(prepare, todo))
            for p in prepared:
                stats.unreadable_frames += p.unreadable
                stats.skipped_segments += not p.image_path and p.segment.caption is None
                if p.error:
                    stats.fail(1, p.error)
                    redo_failed = redo_failed or p.segment.id in stored
                    in_a_row = in_a_row + 1 if p.model_error else in_a_row
                else:
                    in_a_row = 0
            ready = [p for p in prepared if not p.error]
            if ready and not _store_batch(ready, embedder, store, stats):
                in_a_row += len(ready)
            elif ready:  # recorded as it happens: a store lost after a killed build is then noticed
                seen = previously if recording.appends else stats.already_stored
                memory.update_recording(recording.id, **{PROGRESS_KEY: stats.added + seen})
            if in_a_row >= MAX_FAILURES_IN_A_ROW:
                stats.stopped_early = True
                log.warning("%d model failures in a row; stopping the build: %s", in_a_row, stats.first_error)
                break
            bar(len(batch))
        else:
            exhausted = True
    except KeyboardInterrupt:
        stats.interrupted = True
        pool.shutdown(wait=False, cancel_futures=True)
        log.warning("build interrupted: %d segments stored; re-run the same command to resume", stats.added)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        bar(None)
        stats.seconds = time.perf_counter() - started
        facts: dict[str, Any] = {}
        total = stats.added + stats.already_stored + redo_failed
        keys = recording.item_keys()
        # only a whole pass says where the recording ends now (for when it grows again); a redo
        # that failed is tried again next time
        if exhausted and keys is not None and not redo_failed:
            facts = {"segmented_items": len(keys), "last_index": last_index}
        merged_total = stats.consolidated
        if recording.appends:  # this pass saw only what is new
            total, merged_total = previously + stats.added, merged_before + stats.consolidated
        elif not exhausted:  # the part not reached holds what earlier builds stored (or merged) of it
            total = max(total, previously)
            merged_total = max(merged_total, merged_before)
        if recording.format == "captions":  # entries edited out of the file stay stored
            total = max(total, previously + stats.added)
        if plan.consolidate or merged_total:
            facts["consolidated"] = merged_total
        # `exhausted` is False when an exception escaped: then the build is not complete either
        memory.finish_recording(recording.id, total, exhausted and stats.complete, **facts)
    if stats.rejected_segments:
        log.info(
            "%s: %d segment(s) left out: their values cannot be stored (first: %s)",
            recording.path,
            stats.rejected_segments,
            stats.first_rejection,
        )
    if stats.captions_cut:
        log.info("%s: %d caption(s) too long, cut", recording.path, stats.captions_cut)
    if stats.unreadable_frames:
        warnings.warn(
            f"{recording.path}: {stats.unreadable_frames} unreadable frame(s) skipped"
            + (
                f", {stats.skipped_segments} segment(s) had no readable frame"
                if stats.skipped_segments
                else ""
            ),
            stacklevel=2,
        )
    return stats


def _redo(segment: Segment, plan: BuildPlan) -> bool:
    """The stored last segment of a recording that grew: cut again from all its frames now."""
    return segment.index == plan.redo_index and segment.caption is None


def _store_batch(ready: list[_Prepared], embedder: Embedder, store: Any, stats: BuildStats) -> bool:
    """Embed and store ``ready``; False (counted as failed) when the embedder fails."""
    t = time.perf_counter()
    try:
        vectors = embedder.embed([p.caption for p in ready])
    except MetamemoryError as exc:  # e.g. an embedding endpoint that failed: the batch is not stored
        stats.fail(len(ready), f"embedding {len(ready)} captions: {exc}")
        return False
    finally:
        stats.timings["embed"] += time.perf_counter() - t
    t = time.perf_counter()
    store.add([_record(p, v) for p, v in zip(ready, vectors, strict=True)])
    stats.timings["store"] += time.perf_counter() - t
    stats.added += len(ready)
    return True


def _unreadable_reason(segment: Segment) -> str:
    """Why a segment has no readable frame: the first frame's decoding error."""
    try:
        segment.frames[0].image()
    except UnreadableFrameError as exc:
        return f"{segment.id}: none of its {len(segment.frames)} frames could be decoded ({exc})"
    return f"{segment.id}: none of its {len(segment.frames)} frames could be decoded"


def _record(p: _Prepared, vector: Any) -> MemoryRecord:
    s = p.segment
    return MemoryRecord(
        id=s.id,
        caption=p.caption,
        embedding=vector,
        time=s.time,
        start_time=p.start_time,
        end_time=s.end_time,
        x=s.position[0],
        y=s.position[1],
        z=s.position[2],
        yaw=s.yaw,
        image_path=p.image_path,
        recording_id=s.recording_id,
        segment_index=s.index,
    )


def _progress_bar(
    recording: Recording, seconds: float, progress: bool | Callable[[int], None]
) -> Callable[[int | None], None]:
    """A callable advancing a tqdm bar (rate and ETA when the recording's span is known)."""
    if callable(progress):
        return lambda n: progress(n) if n is not None else None
    if not progress:
        return lambda n: None
    from tqdm import tqdm

    bar = tqdm(total=recording.segment_count(seconds), unit="seg", desc=f"building {recording.path.name}", dynamic_ncols=True)

    def update(n: int | None) -> None:
        if n is None:
            bar.close()
        else:
            bar.update(n)

    return update
