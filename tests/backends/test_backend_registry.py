"""Resolving provider:model specs to the built-in backends."""

from __future__ import annotations

import pytest

from metamemory.backends import providers, resolve
from metamemory.backends.fake import FakeEmbedder
from metamemory.backends.openai_compat import OpenAIEmbedder, OpenAILLM, OpenAIVLM
from metamemory.backends.sentence_transformers import SentenceTransformerEmbedder
from metamemory.errors import BackendError


def test_model_with_a_colon(monkeypatch):
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    vlm = resolve("vlm", "ollama:qwen2.5vl:7b")
    assert isinstance(vlm, OpenAIVLM)
    assert vlm.model == "qwen2.5vl:7b"
    assert vlm.name == "ollama:qwen2.5vl:7b"
    assert vlm.client.url("/chat/completions") == "http://localhost:11434/v1/chat/completions"


@pytest.mark.parametrize("provider", ["openai", "vllm", "ollama", "lmstudio"])
def test_every_openai_compatible_provider_serves_every_role(provider):
    options = {"api_key": "sk-test"}
    assert isinstance(resolve("vlm", f"{provider}:m", **options), OpenAIVLM)
    assert isinstance(resolve("embedder", f"{provider}:m", **options), OpenAIEmbedder)
    llm = resolve("llm", f"{provider}:m", **options)
    assert isinstance(llm, OpenAILLM) and llm.name == f"{provider}:m"


def test_unknown_provider_lists_the_known_ones():
    with pytest.raises(BackendError, match=r"unknown vlm provider 'olama' in 'olama:llava'.*ollama"):
        resolve("vlm", "olama:llava")
    assert {"openai", "vllm", "ollama", "lmstudio", "fake"} <= set(providers("llm"))
    assert {"st", "sentence-transformers", "fake"} <= set(providers("embedder"))


def test_st_and_fake_resolve_without_loading_anything():
    st = resolve("embedder", "sentence-transformers:sentence-transformers/all-MiniLM-L6-v2", concurrency=2)
    assert isinstance(st, SentenceTransformerEmbedder)
    assert st.name == "st:all-MiniLM-L6-v2" and st._model is None
    assert resolve("embedder", "st").name == "st:all-MiniLM-L6-v2"
    assert isinstance(resolve("embedder", "fake:hash-8"), FakeEmbedder)
