"""The simulated VLM: drop rate, captions, verification and map reading on hand-made recordings."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from PIL import Image

from metamemory.backends.base import CaptionRequest
from metamemory.backends.registry import resolve
from metamemory.backends.sim import SeenObject, SimulatedVLM, Target, list_objects
from metamemory.errors import BackendError, RecordingError
from metamemory.sim.files import write_world
from metamemory.types import MemoryRecord

IMAGE = Image.new("RGB", (4, 4))


def write_recording(root: Path, world: dict, frames: list[dict]) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    write_world(root / "world.json", world)
    (root / "visibility.jsonl").write_text("".join(json.dumps(f) + "\n" for f in frames))
    return root


def request(index: int, start: float, end: float, rec: str = "rec") -> CaptionRequest:
    return CaptionRequest(None, f"{rec}-{index:06d}", start, end, (0.0, 0.0, 0.0))


def record(rid: str, start: float, end: float, caption: str = "", rec: str = "rec") -> MemoryRecord:
    return MemoryRecord(rid, caption, None, (start + end) / 2, start, end, 0.0, 0.0, recording_id=rec)


@pytest.fixture
def many_objects(tmp_path: Path) -> Path:
    """300 segments of 3 s, each seeing 5 objects of its own at assorted distances and sizes."""
    rng = random.Random(7)
    objects, frames = [], []
    for seg in range(300):
        ids = []
        for _ in range(5):
            oid = f"item{len(objects):04d}"
            objects.append({"id": oid, "kind": oid, "color": "red", "x": 0, "y": 0, "room": None,
                            "size": rng.choice([0.1, 0.3, 0.8, 2.0])})  # fmt: skip
            ids.append((oid, rng.uniform(0.5, 15.0)))
        for k in range(6):  # 2 frames/s
            visible = [{"id": oid, "distance": d + 0.3 * k} for oid, d in ids]
            frames.append({"timestamp": seg * 3 + 0.5 * k, "place": None, "visible": visible, "signs": []})
    world = {"seed": 0, "size": 10, "rooms": [], "objects": objects, "signs": []}
    return write_recording(tmp_path / "many", world, frames)


def measured_drop(vlm: SimulatedVLM, n_segments: int = 300) -> tuple[float, list[tuple[str, bool]]]:
    outcome = []
    for seg in range(n_segments):
        text = vlm.caption(request(seg, seg * 3, seg * 3 + 2.5))
        for i in range(seg * 5, seg * 5 + 5):
            outcome.append((f"item{i:04d}", f"red item{i:04d}" not in text))
    return sum(d for _, d in outcome) / len(outcome), outcome


@pytest.mark.parametrize("rate", [0.2, 0.5])
def test_measured_drop_rate_matches_parameter(many_objects: Path, rate: float) -> None:
    vlm = SimulatedVLM(drop_rate=rate, recordings=[many_objects])
    measured, _ = measured_drop(vlm)
    assert measured == pytest.approx(rate, abs=0.05)


def test_zero_drop_rate_keeps_everything(many_objects: Path) -> None:
    measured, _ = measured_drop(SimulatedVLM("sim:drop=0", recordings=[many_objects]))
    assert measured == 0.0


def test_far_and_small_objects_are_dropped_more(many_objects: Path) -> None:
    vlm = SimulatedVLM(drop_rate=0.4, recordings=[many_objects])
    _, outcome = measured_drop(vlm)
    world = json.loads((many_objects / "world.json").read_text())
    size = {o["id"]: o["size"] for o in world["objects"]}
    small = [d for oid, d in outcome if size[oid] <= 0.1]
    big = [d for oid, d in outcome if size[oid] >= 2.0]
    assert sum(small) / len(small) > sum(big) / len(big) + 0.15


CAMPUS = {
    "seed": 0,
    "size": 20,
    "rooms": [
        {"name": "Library", "type": "reading room", "polygon": [[0, 0], [10, 0], [10, 10], [0, 10]]},
        {"name": "Corridor 2", "type": "corridor", "polygon": [[10, 0], [30, 0], [30, 4], [10, 4]]},
    ],
    "objects": [
        {"id": "chair1", "kind": "chair", "color": "red", "x": 2, "y": 2, "room": "Library", "size": 0.8},
        {"id": "bin1", "kind": "trash bin", "color": "blue", "x": 4, "y": 2, "room": "Library", "size": 0.6},
        {"id": "sofa1", "kind": "sofa", "color": "green", "x": 6, "y": 8, "room": "Library", "size": 2.0},
        {"id": "cup1", "kind": "cup", "color": "white", "x": 20, "y": 2, "room": "Corridor 2", "size": 0.1},
    ],
    "signs": [{"text": "Gym", "x": 29, "y": 2, "room": "Corridor 2"}],
}
# t in [0, 3): the Library, chair + bin + sofa in view; t in [3, 6): the corridor, the cup and the Gym sign
CAMPUS_FRAMES = [
    {"timestamp": 0.0, "place": "Library", "visible": [{"id": "chair1", "distance": 2.0}], "signs": []},
    {"timestamp": 1.0, "place": "Library", "visible": [{"id": "bin1", "distance": 3.0},
                                                       {"id": "sofa1", "distance": 9.0}], "signs": []},
    {"timestamp": 2.0, "place": "Library", "visible": [{"id": "chair1", "distance": 1.0}], "signs": []},
    {"timestamp": 3.0, "place": "Corridor 2", "visible": [{"id": "cup1", "distance": 4.0}], "signs": ["Gym"]},
    {"timestamp": 4.0, "place": "Corridor 2", "visible": [], "signs": ["Gym"]},
]  # fmt: skip


@pytest.fixture
def campus(tmp_path: Path) -> Path:
    return write_recording(tmp_path / "campus", CAMPUS, CAMPUS_FRAMES)


def test_caption_names_place_signs_and_coloured_objects(campus: Path) -> None:
    vlm = SimulatedVLM(drop_rate=0.0, recordings=[campus])
    library = vlm.caption(request(0, 0.0, 2.9))
    assert "the Library reading room" in library
    for phrase in ("a red chair", "a blue trash bin", "a green sofa"):
        assert phrase in library
    corridor = vlm.caption(request(1, 3.0, 5.9))
    assert "a corridor" in corridor.lower() and "'Gym'" in corridor and "a white cup" in corridor
    assert "chair" not in corridor
    assert vlm.usage.calls == 2


def test_captions_are_deterministic_by_seed(many_objects: Path) -> None:
    def captions(seed: int) -> list[str]:
        vlm = resolve("vlm", "sim", recordings=[many_objects], seed=seed)
        return [vlm.caption(request(i, i * 3, i * 3 + 2.5)) for i in range(30)]

    assert captions(1) == captions(1)
    assert captions(1) != captions(2)


def test_verify_uses_full_visibility_with_colours_and_synonyms(campus: Path) -> None:
    vlm = SimulatedVLM(verify_error=0.0, recordings=[campus])
    lib = record("rec-000000", 0.0, 2.9, caption="A view of the Library reading room with a red chair.")
    assert vlm.verify(IMAGE, lib, "red chair").present
    assert vlm.verify(IMAGE, lib, "a green couch").present  # sofa, though the caption dropped it
    assert vlm.verify(IMAGE, lib, "trash can").present
    assert vlm.verify(IMAGE, lib, "blue garbage bin near the door").present
    assert not vlm.verify(IMAGE, lib, "blue chair").present  # colour mismatch
    assert not vlm.verify(IMAGE, lib, "white cup").present  # seen, but in another segment
    refined = vlm.verify(IMAGE, lib, "sofa").caption
    for phrase in ("a red chair", "a blue trash bin", "a green sofa"):
        assert phrase in refined
    corridor = record("rec-000001", 3.0, 5.9)
    assert vlm.verify(IMAGE, corridor, "mug").present
    assert not vlm.verify(IMAGE, corridor, "sofa").present


def test_verify_without_image_reads_only_the_caption(tmp_path: Path) -> None:
    vlm = SimulatedVLM(verify_error=0.0)  # no recordings needed: no ground truth is read
    rec = record("rec-000000", 0.0, 2.9, caption="A corridor with a red chair and a blue trash bin.")
    assert vlm.verify(None, rec, "red chair").present
    assert vlm.verify(None, rec, "chair").present
    assert vlm.verify(None, rec, "garbage can").present
    assert vlm.verify(None, rec, "blue bin").present
    assert not vlm.verify(None, rec, "blue chair").present
    assert not vlm.verify(None, rec, "red bin").present
    assert not vlm.verify(None, rec, "sofa").present
    assert vlm.verify(None, rec, "sofa").caption == rec.caption


def test_verify_error_rate(campus: Path) -> None:
    vlm = SimulatedVLM(verify_error=0.2, recordings=[campus])
    results = [vlm.verify(IMAGE, record(f"rec-{i:06d}", 0.0, 2.9), "red chair").present for i in range(600)]
    assert 1 - sum(results) / len(results) == pytest.approx(0.2, abs=0.05)
    again = [vlm.verify(IMAGE, record(f"rec-{i:06d}", 0.0, 2.9), "red chair").present for i in range(600)]
    assert again == results


@pytest.mark.parametrize("word", ["harp", "zyxwv", "spot", "Library piano", "the thing you mentioned"])
def test_verify_says_no_to_a_thing_it_has_no_notion_of(campus: Path, word: str) -> None:
    vlm = SimulatedVLM(verify_error=0.0, recordings=[campus])
    lib = record("rec-000000", 0.0, 2.9, caption="A view of the Library reading room with a red chair.")
    assert not vlm.verify(IMAGE, lib, word).present
    # with its error rate, a slip is as rare for an unknown word as for a known one
    slips = SimulatedVLM(verify_error=0.2, recordings=[campus])
    yes = [slips.verify(IMAGE, record(f"rec-{i:06d}", 0.0, 2.9), word).present for i in range(400)]
    assert sum(yes) / len(yes) == pytest.approx(0.2, abs=0.06)


def test_object_listing_groups_and_pluralises() -> None:
    seen = [
        SeenObject("a", "atm", "grey", 1, 1),
        SeenObject("b", "trash_bin", "green", 1, 1),
        SeenObject("c", "trash_bin", "green", 1, 2),
    ]
    seen += [
        SeenObject("d", "bookshelf", None, 1, 1),
        SeenObject("e", "bookshelf", None, 1, 1),
        SeenObject("f", "bench", "brown", 1, 1),
    ]
    assert list_objects(seen) == "a grey ATM, two green trash bins, two bookshelves and a brown bench"


def test_target_parsing() -> None:
    t = Target.parse("the blue plastic chairs near the window")
    assert (t.colour, t.core) == ("blue", ("plastic", "chair"))
    assert t.matches("chair", "Blue") and not t.matches("chair", "red")
    assert Target.parse("chair").matches("office chair", None)
    assert not Target.parse("coffee machine").matches("vending machine", None)
    assert Target.parse("grey couch").matches("sofa", "gray")
    assert not Target.parse("coffee machine").in_text("I see a vending machine.")
    assert Target.parse("plastic chair").in_text("I see a red chair.")
    assert not Target.parse("office chair").in_text("I see a red chair.")
    assert not Target.parse("chess table").matches("table", None)
    assert Target.parse("table").matches("chess table", None)
    assert Target.parse("cash machine").matches("atm", None)
    assert Target.parse("bookshelves").matches("shelf", None)
    assert Target.parse("two benches").matches("bench", None)


ROUTE_CANDIDATES = [
    {"label": "C1", "x": 0, "y": 0, "distance_to_path": 0.5, "detour": 6.0, "distance_from_start": 3.0,
     "bearing_from_start": 270.0, "direction": "west"},
    {"label": "C2", "x": 5, "y": 1, "distance_to_path": 1.0, "detour": 1.5, "distance_from_start": 12.0,
     "bearing_from_start": 90.0, "direction": "east"},
    {"label": "C3", "x": 9, "y": 9, "distance_to_path": 0.2, "detour": 1.5, "distance_from_start": 20.0,
     "bearing_from_start": 280.0, "direction": "west"},
    {"label": "C4", "x": 9, "y": 9, "distance_to_path": 3.0, "detour": 9.0, "distance_from_start": 8.0,
     "bearing_from_start": 275.0, "direction": "north-west"},
]  # fmt: skip


@pytest.mark.parametrize(
    ("question", "expected"),
    [
        ("Where is the trash bin on the route from the Library to the Gym?", "C3"),  # tie on detour
        ("I'm going from A to B. Where can I find a bin on my way?", "C3"),
        ("I am at [1.0, 2.0]. Where is the nearest trash bin?", "C1"),
        ("Which trash bin is closest to the Library?", "C1"),
        ("Where is the nearest trash bin east of the Library?", "C2"),
        ("Where is the nearest trash bin west of the Library?", "C1"),
        ("Where is the nearest trash bin north-west of the Library?", "C4"),
    ],
)
def test_read_map_picks_what_a_careful_reader_would(question: str, expected: str) -> None:
    vlm = SimulatedVLM(map_noise=0.0)
    choice = vlm.read_map(IMAGE, question, ROUTE_CANDIDATES)
    assert choice.label == expected and choice.reasoning


def test_read_map_direction_from_bearing_when_no_direction_given() -> None:
    cands = [{k: v for k, v in c.items() if k != "direction"} for c in ROUTE_CANDIDATES]
    vlm = SimulatedVLM(map_noise=0.0)
    assert vlm.read_map(IMAGE, "the nearest bin east of the gym?", cands).label == "C2"
    assert vlm.read_map(IMAGE, "the nearest bin west of the gym?", cands).label == "C1"


def test_read_map_noise_picks_the_second_best() -> None:
    assert SimulatedVLM(map_noise=1.0).read_map(IMAGE, "nearest bin?", ROUTE_CANDIDATES).label == "C4"
    vlm = SimulatedVLM(map_noise=0.3)
    picks = [
        vlm.read_map(IMAGE, f"Where is the nearest bin {i}?", ROUTE_CANDIDATES).label for i in range(500)
    ]
    assert picks.count("C4") / len(picks) == pytest.approx(0.3, abs=0.06)
    assert set(picks) == {"C1", "C4"}
    with pytest.raises(BackendError, match="no candidates"):
        vlm.read_map(IMAGE, "nearest bin?", [])


def test_registry_options_and_model_string(campus: Path) -> None:
    vlm = resolve("vlm", "sim:drop=0.4,noise=0.2,seed=3", recordings=[campus], base_url="ignored", timeout=5)
    assert isinstance(vlm, SimulatedVLM)
    assert (vlm.drop_rate, vlm.map_noise, vlm.seed, vlm.verify_error) == (0.4, 0.2, 3, 0.05)
    assert resolve("vlm", "sim").drop_rate == 0.3
    assert resolve("vlm", "sim:drop=0.4", drop_rate=0.1).drop_rate == 0.1  # keyword wins
    assert resolve("vlm", "sim", world_dir=campus).caption(request(1, 3.0, 5.9))
    with pytest.raises(BackendError, match="cannot read"):
        resolve("vlm", "sim:dorp=0.4")
    with pytest.raises(BackendError, match=r"drop_rate must be in \[0, 1\]"):
        resolve("vlm", "sim", drop_rate=1.5)


def test_errors_name_the_problem(tmp_path: Path, campus: Path) -> None:
    with pytest.raises(BackendError, match="recordings="):
        SimulatedVLM().caption(request(0, 0, 1))
    with pytest.raises(RecordingError, match=r"world.json is missing"):
        SimulatedVLM(recordings=[tmp_path / "empty"]).caption(request(0, 0, 1))
    broken = write_recording(
        tmp_path / "broken", CAMPUS, [{"timestamp": 0, "visible": [{"id": "ghost", "distance": 1}]}]
    )
    with pytest.raises(RecordingError, match=r"visibility.jsonl:1: .*ghost"):
        SimulatedVLM(recordings=[broken]).caption(request(0, 0, 1))
    with pytest.raises(RecordingError, match=r"no frame near t=\[50.000, 52.000\]"):
        SimulatedVLM(recordings=[campus]).caption(request(0, 50, 52))
    old = write_recording(tmp_path / "old", CAMPUS, CAMPUS_FRAMES)
    (old / "world.json").write_text(json.dumps({**CAMPUS, "version": 0}))  # the version is checked
    with pytest.raises(RecordingError, match=r"unknown world.json version 0.*regenerate"):
        SimulatedVLM(recordings=[old]).caption(request(0, 0, 1))


def test_several_recordings_by_id_or_by_time(tmp_path: Path) -> None:
    later = [dict(f, timestamp=f["timestamp"] + 100) for f in CAMPUS_FRAMES]
    a = write_recording(tmp_path / "a", CAMPUS, CAMPUS_FRAMES[:3])
    b = write_recording(tmp_path / "b", CAMPUS, later[3:])
    vlm = SimulatedVLM(drop_rate=0.0, recordings=[a, b])
    assert "cup" in vlm.caption(request(0, 103.0, 105.9, rec="x"))
    assert "chair" in vlm.caption(request(0, 0.0, 2.9, rec="x"))
    by_id = SimulatedVLM(
        drop_rate=0.0, recordings={"ra": a, "rb": write_recording(tmp_path / "c", CAMPUS, CAMPUS_FRAMES[3:])}
    )
    assert "cup" in by_id.caption(request(0, 3.0, 5.9, rec="rb"))
    assert "cup" not in by_id.caption(request(0, 3.0, 5.9, rec="ra"))  # nearest frame of ra: the Library


def test_named_signs_and_places_are_recognised_only_by_name() -> None:
    from metamemory.backends.sim import names_in

    assert names_in("the sign that reads 'Room 335'", ["Room 335", "Gym"], whole=True)
    assert not names_in("the sign that reads 'Room 336'", ["Room 335"], whole=True)
    assert names_in("Cafeteria Restroom", ["Cafeteria Restroom"], whole=True)
    assert not names_in("blue chair", ["Blue"], whole=True)  # not name-like: objects go by kind
    assert names_in("Room 423", ["A corridor. A sign reads 'Room 423'."])
    assert not names_in("Room 423", ["A corridor. A sign reads 'Room 424'."])
