"""parse_grounding_reply on the reply shapes grounding VLMs really give, for a 640x480 frame."""

from __future__ import annotations

import contextlib
import time

import pytest

from metamemory.backends.boxes import Box, parse_grounding_reply
from metamemory.errors import MalformedReplyError

W, H = 640, 480


def corners(boxes: list[Box]) -> list[tuple[float, float, float, float]]:
    return [tuple(round(v, 4) for v in (b.x0, b.y0, b.x1, b.y1)) for b in boxes]  # type: ignore[misc]


def test_qwen25_fenced_json_in_absolute_pixels_with_several_boxes():
    reply = (
        "```json\n[\n"
        '\t{"bbox_2d": [64, 48, 320, 240], "label": "red chair"},\n'
        '\t{"bbox_2d": [400, 120, 600, 480], "label": "red chair"}\n'
        "]\n```"
    )
    boxes = parse_grounding_reply(reply, W, H)
    assert corners(boxes) == [(0.1, 0.1, 0.5, 0.5), (0.625, 0.25, 0.9375, 1.0)]
    assert [b.label for b in boxes] == ["red chair", "red chair"]


def test_qwen25_pixels_of_its_resized_input_just_past_the_edge_stay_pixels():
    # Qwen2.5-VL sees 640x480 as 644x476 (sides rounded to 28): a box may end at x=644
    boxes = parse_grounding_reply('[{"bbox_2d": [320, 240, 644, 470], "label": "door"}]', W, H)
    assert corners(boxes) == [(0.5, 0.5, 1.0, round(470 / 480, 4))]


def test_qwen2_box_tokens_on_the_0_1000_grid():
    reply = (
        "<|object_ref_start|>the red chair<|object_ref_end|><|box_start|>(100,200),(500,600)<|box_end|>"
        "<|box_start|>(600,100),(900,400)<|box_end|>"
    )
    boxes = parse_grounding_reply(reply, W, H)
    assert corners(boxes) == [(0.1, 0.2, 0.5, 0.6), (0.6, 0.1, 0.9, 0.4)]
    assert [b.label for b in boxes] == ["the red chair", "the red chair"]


def test_qwen2_reply_with_special_tokens_stripped_by_the_server_keeps_the_0_1000_grid():
    # values below the image size: only the format says it is the 0-1000 grid, not pixels
    assert corners(parse_grounding_reply("the red chair(100,200),(500,400)", W, H)) == [(0.1, 0.2, 0.5, 0.4)]


def test_qwen_vl_ref_and_box_tags():
    reply = "<ref>cup</ref><box>(10,20),(300,400)</box> and <ref>mug</ref><box>(500,500),(600,600)</box>"
    boxes = parse_grounding_reply(reply, W, H)
    assert [(b.label, *corners([b])[0]) for b in boxes] == [
        ("cup", 0.01, 0.02, 0.3, 0.4),
        ("mug", 0.5, 0.5, 0.6, 0.6),
    ]


def test_gemini_box_2d_is_ymin_xmin_ymax_xmax_on_0_1000():
    reply = '```json\n[\n  {"box_2d": [100, 200, 500, 600], "label": "chair"}\n]\n```'
    assert corners(parse_grounding_reply(reply, W, H)) == [(0.2, 0.1, 0.6, 0.5)]


def test_normalised_floats_with_score():
    boxes = parse_grounding_reply('[{"bbox": [0.1, 0.2, 0.5, 0.6], "label": "plant", "score": 0.83}]', W, H)
    assert corners(boxes) == [(0.1, 0.2, 0.5, 0.6)] and boxes[0].score == 0.83


def test_values_beyond_the_image_but_within_1000_are_the_0_1000_grid():
    assert corners(parse_grounding_reply('[{"bbox_2d": [600, 400, 900, 700]}]', W, H)) == [
        (0.6, 0.4, 0.9, 0.7)
    ]


@pytest.mark.parametrize(
    "reply",
    [
        '{"boxes": [{"bbox_2d": [64, 48, 320, 240], "label": "cup"}]}',
        '{"objects": [{"bbox_2d": [64, 48, 320, 240], "label": "cup"}]}',
        '{"result": {"detections": [{"x1": 64, "y1": 48, "x2": 320, "y2": 240, "label": "cup"}]}}',
        '{"label": "cup", "boxes": [[64, 48, 320, 240]]}',
        '{"bbox_2d": [64, 48, 320, 240], "label": "cup"}',
        "[{'bbox_2d': [64, 48, 320, 240], 'label': 'cup'}]",  # Python quotes: not JSON
    ],
)
def test_wrapped_and_single_object_shapes(reply):
    boxes = parse_grounding_reply(reply, W, H)
    assert corners(boxes) == [(0.1, 0.1, 0.5, 0.5)] and boxes[0].label == "cup"


def test_bare_box_list_and_list_of_boxes():
    assert corners(parse_grounding_reply("[64, 48, 320, 240]", W, H)) == [(0.1, 0.1, 0.5, 0.5)]
    assert corners(parse_grounding_reply("[[64, 48, 320, 240], [0, 0, 64, 48]]", W, H)) == [
        (0.1, 0.1, 0.5, 0.5),
        (0.0, 0.0, 0.1, 0.1),
    ]


