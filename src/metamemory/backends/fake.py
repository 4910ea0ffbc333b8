"""Fakes for tests: deterministic, offline, instant. Registered as provider ``fake``.

- ``fake:hash-64`` embedder: bag-of-words hashing, so texts that share words are similar.
- ``fake`` VLM (:class:`ScriptedVLM`): captions, verifications, map readings and grounding boxes
  from options.
- ``fake`` LLM (:class:`ScriptedLLM`): replies from a script, recording every call.

These are test doubles, not models: never use them to build a real memory.
"""

from __future__ import annotations

import copy
import re
import threading
import zlib
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from ..errors import BackendError
from .base import (
    LLM,
    VLM,
    CaptionRequest,
    ChatReply,
    Embedder,
    GroundingRequest,
    MapChoice,
    Verification,
)
from .registry import register

if TYPE_CHECKING:
    import numpy as np
    from PIL.Image import Image

    from ..types import MemoryRecord
    from .boxes import Box

DEFAULT_DIMENSION = 64
_WORD = re.compile(r"[a-z0-9]+")
_STOPWORDS = frozenset(
    [
        "a",
        "an",
        "and",
        "are",
        "as",
        "at",
        "be",
        "by",
        "for",
        "from",
        "has",
        "i",
        "in",
        "is",
        "it",
        "its",
        "me",
        "my",
        "near",
        "of",
        "on",
        "or",
        "the",
        "there",
        "this",
        "to",
        "was",
        "where",
        "which",
        "with",
    ]
)


def words(text: str) -> list[str]:
    """Lowercase word tokens without stopwords, with a plain plural ``s`` dropped."""
    tokens = []
    for token in _WORD.findall(text.lower()):
        if token in _STOPWORDS:
            continue
        if len(token) > 3 and token.endswith("s") and not token.endswith("ss"):
            token = token[:-1]
        tokens.append(token)
    return tokens


class FakeEmbedder(Embedder):
    """Hashes each word (crc32, stable across runs) into one of ``dimension`` signed buckets."""

    provider = "fake"

    def __init__(self, model: str = "", **_ignored: Any) -> None:
        model = model or f"hash-{DEFAULT_DIMENSION}"
        match = re.fullmatch(r"hash-(\d+)", model)
        if not match or int(match.group(1)) < 2:
            raise BackendError(
                f"fake embedder model must look like hash-<dimension >= 2>, e.g. hash-64; got {model!r}"
            )
        super().__init__(model)
        self.dimension = int(match.group(1))

    def _embed(self, texts: list[str]) -> np.ndarray:
        import numpy as np

        vectors = np.zeros((len(texts), self.dimension), dtype=np.float32)
        for row, text in enumerate(texts):
            for token in words(text):
                h = zlib.crc32(token.encode("utf-8"))
                vectors[row, h % self.dimension] += 1.0 if (h >> 31) & 1 else -1.0
        self.usage.add(prompt_tokens=sum(len(t.split()) for t in texts))
        return vectors


class ScriptedFailure(BackendError):
    """Raised by a fake told to fail (``fail_times``)."""


