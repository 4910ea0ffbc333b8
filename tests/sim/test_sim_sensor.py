"""The semantic sensor on hand-placed scenes: walls hide, the field of view and range limit."""

from __future__ import annotations

import math

from sim_scenes import hall, obj, two_rooms

from metamemory.sim.layout import Sign
from metamemory.sim.sensor import Camera, Sensor


def seen(sensor: Sensor, x: float, y: float, yaw: float) -> set[str]:
    return {v.id for v in sensor.visible(x, y, yaw)}


def test_wall_hides_an_object_the_door_does_not():
    world = two_rooms(
        [
            obj("behind-wall", "vending machine", 15.0, 1.5, "B"),
            obj("through-door", "vending machine", 15.0, 5.0, "B"),
            obj("in-room", "vending machine", 8.0, 2.5, "A"),
        ]
    )
    sensor = Sensor(world)
    got = seen(sensor, 5.0, 5.0, 0.0)  # looking east at the wall with the door
    assert "through-door" in got
    assert "in-room" in got
    assert "behind-wall" not in got
    # the same object is seen once the camera stands in its room
    assert "behind-wall" in seen(sensor, 12.0, 5.0, -math.pi / 4)


def test_behind_the_camera_and_out_of_range_are_not_seen():
    world = hall(
        [
            obj("ahead", "vending machine", 20.0, 30.0, "Hall"),
            obj("behind", "vending machine", 0.5 + 9.0, 30.0, "Hall"),
            obj("far", "vending machine", 30.0 + 13.0, 30.0, "Hall"),
        ]
    )
    sensor = Sensor(world)
    got = seen(sensor, 12.0, 30.0, 0.0)  # facing east along y=30
    assert got == {"ahead"}
    # turn around: the one behind comes into view, the one ahead leaves it
    assert seen(sensor, 12.0, 30.0, math.pi) == {"behind"}
    # a longer range sees the far one
    wide = Sensor(world, Camera(view_range=40.0))
    assert "far" in seen(wide, 12.0, 30.0, 0.0)


def test_horizontal_field_of_view_edges_and_bearing_side():
    cam = Camera()
    half = math.radians(cam.hfov_deg) / 2
    d = 6.0
    inside = obj("inside", "trash bin", 10 + d * math.cos(half - 0.1), 30 + d * math.sin(half - 0.1), "Hall")
    outside = obj(
        "outside", "trash bin", 10 + d * math.cos(half + 0.25), 30 + d * math.sin(half + 0.25), "Hall"
    )
    right = obj("right", "trash bin", 10 + d * math.cos(-0.4), 30 + d * math.sin(-0.4), "Hall")
    sensor = Sensor(hall([inside, outside, right]))
    got = {v.id: v for v in sensor.visible(10.0, 30.0, 0.0)}
    assert set(got) == {"inside", "right"}
    assert got["inside"].bearing > 0 > got["right"].bearing  # positive bearing = to the left
    assert abs(got["inside"].distance - d) < 1e-6
    assert math.isclose(cam.hfov_deg, 2 * math.degrees(math.atan(math.tan(math.radians(30)) * 4 / 3)))


def test_small_object_at_the_feet_is_below_the_view():
    duck = obj("duck", "rubber duck", 11.0, 30.0, "Hall")
    sensor = Sensor(hall([duck]))
    assert seen(sensor, 10.0, 30.0, 0.0) == set()  # 1 m ahead, 0.4 m tall: under the image
    assert seen(sensor, 6.0, 30.0, 0.0) == {"duck"}  # 5 m ahead: in the picture


def test_signs_read_only_from_the_front_within_range_and_not_through_walls():
    facing_west = Sign(
        "Room 101", 10.0, 2.0, 2.45, math.pi, 0.25, "A", "Room 101"
    )  # on B's west wall, read from A
    world = two_rooms([], [facing_west])
    sensor = Sensor(world)
    assert sensor.signs(5.0, 2.0, 0.0) == ["Room 101"]
    assert sensor.signs(5.0, 2.0, math.pi) == []  # looking away
    assert sensor.signs(15.0, 2.0, math.pi) == []  # from behind, through the wall
    far = Sensor(world, Camera(sign_range=3.0))
    assert far.signs(5.0, 2.0, 0.0) == []


def test_frame_line_has_place_visible_and_signs():
    world = two_rooms([obj("bin", "trash bin", 8.0, 5.0, "A")])
    line = Sensor(world).frame(1700000000.5, 5.0, 5.0, 0.0)
    assert line["timestamp"] == 1700000000.5
    assert line["place"] == "A"
    assert [v["id"] for v in line["visible"]] == ["bin"]
    assert line["visible"][0]["distance"] == 3.0
    assert line["signs"] == []
    assert Sensor(world).frame(0.0, 50.0, 50.0, 0.0)["place"] is None
