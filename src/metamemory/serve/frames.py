"""Frames + poses posted to ``POST /v1/segments`` (multipart), spooled durably, captioned later.

An upload is a ``poses`` part (a JSON list of ``{"time", "position": [x, y(, z)], "yaw"?}`` or the
text of an ``odometry.txt``: ``timestamp x y z [yaw | qx qy qz qw]`` per line) and image parts
(PNG or JPEG) whose file name (else part name) is the frame's unix timestamp, ``1700000000.25.png``.

Before the reply, the upload is written as a frame folder (the layout
:class:`~metamemory.recordings.folder.FolderRecording` reads) into the memory directory::

    MEMDIR/inbox/.tmp-<random>/            written here first, every file fsynced
        camera/<timestamp>.png|jpg
        odometry.txt
        batch.json                         {"batch", "frames", "received"}
    MEMDIR/inbox/upload-<12 hex>/          then renamed (atomic), and the inbox fsynced

and validated by opening it as that recording (timestamps, poses covering the frames), so what
is acknowledged is exactly what the build pipeline will read. The batch id is a hash of the
content: the same upload twice is one batch, and its recording id (hence its segment ids, see
:mod:`metamemory.building.pipeline`) is the same every time it is processed, so a batch processed
again after a crash stores nothing twice. ``.tmp-*`` folders are unacknowledged uploads: removed
at the start.

An upload may instead be **one segment cut by its sender** (a robot bridge, :mod:`metamemory.robot`):
a ``segment`` text part ``{"recording", "index", "origin", "start_time"?}`` names the recording, the
time bin and where the recording's bins start; the batch is then stored as segment
``<recording>-<index>`` of that recording (:mod:`.live`), the id a local build gives it, so the
same segment sent again, even cut from other frames after a restart, is stored once.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import re
import shutil
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import RecordingError
from ..memory_meta import INBOX_DIR
from ..recordings.base import CAMERA_DIR, ODOMETRY_FILE
from ..validate import InvalidValueError, check_coordinate, check_time, check_yaw
from .errors import InvalidRequestError

#: the manifest of a spooled batch (written last, before the rename)
MANIFEST = "batch.json"
#: the most frames one upload may hold (the body limit bounds the bytes)
MAX_FRAMES_PER_UPLOAD = 5000
#: the most poses one upload may hold
MAX_POSES_PER_UPLOAD = 100_000
#: the part holding the poses
POSES_PART = "poses"
#: the part naming the one segment an upload is (see the module docstring)
SEGMENT_PART = "segment"
#: the longest recording name a segment part may give (as for posted JSON segments)
MAX_RECORDING_CHARS = 40
_SEGMENT_FIELDS = frozenset({"recording", "index", "origin", "start_time"})
_STAMP = re.compile(r"^[0-9]{1,20}(\.[0-9]{1,12})?$")
_FORMATS = {"PNG": ".png", "JPEG": ".jpg"}
_POSE_FIELDS = frozenset({"time", "position", "yaw"})


@dataclass(frozen=True)
class Upload:
    """A validated upload, not yet on disk: odometry text and ``[(stamp text, suffix, bytes)]``."""

    odometry: str
    frames: list[tuple[str, str, bytes]]
    #: the segment the upload is, when its sender cut it (see :func:`check_segment`)
    segment: dict[str, Any] | None = None

    @property
    def batch_id(self) -> str:
        h = hashlib.sha1(self.odometry.encode("utf-8"))
        if self.segment is not None:
            h.update(json.dumps(self.segment, sort_keys=True).encode("utf-8"))
        for stamp, suffix, data in self.frames:
            h.update(f"\0{stamp}{suffix}\0".encode() + hashlib.sha1(data).digest())
        return f"upload-{h.hexdigest()[:12]}"


def _number(value: Any, where: str, check: Callable[[Any, str], float] = check_yaw) -> float:
    """A finite number that passes ``check`` (a :mod:`metamemory.validate` bound), or a 422."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidRequestError(f"field {where!r} must be a finite number, got {value!r:.40}", field=where)
    try:
        return check(value, f"field {where!r}")
    except InvalidValueError as exc:
        raise InvalidRequestError(str(exc), field=where) from None


