"""The three OpenAI-compatible roles: a VLM and a tool-calling LLM over ``/chat/completions``, and
an embedder over ``/embeddings``. One class per role serves every provider (its client knows which)."""

from __future__ import annotations

import json
import threading
import time
from typing import TYPE_CHECKING, Any

from ... import jsonio
from ...errors import BackendError, MalformedReplyError
from ...quoting import clip
from ..base import LLM, ChatReply, ChatVLM, Embedder, ToolCall, truncate_texts
from .client import OpenAICompatibleClient, make_client
from .messages import image_part, short, text_of, usage_tokens, with_image_parts

if TYPE_CHECKING:
    from PIL.Image import Image

MAX_EMBED_BATCH = 256

#: embedding widths known without asking the server (Ollama tags like ":latest" are ignored)
KNOWN_DIMENSIONS: dict[str, int] = {
    "text-embedding-3-small": 1536,
    "text-embedding-3-large": 3072,
    "text-embedding-ada-002": 1536,
    "mxbai-embed-large": 1024,
    "nomic-embed-text": 768,
}


class _OpenAIBackend:
    """Shared construction: provider name, model check and the HTTP client."""

    provider: str
    model: str
    name: str  # Backend.name

    def _setup(self, model: str, provider: str, role: str, options: dict[str, Any]) -> None:
        if not model:
            raise BackendError(
                f"{role} spec {provider!r} names no model; write {provider}:<model>, e.g. {_EXAMPLES[role]}"
            )
        self.provider = provider  # one class serves every provider
        # sampling options for chat roles, sent only when given (some models reject them)
        self.temperature: float | None = options.pop("temperature", None)
        self.max_tokens: int | None = options.pop("max_tokens", None)
        client = options.pop("client", None)
        self.client: OpenAICompatibleClient = client or make_client(provider, **options)

    def _chat_completion(self, payload: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any], float]:
        """POST a chat completion with the backend's sampling options; (reply, message, seconds)."""
        if self.temperature is not None:
            payload["temperature"] = self.temperature
        if self.max_tokens is not None:
            payload["max_tokens"] = self.max_tokens
        start = time.perf_counter()
        reply = self.client.post("/chat/completions", payload)
        seconds = time.perf_counter() - start
        return reply, self._message(reply), seconds

    def _message(self, reply: dict[str, Any]) -> dict[str, Any]:
        """``choices[0].message`` of a chat reply, or MalformedReplyError."""
        choices = reply.get("choices")
        if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
            raise MalformedReplyError(f"{self.name}: chat reply has no choices: {short(reply)}")
        message = choices[0].get("message")
        if not isinstance(message, dict):
            raise MalformedReplyError(f"{self.name}: chat reply has no message: {short(reply)}")
        return message


_EXAMPLES = {
    "vlm": "openai:gpt-4o or ollama:qwen2.5vl:7b",
    "embedder": "openai:text-embedding-3-small or ollama:mxbai-embed-large",
    "llm": "openai:gpt-4o or vllm:Qwen/Qwen2.5-7B-Instruct",
}


class OpenAIVLM(_OpenAIBackend, ChatVLM):
    """A vision-language model behind ``/chat/completions`` with inline JPEG image parts.

    Options: ``temperature`` and ``max_tokens`` are sent only when given (some models reject them).
    """

    def __init__(self, model: str, provider: str = "openai", **options: Any) -> None:
        ChatVLM.__init__(self, model)
        self._setup(model, provider, "vlm", options)

    def chat(self, prompt: str, images: list[Image], system: str | None = None) -> str:
        content: str | list[dict[str, Any]] = prompt
        if images:
            content = [{"type": "text", "text": prompt}, *(image_part(im) for im in images)]
        messages: list[dict[str, Any]] = [{"role": "user", "content": content}]
        if system:
            messages.insert(0, {"role": "system", "content": system})
        reply, message, seconds = self._chat_completion({"model": self.model, "messages": messages})
        text = text_of(message.get("content"))
        if not text:
            refusal = message.get("refusal")
            why = f"refused: {clip(refusal)}" if refusal else f"returned no text: {short(reply)}"
            raise MalformedReplyError(f"{self.name} {why}")
        self.usage.add(*usage_tokens(reply), seconds=seconds)
        return text