class ScriptedVLM(VLM):
    """A task-level VLM whose answers come from options.

    - ``captions``: dict segment id -> caption, or ``callable(request) -> str``; default
      ``"segment <id> at (x, y)"``.
    - ``present``: ``callable(record, target) -> bool`` or a set of record ids; default: every
      word of the target appears in the record's caption. A present target refines the caption to
      ``caption + " (verified: target)"``.
    - ``choose``: ``callable(question, candidates) -> label`` (or a MapChoice); default the first.
    - ``boxes``: ``callable(request) -> list[list[Box]]`` or a dict record id -> list[list[Box]]
      (one list per image of the request); default: the target is in no frame. Grounding counts
      one call in ``usage`` per non-None image, as a real VLM pays.
    - ``fail_times``: the first N calls (any task) raise :class:`ScriptedFailure`.

    Every call is appended to ``calls`` as ``(task, arguments)``.
    """

    provider = "fake"

    def __init__(
        self,
        model: str = "",
        captions: dict[str, str] | Callable[[CaptionRequest], str] | None = None,
        present: Callable[[MemoryRecord, str], bool] | Iterable[str] | None = None,
        choose: Callable[[str, list[dict[str, Any]]], str | MapChoice] | None = None,
        boxes: dict[str, list[list[Box]]] | Callable[[GroundingRequest], list[list[Box]]] | None = None,
        fail_times: int = 0,
        **_ignored: Any,
    ) -> None:
        super().__init__(model or "scripted")
        self.captions = captions
        self.present = present if present is None or callable(present) else frozenset(present)
        self.choose = choose
        self.boxes = boxes
        self.fail_times = int(fail_times)
        self.calls: list[tuple[str, dict[str, Any]]] = []
        self._lock = threading.Lock()

    def _enter(self, task: str, **arguments: Any) -> None:
        with self._lock:
            self.calls.append((task, arguments))
            if len(self.calls) <= self.fail_times:
                raise ScriptedFailure(
                    f"{self.name}: scripted failure {len(self.calls)} of {self.fail_times} ({task})"
                )

    def caption(self, request: CaptionRequest) -> str:
        self._enter("caption", request=request)
        if callable(self.captions):
            text = self.captions(request)
        elif self.captions is not None and request.segment_id in self.captions:
            text = self.captions[request.segment_id]
        else:
            x, y = request.position[0], request.position[1]
            text = f"segment {request.segment_id} at ({x:.1f}, {y:.1f})"
        self.usage.add()
        return text

    def verify(self, image: Image | None, record: MemoryRecord, target: str) -> Verification:
        self._enter("verify", image=image, record=record, target=target)
        if self.present is None:
            found = set(words(target)) <= set(words(record.caption))
        elif callable(self.present):
            found = bool(self.present(record, target))
        else:
            found = record.id in self.present
        self.usage.add()
        caption = f"{record.caption} (verified: {target})" if found else record.caption
        return Verification(present=found, caption=caption)

    def read_map(self, image: Image, question: str, candidates: list[dict[str, Any]]) -> MapChoice:
        self._enter("read_map", image=image, question=question, candidates=candidates)
        if not candidates:
            raise BackendError(f"{self.name}: read_map was given no candidates")
        choice: str | MapChoice = (
            candidates[0]["label"] if self.choose is None else self.choose(question, candidates)
        )
        self.usage.add()
        return choice if isinstance(choice, MapChoice) else MapChoice(label=str(choice), reasoning="scripted")

    def ground(self, request: GroundingRequest) -> list[list[Box]]:
        self._enter("ground", request=request)
        if callable(self.boxes):
            scripted = self.boxes(request)
        elif self.boxes is not None and request.record.id in self.boxes:
            scripted = self.boxes[request.record.id]
        else:
            scripted = [[] for _ in request.images]
        if len(scripted) != len(request.images):
            raise BackendError(
                f"{self.name}: scripted boxes for {request.record.id!r} give {len(scripted)} frames, "
                f"the request has {len(request.images)} images"
            )
        for _ in range(sum(image is not None for image in request.images)):
            self.usage.add()
        return [list(frame) for frame in scripted]  # copies: a caller's edits do not change the script


class ScriptExhaustedError(BackendError):
    """A :class:`ScriptedLLM` was asked for more replies than its script holds."""


Reply = ChatReply | str | Callable[[list[dict[str, Any]], Any, Any], ChatReply]


class ScriptedLLM(LLM):
    """An LLM replaying ``replies`` in order.

    Each reply is a :class:`ChatReply`, a string (a text-only reply) or
    ``callable(messages, tools, tool_choice) -> ChatReply``. Every call is recorded in ``calls``
    as ``{"messages", "tools", "tool_choice"}`` (deep copies, so later edits do not leak in).
    """

    provider = "fake"

    def __init__(self, model: str = "", replies: Iterable[Reply] | None = None, **_ignored: Any) -> None:
        super().__init__(model or "scripted")
        self.replies: list[Reply] = list(replies or [])
        self.calls: list[dict[str, Any]] = []
        self._lock = threading.Lock()

    def chat(
        self,
        messages: list[dict[str, Any]],
        tools: list[dict[str, Any]] | None = None,
        tool_choice: str | dict[str, Any] | None = None,
    ) -> ChatReply:
        with self._lock:
            call = {
                "messages": copy.deepcopy(messages),
                "tools": copy.deepcopy(tools),
                "tool_choice": copy.deepcopy(tool_choice),
            }
            self.calls.append(call)
            index = len(self.calls) - 1
            if index >= len(self.replies):
                last = messages[-1] if messages else None
                raise ScriptExhaustedError(
                    f"{self.name}: script ran out: call {index + 1} but only {len(self.replies)} "
                    f"replies scripted; last message: {last!r}"
                )
            reply = self.replies[index]
        if callable(reply):
            reply = reply(messages, tools, tool_choice)
        if isinstance(reply, str):
            reply = ChatReply(content=reply)
        if not isinstance(reply, ChatReply):
            raise TypeError(
                f"{self.name}: scripted reply {index + 1} is {type(reply).__name__}, not ChatReply"
            )
        self.usage.add(reply.prompt_tokens, reply.completion_tokens)
        return reply


register("embedder", "fake")(FakeEmbedder)
register("vlm", "fake")(ScriptedVLM)
register("llm", "fake")(ScriptedLLM)
