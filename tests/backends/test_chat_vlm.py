"""The tasks ChatVLM derives from chat(): prompts in, parsed replies out."""

from __future__ import annotations

import pytest

from metamemory.backends import ChatVLM
from metamemory.errors import MalformedReplyError
from metamemory.types import MemoryRecord


class ReplayVLM(ChatVLM):
    provider = "replay"

    def __init__(self, *replies: str) -> None:
        super().__init__("test")
        self.replies = list(replies)
        self.prompts: list[tuple[str, int]] = []

    def chat(self, prompt, images, system=None):
        self.prompts.append((prompt, len(images)))
        return self.replies.pop(0)


RECORD = MemoryRecord(
    id="r-1",
    caption="a grey corridor with a fire extinguisher",
    embedding=None,
    time=0,
    start_time=0,
    end_time=1,
    x=0,
    y=0,
)
CANDIDATES = [
    {"label": "C1", "x": 1.0, "y": 2.0, "description": "kitchen"},
    {"label": "C2", "x": -4.0, "y": 0.5},
]


def test_verify_parses_json_wrapped_in_prose():
    vlm = ReplayVLM('Looking closely... {"present": false, "caption": "a grey corridor"} Hope that helps!')
    result = vlm.verify(None, RECORD, "fire extinguisher")
    assert result.present is False and result.caption == "a grey corridor"
    prompt, n_images = vlm.prompts[0]
    assert n_images == 0 and "fire extinguisher" in prompt and RECORD.caption in prompt


def test_verify_keeps_the_stored_caption_when_none_is_given():
    result = ReplayVLM('{"present": true}').verify(object(), RECORD, "door")
    assert result.present and result.caption == RECORD.caption


@pytest.mark.parametrize(
    "reply",
    ['{"caption": "no verdict"}', '{"present": "yes"}', "Yes, it is there.", '{"present": tru'],
)
def test_verify_rejects_replies_without_a_boolean_present(reply):
    with pytest.raises(MalformedReplyError):
        ReplayVLM(reply).verify(None, RECORD, "door")


def test_read_map_parses_the_label_and_lists_the_candidates():
    vlm = ReplayVLM('```json\n{"label": " C2 ", "reasoning": "on the way"}\n```')
    choice = vlm.read_map(object(), "nearest kitchen on my way?", CANDIDATES)
    assert choice.label == "C2" and choice.reasoning == "on the way"
    prompt, n_images = vlm.prompts[0]
    assert n_images == 1 and "nearest kitchen on my way?" in prompt
    assert "C1: (1.0, 2.0) kitchen\nC2: (-4.0, 0.5)" in prompt


@pytest.mark.parametrize("reply", ['{"label": "C3"}', '{"reasoning": "no label"}', "C1"])
def test_read_map_rejects_unknown_or_missing_labels(reply):
    with pytest.raises(MalformedReplyError):
        ReplayVLM(reply).read_map(object(), "q", CANDIDATES)
