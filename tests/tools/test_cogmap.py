"""The cognitive-map renderer: what it draws and what it refuses."""

from __future__ import annotations

import re

import numpy as np
import pytest
from PIL import Image

from metamemory.errors import MetamemoryError
from metamemory.tools.cogmap import CognitiveMapError, _scale_length, render_cognitive_map
from metamemory.topomap import TopoMap


def corridor():
    x = np.arange(0, 40.0, 0.5)
    return np.c_[x, 0.2 * np.sin(x)]


def count_colour(img, rgb, tol=40):
    a = np.asarray(img).astype(int)
    return int((np.abs(a - np.array(rgb)).sum(axis=2) < tol).sum())


def test_map_draws_every_marker_label_north_scale_and_route_length(tmp_path):
    bg = corridor()
    tm = TopoMap.build([str(i) for i in range(len(bg))], bg, np.arange(len(bg), dtype=float))
    route = tm.shortest_path((0, 0), (39.5, 0.2 * np.sin(39.5)))
    m = render_cognitive_map(
        bg,
        [route],
        starts=[("S1", 0.0, 0.0)],
        ends=[("E1", 39.5, 0.0)],
        candidates=[("C1", 12.34, -4.0), ("C2", 12.8, -3.5), ("", 30.0, 2.0)],
        title="Where is the vending machine on the route?",
        size_px=600,
    )
    for want in ["S1 (0.0, 0.0)", "E1 (39.5, 0.0)", "C1 (12.3, -4.0)", "C2 (12.8, -3.5)", "C3 (30.0, 2.0)"]:
        assert want in m.labels
    assert "N" in m.labels
    scale = [t for t in m.labels if re.fullmatch(r"\d+(\.\d+)? m", t)]
    assert len(scale) == 1
    assert f"route 1: {route.length:.1f} m" in m.labels
    assert "Where is the vending machine on the route?" in m.labels
    assert not any(t.startswith("direction") for t in m.labels)
    assert m.image.mode == "RGB" and m.image.size == (600, 600)
    assert count_colour(m.image, (230, 25, 75)) > 300  # the route polyline (first route colour)
    assert count_colour(m.image, (44, 160, 44)) > 30  # the start marker
    m.save(tmp_path / "map.png")
    assert Image.open(tmp_path / "map.png").size == (600, 600)
    assert m.png_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_direction_indicator_is_drawn_and_named():
    plain = render_cognitive_map(corridor(), [], [("S1", 20.0, 0.0)], [], [("C1", 5.0, 0.0)])
    m = render_cognitive_map(
        corridor(), [], [("S1", 20.0, 0.0)], [], [("C1", 5.0, 0.0)], direction="South West"
    )
    assert "south-west" in m.labels and "direction: south-west" in m.labels
    green_dash = count_colour(m.image, (44, 160, 44)) - count_colour(plain.image, (44, 160, 44))
    assert green_dash > 50


def test_large_background_is_subsampled_and_still_renders():
    rng = np.random.default_rng(0)
    bg = rng.uniform(-500, 500, (200_000, 3))
    m = render_cognitive_map(bg, [], [], [], [], size_px=400)  # framed on the background
    assert "memory positions" in m.labels
    # 200k dots would grey the whole plot; the <= 5000 drawn cover a small part of it.
    grey = count_colour(m.image, (176, 176, 176), tol=60)
    assert 1000 < grey < 400 * 400 // 4


def test_routes_accept_dicts_and_list_lengths_in_legend():
    routes = [
        {"waypoints": [(0, 0), (10, 0)], "length": 10.0},
        {"waypoints": [(0, 0), (0, 7.5)], "length": 7.5},
    ]
    m = render_cognitive_map(np.zeros((0, 2)), routes, [("S1", 0, 0)], [("E1", 10, 0), ("E2", 0, 7.5)], [])
    assert "route 1: 10.0 m" in m.labels and "route 2: 7.5 m" in m.labels


def test_scale_bar_is_a_round_number():
    assert _scale_length(78.0) == 10.0
    assert _scale_length(1000.0) == 200.0
    assert _scale_length(26.0) == 5.0
    assert _scale_length(7.0) == 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"direction": "up"}, "unknown direction"),
        ({"candidates": [("C1", "x", 2)]}, "candidate #0"),
        ({"candidates": [(1.0, 2.0)]}, "candidate #0"),
        ({"routes": [{"waypoints": [], "length": 1}]}, "route #0"),
        ({"size_px": 50}, "size_px"),
        ({"background": np.zeros((3, 5))}, "background"),
    ],
)
def test_bad_input_raises(kwargs, match):
    args = {"background": corridor(), "routes": [], "starts": [], "ends": [], "candidates": []}
    args.update(kwargs)
    with pytest.raises(CognitiveMapError, match=match) as e:
        render_cognitive_map(**args)
    assert isinstance(e.value, MetamemoryError)


def test_an_answers_map_marks_the_candidate_it_chose():
    from types import SimpleNamespace

    from metamemory.tools.cogmap import answer_map, deferred_cognitive_map

    args = dict(background=corridor(), routes=[], starts=[("S1", 0.0, 0.0)], ends=[],
                candidates=[("C1", 12.0, -4.0), ("C2", 30.0, 2.0)], size_px=400)  # fmt: skip
    plain = deferred_cognitive_map(**args)
    assert plain.image.size == (400, 400)  # drawn (as a VLM reading it would), and still markable after
    answer = SimpleNamespace(cognitive_map=plain, seen_from=(30.0, 2.0, 0.0), position=(31.0, 2.5))
    marked = answer_map(answer)
    assert "chosen (30.0, 2.0)" in marked.labels and "chosen" not in " ".join(plain.labels)
    amber = (255, 191, 0)
    assert count_colour(marked.image, amber) > 100 and count_colour(plain.image, amber) == 0
    assert answer_map(SimpleNamespace(cognitive_map=None, seen_from=None, position=None)) is None
