"""The one place that imports MiniWorld: headless pyglet first, a clear error if it is missing."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import MetamemoryError


class SimError(MetamemoryError):
    """The simulator cannot run: MiniWorld missing, an unknown world size, a bad world file..."""


def ensure_headless() -> None:
    """Make pyglet render off-screen (EGL) before anything from MiniWorld is imported."""
    try:
        import pyglet
    except ImportError as err:
        raise SimError(
            "the simulated campus needs MiniWorld; install it with `pip install metamemory[sim]` "
            "(or `pip install miniworld==2.1.0`)."
        ) from err
    pyglet.options["headless"] = True


def miniworld() -> ModuleType:
    """Import and return ``miniworld`` with pyglet set to render headless."""
    ensure_headless()
    try:
        return importlib.import_module("miniworld")
    except ImportError as err:
        raise SimError(
            "the simulated campus needs MiniWorld; install it with `pip install metamemory[sim]` "
            f"(or `pip install miniworld==2.1.0`). Import failed: {err}"
        ) from err
