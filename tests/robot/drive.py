"""A synthetic drive for the robot tests: a corridor along +x with a red fire extinguisher.

Frames are small flat-coloured images (red where the extinguisher is in view, grey elsewhere);
the VLM captions a tile by its colour, so what is stored, and answered, follows the images.
"""

from __future__ import annotations

from metamemory.backends.fake import ScriptedVLM
from metamemory.robot import ImageMsg, PoseMsg

START = 1_700_000_000.0
W, H = 32, 24
RED = (200, 30, 30)
GREY = (90, 90, 90)
#: the stretch of the corridor (x, metres) where the camera sees the extinguisher
RED_SPAN = (10.0, 13.0)
RED_CAPTION = "a red fire extinguisher on the wall of a corridor"
GREY_CAPTION = "a grey corridor with a closed door"


def caption_by_colour(request) -> str:
    r, g, b = request.image.convert("RGB").resize((1, 1)).getpixel((0, 0))
    return RED_CAPTION if r > 2 * g else GREY_CAPTION


def colour_vlm() -> ScriptedVLM:
    return ScriptedVLM(captions=caption_by_colour)


def frame_at(t: float, x: float) -> ImageMsg:
    colour = RED if RED_SPAN[0] <= x < RED_SPAN[1] else GREY
    return ImageMsg(t, bytes(colour) * (W * H), "rgb8", W, H, W * 3)


def pose_at(t: float, x: float, std: float = 0.05) -> PoseMsg:
    cov = [0.0] * 36
    cov[0] = cov[7] = std * std
    return PoseMsg(t, x, 0.0, covariance=tuple(cov), frame_id="map")


def drive(seconds: float = 24.0, fps: float = 10.0, speed: float = 1.0, start: float = START, poor=None):
    """(image, pose) per tick, driving at ``speed`` m/s along +x; ``poor`` (t0, t1) seconds after
    the start with a 3 m position standard deviation."""
    for k in range(int(seconds * fps)):
        dt = k / fps
        t, x = start + dt, speed * dt
        std = 3.0 if poor and poor[0] <= dt < poor[1] else 0.05
        yield frame_at(t, x), pose_at(t, x, std)
