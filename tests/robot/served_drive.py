"""The neutral bridge as a process of its own, into a running server: ``python served_drive.py URL
FIRST_TICK`` feeds the test drive (:mod:`drive`) from tick FIRST_TICK on, printing each tick fed,
then closes (sending what is left) and prints the bridge's status as JSON. Killed with -9 by
tests/robot/test_served.py mid-drive, as a robot's node may be."""

from __future__ import annotations

import json
import logging
import sys
import time

from drive import drive

from metamemory.robot import Bridge, BridgeSettings
from metamemory.serve.client import RemoteMemory

#: the drive fed: 30 s at 4 frames/s (every frame kept), 10 segments of 12 frames
SECONDS, FPS = 30.0, 4.0
#: ticks fed per second of wall time (12x the drive's own pace)
PACE = 48.0


def main(url: str, first: int) -> int:
    logging.basicConfig(level=logging.INFO, format="bridge: %(message)s")
    settings = BridgeSettings(recording="corridor", frame_rate=100.0)
    bridge = Bridge(None, None, settings=settings, server=RemoteMemory(url)).start()
    for k, (image, pose) in enumerate(drive(seconds=SECONDS, fps=FPS)):
        if k < first:
            continue
        bridge.on_pose(pose)
        bridge.on_image(image)
        print(f"tick {k}", flush=True)
        time.sleep(1.0 / PACE)
    bridge.close(timeout=60)
    print(json.dumps(bridge.status()), flush=True)
    return 1 if bridge.error is not None else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], int(sys.argv[2])))
