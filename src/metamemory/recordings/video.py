"""A video file (decoded with PyAV) posed by a CSV of timestamped poses.

The CSV has a header row with ``timestamp,x,y,z`` and ``yaw`` or ``qx,qy,qz,qw``
(:func:`~metamemory.recordings.poses.read_pose_csv`). By default it is ``<video stem>.csv`` or
``poses.csv`` beside the video. A frame's time is ``start_time`` plus its presentation time
relative to the first frame; ``start_time`` defaults to the first pose timestamp.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import RecordingError
from ..types import Frame
from .base import Recording
from .poses import POSE_TOLERANCE, content_id, fit_frames, read_pose_csv

if TYPE_CHECKING:
    from PIL.Image import Image

VIDEO_SUFFIXES = (".mp4", ".mov", ".m4v", ".mkv", ".avi", ".webm", ".mpg", ".mpeg")
_HASH_BYTES = 1 << 20


def _import_av() -> Any:
    try:
        import av
    except ImportError:
        raise RecordingError(
            "Reading video needs PyAV: pip install 'metamemory[video]' (or pip install av)."
        ) from None
    return av


def default_pose_csv(video: Path) -> Path | None:
    """``<stem>.csv`` or ``poses.csv`` beside the video, if one exists."""
    for cand in (video.with_suffix(".csv"), video.parent / "poses.csv"):
        if cand.is_file():
            return cand
    return None


def _file_fingerprint(path: Path) -> list[bytes]:
    """Size plus the first and last MiB: content-derived without reading a whole video."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(_HASH_BYTES)
        fh.seek(max(0, size - _HASH_BYTES))
        tail = fh.read(_HASH_BYTES)
    return [str(size).encode(), head, tail]


def _frame_loader(vframe: Any) -> Callable[[], Image]:
    """Convert a decoded frame to PIL once, on first use, then drop the decoder's buffer."""
    cache: dict[str, Any] = {"frame": vframe}

    def load() -> Image:
        if "image" not in cache:
            cache["image"] = cache.pop("frame").to_image()
        return cache["image"]

    return load


class VideoRecording(Recording):
    """A video file plus a pose CSV."""

    format = "video"

    def __init__(
        self,
        path: str | Path,
        *,
        poses: str | Path | None = None,
        start_time: float | None = None,
        clip_to_poses: bool = False,
    ) -> None:
        video = Path(path)
        if not video.is_file():
            raise RecordingError(f"{video}: video file not found.")
        csv_path = Path(poses) if poses is not None else default_pose_csv(video)
        if csv_path is None:
            raise RecordingError(
                f"{video}: no pose CSV found (looked for {video.with_suffix('.csv').name} and poses.csv "
                "beside it). Pass poses=PATH (CLI --poses) naming a CSV with timestamp,x,y,z,yaw."
            )
        self.track = read_pose_csv(csv_path)
        self.start_time = float(self.track.start if start_time is None else start_time)
        rel = self._scan(video)
        self._rel_first = float(rel[0]) if rel.size else 0.0
        times = self.start_time + (rel - self._rel_first)
        keep = fit_frames(times, self.track, source=str(video), clip=clip_to_poses)
        kept = times[keep]
        self._span = (float(kept[0]), float(kept[-1]))
        self.frame_count = int(keep.sum())
        rid = content_id(
            video.stem, [*_file_fingerprint(video), csv_path.read_bytes(), repr(self.start_time)]
        )
        super().__init__(video, rid)

    def _open(self, video: Path) -> Any:
        av = _import_av()
        try:
            container = av.open(os.fspath(video))
        except (av.FFmpegError, OSError) as err:
            raise RecordingError(f"{video}: cannot open the video ({err}).") from err
        if not container.streams.video:
            container.close()
            raise RecordingError(f"{video}: the file has no video stream.")
        return container

    def _scan(self, video: Path) -> np.ndarray:
        """Presentation times (s, sorted) of all frames, from the packets without decoding."""
        container = self._open(video)
        try:
            stream = container.streams.video[0]
            pts = [p.pts for p in container.demux(stream) if p.size and p.pts is not None]
            tb = float(stream.time_base) if stream.time_base else 0.0
            if not pts or not tb:
                n = stream.frames or sum(1 for p in container.demux(stream) if p.size)
                fps = float(stream.average_rate or 0) or 30.0
                return np.arange(n) / fps
            return np.sort(np.asarray(pts, dtype=np.float64)) * tb
        finally:
            container.close()

    def time_span(self) -> tuple[float, float]:
        return self._span

    def frames(self) -> Iterator[Frame]:
        av = _import_av()
        container = self._open(self.path)
        lo, hi = self.track.start - POSE_TOLERANCE, self.track.end + POSE_TOLERANCE
        try:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            fps = float(stream.average_rate or 0) or 30.0
            index, last, repeated = 0, -np.inf, 0
            for packet in container.demux(stream):
                try:
                    decoded = packet.decode()
                except av.FFmpegError as err:
                    self.skipped_frames += 1
                    warnings.warn(f"{self.path}: skipped an undecodable packet ({err}).", stacklevel=2)
                    continue
                for vframe in decoded:
                    rel = vframe.time if vframe.time is not None else index / fps
                    t = self.start_time + (rel - self._rel_first)
                    index += 1
                    if not lo <= t <= hi:  # only reachable with clip_to_poses (checked at open)
                        continue
                    if t <= last:  # the segmenter needs strictly increasing times
                        repeated += 1
                        continue
                    last = t
                    yield Frame(t, self.track.at(t), _frame_loader(vframe), f"{self.path}#frame{index - 1}")
            if repeated:
                warnings.warn(
                    f"{self.path}: dropped {repeated} frames with a repeated timestamp.", stacklevel=2
                )
        finally:
            container.close()
