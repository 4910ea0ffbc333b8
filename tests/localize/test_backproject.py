"""Back-projection of a box through its depth map, against scenes rendered analytically here.

The scene helpers (an independent camera rig, projection and a ray-cast of axis-aligned boxes)
are shared with test_fuse.py. The rig is built from the look direction, not from camera.py, so a
convention error in the code under test cannot cancel out against the same error in the scene.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from metamemory.backends.boxes import Box
from metamemory.camera import CameraModel
from metamemory.localize import backproject
from metamemory.localize.backproject import backproject_box, nearest_mode
from metamemory.localize.observe import FrameObservation
from metamemory.types import Pose

Aabb = tuple[tuple[float, float, float], tuple[float, float, float]]


def make_camera(width: int = 160, height: int = 120, pitch: float = 0.0, **kw) -> CameraModel:
    return CameraModel.from_fov(width, height, 60.0, mount_xyz=(0.1, 0.0, 1.2), mount_rpy=(0.0, pitch, 0.0), **kw)


def rig(camera: CameraModel, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """World-from-optical of a base pose (yaw only) and a camera pitched by mount_rpy[1] (down
    positive), from the look direction: columns right, down, forward."""
    yaw, pitch = pose.yaw, camera.mount_rpy[1]
    forward = np.array([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(forward, right)
    mx, my, mz = camera.mount_xyz
    t = np.array([pose.x + math.cos(yaw) * mx - math.sin(yaw) * my,
                  pose.y + math.sin(yaw) * mx + math.cos(yaw) * my, pose.z + mz])
    return np.stack([right, down, forward], axis=1), t


def project(camera: CameraModel, pose: Pose, points: np.ndarray) -> np.ndarray:
    """Pixel (u, v) of world points (n, 3)."""
    r, t = rig(camera, pose)
    p = (np.asarray(points, dtype=np.float64) - t) @ r
    assert np.all(p[:, 2] > 0), "point behind the camera"
    return np.stack([camera.fx * p[:, 0] / p[:, 2] + camera.cx, camera.fy * p[:, 1] / p[:, 2] + camera.cy], axis=1)


def render(camera: CameraModel, pose: Pose, boxes: list[Aabb]) -> np.ndarray:
    """Exact depth (optical z, float32; 0 where nothing is hit) of axis-aligned boxes."""
    r, t = rig(camera, pose)
    u, v = np.meshgrid(np.arange(camera.width) + 0.5, np.arange(camera.height) + 0.5)
    rays = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], axis=-1)
    d = rays @ r.T  # world direction per unit of optical z
    depth = np.full(u.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi in boxes:
            t0 = (np.asarray(lo) - t) / d
            t1 = (np.asarray(hi) - t) / d
            near = np.nanmax(np.minimum(t0, t1), axis=-1)
            far = np.nanmin(np.maximum(t0, t1), axis=-1)
            hit = (near <= far) & (near > 0)
            depth = np.where(hit, np.minimum(depth, near), depth)
    return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)


def box_of(camera: CameraModel, pose: Pose, corners: np.ndarray, grow: float = 1.0) -> Box:
    """The normalised box around the projections of ``corners``, grown about its centre."""
    uv = project(camera, pose, corners)
    (u0, v0), (u1, v1) = uv.min(axis=0), uv.max(axis=0)
    cu, cv, hu, hv = (u0 + u1) / 2, (v0 + v1) / 2, grow * (u1 - u0) / 2, grow * (v1 - v0) / 2
    return Box((cu - hu) / camera.width, (cv - hv) / camera.height, (cu + hu) / camera.width,
               (cv + hv) / camera.height, label="target")


def face(x: float, y0: float, y1: float, z0: float, z1: float) -> np.ndarray:
    """Corners of the face x = const of a box."""
    return np.array([[x, y0, z0], [x, y1, z0], [x, y0, z1], [x, y1, z1]])


def surface_hit(camera: CameraModel, pose: Pose, box: Box, plane_x: float) -> np.ndarray:
    """Where the ray through the box centre meets the plane x = plane_x."""
    r, t = rig(camera, pose)
    u, v = box.center[0] * camera.width, box.center[1] * camera.height
    d = r @ np.array([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0])
    return t + (plane_x - t[0]) / d[0] * d


def obs_of(camera: CameraModel, pose: Pose, depth: np.ndarray | None, boxes: list[Box], frame: int = 0,
           record: str = "rec-000001") -> FrameObservation:
    return FrameObservation(record_id=record, frame=frame, pose=pose, camera=camera, boxes=boxes, depth=depth)


WALL: Aabb = ((12.0, -20.0, 0.0), (12.5, 20.0, 6.0))
FLOOR: Aabb = ((-30.0, -30.0, -0.5), (30.0, 30.0, 0.0))


def test_fronto_parallel_face_lands_on_its_centre() -> None:
    cam, pose = make_camera(), Pose(1.0, 2.0, 0.0, 0.0)
    cube: Aabb = ((6.0, 1.7, 0.9), (6.6, 2.5, 1.6))  # front face x = 6, slightly off the optical axis
    depth = render(cam, pose, [cube, WALL, FLOOR])
    front = face(6.0, 1.7, 2.5, 0.9, 1.6)
    est = backproject_box(obs_of(cam, pose, depth, []), box_of(cam, pose, front))
    assert est is not None and est.method == "depth"
    np.testing.assert_allclose([est.x, est.y, est.z], front.mean(axis=0), atol=0.01)
    assert est.frames[0]["range_m"] == pytest.approx(np.linalg.norm(front.mean(axis=0) - rig(cam, pose)[1]), abs=0.01)
    assert 0.05 <= est.uncertainty_m < 0.3


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.4])
def test_pitched_and_yawed_camera_on_a_slanted_face(yaw: float) -> None:
    """A camera pitched down 15 degrees, at a yaw, sees the wall x = 5 slanted in depth across
    the box both ways: the reading must be the wall's point on the box centre's ray."""
    cam = make_camera(pitch=math.radians(15.0))
    target = np.array([5.0, -1.0, 0.6])
    pose = Pose(target[0] - 7.0 * math.cos(yaw), target[1] - 7.0 * math.sin(yaw), 0.0, yaw)
    wall: Aabb = ((5.0, -20.0, 0.0), (5.2, 20.0, 4.0)) if math.cos(yaw) > 0 else ((4.8, -20.0, 0.0), (5.0, 20.0, 4.0))
    depth = render(cam, pose, [wall, FLOOR])
    box = box_of(cam, pose, face(5.0, -1.5, -0.5, 0.2, 1.0))
    truth = surface_hit(cam, pose, box, 5.0)
    assert np.linalg.norm(truth - target) < 0.3
    h, w = depth.shape
    patch = depth[int(box.y0 * h):int(box.y1 * h), int(box.x0 * w):int(box.x1 * w)]
    assert np.ptp(patch) > 0.1  # the face is slanted in depth
    est = backproject_box(obs_of(cam, pose, depth, []), box)
    assert est is not None
    np.testing.assert_allclose([est.x, est.y, est.z], truth, atol=0.01)


def test_holes_on_one_side_of_a_slanted_face() -> None:
    """Depth holes (an IR shadow) over the left half of a box on a wall seen at 40 degrees: the
    depths left are all of the far side, so their median is not the centre's depth; the fitted
    surface still is."""
    cam, yaw = make_camera(pitch=math.radians(10.0)), 0.7
    pose = Pose(5.0 - 7.0 * math.cos(yaw), -1.0 - 7.0 * math.sin(yaw), 0.0, yaw)
    depth = render(cam, pose, [((5.0, -20.0, 0.0), (5.2, 20.0, 4.0)), FLOOR])
    box = box_of(cam, pose, face(5.0, -1.7, -0.3, 0.2, 1.0))
    h, w = depth.shape
    depth[:, : int(box.center[0] * w) + 1] = np.nan
    truth = surface_hit(cam, pose, box, 5.0)
    est = backproject_box(obs_of(cam, pose, depth, []), box)
    assert est is not None
    np.testing.assert_allclose([est.x, est.y, est.z], truth, atol=0.01)


def test_thin_object_in_front_of_a_far_wall_wins() -> None:
    """A 10 cm pole 4 m away in a box five times its width: most box pixels are the wall 8 m
    behind it, so a median reads the wall; the nearest mode reads the pole."""
    cam, pose = make_camera(), Pose(0.0, 0.0, 0.0, 0.0)
    pole: Aabb = ((4.0, -0.05, 0.0), (4.1, 0.05, 2.2))
    wall: Aabb = ((12.0, -20.0, 0.0), (12.2, 20.0, 6.0))
    depth = render(cam, pose, [pole, wall, FLOOR])
    box = box_of(cam, pose, face(4.0, -0.05, 0.05, 0.5, 1.9), grow=1.0)
    box = Box(box.center[0] - 2.5 * (box.x1 - box.x0), box.y0, box.center[0] + 2.5 * (box.x1 - box.x0), box.y1)
    h, w = depth.shape
    patch = depth[int(box.y0 * h):int(box.y1 * h), int(box.x0 * w):int(box.x1 * w)]
    assert np.median(patch) > 10.0  # the scene does what this test is about
    est = backproject_box(obs_of(cam, pose, depth, []), box)
    assert est is not None
    truth = surface_hit(cam, pose, box, 4.0)
    np.testing.assert_allclose([est.x, est.y, est.z], truth, atol=0.01)


def test_noise_invalid_and_flying_pixels() -> None:
    cam, pose = make_camera(80, 60), Pose(-3.0, 1.0, 0.0, 0.3)
    centre = np.array([3.0, 3.0])  # 6.3 m ahead, about 0.3 rad left of the x axis
    cube: Aabb = ((centre[0] - 0.4, centre[1] - 0.4, 0.0), (centre[0] + 0.4, centre[1] + 0.4, 1.2))
    clean = render(cam, pose, [cube, WALL, FLOOR])
    rng = np.random.default_rng(7)
    noisy = clean + rng.normal(0.0, 0.03, clean.shape).astype(np.float32)
    noisy[rng.random(clean.shape) < 0.2] = np.nan  # holes
    noisy[rng.random(clean.shape) < 0.03] = 1.0  # flying pixels near the camera
    corners = np.array([[x, y, z] for x in (2.6, 3.4) for y in (2.6, 3.4) for z in (0.0, 1.2)])
    box = box_of(cam, pose, corners)
    exact = backproject_box(obs_of(cam, pose, clean, []), box)
    est = backproject_box(obs_of(cam, pose, noisy, []), box)
    assert exact is not None and est is not None
    assert math.hypot(est.x - exact.x, est.y - exact.y) < 0.06
    assert est.uncertainty_m >= 0.05
    assert math.hypot(est.x - pose.x, est.y - pose.y) > 5.0  # not the flying pixels at 1 m


def test_depth_at_another_resolution_than_the_camera() -> None:
    """A 640x480 camera with a 160x120 depth map: the camera is scaled to the map."""
    full, small = make_camera(640, 480), make_camera(160, 120)
    pose = Pose(0.0, 0.0, 0.0, 0.0)
    cube: Aabb = ((6.0, -0.6, 0.4), (6.5, 0.2, 1.5))
    depth = render(small, pose, [cube, WALL, FLOOR])
    front = face(6.0, -0.6, 0.2, 0.4, 1.5)
    box = box_of(full, pose, front)
    est = backproject_box(obs_of(full, pose, depth, []), box)
    assert est is not None
    np.testing.assert_allclose([est.x, est.y, est.z], front.mean(axis=0), atol=0.01)


def test_no_reading_without_enough_valid_depth() -> None:
    cam, pose = make_camera(), Pose(0.0, 0.0, 0.0, 0.0)
    box = Box(0.4, 0.4, 0.6, 0.6)
    assert backproject_box(obs_of(cam, pose, None, [box]), box) is None
    assert backproject_box(obs_of(cam, pose, np.full((120, 160), np.nan, np.float32), [box]), box) is None
    sparse = np.zeros((120, 160), np.float32)
    sparse[60, 80] = sparse[61, 81] = 5.0  # two valid pixels are not a reading
    assert backproject_box(obs_of(cam, pose, sparse, [box]), box) is None
    sparse[55:65, 75:85] = 5.0
    assert backproject_box(obs_of(cam, pose, sparse, [box]), box) is not None


def test_nearest_mode_ignores_a_speck_but_not_an_object() -> None:
    rng = np.random.default_rng(1)
    wall = rng.normal(9.0, 0.05, 300)
    speck = np.full(5, 1.2)  # under MIN_MODE_FRACTION: noise
    thing = rng.normal(4.0, 0.02, 60)
    lo, hi = nearest_mode(np.concatenate([wall, speck, thing]))
    assert 3.9 < lo <= hi < 4.1
    lo, hi = nearest_mode(np.concatenate([wall, speck]))
    assert lo > 8.5
    # noise within a surface does not split it
    lo, hi = nearest_mode(rng.normal(6.0, backproject.depth_sigma(6.0), 2000))
    assert hi - lo > 0.3
