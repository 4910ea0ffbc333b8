"""The grounding task: ChatVLM.ground over the OpenAI-compatible wire, and ScriptedVLM.ground."""

from __future__ import annotations

import base64
import io
import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from PIL import Image

from metamemory.backends.base import FrameView, GroundingRequest
from metamemory.backends.boxes import Box
from metamemory.backends.fake import ScriptedFailure, ScriptedVLM
from metamemory.backends.openai_compat import OpenAIVLM
from metamemory.errors import BackendError, MalformedReplyError
from metamemory.types import MemoryRecord, Pose


@pytest.fixture(autouse=True)
def _no_user_endpoint(monkeypatch):
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)


RECORD = MemoryRecord(
    id="r-000007", caption="a kitchen", embedding=None, time=1.0, start_time=0.0, end_time=3.0, x=1.0, y=2.0
)


def request_for(images: list[Image.Image | None], target: str = "red mug") -> GroundingRequest:
    frames = [FrameView(timestamp=float(i), pose=Pose(x=1.0, y=2.0, yaw=0.1 * i)) for i in range(len(images))]
    return GroundingRequest(target=target, images=images, record=RECORD, frames=frames)


def chat_reply(content: str) -> dict[str, Any]:
    return {
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}}],
        "usage": {"prompt_tokens": 100, "completion_tokens": 20},
    }


class Server:
    """Answers chat completions with ``replies`` in order, keeping every request body."""

    def __init__(self, *replies: str) -> None:
        self._replies: Iterator[str] = iter(replies)
        self.bodies: list[dict[str, Any]] = []
        self.transport = httpx.MockTransport(self._handle)

    def _handle(self, request: httpx.Request) -> httpx.Response:
        assert request.url.path.endswith("/chat/completions")
        self.bodies.append(json.loads(request.content))
        return httpx.Response(200, json=chat_reply(next(self._replies)))


def vlm_for(server: Server) -> OpenAIVLM:
    return OpenAIVLM("Qwen/Qwen2.5-VL-7B-Instruct", provider="vllm", transport=server.transport)


def sent_image(part: dict[str, Any]) -> Image.Image:
    url = part["image_url"]["url"]
    prefix = "data:image/jpeg;base64,"
    assert url.startswith(prefix)
    return Image.open(io.BytesIO(base64.b64decode(url[len(prefix) :])))


def test_one_request_per_available_image_naming_the_target_and_parsing_pixels():
    server = Server(
        '```json\n[\n\t{"bbox_2d": [64, 48, 320, 240], "label": "red mug"}\n]\n```',
        "```json\n[]\n```",
    )
    vlm = vlm_for(server)
    green = Image.new("RGB", (640, 480), (20, 200, 20))
    blue = Image.new("RGB", (320, 240), (20, 20, 200))

    boxes = vlm.ground(request_for([green, None, blue]))

    assert len(server.bodies) == 2  # the missing frame costs no call
    assert boxes[0] == [Box(0.1, 0.1, 0.5, 0.5, label="red mug")]
    assert boxes[1] == [] and boxes[2] == []
    for body, image in zip(server.bodies, (green, blue), strict=True):
        assert body["model"] == "Qwen/Qwen2.5-VL-7B-Instruct"
        (message,) = body["messages"]
        text_part, image_part = message["content"]
        assert text_part["type"] == "text"
        assert "Locate every red mug" in text_part["text"] and "bbox_2d" in text_part["text"]
        assert f"{image.width}x{image.height}" in text_part["text"]
        decoded = sent_image(image_part)
        assert decoded.size == image.size  # sent at its own size: the boxes are in its pixels
        assert decoded.convert("RGB").getpixel((5, 5)) == pytest.approx(image.getpixel((5, 5)), abs=12)
    assert vlm.usage.calls == 2 and vlm.usage.prompt_tokens == 200


def test_several_boxes_of_other_shapes_and_the_target_as_default_label():
    server = Server("<|box_start|>(100,200),(500,600)<|box_end|><|box_start|>(600,100),(900,400)<|box_end|>")
    boxes = vlm_for(server).ground(request_for([Image.new("RGB", (64, 48))], target="chair"))
    assert boxes == [[Box(0.1, 0.2, 0.5, 0.6, label="chair"), Box(0.6, 0.1, 0.9, 0.4, label="chair")]]


def test_no_images_means_no_calls():
    server = Server()
    assert vlm_for(server).ground(request_for([None, None])) == [[], []]
    assert server.bodies == []


def test_malformed_reply_raises_naming_the_model_frame_and_reply():
    server = Server("[]", "The red mug sits on the counter, left of the sink.")
    vlm = vlm_for(server)
    with pytest.raises(MalformedReplyError) as info:
        vlm.ground(request_for([Image.new("RGB", (32, 32)), Image.new("RGB", (32, 32))]))
    message = str(info.value)
    assert message.startswith("vllm:Qwen/Qwen2.5-VL-7B-Instruct grounding 'red mug' in frame 1 of r-000007")
    assert "The red mug sits on the counter" in message


def test_request_needs_one_frame_view_per_image():
    with pytest.raises(ValueError, match="2 images but 1 frames"):
        GroundingRequest(target="x", images=[None, None], record=RECORD, frames=[FrameView(0.0, Pose(0, 0))])


def test_scripted_grounding_defaults_to_no_boxes_and_records_the_call():
    vlm = ScriptedVLM()
    request = request_for([Image.new("RGB", (8, 8)), None, Image.new("RGB", (8, 8))])
    assert vlm.ground(request) == [[], [], []]
    assert vlm.calls == [("ground", {"request": request})]
    assert vlm.usage.calls == 2  # one per available image, as a real VLM pays


def test_scripted_grounding_by_record_id_returns_copies():
    box = Box(0.1, 0.2, 0.3, 0.4, label="red mug")
    vlm = ScriptedVLM(boxes={RECORD.id: [[box], []]})
    request = request_for([None, None])
    first = vlm.ground(request)
    assert first == [[box], []]
    first[0].clear()
    assert vlm.ground(request) == [[box], []]
    other = GroundingRequest(
        target="x",
        images=[None],
        record=MemoryRecord("r-other", "", None, 0, 0, 0, 0, 0),
        frames=[FrameView(0.0, Pose(0, 0))],
    )
    assert vlm.ground(other) == [[]]


def test_scripted_grounding_by_callable_and_its_length_check():
    def script(request: GroundingRequest) -> list[list[Box]]:
        return [[Box(0.0, 0.0, f.timestamp / 10 + 0.1, 0.5, label=request.target)] for f in request.frames]

    boxes = ScriptedVLM(boxes=script).ground(request_for([None, None], target="door"))
    assert boxes == [[Box(0.0, 0.0, 0.1, 0.5, label="door")], [Box(0.0, 0.0, 0.2, 0.5, label="door")]]
    with pytest.raises(BackendError, match="give 1 frames, the request has 2 images"):
        ScriptedVLM(boxes=lambda request: [[]]).ground(request_for([None, None]))


def test_scripted_grounding_fails_when_told_to():
    vlm = ScriptedVLM(fail_times=1)
    with pytest.raises(ScriptedFailure):
        vlm.ground(request_for([None]))
    assert vlm.ground(request_for([None])) == [[]]
