"""What localising one answer costs: back-projection through depth and triangulation of bearings.

    python benchmarks/localize.py [--runs 2000] [--seed 0]

Synthetic answers, generated once before timing: a thing 4-9 m away seen in 4 frames with
depth maps of 80x60 to 160x120 pixels (a near box in front of a far background, 3 cm noise, 10 %
holes), and in 8-12 frames without depth whose boxes' bearing rays meet at it (1 degree noise,
one ray in six on something else). Each row times ``localize()`` per answer (for triangulation
also ``triangulate()`` on the rays alone), median and p99 over ``--runs`` answers, against the
issue's 5 ms target, and the worst answer: the highest of the distinct answers' own medians,
which is what an answer costs without the pauses of a busy machine (the p99 has them). The
reference rows, timed in the same run: the segment fallback (no boxes, what answers cost
today, near zero) and one ``np.median`` over a 160x120 map (the scale of a single pass over a
depth map; its p99 against its median shows how busy the machine was). Each row stops after 5 s whatever ``--runs`` says, so a run
stays under 30 s.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable

import numpy as np

from metamemory.backends.boxes import Box
from metamemory.camera import CameraModel, world_from_optical
from metamemory.localize.fuse import localize
from metamemory.localize.observe import FrameObservation
from metamemory.localize.triangulate import bearing_ray, triangulate
from metamemory.types import Pose

TARGET_MS = 5.0
ROW_BUDGET_S = 5.0
SIZES = ((80, 60), (120, 90), (160, 120))


def _view(rng: np.random.Generator, thing: np.ndarray, size: tuple[int, int]) -> tuple[Pose, CameraModel, Box]:
    """A pose 4-9 m from ``thing`` looking roughly at it, its camera and the thing's box."""
    cam = CameraModel.from_fov(*size, 60.0, mount_xyz=(0.1, 0.0, 1.1), mount_rpy=(0.0, math.radians(8.0), 0.0))
    a, dist = rng.uniform(0, 2 * math.pi), rng.uniform(4.0, 9.0)
    x, y = thing[0] + dist * math.cos(a), thing[1] + dist * math.sin(a)
    pose = Pose(x, y, 0.0, math.atan2(thing[1] - y, thing[0] - x) + rng.normal(0.0, 0.15))
    r, t = world_from_optical(cam, pose)
    p = r.T @ (np.array([thing[0], thing[1], 0.6]) - t)
    u, v = cam.fx * p[0] / p[2] + cam.cx, cam.fy * p[1] / p[2] + cam.cy
    hu, hv = 0.25 * cam.fx / p[2], 0.5 * cam.fy / p[2]  # a 0.5 m x 1 m thing
    box = Box(max(0.0, (u - hu) / cam.width), max(0.0, (v - hv) / cam.height),
              min(1.0, (u + hu) / cam.width), min(1.0, (v + hv) / cam.height), score=0.8)
    return pose, cam, box


def depth_answer(rng: np.random.Generator) -> list[FrameObservation]:
    thing = rng.uniform(-10, 10, 2)
    out = []
    for k in range(4):
        size = SIZES[int(rng.integers(len(SIZES)))]
        pose, cam, box = _view(rng, thing, size)
        w, h = size
        dmap = np.full((h, w), 12.0, np.float32)
        near = float(math.hypot(pose.x - thing[0], pose.y - thing[1]))
        dmap[int(box.y0 * h):int(math.ceil(box.y1 * h)), int(box.x0 * w):int(math.ceil(box.x1 * w))] = near
        dmap += rng.normal(0.0, 0.03, dmap.shape).astype(np.float32)
        dmap[rng.random(dmap.shape) < 0.1] = np.nan
        out.append(FrameObservation("rec-000001", k, pose, cam, [box], dmap))
    return out


