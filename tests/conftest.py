"""Shared test setup: no test may reach a real model endpoint."""

from __future__ import annotations

import os

# The off-switch: OpenAI-compatible backends refuse real requests unless a transport is injected.
os.environ.setdefault("METAMEMORY_BLOCK_REQUESTS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
