"""A stand-in for MemoryService, for the MCP server's tests only: canned answers shaped like the
real service's, every call recorded, and a switch that makes the next call raise."""

from __future__ import annotations

from typing import Any

import pytest


class FakeMemoryService:
    """Test double of :class:`metamemory.serve.service.MemoryService` (only its interface)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple, dict]] = []
        self.raises: BaseException | None = None
        self.returns: dict[str, Any] = {}
        self.closed = False

    def _call(self, name: str, *args: Any, **kwargs: Any) -> None:
        self.calls.append((name, args, kwargs))
        if self.raises is not None:
            raise self.raises

    def ask(self, question: str, at: tuple[float, float] | None = None) -> dict:
        self._call("ask", question, at=at)
        start = (
            {"x": at[0], "y": at[1], "source": "at"} if at else {"x": 0.0, "y": 0.0, "source": "last_pose"}
        )
        return self.returns.get("ask") or {
            "question": question,
            "answer": {"x": 10.0, "y": 0.0},
            "reason": None,
            "reasoning": "red vending machine: memory rec-000005 (verified by caption)",
            "evidence": [
                {
                    "id": "rec-000005",
                    "caption": "a red vending machine",
                    "image_path": "",
                    "x": 10.0,
                    "y": 0.0,
                }
            ],
            "route": {"start": start, "waypoints": [[start["x"], start["y"]], [10.0, 0.0]], "length": 10.0},
            "trace": {"steps": [{"tool": "ssr"}], "totals": {"tool_calls": 1}},
        }

    def route(self, start: tuple[float, float], end: tuple[float, float]) -> dict:
        self._call("route", start, end)
        return self.returns.get("route") or {"waypoints": [list(start), list(end)], "length": 5.0}

    def search(
        self, text=None, box=None, time_min=None, time_max=None, limit: int = 50, offset: int = 0
    ) -> dict:
        self._call(
            "search", text=text, box=box, time_min=time_min, time_max=time_max, limit=limit, offset=offset
        )
        item = {"id": "rec-000005", "caption": "a red vending machine", "x": 10.0, "y": 0.0, "time": 115.0,
                "z": 0.0, "image": None}  # fmt: skip
        return self.returns.get("search") or {"total": 1, "truncated": False, "items": [item]}

    def status(self) -> dict:
        self._call("status")
        return self.returns.get("status") or {
            "memory": "mem",
            "count": 30,
            "embedder": {"name": "fake:hash-64"},
        }

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def fake_service() -> FakeMemoryService:
    return FakeMemoryService()


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"