def test_prose_around_the_json_and_brackets_in_the_prose():
    reply = (
        "Sure [as requested]! I found the mug:\n"
        '{"bbox_2d": [320, 240, 640, 480], "label": "mug"}\n'
        "Let me know if you need anything else."
    )
    assert corners(parse_grounding_reply(reply, W, H)) == [(0.5, 0.5, 1.0, 1.0)]


def test_reply_cut_off_mid_list_keeps_the_complete_boxes():
    reply = '```json\n[\n  {"bbox_2d": [64, 48, 320, 240], "label": "a"},\n  {"bbox_2d": [5, 6'
    boxes = parse_grounding_reply(reply, W, H)
    assert corners(boxes) == [(0.1, 0.1, 0.5, 0.5)] and boxes[0].label == "a"


@pytest.mark.parametrize(
    "reply",
    [
        "[]",
        "```json\n[]\n```",
        "None",
        "not found",
        "There is no red chair in this image.",
        "I cannot find a red chair in the picture.",
        '{"present": false}',
        '{"boxes": []}',
        "null",
    ],
)
def test_replies_saying_the_target_is_absent_give_no_boxes(reply):
    assert parse_grounding_reply(reply, W, H) == []


def test_reversed_corners_are_swapped():
    assert corners(parse_grounding_reply('[{"bbox_2d": [320, 240, 64, 48]}]', W, H)) == [(0.1, 0.1, 0.5, 0.5)]


def test_boxes_are_clamped_to_the_image():
    boxes = parse_grounding_reply('[{"bbox_2d": [-30, -10, 2000, 240]}]', W, H)
    assert corners(boxes) == [(0.0, 0.0, 1.0, 0.5)]
    assert corners(parse_grounding_reply('[{"bbox": [-0.02, 0.5, 1.03, 1.04]}]', W, H)) == [
        (0.0, 0.5, 1.0, 1.0)
    ]


def test_degenerate_and_non_finite_boxes_are_dropped():
    reply = (
        '[{"bbox_2d": [10, 10, 10, 200]}, {"bbox_2d": [1500, 10, 1900, 200]}, {"bbox_2d": [NaN, 1, 2, 3]},'
        ' {"bbox_2d": [64, 48, 320, 240], "label": "kept"}]'
    )
    # zero width; wholly right of the 640-px image (pixels: past 1000), clamped to zero width; NaN
    boxes = parse_grounding_reply(reply, W, H)
    assert corners(boxes) == [(0.1, 0.1, 0.5, 0.5)] and boxes[0].label == "kept"


def test_a_box_without_a_fixed_grid_takes_the_scale_of_the_whole_reply():
    # one box past the image makes the reply 0-1000, so the small box is 0-1000 too, not pixels
    reply = '[{"bbox_2d": [10, 10, 50, 50]}, {"bbox_2d": [500, 500, 900, 900]}]'
    assert corners(parse_grounding_reply(reply, W, H)) == [(0.01, 0.01, 0.05, 0.05), (0.5, 0.5, 0.9, 0.9)]


@pytest.mark.parametrize(
    "reply",
    [
        "The red chair is on the left, next to the window.",
        '{"caption": "a corridor"}',
        '[{"label": "chair"}]',
        "",
    ],
)
def test_unreadable_replies_raise_quoting_the_reply(reply):
    with pytest.raises(MalformedReplyError, match="grounding reply holds no boxes") as info:
        parse_grounding_reply(reply, W, H, who="vllm:qwen")
    assert str(info.value).startswith("vllm:qwen: ")
    assert repr(reply[:20])[1:-1] in str(info.value)


def test_long_unreadable_reply_is_quoted_clipped():
    reply = "The chair is on the left. " * 10_000
    with pytest.raises(MalformedReplyError) as info:
        parse_grounding_reply(reply, W, H)
    assert len(str(info.value)) < 600 and f"({len(reply)} characters in all)" in str(info.value)


def test_json_nested_absurdly_deep_is_refused_cleanly():
    reply = "Not found. " + "[" * 100_000 + "]" * 100_000
    with pytest.raises(MalformedReplyError, match="nested too deeply"):
        parse_grounding_reply(reply, W, H)


@pytest.mark.parametrize(
    "reply",
    [
        "(" * 1_000_000,
        '"bbox_2d": [1, 2, 3' * 100_000,
        "```" * 300_000,
        "<|object_ref_start|>a<|object_ref_end|><|box_start|>(1,2),(30,40)<|box_end|>" * 20_000,
    ],
)
def test_hostile_replies_are_read_in_linear_time(reply):
    start = time.perf_counter()
    with contextlib.suppress(MalformedReplyError):
        parse_grounding_reply(reply, W, H)
    assert time.perf_counter() - start < 5.0


def test_image_size_must_be_positive():
    with pytest.raises(ValueError):
        parse_grounding_reply("[]", 0, 480)
