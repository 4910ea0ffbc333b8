"""What a build resumes, and what it must refuse to mix.

Before a build touches the store, :func:`plan_build` settles three things against memory.json:

- **the segmenting**: one memory holds one segmentation. A build with another segment length
  would store segments of two granularities side by side (a 3 s and a 1 s segment of the same
  walk), so it is refused with the two ways out: another ``--memory``, or ``--rebuild``. So is a
  build that would consolidate idle stretches (:mod:`.consolidate`) into a memory built without,
  or the other way round: one recording's idling would be one segment, another's a hundred, and
  a re-run would find "missing" segments that were merged on purpose. A memory that has not
  recorded the choice (new, or older than consolidation) takes this build's; one that has is
  built with its own unless the build asks otherwise.
- **the recording's identity**: a recording's id derives from its content, so a robot that keeps
  recording into the same folder would get a new id on every build and be stored again in full.
  A recording at the path of one already built, whose first items (frames, caption entries: see
  :meth:`Recording.item_keys`) are exactly those of the earlier build, *is* that recording grown:
  it keeps the earlier id, so its stored segments keep their ids and only new ones are added. A
  captions file at the path of one built earlier is that file, edited anywhere: its segments are
  named by their entries' content (:func:`~metamemory.recordings.captions.entry_key`), so entries
  inserted before, inside or after the known span are added and the others found stored.
- **ids of older memories**: a captions recording built before its segments were named by content
  (memory.json's ``segment_ids`` absent or 1: rows named ``<recording>-<index in the file>``) keeps
  its rows as they are; its build reads them back and names each entry it finds stored by the old
  id (:func:`legacy_keys`), so nothing is stored twice and no row is rewritten (a migration would
  re-key every row of a store a kill could leave half done, and the derived files name rows by id).
- **what to redo**: the last segment of a recording that grew was cut from fewer frames than it
  has now; it is built again (the store upserts by id).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..errors import MetamemoryError
from ..memory_meta import PROGRESS_KEY, positive_seconds
from ..recordings.captions import CONTENT_IDS, entry_key
from ..types import Segment, segment_id

if TYPE_CHECKING:
    from ..memory_dir import MemoryDir
    from ..recordings.base import Recording

log = logging.getLogger(__name__)

DEFAULT_SEGMENT_SECONDS = 3.0
#: a new memory consolidates idle stretches unless the build says --no-consolidate
DEFAULT_CONSOLIDATE = True


class SettingsMismatchError(MetamemoryError):
    """A build would mix segments cut with other settings into a memory."""


@dataclass
class BuildPlan:
    seconds: float
    #: index of a stored segment to build again (the last one of a recording that grew)
    redo_index: int | None = None
    #: the time the recording's bins started at in an earlier build (None: not known yet)
    origin: float | None = None
    #: merge idle stretches (see .consolidate); False for captions recordings, which are not cut
    consolidate: bool = False
    #: entry key -> the index an older build named its stored row by (see legacy_keys)
    legacy: dict[str, str] = field(default_factory=dict)


#: the field of a recording's memory.json entry that says how its caption segments are named
SEGMENT_IDS_KEY = "segment_ids"
#: rows read back at a time when an older captions recording's rows are looked up
LOOKUP_BATCH = 1000


def items_digest(keys: Sequence[str]) -> str:
    h = hashlib.sha1()
    for key in keys:
        h.update(key.encode("utf-8") + b"\0")
    return h.hexdigest()


def rebuild_hint(memory: MemoryDir) -> str:
    n, k = memory.stored_count(), len(memory.recordings())
    others = f" of {k} recordings; build the others again after" if k > 1 else ""
    return (
        f"build it into another memory (--memory OTHER_DIR), or rebuild this one with --rebuild "
        f"(deletes its {n} stored segments{others})"
    )


def check_seconds(seconds: float) -> float:
    if not positive_seconds(seconds):
        raise MetamemoryError(f"segment length must be a positive number of seconds, got {seconds!r}")
    return float(seconds)


def adopt_grown_recording(recording: Recording, memory: MemoryDir) -> str | None:
    """If ``recording`` is a recording built earlier that has grown since, give it that build's id
    (in place) and return it; otherwise None. Idempotent."""
    recordings = memory.recordings()
    if recording.id in recordings:
        return None
    keys = recording.item_keys()
    if keys is None:
        return None
    path = str(recording.path.resolve())
    for rid, entry in recordings.items():
        if entry.get("path") != path or entry.get("format") != recording.format:
            continue
        if recording.format == "captions":  # named by content: whatever changed, the rest is stored
            log.info("%s changed since it was built: adding the entries %s does not hold yet", path, rid)
            recording.id = rid
            return rid
        n = entry.get("items")
        if isinstance(n, int) and 0 < n <= len(keys) and entry.get("items_sha1") == items_digest(keys[:n]):
            log.info("%s grew since it was built (%d -> %d items): extending %s", path, n, len(keys), rid)
            recording.id = rid
            return rid
        log.warning(
            "%s changed since it was built as %s (its first items differ): building it as a new "
            "recording %s; the old segments stay (build --rebuild to drop them)",
            path,
            rid,
            recording.id,
        )
    return None


def legacy_keys(recording: Recording, memory: MemoryDir) -> dict[str, str]:
    """For a captions recording whose stored rows are named by index (built before content ids):
    each stored entry's :func:`~metamemory.recordings.captions.entry_key` -> the index its row is
    named by. Empty for any other recording."""
    entry = memory.recordings().get(recording.id)
    version = entry.get(SEGMENT_IDS_KEY, 1) if entry else CONTENT_IDS
    if recording.format != "captions" or version == CONTENT_IDS:
        return {}
    counts = [entry.get(k) for k in ("items", "segments_stored", PROGRESS_KEY)]
    n = max((c for c in counts if isinstance(c, int) and not isinstance(c, bool)), default=0)
    ids = [segment_id(recording.id, i) for i in range(n)]
    named: dict[str, str] = {}
    for i in range(0, n, LOOKUP_BATCH):
        for r in memory.store.get(ids[i : i + LOOKUP_BATCH]):
            named[entry_key(r.start_time, r.end_time, (r.x, r.y, r.z), r.yaw, r.caption)] = r.id.rsplit("-", 1)[1]
    log.info(
        "%s was built before caption segments were named by content (%s %s): its %d stored "
        "entries keep their ids, new entries are named by content",
        recording.path,
        SEGMENT_IDS_KEY,
        version,
        len(named),
    )
    return named


def check_captions_settings(recording: Recording, seconds: float | None, consolidate: bool | None) -> None:
    """Refuse segmenting settings for a captions file (one segment per entry: never cut nor
    consolidated), as other settings that cannot apply are refused; before anything is written."""
    if recording.format != "captions" or (seconds is None and consolidate is None):
        return
    flag = f"--segment-seconds {seconds:g}" if seconds is not None else (
        "--consolidate" if consolidate else "--no-consolidate"
    )
    raise SettingsMismatchError(
        f"{recording.path} is a captions file: each entry is one segment, never cut or consolidated, "
        f"so {flag} does not apply; leave it out"
    )


def plan_build(
    recording: Recording,
    memory: MemoryDir,
    seconds: float | None = None,
    rebuild: bool = False,
    consolidate: bool | None = None,
) -> BuildPlan:
    """Check and record what this build of ``recording`` into ``memory`` will do (see the module
    docstring); ``seconds`` None takes the memory's own segment length (3 s for a new memory),
    ``consolidate`` None the memory's own choice (on for a new memory). ``rebuild`` first clears
    the memory (:meth:`MemoryDir.clear`)."""
    check_captions_settings(recording, seconds, consolidate)
    if seconds is None:
        seconds = memory.segment_seconds or DEFAULT_SEGMENT_SECONDS
    seconds = check_seconds(seconds)
    if rebuild:
        log.warning("--rebuild: deleting the %d stored segments of %s", memory.stored_count(), memory.root)
        memory.clear()
    adopt_grown_recording(recording, memory)
    legacy = legacy_keys(recording, memory)
    cut = recording.format != "captions"  # a captions file is one segment per entry: no length applies
    if cut:
        recorded = memory.segment_seconds
        if recorded is not None and recorded != seconds:
            raise SettingsMismatchError(
                f"{memory.root} holds {recorded:g}-second segments; building {recording.path} with "
                f"--segment-seconds {seconds:g} would mix two segmentations. Either {rebuild_hint(memory)}"
            )
        chosen = memory.consolidate
        if consolidate is None:
            consolidate = DEFAULT_CONSOLIDATE if chosen is None else chosen
        elif chosen is not None and chosen != bool(consolidate):
            built, asked = ("with", "--no-consolidate") if chosen else ("without", "--consolidate")
            raise SettingsMismatchError(
                f"{memory.root} was built {built} consolidation of idle stretches; building "
                f"{recording.path} with {asked} would mix the two (leave {asked} out to build as the "
                f"memory was). Either {rebuild_hint(memory)}"
            )
        if memory.meta.get("segmenting", {}).get("segment_seconds") is None:
            memory.set_segment_seconds(seconds)  # an older memory adopts what it holds, or this build's
        if chosen is None:
            memory.set_consolidate(consolidate)
    entry = memory.recordings().get(recording.id, {})
    keys = recording.item_keys()
    identity: dict[str, Any] = {"items": len(keys), "items_sha1": items_digest(keys)} if keys is not None else {}
    if not cut:  # how its rows are named (an older recording keeps saying so: see legacy_keys)
        identity[SEGMENT_IDS_KEY] = entry.get(SEGMENT_IDS_KEY, 1) if entry else CONTENT_IDS
    redo = None
    done, last = entry.get("segmented_items"), entry.get("last_index")
    if cut and keys is not None and isinstance(done, int) and len(keys) > done and isinstance(last, int):
        redo = last
    memory.add_recording(recording.id, recording.path, recording.format, seconds, **identity)
    origin = entry.get("origin")
    origin = float(origin) if isinstance(origin, int | float) else None
    return BuildPlan(seconds, redo, origin, consolidate=bool(cut and consolidate), legacy=legacy)


def named_as_stored(segments: Iterable[Segment], plan: BuildPlan) -> Iterator[Segment]:
    """``segments``, each entry an older build stored named by its stored row's id."""
    for s in segments:
        if s.key is not None and s.key in plan.legacy:
            s.key = plan.legacy[s.key]
        yield s


def check_origin(plan: BuildPlan, recording: Recording, memory: MemoryDir, origin: float) -> None:
    """Refuse a recording whose time bins now start elsewhere than when it was built (frames
    clipped or re-timed: ``--clip-to-poses``, ``--start-time``): its segment ids would name other
    time spans. Records the origin the first time. A captions file's segments are no time bins
    (each is named by its entry): its entries may start earlier than before."""
    if recording.format == "captions":
        return
    if plan.origin is None:
        memory.update_recording(recording.id, origin=origin)
        plan.origin = origin
    elif abs(plan.origin - origin) > 1e-6:
        raise SettingsMismatchError(
            f"{recording.path} was built with its first segment starting at t={plan.origin:.3f}, now "
            f"at t={origin:.3f} (were --clip-to-poses or --start-time changed?); its segments would "
            f"not line up. Either {rebuild_hint(memory)}"
        )