def poses_text(raw: str) -> str:
    """The ``poses`` part as odometry text: JSON poses converted, text passed through."""
    if not raw.strip():
        raise InvalidRequestError("field 'poses' is empty: send the poses of the frames", field="poses")
    if raw.lstrip()[:1] not in ("[", "{"):
        return raw
    try:
        poses = json.loads(raw)
    except ValueError as exc:
        raise InvalidRequestError(f"field 'poses' is not valid JSON: {exc}", field="poses") from None
    if not isinstance(poses, list) or not poses:
        raise InvalidRequestError(
            'field \'poses\' must be a non-empty JSON list of {"time", "position": [x, y(, z)], "yaw"?}',
            field="poses",
        )
    if len(poses) > MAX_POSES_PER_UPLOAD:
        raise InvalidRequestError(
            f"field 'poses' holds {len(poses)} poses; send at most {MAX_POSES_PER_UPLOAD}", field="poses"
        )
    with_yaw = isinstance(poses[0], dict) and "yaw" in poses[0]
    lines = []
    for i, pose in enumerate(poses):
        where = f"poses[{i}]"
        if not isinstance(pose, dict):
            raise InvalidRequestError(f"field {where!r} must be an object", field=where)
        if unknown := set(pose) - _POSE_FIELDS:
            raise InvalidRequestError(
                f"field {where!r}: unknown field(s) {sorted(unknown)[:5]}; a pose has time, position, yaw",
                field=f"{where}.{sorted(unknown)[0]}",
            )
        t = _number(pose.get("time"), f"{where}.time", check_time)
        position = pose.get("position")
        if not isinstance(position, list) or len(position) not in (2, 3):
            raise InvalidRequestError(
                f"field '{where}.position' must be [x, y] or [x, y, z], got {position!r:.40}",
                field=f"{where}.position",
            )
        xyz = [_number(v, f"{where}.position[{k}]", check_coordinate) for k, v in enumerate(position)] + [0.0]
        if ("yaw" in pose) != with_yaw:
            raise InvalidRequestError(
                f"field '{where}.yaw': give a yaw on every pose or on none", field=f"{where}.yaw"
            )
        row = [t, *xyz[:3]] + ([_number(pose["yaw"], f"{where}.yaw")] if with_yaw else [])
        lines.append(" ".join(repr(v) for v in row))
    return "\n".join(lines) + "\n"


def check_segment(raw: str, frames: list[tuple[str, str, bytes]]) -> dict[str, Any]:
    """The ``segment`` part as ``{"recording", "index", "origin", "start_time"}`` (a 422 naming the
    field when it is not one): a recording name, a time bin >= 0, the bins' origin at or before
    every frame, the stored start (an idle run's kept segment starts where the run began)."""
    from ..recordings.poses import slug

    try:
        value = json.loads(raw)
    except ValueError as exc:
        raise InvalidRequestError(f"field 'segment' is not valid JSON: {exc}", field=SEGMENT_PART) from None
    if not isinstance(value, dict) or (unknown := set(value) - _SEGMENT_FIELDS):
        raise InvalidRequestError(
            'field \'segment\' must be {"recording", "index", "origin", "start_time"?}'
            + (f"; unknown field(s) {sorted(unknown)[:5]}" if isinstance(value, dict) else ""),
            field=SEGMENT_PART,
        )
    recording = value.get("recording")
    if not isinstance(recording, str) or not recording.strip() or len(recording) > MAX_RECORDING_CHARS:
        raise InvalidRequestError(
            f"field 'segment.recording' must be a name of at most {MAX_RECORDING_CHARS} characters, "
            f"got {recording!r:.60}",
            field="segment.recording",
        )
    index = value.get("index")
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < 10**9:
        raise InvalidRequestError(
            f"field 'segment.index' must be a whole number from 0, got {index!r:.40}", field="segment.index"
        )
    origin = _number(value.get("origin"), "segment.origin", check_time)
    first = min(float(stamp) for stamp, _, _ in frames)
    start = _number(value.get("start_time", first), "segment.start_time", check_time)
    if not origin <= min(start, first) + 1e-6 or start > first + 1e-6:
        raise InvalidRequestError(
            f"field 'segment': origin {origin!r} <= start_time {start!r} <= the first frame ({first!r}) "
            "must hold",
            field="segment.origin",
        )
    return {"recording": slug(recording), "index": index, "origin": origin, "start_time": start}


def check_frame(name: str, filename: str | None, data: bytes, index: int) -> tuple[str, str, bytes]:
    """One image part: its timestamp text (from the file name, else the part name), the suffix
    of its decoded format, its bytes; 422 naming the part when it is not a PNG/JPEG frame."""
    from PIL import Image

    where = f"{name}[{index}]" if name else f"frames[{index}]"
    stem = Path(filename or "").stem if filename else ""
    stamp = stem if _STAMP.match(stem) else name if _STAMP.match(name) else None
    if stamp is None:
        raise InvalidRequestError(
            f"part {where!r} ({filename!r:.60}): name each frame by its unix timestamp, e.g. "
            "filename '1700000000.25.png' (a finite, non-negative number)",
            field=where,
        )
    if not data:
        raise InvalidRequestError(f"part {where!r} ({filename!r:.60}) is empty", field=where)
    try:
        with Image.open(io.BytesIO(data)) as im:
            kind = im.format
            im.convert("RGB")  # decodes it whole: a truncated file fails here, not at captioning
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        why = re.sub(r"\s*<[^<>]* object at 0x[0-9a-fA-F]+>", "", str(exc)) or type(exc).__name__
        raise InvalidRequestError(
            f"part {where!r} ({filename!r:.60}) is not a decodable image ({why}); send PNG or JPEG frames",
            field=where,
        ) from None
    if kind not in _FORMATS:
        raise InvalidRequestError(
            f"part {where!r} ({filename!r:.60}) is {kind}; send PNG or JPEG frames", field=where
        )
    return stamp, _FORMATS[kind], data


