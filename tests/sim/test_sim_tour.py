"""The filming walk: visits every room, never touches a wall or an object, ~1 m/s, smooth turns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from metamemory.sim import generate_world, tour_trajectory
from metamemory.sim.geometry import point_segment_distance, segments_cross
from metamemory.sim.tour import SPEED, TURN_RATE, smooth_route, time_route


@pytest.fixture(scope="module", params=["small", "medium"])
def world(request):
    return generate_world(request.param, 2)


def test_path_is_collision_free(world):
    path = world.path
    assert point_segment_distance(path, world.walls).min() >= 0.5
    assert not segments_cross(path[:-1], path[1:], world.walls).any()
    segs = np.stack([path[:-1], path[1:]], axis=1)
    for o in world.objects:
        assert point_segment_distance([[o.x, o.y]], segs)[0] >= o.radius + 0.5, o.id


def test_tour_enters_every_room(world):
    traj = tour_trajectory(world, fps=4.0)
    for r in world.rooms:
        x0, y0, x1, y1 = r.rect
        inside = (traj.x > x0 + 0.5) & (traj.x < x1 - 0.5) & (traj.y > y0 + 0.5) & (traj.y < y1 - 0.5)
        assert inside.any(), r.name


def test_walks_at_about_one_metre_per_second_and_turns_smoothly(world):
    traj = tour_trajectory(world, fps=2.0)
    v = np.hypot(np.diff(traj.x), np.diff(traj.y)) * 2.0
    assert v.max() <= SPEED * 1.02
    moving = v[v > 0.2]
    assert 0.85 <= np.median(moving) <= 1.0
    w = np.abs(np.diff(traj.yaw)) * 2.0
    assert w.max() <= TURN_RATE * 1.05
    assert abs(traj.length / traj.duration - 0.9) < 0.15  # stops to turn lower the mean a little


def test_straight_walk_timing():
    traj = time_route(np.array([[0.0, 0.0], [20.0, 0.0]]), fps=2.0)
    # 20 m at 1 m/s with 0.6 m/s^2 to start and stop: 20 + 1/0.6 s
    assert traj.duration == pytest.approx(20 + 1 / 0.6, abs=0.6)
    assert np.allclose(traj.yaw, 0.0) and np.allclose(traj.y, 0.0)
    assert traj.x[0] == 0.0 and traj.x[-1] == pytest.approx(20.0, abs=0.05)


def test_doubling_back_stops_and_turns_on_the_spot():
    path = smooth_route(np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 0.0]]))
    traj = time_route(path, fps=10.0)
    assert traj.yaw[-1] - traj.yaw[0] == pytest.approx(math.pi, abs=0.05)
    turning = np.abs(np.diff(traj.yaw)) > 1e-3
    still = np.hypot(np.diff(traj.x), np.diff(traj.y)) < 1e-6
    assert (turning & still).sum() >= int(math.pi / TURN_RATE * 10) - 2


def test_the_tour_starts_with_a_look_around(world):
    traj = tour_trajectory(world, fps=2.0)
    n = int(2 * math.pi / TURN_RATE * 2)
    assert traj.yaw[n] - traj.yaw[0] == pytest.approx(
        2 * math.pi * n / (2 * math.pi / TURN_RATE * 2), abs=0.01
    )
    assert np.ptp(traj.x[: n + 1]) == 0.0 and np.ptp(traj.y[: n + 1]) == 0.0


def test_smoothing_keeps_the_ends_and_cuts_corners():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    sm = smooth_route(pts)
    assert np.allclose(sm[0], pts[0]) and np.allclose(sm[-1], pts[-1])
    assert np.linalg.norm(sm - pts[1], axis=1).min() > 0.3  # the corner itself is cut
    assert np.linalg.norm(sm - pts[1], axis=1).min() < 1.0  # but not by much
