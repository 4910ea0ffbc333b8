"""The three model roles and their small protocols.

- **Embedder**: ``embed(texts) -> (n, d) float32`` of unit vectors; ``name`` and ``dimension``.
- **VLM**: task-level methods the pipeline and the tools call: ``caption``, ``verify``,
  ``read_map``, ``ground``. A chat-based VLM only implements :meth:`ChatVLM.chat` and inherits
  the tasks built on prompts (package data). The simulated perception (``sim``) overrides the
  tasks directly because it reads ground truth instead of pixels.
- **LLM**: ``chat(messages, tools, tool_choice) -> ChatReply`` (OpenAI message format).

Every backend counts its calls and tokens in ``usage`` so traces can report cost.

Hostile or broken input stays bounded here: every embedder sees each text cut to
:data:`MAX_EMBED_CHARS` characters (a 50 MB caption once took 70 s and 7 GB to tokenise), and
error messages quote at most :data:`~metamemory.quoting.QUOTE_LIMIT` characters of a model's reply (:func:`~metamemory.quoting.clip`).
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, ClassVar

from .. import jsonio
from ..errors import MalformedReplyError
from ..prompts import load_prompt
from ..quoting import clip
from .boxes import parse_grounding_reply

if TYPE_CHECKING:
    import numpy as np
    from PIL.Image import Image

    from ..camera import CameraModel
    from ..types import MemoryRecord, Pose
    from .boxes import Box

#: longest text (characters) any embedder is given; longer texts are cut first. Embedding models
#: read at most a few thousand tokens (MiniLM 256, OpenAI's 8191), so this changes no real caption.
MAX_EMBED_CHARS = 8192
def truncate_texts(texts: list[str], limit: int = MAX_EMBED_CHARS) -> list[str]:
    """``texts`` with each one cut to ``limit`` characters (see :data:`MAX_EMBED_CHARS`)."""
    return [t if len(t) <= limit else t[:limit] for t in texts]


@dataclass
class Usage:
    """Calls and tokens used by one backend instance (thread-safe)."""

    calls: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    seconds: float = 0.0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def add(self, prompt_tokens: int = 0, completion_tokens: int = 0, seconds: float = 0.0) -> None:
        with self._lock:
            self.calls += 1
            self.prompt_tokens += prompt_tokens
            self.completion_tokens += completion_tokens
            self.seconds += seconds

    def snapshot(self) -> dict[str, float]:
        with self._lock:
            return {
                "calls": self.calls,
                "prompt_tokens": self.prompt_tokens,
                "completion_tokens": self.completion_tokens,
                "seconds": round(self.seconds, 4),
            }


class Backend:
    """Common base: a ``provider:model`` name and a usage counter."""

    provider: ClassVar[str] = ""

    def __init__(self, model: str = "") -> None:
        self.model = model
        self.usage = Usage()

    @property
    def name(self) -> str:
        return f"{self.provider}:{self.model}" if self.model else self.provider


# ---------------------------------------------------------------------------------------------
# Embedder


class QueryCache:
    """A bounded LRU of single-text embeddings keyed by (embedder name, text), thread-safe.

    A question embeds its few targets again and again (SSR, then SRR around each place, for each
    thing) and a server is asked the same things often; an embedding depends on the model and the
    text alone, so it can be reused for as long as the embedder lives. Vectors are stored and
    returned read-only (a caller cannot change what the next one gets); texts longer than
    ``max_chars`` are not kept.
    """

    def __init__(self, size: int, max_chars: int = 1024) -> None:
        from collections import OrderedDict

        self.size = int(size)
        self.max_chars = int(max_chars)
        self._data: OrderedDict[tuple[str, str], np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    def get(self, name: str, text: str) -> np.ndarray | None:
        with self._lock:
            vector = self._data.get((name, text))
            if vector is None:
                self.misses += 1
                return None
            self._data.move_to_end((name, text))
            self.hits += 1
            return vector

    def put(self, name: str, text: str, vector: np.ndarray) -> np.ndarray:
        """Store a read-only copy of ``vector`` (unless ``text`` is too long) and return it."""
        import numpy as np

        kept = np.array(vector, dtype=np.float32, copy=True)
        kept.flags.writeable = False
        if self.size <= 0 or len(text) > self.max_chars:
            return kept
        with self._lock:
            self._data[(name, text)] = kept
            self._data.move_to_end((name, text))
            while len(self._data) > self.size:
                self._data.popitem(last=False)
        return kept

    def clear(self) -> None:
        with self._lock:
            self._data.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)


_QUERY_CACHE_LOCK = threading.Lock()


class Embedder(Backend):
    """Subclasses implement :meth:`_embed` and set ``dimension``; :meth:`embed` cuts each text to
    :data:`MAX_EMBED_CHARS` and normalises.

    :meth:`embed_one` (the tools' query embeddings) keeps the last ``query_cache_size`` results in
    a :class:`QueryCache` when a subclass sets it above 0 (off by default: an embedder whose vectors
    could change for the same name and text must not). Its vectors are read-only.
    """

    dimension: int = 0
    #: single-text embeddings remembered by :meth:`embed_one` (0: none)
    query_cache_size: ClassVar[int] = 0

    def embed(self, texts: list[str]) -> np.ndarray:
        import numpy as np

        if not texts:
            return np.zeros((0, self.dimension), dtype=np.float32)
        vectors = np.asarray(self._embed(truncate_texts(list(texts))), dtype=np.float32)
        if vectors.ndim != 2 or vectors.shape[0] != len(texts):
            raise MalformedReplyError(
                f"{self.name} returned embeddings of shape {vectors.shape} for {len(texts)} texts"
            )
        norms = np.linalg.norm(vectors, axis=1, keepdims=True)
        norms[norms == 0] = 1.0
        return vectors / norms

    def embed_one(self, text: str) -> np.ndarray:
        cache = self.query_cache
        if cache is None:
            return self.embed([text])[0]
        name = self.name
        vector = cache.get(name, text)
        if vector is None:
            vector = cache.put(name, text, self.embed([text])[0])
        return vector

    @property
    def query_cache(self) -> QueryCache | None:
        """This embedder's cache of :meth:`embed_one` results (None when ``query_cache_size`` is 0)."""
        if self.query_cache_size <= 0:
            return None
        cache = self.__dict__.get("_query_cache")
        if cache is None:
            with _QUERY_CACHE_LOCK:
                cache = self.__dict__.get("_query_cache")
                if cache is None:
                    cache = self.__dict__["_query_cache"] = QueryCache(self.query_cache_size)
        return cache

    def _embed(self, texts: list[str]) -> Any:
        raise NotImplementedError


# ---------------------------------------------------------------------------------------------
# VLM


@dataclass
class CaptionRequest:
    """Caption one segment: its 2x2 tile and where/when it was recorded."""

    image: Image | None
    segment_id: str
    start_time: float
    end_time: float
    position: tuple[float, float, float]


@dataclass
class Verification:
    present: bool
    caption: str


@dataclass
class MapChoice:
    """The VLM's reading of a cognitive map: the chosen candidate label (e.g. "C2") and why."""

    label: str
    reasoning: str = ""


@dataclass(frozen=True)
class FrameView:
    """When and from where one frame of a segment was taken (what a grounding backend that reads
    the world instead of pixels, or a caller back-projecting its boxes, needs)."""

    timestamp: float
    pose: Pose


@dataclass
class GroundingRequest:
    """Find ``target`` in each frame of one memory's segment.

    ``images`` are the frames in time order, None where a frame's image is not available;
    ``frames`` (same length) say when and from where each was taken; ``camera`` holds the
    intrinsics at the size of the images, where known.
    """

    target: str
    images: list[Image | None]
    record: MemoryRecord
    frames: list[FrameView]
    camera: CameraModel | None = None

    def __post_init__(self) -> None:
        if len(self.frames) != len(self.images):
            raise ValueError(
                f"grounding request for {self.record.id!r}: {len(self.images)} images but "
                f"{len(self.frames)} frames; give one FrameView per image (None for a missing image)"
            )


class VLM(Backend):
    """Task-level vision-language model interface."""

    def caption(self, request: CaptionRequest) -> str:
        raise NotImplementedError

    def verify(self, image: Image | None, record: MemoryRecord, target: str) -> Verification:
        """Is ``target`` really in this memory? ``image`` is None when raw images are not used."""
        raise NotImplementedError

    def read_map(self, image: Image, question: str, candidates: list[dict[str, Any]]) -> MapChoice:
        """Pick one of ``candidates`` (each with a ``label`` like "C1") from a cognitive map."""
        raise NotImplementedError

    def ground(self, request: GroundingRequest) -> list[list[Box]]:
        """Where ``request.target`` is in each frame: one list of normalised boxes per image, in
        the order of ``request.images``, empty where the target is not in that frame.

        Cost: a pixel-reading VLM makes one model call per non-None image (none for a None
        image), so callers can count model calls per question from ``len(images)``.
        """
        raise NotImplementedError


class ChatVLM(VLM):
    """A VLM reached by chat messages with image parts. Subclasses implement :meth:`chat`."""

    def chat(self, prompt: str, images: list[Image], system: str | None = None) -> str:
        raise NotImplementedError

    def caption(self, request: CaptionRequest) -> str:
        images = [request.image] if request.image is not None else []
        return self.chat(load_prompt("caption"), images).strip()

    def verify(self, image: Image | None, record: MemoryRecord, target: str) -> Verification:
        prompt = load_prompt("verify").format(target=target, caption=record.caption)
        reply = self.chat(prompt, [image] if image is not None else [])
        data = parse_json_object(reply, self.name)
        present = data.get("present")
        if not isinstance(present, bool):
            raise MalformedReplyError(
                f"{self.name}: verification reply lacks a boolean 'present': {clip(reply)!r}"
            )
        return Verification(present=present, caption=str(data.get("caption") or record.caption))

    def read_map(self, image: Image, question: str, candidates: list[dict[str, Any]]) -> MapChoice:
        listing = "\n".join(
            f"{c['label']}: ({c['x']:.1f}, {c['y']:.1f}) {c.get('description', '')}".rstrip()
            for c in candidates
        )
        prompt = load_prompt("read_map").format(question=question, candidates=listing)
        data = parse_json_object(self.chat(prompt, [image]), self.name)
        label = str(data.get("label", "")).strip()
        if label not in {c["label"] for c in candidates}:
            raise MalformedReplyError(f"{self.name}: map reading chose unknown candidate {clip(label)!r}")
        return MapChoice(label=label, reasoning=str(data.get("reasoning", "")))

    def ground(self, request: GroundingRequest) -> list[list[Box]]:
        """One chat call per available image asking for the target's boxes as JSON (the way
        Qwen2.5-VL is prompted for grounding), each reply read by
        :func:`~metamemory.backends.boxes.parse_grounding_reply`; a box without a label gets the
        target as its label."""
        out: list[list[Box]] = []
        for index, image in enumerate(request.images):
            if image is None:
                out.append([])
                continue
            width, height = image.size
            prompt = load_prompt("ground").format(target=request.target, width=width, height=height)
            reply = self.chat(prompt, [image])
            who = (
                f"{self.name} grounding {clip(request.target, 60)!r} in frame {index} of {request.record.id}"
            )
            boxes = parse_grounding_reply(reply, width, height, who=who)
            out.append([b if b.label else replace(b, label=request.target) for b in boxes])
        return out


def parse_json_object(text: str, who: str = "model") -> dict[str, Any]:
    """Parse the first JSON object in a model reply (models like to wrap JSON in prose/fences):
    the text from its first ``{`` to its last ``}``."""
    text = text or ""
    # find/rfind rather than a regex: r"\{.*\}" is quadratic on a reply of many "{"
    start, end = text.find("{"), text.rfind("}")
    if start < 0 or end < start:
        raise MalformedReplyError(f"{who}: expected a JSON object, got {clip(text)!r}")
    try:
        data = jsonio.loads(text[start : end + 1])
    except json.JSONDecodeError as exc:
        raise MalformedReplyError(f"{who}: reply is not valid JSON ({exc}): {clip(text)!r}") from exc
    if not isinstance(data, dict):
        raise MalformedReplyError(f"{who}: expected a JSON object, got {clip(text)!r}")
    return data


# ---------------------------------------------------------------------------------------------
# LLM


@dataclass
class ToolCall:
    id: str
    name: str
    arguments: dict[str, Any]
    raw_arguments: str = ""


@dataclass
class ChatReply:
    content: str | None
    tool_calls: list[ToolCall] = field(default_factory=list)
    prompt_tokens: int = 0
    completion_tokens: int = 0
    raw: dict[str, Any] | None = None


class LLM(Backend):
    """Chat with tool calling in the OpenAI message format."""

    def chat(
        self,
        messages: list[dict[str, Any]],
        tools: list[dict[str, Any]] | None = None,
        tool_choice: str | dict[str, Any] | None = None,
    ) -> ChatReply:
        raise NotImplementedError
