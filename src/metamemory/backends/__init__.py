"""Model backends (VLM, Embedder, LLM) behind one ``provider:model`` registry."""

from __future__ import annotations

from .base import LLM, VLM, CaptionRequest, ChatReply, ChatVLM, Embedder, MapChoice, ToolCall, Verification
from .registry import providers, register, resolve

__all__ = [
    "LLM",
    "VLM",
    "CaptionRequest",
    "ChatReply",
    "ChatVLM",
    "Embedder",
    "MapChoice",
    "ToolCall",
    "Verification",
    "providers",
    "register",
    "resolve",
]
