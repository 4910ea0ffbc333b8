from __future__ import annotations

import pytest
from PIL import Image

from metamemory.building.tiling import load_tile_frames, pick_evenly, save_jpeg, tile_images
from metamemory.errors import UnreadableFrameError
from metamemory.types import Frame, Pose

COLOURS = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0), (0, 255, 255), (255, 0, 255), (9, 9, 9)]


def _frame(i, bad=False):
    def load():
        if bad:
            raise UnreadableFrameError(f"frame {i} is corrupt")
        return Image.new("RGB", (32, 24), COLOURS[i])

    return Frame(float(i), Pose(0, 0), load, source=f"frame{i}")


def test_pick_evenly_spreads_and_includes_ends():
    assert pick_evenly(7) == [0, 2, 4, 6]
    assert pick_evenly(4) == [0, 1, 2, 3]
    assert pick_evenly(2) == [0, 0, 1, 1]
    assert pick_evenly(1) == [0, 0, 0, 0]
    assert pick_evenly(0) == []


def test_tile_places_frames_row_major_in_time_order():
    images = [Image.new("RGB", (32, 24), c) for c in COLOURS[:4]]
    tile = tile_images(images)
    assert tile.size == (64, 48)
    assert tile.getpixel((5, 5)) == COLOURS[0]
    assert tile.getpixel((40, 5)) == COLOURS[1]
    assert tile.getpixel((5, 30)) == COLOURS[2]
    assert tile.getpixel((40, 30)) == COLOURS[3]


def test_tile_resizes_mismatched_frames():
    images = [Image.new("RGB", (32, 24), COLOURS[0]), Image.new("RGB", (10, 10), COLOURS[1])]
    tile = tile_images(images)
    assert tile.size == (64, 48)
    assert tile.getpixel((63, 0)) == COLOURS[1]


def test_unreadable_frame_is_replaced_by_a_neighbour_and_counted():
    frames = [_frame(i, bad=(i == 2)) for i in range(7)]  # evenly picks 0,2,4,6; 2 is bad
    images, failed = load_tile_frames(frames)
    assert failed == 1
    assert [im.getpixel((0, 0)) for im in images] == [COLOURS[0], COLOURS[3], COLOURS[4], COLOURS[6]]


def test_all_frames_unreadable_gives_no_images():
    images, failed = load_tile_frames([_frame(i, bad=True) for i in range(3)])
    assert images == [] and failed == 3


def test_save_jpeg_is_readable_and_leaves_no_temp_files(tmp_path):
    path = tmp_path / "images" / "a.jpg"
    save_jpeg(tile_images([Image.new("RGB", (32, 24), COLOURS[0])]), path)
    assert Image.open(path).size == (64, 48)
    assert [p.name for p in path.parent.iterdir()] == ["a.jpg"]


def test_tile_of_nothing_is_an_error():
    with pytest.raises(ValueError):
        tile_images([])