def _write(path: Path, data: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def spool(root: Path, upload: Upload) -> tuple[str, bool]:
    """Write ``upload`` durably into ``root/inbox`` (see the module docstring) after validating it
    as a frame folder; returns its batch id and whether it was new (False: already spooled)."""
    from ..recordings.folder import FolderRecording

    inbox = root / INBOX_DIR
    inbox.mkdir(exist_ok=True)
    batch = upload.batch_id
    final = inbox / batch
    tmp = inbox / f".tmp-{uuid.uuid4().hex}"
    camera = tmp / CAMERA_DIR
    camera.mkdir(parents=True)
    try:
        _write(tmp / ODOMETRY_FILE, upload.odometry.encode("utf-8"))
        for stamp, suffix, data in upload.frames:
            if (camera / f"{stamp}{suffix}").exists():
                raise InvalidRequestError(f"two frames are named {stamp}{suffix}", field="frames")
            _write(camera / f"{stamp}{suffix}", data)
        try:
            FolderRecording(tmp)  # what the worker will read: timestamps, poses covering the frames
        except RecordingError as exc:
            text = str(exc).replace(str(tmp / ODOMETRY_FILE), "poses").replace(str(camera), "frames")
            text = text.replace(str(tmp), "the upload")
            field = "poses" if "pose" in text else "frames"
            raise InvalidRequestError(f"{text} (clip_to_poses does not apply to uploads)", field=field) from None
        manifest = {"batch": batch, "frames": len(upload.frames), "received": time.time()}
        if upload.segment is not None:
            manifest["segment"] = upload.segment
        _write(tmp / MANIFEST, json.dumps(manifest).encode("utf-8"))
        _fsync_dir(camera)
        _fsync_dir(tmp)
        if final.exists():  # the same upload, still waiting: one batch
            shutil.rmtree(tmp, ignore_errors=True)
            return batch, False
        os.rename(tmp, final)
        _fsync_dir(inbox)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return batch, True


def manifest_of(folder: Path) -> dict[str, Any]:
    """A spooled batch's manifest (``{}`` when unreadable)."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return manifest if isinstance(manifest, dict) else {}


def pending(root: Path) -> list[tuple[str, int]]:
    """The spooled batches, oldest first: ``[(batch id, frames)]`` (unacknowledged ``.tmp-*`` skipped)."""
    inbox = root / INBOX_DIR
    if not inbox.is_dir():
        return []
    found = []
    for d in inbox.iterdir():
        if d.name.startswith(".") or not (d / MANIFEST).is_file():
            continue
        manifest = manifest_of(d)
        try:
            found.append((float(manifest.get("received", 0.0)), d.name, int(manifest.get("frames", 0))))
        except (ValueError, TypeError):
            found.append((0.0, d.name, 0))
    return [(name, frames) for _, name, frames in sorted(found)]


def remove_unacknowledged(root: Path) -> int:
    """Delete ``.tmp-*`` folders of uploads that were never acknowledged (a killed server's)."""
    inbox = root / INBOX_DIR
    if not inbox.is_dir():
        return 0
    removed = 0
    for d in inbox.glob(".tmp-*"):
        shutil.rmtree(d, ignore_errors=True)
        removed += 1
    return removed


def remove_batch(root: Path, batch: str) -> None:
    """Delete a processed batch (renamed away first, so a half-deleted one is never resumed)."""
    inbox = root / INBOX_DIR
    gone = inbox / f".tmp-done-{batch}"
    os.rename(inbox / batch, gone)
    _fsync_dir(inbox)
    shutil.rmtree(gone, ignore_errors=True)


__all__ = [
    "INBOX_DIR",
    "MAX_FRAMES_PER_UPLOAD",
    "POSES_PART",
    "SEGMENT_PART",
    "Upload",
    "check_frame",
    "check_segment",
    "manifest_of",
    "pending",
    "poses_text",
    "remove_batch",
    "remove_unacknowledged",
    "spool",
]
