"""What localisation works from: one frame of an answer's candidate segment, with its pose, its
camera, the grounding model's boxes of the target and, where the recording has one, its depth map."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..backends.boxes import Box
from ..camera import CameraModel, world_from_optical
from ..types import Pose


@dataclass
class FrameObservation:
    """One frame (``frame`` 0-3 of the segment ``record_id``) and the target's boxes in it.

    ``camera`` is at the resolution of ``depth`` when depth is given (boxes are normalised, so the
    rays through them do not care about resolution); ``depth`` is (H, W) float32 metres along the
    optical axis, 0 or NaN where unknown.
    """

    record_id: str
    frame: int
    pose: Pose
    camera: CameraModel
    boxes: list[Box] = field(default_factory=list)
    depth: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.depth is not None:
            depth = np.asarray(self.depth)
            if depth.ndim != 2 or depth.size == 0:
                raise ValueError(f"{self.record_id} frame {self.frame}: depth must be a 2-D map, got shape {depth.shape}")
            self.depth = depth

    def world_from_optical(self) -> tuple[np.ndarray, np.ndarray]:
        """R (3x3), t (3,) taking this frame's optical coordinates to the world."""
        return world_from_optical(self.camera, self.pose)

    def depth_camera(self) -> CameraModel:
        """The camera at the depth map's resolution (``camera`` itself when it already is): a
        downsampled map with an unscaled camera would otherwise put every pixel on the wrong ray."""
        if self.depth is None:
            return self.camera
        h, w = self.depth.shape
        if (self.camera.width, self.camera.height) == (w, h):
            return self.camera
        return self.camera.scaled(w, h)
