"""Pins the simulated outputs: the same world and seeds give the same questions, captions,
verifications and map readings as when ``golden/small-3.json`` was written.

The recording is simulated without rendering (the sensor gives each frame's visibility; only the
pixels are skipped), so this runs in seconds; the golden file was written by the code before
``backends/sim.py`` was split, so the split is pinned to change nothing. A deliberate change to the simulation regenerates
the file with ``METAMEMORY_REGEN_GOLDEN=1 pytest tests/sim/test_sim_golden.py`` and says why in
its commit; any other difference is a regression.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from recording_fixtures import write_unrendered_world

GOLDEN = Path(__file__).parent / "golden" / "small-3.json"
TARGETS = (
    "red chair",
    "trash can",
    "the Library",
    "vending machine",
    "blue sofa",
    "potted plant",
    "Room 101",
)
QUESTIONS = (
    "Where is the nearest bin west of the Gym?",
    "Where is the cup on the route from the Library to the Gym?",
    "Where is the closest chair?",
    "Which bench is closest to the Library on its north-east side?",
    "Head south to the cafe",
)


def simulated_outputs(root: Path) -> dict:
    """Everything the sim perception and the question generator say about small campus 3."""
    from PIL import Image

    from metamemory.backends.base import CaptionRequest
    from metamemory.backends.registry import resolve
    from metamemory.sim.files import iter_visibility, load_world
    from metamemory.sim.questions import generate_questions
    from metamemory.types import MemoryRecord

    write_unrendered_world(root, "small", 3, frames=False)
    stamps = [frame["timestamp"] for _, frame in iter_visibility(root)]
    # 3-s segments as the build makes them: time bins from the first frame
    bins: dict[int, list[float]] = {}
    for t in stamps:
        bins.setdefault(math.floor((t - stamps[0]) / 3.0), []).append(t)
    segments = [(f"rec-{i:06d}", ts[0], ts[-1]) for i, ts in sorted(bins.items())]

    out: dict = {"questions": generate_questions(load_world(root), n_per_category=15, seed=3), "captions": {}}
    for drop in (0.0, 0.3, 0.6):
        vlm = resolve("vlm", "sim", recordings={"rec": root}, drop_rate=drop, seed=2)
        out["captions"][str(drop)] = [
            vlm.caption(CaptionRequest(None, sid, s, e, (0.0, 0.0, 0.0))) for sid, s, e in segments
        ]
    vlm = resolve("vlm", "sim", recordings={"rec": root}, seed=4)
    image = Image.new("RGB", (4, 4))
    out["verify"] = []
    for k, (sid, s, e) in enumerate(segments[::6]):
        record = MemoryRecord(sid, out["captions"]["0.3"][6 * k], None, (s + e) / 2, s, e, 0.0, 0.0,
                              recording_id="rec")  # fmt: skip
        for target in TARGETS:
            seen, read = vlm.verify(image, record, target), vlm.verify(None, record, target)
            out["verify"].append([sid, target, seen.present, seen.caption, read.present])
    candidates = [
        {"label": f"C{i}", "distance_from_start": 10.0 - i, "bearing_from_start": 40.0 * i,
         "detour": float((i * 7) % 5), "distance_to_path": float(i % 3), "score": 0.1 * i}
        for i in range(6)
    ]  # fmt: skip
    out["maps"] = [[q, (m := vlm.read_map(image, q, candidates)).label, m.reasoning] for q in QUESTIONS]
    return out


def test_simulated_outputs_match_the_golden_file(tmp_path):
    got = json.loads(json.dumps(simulated_outputs(tmp_path)))  # tuples -> lists, as stored
    if os.environ.get("METAMEMORY_REGEN_GOLDEN"):
        GOLDEN.write_text(json.dumps(got, indent=1) + "\n")
    want = json.loads(GOLDEN.read_text())
    assert len(got["captions"]["0.3"]) > 80 and len(got["verify"]) > 50
    assert any(v[2] for v in got["verify"]) and not all(v[2] for v in got["verify"])
    for key in ("questions", "captions", "verify", "maps"):
        assert got[key] == want[key], f"simulated {key} changed"


@pytest.mark.parametrize("drop", ["0.0", "0.6"])
def test_the_golden_captions_drop_what_the_rate_says(drop):
    """The pinned captions are not degenerate: more dropped at 0.6 than at 0.0."""
    captions = json.loads(GOLDEN.read_text())["captions"]
    words = sum(len(c.split()) for c in captions[drop])
    assert (words < sum(len(c.split()) for c in captions["0.0"])) == (drop == "0.6")
