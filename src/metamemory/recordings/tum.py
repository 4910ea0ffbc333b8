"""TUM RGB-D sequences: ``rgb.txt`` (``timestamp filename``) + ``groundtruth.txt``.

``groundtruth.txt`` holds ``timestamp tx ty tz qx qy qz qw`` lines; ``#`` starts a comment in
both files. Image paths in ``rgb.txt`` are relative to the sequence folder. TUM ground truth
often starts a little after the first frame: pass ``clip_to_poses=True`` to drop those frames.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import RecordingError
from .folder import ImageFileRecording
from .poses import content_id, fit_frames, read_pose_text


def read_rgb_list(path: Path) -> list[tuple[float, str]]:
    """``(timestamp, relative image path)`` per line of a TUM ``rgb.txt``, checked to be in order."""
    entries: list[tuple[float, str]] = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            toks = line.split()
            if len(toks) != 2:
                raise RecordingError(f"{path} (line {lineno}): expected 'timestamp filename', got {line!r}.")
            try:
                t = float(toks[0])
            except ValueError:
                raise RecordingError(
                    f"{path} (line {lineno}): timestamp {toks[0]!r} is not a number."
                ) from None
            if entries and t <= entries[-1][0]:
                raise RecordingError(
                    f"{path} (line {lineno}): frame timestamps out of order ({t:.6f} after "
                    f"{entries[-1][0]:.6f}); rgb.txt must list frames in strictly increasing time."
                )
            entries.append((t, toks[1]))
    return entries


class TumRecording(ImageFileRecording):
    """A TUM RGB-D sequence folder (depth is ignored)."""

    format = "tum"

    def __init__(self, path: str | Path, *, clip_to_poses: bool = False) -> None:
        root = Path(path)
        rgb, gt = root / "rgb.txt", root / "groundtruth.txt"
        missing = [str(p) for p in (rgb, gt) if not p.is_file()]
        if missing:
            raise RecordingError(
                f"{root}: not a TUM RGB-D sequence; missing {', '.join(missing)}. Expected rgb.txt "
                "(timestamp filename) and groundtruth.txt (timestamp tx ty tz qx qy qz qw)."
            )
        entries = read_rgb_list(rgb)
        if not entries:
            raise RecordingError(f"{rgb}: no frames listed.")
        self.track = read_pose_text(gt)
        keep = fit_frames([t for t, _ in entries], self.track, source=str(root), clip=clip_to_poses)
        self._frames = [(t, root / name) for (t, name), k in zip(entries, keep, strict=True) if k]
        self._keys = [f"{t!r}:{name}" for t, name in entries]
        rid = content_id(root.resolve().name, [gt.read_bytes(), rgb.read_bytes()])
        super().__init__(root, rid)

    def item_keys(self) -> list[str]:
        """Every frame rgb.txt lists, time and file name, in its order (appended lines come last)."""
        return self._keys
