"""metamemory: a semantic-spatial memory for robots (an implementation of Meta-Memory).

Build a memory from a recording, then ask where things are::

    from metamemory import Memory
    memory = Memory.open("mem")
"""

from __future__ import annotations

from .errors import MetamemoryError
from .memory import Memory
from .types import Frame, MemoryRecord, Pose, ScoredRecord, Segment

__version__ = "0.1.0"

__all__ = [
    "Frame",
    "Memory",
    "MemoryRecord",
    "MetamemoryError",
    "Pose",
    "ScoredRecord",
    "Segment",
    "__version__",
]
