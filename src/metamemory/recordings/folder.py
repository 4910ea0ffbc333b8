"""Frames + odometry in a folder (the SpaceLocQA layout).

::

    DIR/camera/<unix-timestamp>.png   (or .jpg / .jpeg; ms/us/ns timestamps are recognised)
    DIR/odometry.txt                  timestamp x y z [qx qy qz qw]   per line

``odometry.txt`` may be whitespace or comma separated, with ``#`` comments. Without a quaternion
the yaw is taken from the direction of motion; a fifth column is read as the yaw in radians.
Poses are interpolated to the frame times.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import RecordingError, UnreadableFrameError
from ..types import Frame
from .base import CAMERA_DIR, ODOMETRY_FILE, Recording
from .poses import PoseTrack, content_id, fit_frames, read_pose_text, stamp_scale

if TYPE_CHECKING:
    from PIL.Image import Image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def load_image_file(path: Path) -> Image:
    """Decode an image file to RGB; :class:`UnreadableFrameError` names the file when it cannot."""
    from PIL import Image as PILImage

    try:
        with PILImage.open(path) as im:
            return im.convert("RGB")
    except (OSError, ValueError, SyntaxError) as err:  # PIL raises all three for damaged files
        raise UnreadableFrameError(f"{path}: cannot decode the image ({err}).") from err


def image_loader(path: Path) -> Callable[[], Image]:
    return lambda: load_image_file(path)


class ImageFileRecording(Recording):
    """Image files on disk with a pose track: subclasses fill ``track`` and ``_frames`` ``[(t, path)]``."""

    track: PoseTrack
    _frames: list[tuple[float, Path]]

    def __len__(self) -> int:
        return len(self._frames)

    def time_span(self) -> tuple[float, float]:
        return self._frames[0][0], self._frames[-1][0]

    def frames(self) -> Iterator[Frame]:
        poses = self.track.poses_at([t for t, _ in self._frames])
        for (t, f), pose in zip(self._frames, poses, strict=True):
            yield Frame(t, pose, image_loader(f), str(f))


class FolderRecording(ImageFileRecording):
    """``DIR/camera/*.png`` named by unix timestamp, posed by ``DIR/odometry.txt``."""

    format = "folder"

    def __init__(self, path: str | Path, *, clip_to_poses: bool = False) -> None:
        root = Path(path)
        camera, odometry = root / CAMERA_DIR, root / ODOMETRY_FILE
        if not camera.is_dir() or not odometry.is_file():
            missing = [str(p) for p in (camera, odometry) if not p.exists()]
            raise RecordingError(
                f"{root}: not a frame folder; missing {', '.join(missing)}. Expected "
                "DIR/camera/<unix-timestamp>.png and DIR/odometry.txt."
            )
        stamped: list[tuple[float, Path]] = []
        for f in camera.iterdir():
            if f.suffix.lower() not in IMAGE_SUFFIXES or not f.is_file():
                continue
            try:
                stamp = float(f.stem)
            except ValueError:
                raise RecordingError(
                    f"{f}: frame file name is not a unix timestamp; name frames <timestamp>{f.suffix} "
                    "(e.g. 1700000000.250.png)."
                ) from None
            stamped.append((stamp * stamp_scale(stamp), f))
        if not stamped:
            raise RecordingError(f"{camera}: no frames (.png, .jpg or .jpeg files) found.")
        stamped.sort(key=lambda sf: (sf[0], sf[1].name))
        for (t0, f0), (t1, f1) in zip(stamped, stamped[1:], strict=False):
            if t1 == t0:
                raise RecordingError(
                    f"{camera}: frames {f0.name} and {f1.name} have the same timestamp {t0}; "
                    "frame times must be unique. Remove or rename one of them."
                )
        self.track = read_pose_text(odometry)
        times = [t for t, _ in stamped]
        keep = fit_frames(times, self.track, source=str(root), clip=clip_to_poses)
        self._frames = [sf for sf, k in zip(stamped, keep, strict=True) if k]
        self._keys = [f"{t!r}:{f.name}" for t, f in stamped]
        rid = content_id(root.resolve().name, [odometry.read_bytes(), *self._keys])
        super().__init__(root, rid)

    def item_keys(self) -> list[str]:
        """Every frame's time and file name (frames outside the poses included): new frames sort last."""
        return self._keys