class OpenAIEmbedder(_OpenAIBackend, Embedder):
    """Text embeddings from ``/embeddings``, in batches of at most 256 texts."""

    def __init__(self, model: str, provider: str = "openai", **options: Any) -> None:
        Embedder.__init__(self, model)
        self.batch_size = max(1, min(int(options.pop("batch_size", MAX_EMBED_BATCH)), MAX_EMBED_BATCH))
        self._setup(model, provider, "embedder", options)
        self._dimension: int | None = KNOWN_DIMENSIONS.get(model) or KNOWN_DIMENSIONS.get(model.split(":")[0])
        self._dimension_lock = threading.Lock()

    @property
    def dimension(self) -> int:  # type: ignore[override]
        """The embedding width; asks the server once (one probe text) when it is not known."""
        if self._dimension is None:
            with self._dimension_lock:
                if self._dimension is None:
                    self._embed(["dimension probe"])
        assert self._dimension is not None
        return self._dimension

    def _embed(self, texts: list[str]) -> list[list[float]]:
        texts = truncate_texts(texts)  # also when called directly, not through embed()
        vectors: list[list[float]] = []
        for start in range(0, len(texts), self.batch_size):
            vectors.extend(self._embed_batch(texts[start : start + self.batch_size]))
        return vectors

    def _embed_batch(self, batch: list[str]) -> list[list[float]]:
        t0 = time.perf_counter()
        reply = self.client.post("/embeddings", {"model": self.model, "input": batch})
        seconds = time.perf_counter() - t0
        data = reply.get("data")
        if not isinstance(data, list) or len(data) != len(batch):
            got = len(data) if isinstance(data, list) else "no"
            raise MalformedReplyError(
                f"{self.name}: asked for {len(batch)} embeddings, got {got} data items: {short(reply)}"
            )
        try:
            items = sorted(data, key=lambda item: int(item.get("index", -1)))
            indices = [int(item["index"]) for item in items]
            vectors = [[float(x) for x in item["embedding"]] for item in items]
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise MalformedReplyError(
                f"{self.name}: embedding items need 'index' and a float list 'embedding': {short(reply)}"
            ) from exc
        if indices != list(range(len(batch))):
            raise MalformedReplyError(
                f"{self.name}: embedding indices {clip(indices)} do not cover 0..{len(batch) - 1}"
            )
        widths = {len(v) for v in vectors}
        if len(widths) != 1 or 0 in widths:
            raise MalformedReplyError(f"{self.name}: embeddings of unequal or zero width {sorted(widths)}")
        width = widths.pop()
        if self._dimension is None:
            self._dimension = width
        elif width != self._dimension:
            raise MalformedReplyError(
                f"{self.name}: server returned {width}-d embeddings, expected {self._dimension}-d"
            )
        self.usage.add(usage_tokens(reply)[0], seconds=seconds)
        return vectors


class OpenAILLM(_OpenAIBackend, LLM):
    """A chat model with tool calling (OpenAI ``tools`` / ``tool_choice`` format).

    ``messages`` are sent as given; a content part that is a PIL image is converted to an inline
    JPEG part (or build parts with :func:`image_part`).
    """

    def __init__(self, model: str, provider: str = "openai", **options: Any) -> None:
        LLM.__init__(self, model)
        self._setup(model, provider, "llm", options)

    def chat(
        self,
        messages: list[dict[str, Any]],
        tools: list[dict[str, Any]] | None = None,
        tool_choice: str | dict[str, Any] | None = None,
    ) -> ChatReply:
        payload: dict[str, Any] = {"model": self.model, "messages": [with_image_parts(m) for m in messages]}
        if tools:
            payload["tools"] = tools
        if tool_choice is not None:
            payload["tool_choice"] = tool_choice
        reply, message, seconds = self._chat_completion(payload)
        calls = [self._tool_call(i, call) for i, call in enumerate(message.get("tool_calls") or [])]
        prompt_tokens, completion_tokens = usage_tokens(reply)
        self.usage.add(prompt_tokens, completion_tokens, seconds)
        return ChatReply(
            content=text_of(message.get("content")),
            tool_calls=calls,
            prompt_tokens=prompt_tokens,
            completion_tokens=completion_tokens,
            raw=reply,
        )

    def _tool_call(self, index: int, call: Any) -> ToolCall:
        function = call.get("function") if isinstance(call, dict) else None
        if not isinstance(function, dict) or not function.get("name"):
            raise MalformedReplyError(f"{self.name}: tool call without a function name: {short(call)}")
        name = str(function["name"])
        raw = function.get("arguments")
        if isinstance(raw, dict):  # some servers send an object instead of JSON text
            arguments, raw_text = raw, json.dumps(raw)
        else:
            raw_text = "" if raw is None else str(raw)
            try:
                arguments = jsonio.loads(raw_text) if raw_text.strip() else {}
            except json.JSONDecodeError as exc:
                raise MalformedReplyError(
                    f"{self.name}: arguments of tool call {clip(name)!r} are not valid JSON ({exc}): "
                    f"{clip(raw_text)!r}"
                ) from exc
            if not isinstance(arguments, dict):
                raise MalformedReplyError(
                    f"{self.name}: arguments of tool call {clip(name)!r} must be a JSON object, "
                    f"got {clip(raw_text)!r}"
                )
        return ToolCall(
            id=str(call.get("id") or f"call_{index}"), name=name, arguments=arguments, raw_arguments=raw_text
        )
