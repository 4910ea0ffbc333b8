"""Hand-made worlds for the sim tests (no randomness, no MiniWorld needed to build them)."""

from __future__ import annotations

import numpy as np

from metamemory.sim.catalog import KINDS
from metamemory.sim.geometry import wall_array
from metamemory.sim.layout import Layout, Portal, Room, Sign
from metamemory.sim.world import SimObject, World


def obj(
    oid: str, kind: str, x: float, y: float, room: str, color: str | None = None, yaw: float = 0.0
) -> SimObject:
    k = KINDS[kind]
    return SimObject(oid, kind, color or k.colors[0], x, y, room, k.size, k.height, yaw, k.radius)


def two_rooms(objects: list[SimObject], signs: list[Sign] | None = None) -> World:
    """Rooms A (x 0-10) and B (x 10-20), y 0-10, joined by a door at x=10, y 4-6."""
    a = Room("A", "office", (0.0, 0.0, 10.0, 10.0))
    b = Room("B", "office", (10.0, 0.0, 20.0, 10.0))
    door = Portal("A", "B", (10.0, 4.0), (10.0, 6.0), 2.2)
    layout = Layout([a, b], [door], signs or [], "A")
    return World(0, "small", layout, objects, np.array([[5.0, 5.0], [15.0, 5.0]]), wall_array(layout))


def hall(objects: list[SimObject], size: float = 60.0) -> World:
    """One big empty room, 0..size on both axes."""
    layout = Layout([Room("Hall", "library", (0.0, 0.0, size, size))], [], [], "Hall")
    return World(0, "small", layout, objects, np.array([[1.0, 1.0], [2.0, 1.0]]), wall_array(layout))
