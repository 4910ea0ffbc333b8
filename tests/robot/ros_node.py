"""``metamemory ros1`` as the ROS test runs it: the real CLI with the colour-captioning test VLM
registered as provider ``colour`` (a test double, through the real registry)."""

from __future__ import annotations

import sys

from drive import colour_vlm

from metamemory.backends.registry import register
from metamemory.cli import main

register("vlm", "colour")(lambda model="", **_: colour_vlm())

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
