"""One OpenAI-compatible backend for OpenAI, vLLM, Ollama (``/v1``) and LM Studio.

The provider (base URL, key, retries) lives in :class:`OpenAICompatibleClient`; the message
formats live in :class:`OpenAIVLM`, :class:`OpenAIEmbedder` and :class:`OpenAILLM`, which every
provider shares. Connection settings come from the caller's options (``base_url``, ``api_key``,
``timeout``, ``max_retries``, ``transport``), else ``OPENAI_BASE_URL`` / ``OPENAI_API_KEY``, else
the provider's default URL.

Tests set ``METAMEMORY_BLOCK_REQUESTS=1``: then a client without an injected transport refuses
to send anything.
"""

from __future__ import annotations

import base64
import email.utils
import io
import json
import os
import random
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import httpx

from ..errors import BackendError, EndpointUnreachableError, MalformedReplyError
from .base import LLM, ChatReply, ChatVLM, Embedder, ToolCall
from .registry import register

if TYPE_CHECKING:
    from PIL.Image import Image

#: provider -> default base URL
PROVIDERS: dict[str, str] = {
    "openai": "https://api.openai.com/v1",
    "vllm": "http://localhost:8000/v1",
    "ollama": "http://localhost:11434/v1",
    "lmstudio": "http://localhost:1234/v1",
}
_OPENAI_HOST = "api.openai.com"

#: longest single wait between retries, whatever Retry-After says
MAX_RETRY_DELAY = 60.0
JPEG_QUALITY = 85
MAX_EMBED_BATCH = 256

#: embedding widths known without asking the server (Ollama tags like ":latest" are ignored)
KNOWN_DIMENSIONS: dict[str, int] = {
    "text-embedding-3-small": 1536,
    "text-embedding-3-large": 3072,
    "text-embedding-ada-002": 1536,
    "mxbai-embed-large": 1024,
    "nomic-embed-text": 768,
}


def requests_blocked() -> bool:
    """True when the test off-switch ``METAMEMORY_BLOCK_REQUESTS=1`` is set."""
    return os.environ.get("METAMEMORY_BLOCK_REQUESTS", "").strip() == "1"


