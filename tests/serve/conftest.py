"""Fixtures of the served memory: a service over the hand-made memory and HTTP clients of it
(helpers that are not fixtures live in serve_helpers.py: every conftest.py of this tree is
imported as the one module ``conftest``, so nothing should import from it)."""

from __future__ import annotations

import pytest
from serve_helpers import TOKEN, make_client


@pytest.fixture
def service(hand_memory):
    """A MemoryService over the in-memory hand-made memory (96 memories, no models: the rule planner)."""
    from metamemory.serve.service import MemoryService

    svc = MemoryService(hand_memory, workers=2)
    yield svc
    svc.close()


@pytest.fixture
def client(service):
    with make_client(service) as c:
        yield c


@pytest.fixture
def token_client(service):
    with make_client(service, token=TOKEN) as c:
        yield c