def bearing_answer(rng: np.random.Generator) -> list[FrameObservation]:
    thing = rng.uniform(-10, 10, 2)
    out = []
    for k in range(int(rng.integers(8, 13))):
        pose, cam, box = _view(rng, thing, (640, 480))
        if k % 6 == 5:  # on something else
            shift = rng.choice([-0.2, 0.2])
            box = Box(box.x0 + shift, box.y0, box.x1 + shift, box.y1, score=box.score)
        else:
            jitter = rng.normal(0.0, math.radians(1.0)) * cam.fx / cam.width
            box = Box(box.x0 + jitter, box.y0, box.x1 + jitter, box.y1, score=box.score)
        out.append(FrameObservation(f"rec-{k // 4:06d}", k % 4, pose, cam, [box]))
    return out


def timed(calls: list[Callable[[], object]], runs: int) -> tuple[float, float, float, int]:
    """Median and p99 (ms) of ``runs`` calls cycling through ``calls``, and the worst call's own
    median (its cost without the scheduler's and the collector's pauses); stops after ROW_BUDGET_S."""
    for call in calls[:10]:  # warm caches and lazy imports
        call()
    times: list[list[float]] = [[] for _ in calls]
    stop = time.perf_counter() + ROW_BUDGET_S
    n = 0
    for i in range(runs):
        call = calls[i % len(calls)]
        t0 = time.perf_counter_ns()
        call()
        times[i % len(calls)].append((time.perf_counter_ns() - t0) / 1e6)
        n += 1
        if time.perf_counter() > stop:
            break
    flat = np.concatenate([np.array(t) for t in times if t])
    worst = max(float(np.median(t)) for t in times if t)
    return float(np.median(flat)), float(np.percentile(flat, 99)), worst, n


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=2000, help="answers timed per row (default 2000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic answers (default 0)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        sys.exit("localize: --runs must be at least 1")
    rng = np.random.default_rng(args.seed)
    n_cases = min(args.runs, 100)
    depth_cases = [depth_answer(rng) for _ in range(n_cases)]
    bearing_cases = [bearing_answer(rng) for _ in range(n_cases)]
    ray_cases = [[r for o in obs for b in o.boxes if (r := bearing_ray(o, b)) is not None] for obs in bearing_cases]
    bare = [[FrameObservation(o.record_id, o.frame, o.pose, o.camera, [], None) for o in obs] for obs in depth_cases]
    big = rng.uniform(1.0, 10.0, (120, 160)).astype(np.float32)

    methods = {"depth": 0, "triangulation": 0}
    for obs in depth_cases + bearing_cases:
        m = localize(obs, (0.0, 0.0)).method
        methods[m] = methods.get(m, 0) + 1
    rows = [
        ("back-projection (4 frames, 80x60-160x120 depth): localize()",
         [lambda obs=obs: localize(obs, (0.0, 0.0)) for obs in depth_cases], True),
        ("triangulation (8-12 frames, no depth): localize()",
         [lambda obs=obs: localize(obs, (0.0, 0.0)) for obs in bearing_cases], True),
        ("triangulation: triangulate() on the 8-12 rays alone",
         [lambda rays=rays: triangulate(rays) for rays in ray_cases], True),
        ("reference: segment fallback (no boxes): localize()",
         [lambda obs=obs: localize(obs, (0.0, 0.0)) for obs in bare], False),
        ("reference: one np.median over a 160x120 map", [lambda: np.median(big)], False),
    ]
    print(f"answers: {n_cases} distinct of each kind, methods chosen: {methods}")
    print(f"| step | runs | median (ms) | p99 (ms) | worst answer (ms) | target {TARGET_MS:.1f} ms |")
    print("|---|---|---|---|---|---|")
    for name, calls, judged in rows:
        med, p99, worst, n = timed(calls, args.runs)
        verdict = ("met" if p99 <= TARGET_MS else f"p99 over, worst answer {'met' if worst <= TARGET_MS else 'over'}"
                   ) if judged else "-"
        print(f"| {name} | {n} | {med:.3f} | {p99:.3f} | {worst:.3f} | {verdict} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