class OpenAICompatibleClient:
    """A thread-safe JSON-over-HTTP client with bounded retries.

    Retries (``max_retries`` times after the first attempt) on 429, 5xx, connection errors and
    timeouts, waiting ``backoff * 2**attempt`` seconds (plus up to 25% jitter) or what the
    server's ``Retry-After`` asks for. Other 4xx replies fail at once with the server's message.
    """

    def __init__(
        self,
        base_url: str,
        api_key: str | None = None,
        timeout: float = 60.0,
        max_retries: int = 4,
        backoff: float = 0.5,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        if not base_url or not base_url.startswith(("http://", "https://")):
            raise BackendError(
                f"base URL {base_url!r} must start with http:// or https:// "
                "(for example http://localhost:11434/v1); set --base-url or OPENAI_BASE_URL"
            )
        if max_retries < 0:
            raise BackendError(f"max_retries must be >= 0, got {max_retries}")
        self.base_url = base_url.rstrip("/")
        self.max_retries = int(max_retries)
        self.backoff = float(backoff)
        self.timeout = float(timeout)
        #: how the client waits between attempts (tests replace it to record the delays)
        self.sleep: Callable[[float], None] = time.sleep
        self._blocked = transport is None and requests_blocked()
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if api_key:
            headers["Authorization"] = f"Bearer {api_key}"
        self._http = httpx.Client(
            headers=headers,
            timeout=httpx.Timeout(self.timeout, connect=min(self.timeout, 10.0)),
            transport=transport,
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> OpenAICompatibleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def url(self, path: str) -> str:
        return f"{self.base_url}/{path.lstrip('/')}"

    def post(self, path: str, payload: dict[str, Any]) -> dict[str, Any]:
        """POST ``payload`` as JSON to ``base_url/path`` and return the decoded JSON object."""
        url = self.url(path)
        if self._blocked:
            raise BackendError(
                f"real model requests are blocked in tests (METAMEMORY_BLOCK_REQUESTS=1): refused POST {url}; "
                "inject an httpx transport (httpx.MockTransport) or use a fake backend"
            )
        try:
            body = json.dumps(payload)
        except (TypeError, ValueError) as exc:
            raise BackendError(
                f"request to {url} is not JSON-serialisable ({exc}); pass images as image_part(image)"
            ) from exc

        attempts = self.max_retries + 1
        last_problem = ""
        for attempt in range(attempts):
            retry_after: float | None = None
            try:
                response = self._http.post(url, content=body)
            except httpx.UnsupportedProtocol as exc:
                raise BackendError(f"cannot POST {url}: {exc}; check --base-url / OPENAI_BASE_URL") from exc
            except httpx.TransportError as exc:
                kind = "timed out" if isinstance(exc, httpx.TimeoutException) else "connection failed"
                last_problem = f"{kind} ({type(exc).__name__}: {exc})"
            else:
                status = response.status_code
                if status < 400:
                    return _decode(response, url)
                message = _server_message(response)
                # a spent quota is a 429 that no amount of waiting fixes
                if (status != 429 and status < 500) or "insufficient_quota" in response.text:
                    raise BackendError(f"POST {url} failed with HTTP {status}: {message}{_hint(status)}")
                last_problem = f"HTTP {status}: {message}"
                retry_after = _retry_after(response)
            if attempt + 1 < attempts:
                delay = self.backoff * (2**attempt) * (1.0 + 0.25 * random.random())
                if retry_after is not None:
                    delay = retry_after
                self.sleep(min(delay, MAX_RETRY_DELAY))

        if last_problem.startswith("HTTP"):
            raise BackendError(
                f"POST {url} still failing after {attempts} attempts; last reply {last_problem}"
            )
        raise EndpointUnreachableError(
            f"model endpoint {url} is unreachable after {attempts} attempts: {last_problem}. "
            f"Is the server running and listening there? Check --base-url / OPENAI_BASE_URL "
            f"(currently {self.base_url}) and --timeout ({self.timeout:g} s)."
        )


def _decode(response: httpx.Response, url: str) -> dict[str, Any]:
    try:
        data = response.json()
    except ValueError as exc:
        raise MalformedReplyError(f"{url} replied with invalid JSON: {response.text[:300]!r}") from exc
    if not isinstance(data, dict):
        raise MalformedReplyError(f"{url} replied with JSON that is not an object: {response.text[:300]!r}")
    return data


def _server_message(response: httpx.Response) -> str:
    """The error text an OpenAI-style server put in its reply (``error.message`` and variants)."""
    try:
        data = response.json()
    except ValueError:
        return response.text[:500].strip() or response.reason_phrase
    if isinstance(data, dict):
        error = data.get("error")
        if isinstance(error, dict) and error.get("message"):
            return str(error["message"])
        if isinstance(error, str):
            return error
        if data.get("message"):
            return str(data["message"])
        if data.get("detail"):
            return str(data["detail"])
    return json.dumps(data)[:500]


def _hint(status: int) -> str:
    if status in (401, 403):
        return " (check the API key: --api-key or OPENAI_API_KEY)"
    if status == 429:
        return " (the account's quota is spent: check billing or use a local server)"
    if status == 404:
        return " (check the model name and the base URL; OpenAI-compatible URLs usually end in /v1)"
    return ""


def _retry_after(response: httpx.Response) -> float | None:
    """Seconds the server asked us to wait (``retry-after-ms``, ``Retry-After`` seconds or date)."""
    ms = response.headers.get("retry-after-ms")
    if ms:
        try:
            return max(0.0, float(ms) / 1000.0)
        except ValueError:
            pass
    value = response.headers.get("retry-after")
    if not value:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return max(0.0, (when - datetime.now(UTC)).total_seconds())


def make_client(
    provider: str,
    base_url: str | None = None,
    api_key: str | None = None,
    timeout: float | None = None,
    max_retries: int | None = None,
    backoff: float = 0.5,
    transport: httpx.BaseTransport | None = None,
    **_ignored: Any,
) -> OpenAICompatibleClient:
    """Build the client for ``provider`` from options, else the environment, else defaults."""
    if provider not in PROVIDERS:
        raise BackendError(f"unknown OpenAI-compatible provider {provider!r}; known: {', '.join(PROVIDERS)}")
    url = base_url or os.environ.get("OPENAI_BASE_URL") or PROVIDERS[provider]
    key = api_key or os.environ.get("OPENAI_API_KEY") or None
    if provider == "openai" and not key and _OPENAI_HOST in httpx.URL(url).host:
        raise BackendError(
            "the openai provider needs an API key: set OPENAI_API_KEY or pass --api-key "
            "(for a local server use vllm:, ollama: or lmstudio:, or set --base-url)"
        )
    return OpenAICompatibleClient(
        url,
        api_key=key,
        timeout=60.0 if timeout is None else timeout,
        max_retries=4 if max_retries is None else max_retries,
        backoff=backoff,
        transport=transport,
    )


def image_part(image: Image, quality: int = JPEG_QUALITY) -> dict[str, Any]:
    """A chat content part carrying ``image`` as an inline JPEG data URL."""
    buffer = io.BytesIO()
    image.convert("RGB").save(buffer, format="JPEG", quality=quality)
    encoded = base64.b64encode(buffer.getvalue()).decode("ascii")
    return {"type": "image_url", "image_url": {"url": f"data:image/jpeg;base64,{encoded}"}}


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
            raise MalformedReplyError(f"{self.name}: chat reply has no choices: {_short(reply)}")
        message = choices[0].get("message")
        if not isinstance(message, dict):
            raise MalformedReplyError(f"{self.name}: chat reply has no message: {_short(reply)}")
        return message


_EXAMPLES = {
    "vlm": "openai:gpt-4o or ollama:qwen2.5vl:7b",
    "embedder": "openai:text-embedding-3-small or ollama:mxbai-embed-large",
    "llm": "openai:gpt-4o or vllm:Qwen/Qwen2.5-7B-Instruct",
}


def _short(data: Any, limit: int = 300) -> str:
    text = json.dumps(data) if not isinstance(data, str) else data
    return text if len(text) <= limit else text[:limit] + "..."


def _tokens(reply: dict[str, Any]) -> tuple[int, int]:
    usage = reply.get("usage")
    if not isinstance(usage, dict):
        return 0, 0
    prompt = usage.get("prompt_tokens") or usage.get("total_tokens") or 0
    completion = usage.get("completion_tokens") or 0
    return int(prompt), int(completion)


def _text(content: Any) -> str | None:
    """Message content as text: a string, or the text parts of a list of parts."""
    if content is None or isinstance(content, str):
        return content
    if isinstance(content, list):
        return "".join(
            str(p.get("text", "")) for p in content if isinstance(p, dict) and p.get("type") == "text"
        )
    return str(content)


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
        text = _text(message.get("content"))
        if not text:
            refusal = message.get("refusal")
            why = f"refused: {refusal}" if refusal else f"returned no text: {_short(reply)}"
            raise MalformedReplyError(f"{self.name} {why}")
        self.usage.add(*_tokens(reply), seconds=seconds)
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
                f"{self.name}: asked for {len(batch)} embeddings, got {got} data items: {_short(reply)}"
            )
        try:
            items = sorted(data, key=lambda item: int(item.get("index", -1)))
            indices = [int(item["index"]) for item in items]
            vectors = [[float(x) for x in item["embedding"]] for item in items]
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise MalformedReplyError(
                f"{self.name}: embedding items need 'index' and a float list 'embedding': {_short(reply)}"
            ) from exc
        if indices != list(range(len(batch))):
            raise MalformedReplyError(
                f"{self.name}: embedding indices {indices} do not cover 0..{len(batch) - 1}"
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
        self.usage.add(_tokens(reply)[0], seconds=seconds)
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
        payload: dict[str, Any] = {"model": self.model, "messages": [_with_image_parts(m) for m in messages]}
        if tools:
            payload["tools"] = tools
        if tool_choice is not None:
            payload["tool_choice"] = tool_choice
        reply, message, seconds = self._chat_completion(payload)
        calls = [self._tool_call(i, call) for i, call in enumerate(message.get("tool_calls") or [])]
        prompt_tokens, completion_tokens = _tokens(reply)
        self.usage.add(prompt_tokens, completion_tokens, seconds)
        return ChatReply(
            content=_text(message.get("content")),
            tool_calls=calls,
            prompt_tokens=prompt_tokens,
            completion_tokens=completion_tokens,
            raw=reply,
        )

    def _tool_call(self, index: int, call: Any) -> ToolCall:
        function = call.get("function") if isinstance(call, dict) else None
        if not isinstance(function, dict) or not function.get("name"):
            raise MalformedReplyError(f"{self.name}: tool call without a function name: {_short(call)}")
        name = str(function["name"])
        raw = function.get("arguments")
        if isinstance(raw, dict):  # some servers send an object instead of JSON text
            arguments, raw_text = raw, json.dumps(raw)
        else:
            raw_text = "" if raw is None else str(raw)
            try:
                arguments = json.loads(raw_text) if raw_text.strip() else {}
            except json.JSONDecodeError as exc:
                raise MalformedReplyError(
                    f"{self.name}: arguments of tool call {name!r} are not valid JSON ({exc}): {raw_text!r}"
                ) from exc
            if not isinstance(arguments, dict):
                raise MalformedReplyError(
                    f"{self.name}: arguments of tool call {name!r} must be a JSON object, got {raw_text!r}"
                )
        return ToolCall(
            id=str(call.get("id") or f"call_{index}"), name=name, arguments=arguments, raw_arguments=raw_text
        )


def _with_image_parts(message: dict[str, Any]) -> dict[str, Any]:
    content = message.get("content")
    if not isinstance(content, list) or not any(hasattr(p, "getbbox") for p in content):
        return message
    parts = [image_part(p) if hasattr(p, "getbbox") else p for p in content]
    return {**message, "content": parts}


def _factory(cls: type, provider: str) -> Callable[..., Any]:
    def make(model: str, **options: Any) -> Any:
        return cls(model, provider=provider, **options)

    make.__name__ = f"{cls.__name__}_{provider}"
    return make


for _provider in PROVIDERS:
    register("vlm", _provider)(_factory(OpenAIVLM, _provider))
    register("embedder", _provider)(_factory(OpenAIEmbedder, _provider))
    register("llm", _provider)(_factory(OpenAILLM, _provider))
