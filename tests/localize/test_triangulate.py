"""Bearing rays of boxes and their triangulation on the floor plane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metamemory.backends.boxes import Box
from metamemory.camera import CameraModel, world_from_optical
from metamemory.localize.observe import FrameObservation
from metamemory.localize.triangulate import MIN_UNCERTAINTY, bearing_ray, triangulate
from metamemory.types import Pose

TARGET = np.array([3.0, -2.0])


def ray_to(origin: np.ndarray, point: np.ndarray, err_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    a = math.atan2(point[1] - origin[1], point[0] - origin[0]) + err_rad
    return np.asarray(origin, dtype=np.float64), np.array([math.cos(a), math.sin(a)])


def ring(n: int, rng: np.random.Generator, arc_deg: float = 140.0) -> np.ndarray:
    """Camera positions 5-10 m from TARGET over an arc (a robot passing by, not circling it)."""
    ang = np.radians(rng.uniform(-arc_deg / 2, arc_deg / 2, n)) + 0.4
    dist = rng.uniform(5.0, 10.0, n)
    return TARGET + np.stack([dist * np.cos(ang), dist * np.sin(ang)], axis=1)


def box_at(camera: CameraModel, pose: Pose, point: np.ndarray, half: float = 0.05) -> Box:
    r, t = world_from_optical(camera, pose)
    p = r.T @ (np.asarray(point, dtype=np.float64) - t)
    u = (camera.fx * p[0] / p[2] + camera.cx) / camera.width
    v = (camera.fy * p[1] / p[2] + camera.cy) / camera.height
    return Box(u - half, v - half, u + half, v + half)


def perpendicular(ray: tuple[np.ndarray, np.ndarray], point: np.ndarray) -> tuple[float, float]:
    o, d = ray
    rel = point - o
    return abs(rel[0] * d[1] - rel[1] * d[0]), float(rel @ d)


@pytest.mark.parametrize(
    ("mount_rpy", "orientation"),
    [
        ((0.0, 0.0, 0.0), None),
        ((0.0, math.radians(20.0), 0.0), None),  # pitched down
        ((0.05, math.radians(10.0), math.radians(30.0)), None),  # camera looking off to the side
        ((0.0, math.radians(10.0), 0.0), (0.05, -0.08, 0.38, 0.92)),  # full base orientation (tilted robot)
    ],
)
def test_bearing_ray_passes_under_the_point(mount_rpy, orientation) -> None:
    camera = CameraModel.from_fov(320, 240, 60.0, mount_xyz=(0.2, 0.1, 1.1), mount_rpy=mount_rpy)
    pose = Pose(1.0, -4.0, 0.0, 0.8, orientation=orientation)
    r, t = world_from_optical(camera, pose)
    point = t + r @ np.array([0.4, 0.3, 6.0])  # a point in view, 6 m along the optical axis
    ray = bearing_ray(FrameObservation("rec", 0, pose, camera, []), box_at(camera, pose, point))
    assert ray is not None
    origin, d = ray
    assert np.linalg.norm(d) == pytest.approx(1.0)
    np.testing.assert_allclose(origin, t[:2])
    off, along = perpendicular(ray, point[:2])
    assert off < 1e-6
    assert along > 0  # pointing at it, not away


def test_bearing_ray_straight_down_has_no_bearing() -> None:
    camera = CameraModel.from_fov(160, 120, 60.0, mount_rpy=(0.0, math.pi / 2, 0.0))
    assert bearing_ray(FrameObservation("rec", 0, Pose(0.0, 0.0), camera, []), Box(0.45, 0.45, 0.55, 0.55)) is None


def test_two_exact_rays_meet_at_the_target() -> None:
    rays = [ray_to(np.array([0.0, 0.0]), TARGET), ray_to(np.array([6.0, 3.0]), TARGET)]
    est = triangulate(rays)
    assert est is not None and est.method == "triangulation"
    assert math.hypot(est.x - TARGET[0], est.y - TARGET[1]) < 1e-9
    assert est.uncertainty_m >= MIN_UNCERTAINTY
    assert [f["ray"] for f in est.frames] == [0, 1]
    assert est.frames[0]["range_m"] == pytest.approx(float(np.linalg.norm(TARGET)), abs=1e-3)


@pytest.mark.parametrize("noise_deg", [1.0, 3.0])
def test_noisy_bearings_converge_with_more_rays(noise_deg: float) -> None:
    """Noisy bearings: the error falls like 1/sqrt(n) and the uncertainty, from the residuals,
    tracks it (also for noise beyond the a priori BEARING_SIGMA)."""
    sigma = math.radians(noise_deg)
    med, unc = {}, {}
    for n in (3, 6, 12):
        errors, sigmas = [], []
        for seed in range(60):
            rng = np.random.default_rng(1000 * n + seed)
            rays = [ray_to(o, TARGET, rng.normal(0.0, sigma)) for o in ring(n, rng)]
            est = triangulate(rays, max_residual=3.0 * noise_deg)
            assert est is not None
            errors.append(math.hypot(est.x - TARGET[0], est.y - TARGET[1]))
            sigmas.append(est.uncertainty_m)
        e, u = np.array(errors), np.array(sigmas)
        med[n], unc[n] = float(np.median(e)), float(np.median(u))
        assert med[n] < 0.4 * noise_deg / math.sqrt(n), (n, med[n])
        assert 0.4 < med[n] / unc[n] < 2.5, (n, med[n], unc[n])  # an honest 1-sigma-like figure
        assert np.mean(e < 3.0 * u) >= 0.9  # a bad geometry says so
    assert med[12] < med[6] < med[3]
    assert unc[12] < unc[6] < unc[3]


def test_near_parallel_rays_are_refused() -> None:
    origins = [np.array([0.0, 0.0]), np.array([2.0, 0.0]), np.array([4.0, 0.0])]
    rays = [(o, np.array([math.cos(a), math.sin(a)])) for o, a in zip(origins, np.radians([88.0, 90.0, 91.5]), strict=True)]
    assert triangulate(rays) is None  # all within 3.5 degrees
    assert triangulate(rays, min_angle_deg=3.0) is not None
    # opposite rays are parallel lines as well
    facing = [ray_to(np.array([0.0, 0.0]), np.array([10.0, 0.1])), ray_to(np.array([10.0, 0.0]), np.array([0.0, 0.1]))]
    assert triangulate(facing) is None


def test_short_baseline_is_refused() -> None:
    point = np.array([0.3, 1.0])
    rays = [ray_to(np.array([0.0, 0.0]), point), ray_to(np.array([0.4, 0.0]), point)]
    assert triangulate(rays) is None  # 0.4 m < 0.5 m, though the angle (28 degrees) is fine
    est = triangulate(rays, min_baseline=0.3)
    assert est is not None and math.hypot(est.x - point[0], est.y - point[1]) < 1e-9


def test_point_behind_the_rays_is_refused() -> None:
    # the lines cross at TARGET, but both rays point away from it
    rays = [(o, -d) for o, d in (ray_to(np.array([0.0, 0.0]), TARGET), ray_to(np.array([6.0, 3.0]), TARGET))]
    assert triangulate(rays) is None


def test_outlier_rays_are_rejected() -> None:
    rng = np.random.default_rng(5)
    origins = ring(10, rng)
    rays = [ray_to(o, TARGET) for o in origins]
    rays[2] = ray_to(origins[2], TARGET, math.radians(25.0))  # boxes on something else
    rays[7] = ray_to(origins[7], TARGET, math.radians(-35.0))
    est = triangulate(rays)
    assert est is not None
    assert math.hypot(est.x - TARGET[0], est.y - TARGET[1]) < 1e-6
    assert sorted(f["ray"] for f in est.frames) == [0, 1, 3, 4, 5, 6, 8, 9]
    # a plain least-squares fit of all ten is dragged well away: the rejection is what helps
    o = np.array([r[0] for r in rays])
    d = np.array([r[1] for r in rays])
    proj = np.eye(2)[None] - d[:, :, None] * d[:, None, :]
    naive = np.linalg.solve(proj.sum(axis=0), np.einsum("ijk,ik->j", proj, o))
    assert np.linalg.norm(naive - TARGET) > 0.5


def test_too_few_or_bad_rays() -> None:
    assert triangulate([]) is None
    assert triangulate([ray_to(np.array([0.0, 0.0]), TARGET)]) is None
    with pytest.raises(ValueError):
        triangulate([(np.array([0.0, 0.0]), np.array([0.0, 0.0])), ray_to(np.array([1.0, 0.0]), TARGET)])
