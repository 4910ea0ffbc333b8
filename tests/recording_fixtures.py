"""Test data writers shared by many test folders: a recorded simulated world, an unrendered one,
the hand-made corridor layout. Imported as ``from recording_fixtures import ...`` (tests/ is on
sys.path through its conftest.py); fixtures stay in conftest.py.
"""

from __future__ import annotations

import math
from pathlib import Path


def write_folder_recording(
    root: Path, n_frames: int = 40, fps: float = 2.0, t0: float = 1_700_000_000.0, size=(64, 48), speed=1.0
) -> Path:
    """A SpaceLocQA-layout recording: camera/<ts>.png + odometry.txt, walking along +x at `speed` m/s."""
    from PIL import Image

    camera = root / "camera"
    camera.mkdir(parents=True)
    lines = []
    for i in range(n_frames):
        t = t0 + i / fps
        shade = (i * 37) % 256
        Image.new("RGB", size, (shade, 255 - shade, (i * 11) % 256)).save(camera / f"{t:.6f}.png")
    # poses every 0.25 s, covering every frame time
    n_poses = int(math.ceil((n_frames - 1) / fps / 0.25)) + 1
    for j in range(n_poses):
        t = t0 + j * 0.25
        lines.append(f"{t:.6f} {speed * j * 0.25:.4f} 0.0 0.0 0 0 0 1")
    (root / "odometry.txt").write_text("\n".join(lines) + "\n")
    return root


def write_unrendered_world(
    root: Path, size: str = "small", seed: int = 3, n_frames: int | None = None, frames: bool = True
) -> Path:
    """A simulated world folder as ``record_tour`` writes it, without rendering: the sensor gives
    each pose's visibility, the frames (unless ``frames=False``) are 8x8 grey placeholders."""
    import json

    from PIL import Image

    from metamemory.sim import BASE_TIME, Sensor, generate_world, tour_trajectory
    from metamemory.sim.files import write_world
    from metamemory.sim.record import odometry_line

    world = generate_world(size, seed)
    traj = tour_trajectory(world)
    sensor = Sensor(world)
    n = len(traj) if n_frames is None else n_frames
    poses = [(BASE_TIME + seed + float(traj.t[i]), traj.x[i], traj.y[i], traj.yaw[i]) for i in range(n)]
    root.mkdir(parents=True, exist_ok=True)
    if frames:
        (root / "camera").mkdir()
        for t, *_ in poses:
            Image.new("RGB", (8, 8), (128, 128, 128)).save(root / "camera" / f"{t:.6f}.png")
        (root / "odometry.txt").write_text("".join(odometry_line(*p) + "\n" for p in poses))
    (root / "visibility.jsonl").write_text("".join(json.dumps(sensor.frame(*p)) + "\n" for p in poses))
    write_world(root / "world.json", world.to_json())
    return root



# ---- a hand-made memory with known positions and captions -------------------------------------

CORRIDOR = "a grey corridor with white walls"
SPECIAL = {
    (0.0, 0.0): "the gym entrance with a sign that reads Gym",
    (10.0, 0.0): "a red vending machine next to a wooden door",
    (40.0, 0.0): "a white refrigerator in a small kitchen",
    (42.0, 0.0): "a microwave on a kitchen counter under a window",
    (60.0, 0.0): "a blue vending machine beside a notice board",
    (100.0, 30.0): "a vending machine with snacks",
    (100.0, 50.0): "the library entrance with a sign that reads Library",
    (50.0, -40.0): "a green vending machine at the end of a dead-end corridor",
    (100.0, 40.0): "a white refrigerator in a storage room",
}


def hand_layout() -> list[tuple[float, float, str]]:
    """An L-shaped corridor (0,0)->(100,0)->(100,50) and a dead-end branch (50,0)->(50,-40), a point every 2 m."""
    points = [(float(x), 0.0) for x in range(0, 101, 2)]
    points += [(100.0, float(y)) for y in range(2, 51, 2)]
    points += [(50.0, float(-y)) for y in range(2, 41, 2)]
    return [(x, y, SPECIAL.get((x, y), CORRIDOR)) for x, y in points]


VENDING = "a red vending machine next to a door"


def write_corridor_captions(path: Path, n: int = 30, specials: dict[int, str] | None = None) -> Path:
    """A captions file: ``n`` memories 2 m apart along +x, 3 s apart, each "a corridor with grey
    walls" but for ``specials`` (index -> caption; default: the red vending machine at index 5,
    i.e. at (10, 0))."""
    import json

    entries = [
        {"caption": "a corridor with grey walls", "time": 100.0 + 3 * i, "position": [2.0 * i, 0.0, 0.0]}
        for i in range(n)
    ]
    for i, caption in (specials if specials is not None else {5: VENDING}).items():
        entries[i]["caption"] = caption
    path.write_text(json.dumps(entries))
    return path


def write_depth_recording(root: Path, camera, thing, n_frames: int = 12, t0: float = 1_700_000_000.0) -> Path:
    """A folder recording with depth: frames at 2 fps walking along +x at 1 m/s (camera 0.5 m up,
    facing +x), ``camera.json`` of ``camera`` (a CameraModel at the frames' size), and depth maps
    that put a surface through ``thing`` (x, y, z) facing the camera, so the depth at the thing's
    pixel is its optical z (0, unknown, once the thing is behind)."""
    import json

    import numpy as np
    from PIL import Image

    from metamemory.camera import world_from_optical
    from metamemory.types import Pose

    (root / "camera").mkdir(parents=True)
    (root / "depth").mkdir()
    lines = []
    for i in range(n_frames):
        t = t0 + i / 2
        x = i / 2
        Image.new("RGB", (camera.width, camera.height), (i * 20 % 256, 90, 40)).save(root / "camera" / f"{t:.6f}.png")
        lines.append(f"{t:.6f} {x:.4f} 0.0 0.5 0 0 0 1")
        rot, trans = world_from_optical(camera, Pose(x, 0.0, 0.5, yaw=0.0))
        z = float((rot.T @ (np.asarray(thing, dtype=float) - trans))[2])
        mm = np.full((camera.height, camera.width), max(round(z * 1000), 0), dtype=np.uint16)
        Image.fromarray(mm).save(root / "depth" / f"{t:.6f}.png")
    (root / "odometry.txt").write_text("\n".join(lines) + "\n")
    (root / "camera.json").write_text(json.dumps(camera.to_json()))
    return root


def caption_memory(root: Path, captions: list, recording: str, embedder_spec: str = "st:all-MiniLM-L6-v2"):
    """An in-memory-store Memory of ``captions`` ((x, y), caption) with the given embedder (the
    bundled MiniLM by default): one recording, a segment every 3 s, ids ``<recording>-000000``..."""
    from metamemory.backends.registry import resolve
    from metamemory.memory import Memory
    from metamemory.types import MemoryRecord

    embedder = resolve("embedder", embedder_spec)
    memory = Memory.create(root, embedder.name, embedder.dimension, store_uri="memory://", embedder=embedder)
    vectors = embedder.embed([c for _, c in captions])
    memory.store.add(
        [
            MemoryRecord(
                f"{recording}-{i:06d}", c, v, 100.0 + 3 * i, 98.5 + 3 * i, 101.5 + 3 * i, x, y,
                recording_id=recording, segment_index=i,
            )
            for i, (((x, y), c), v) in enumerate(zip(captions, vectors, strict=True))
        ]
    )
    return memory
