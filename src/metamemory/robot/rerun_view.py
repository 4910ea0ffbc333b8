"""The memory in Rerun (https://rerun.io): ``metamemory inspect --rerun out.rrd`` and ``ask --rerun``.

What is logged, on the timeline ``memory_time`` (each segment's recorded time):

- ``map/segments``: every stored segment's position, coloured by time (viridis, first to last),
  labelled with its caption (static: the whole map at any time);
- ``map/trajectory/<recording>``: each recording's path through its segments, in time order;
- ``map/edges``: the topological map's edges (what routes walk along);
- ``memory/position``, ``memory/caption``, ``memory/tile``: the segment at each time, its
  caption and its 2x2 tile (the JPEG as stored, not decoded);
- for an answer (``ask --rerun``): ``answer/position``, ``answer/seen_from``,
  ``answer/evidence`` (labelled with their captions), ``answer/route`` and ``answer/text``.

``rerun-sdk`` is an extra (``pip install 'metamemory[rerun]'``), imported only here.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import MetamemoryError

if TYPE_CHECKING:
    from ..memory_dir import MemoryDir

APPLICATION = "metamemory"
TIMELINE = "memory_time"
#: the viewer's default address (``rerun`` started on this machine)
DEFAULT_VIEWER = "rerun+http://127.0.0.1:9876/proxy"
LABEL_CHARS = 48


def _rerun() -> Any:
    try:
        import rerun as rr
    except ImportError:
        raise MetamemoryError(
            "the Rerun view needs rerun-sdk: pip install 'metamemory[rerun]' (or pip install rerun-sdk)"
        ) from None
    return rr


def open_stream(path: str | Path | None = None, connect: str | None = None, name: str = "memory") -> Any:
    """A recording stream writing to ``path`` (an .rrd file) and/or sending to a viewer at ``connect``."""
    rr = _rerun()
    rec = rr.RecordingStream(APPLICATION, recording_id=name)
    if path is not None:
        rec.save(str(path))
    if connect is not None:
        rec.connect_grpc(connect)
    return rec


def _short(text: str) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= LABEL_CHARS else text[: LABEL_CHARS - 3] + "..."


def _time_colours(times: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    span = float(times.max() - times.min()) if len(times) else 0.0
    unit = (times - times.min()) / span if span > 0 else np.zeros(len(times))
    return (colormaps["viridis"](unit)[:, :3] * 255).astype(np.uint8)


def log_memory(rec: Any, memory: MemoryDir, *, tiles: bool = True) -> dict[str, int]:
    """Log the memory (see the module docstring); returns what was logged, by entity."""
    rr = _rerun()
    ids, xyz, times = memory.store.positions()
    order = np.argsort(times, kind="stable")
    ids, xyz, times = [ids[i] for i in order], xyz[order], times[order]
    records = {r.id: r for r in memory.store.get(ids)} if ids else {}
    xy = xyz[:, :2] if len(ids) else np.zeros((0, 2))
    captions = [records[i].caption if i in records else "" for i in ids]
    rec.log("map/segments", rr.Points2D(xy, colors=_time_colours(times), radii=0.3,
                                        labels=[_short(c) for c in captions]), static=True)  # fmt: skip
    by_recording: dict[str, list[int]] = defaultdict(list)
    for k, i in enumerate(ids):
        by_recording[records[i].recording_id if i in records else ""].append(k)
    for name, rows in by_recording.items():
        rec.log(f"map/trajectory/{name or 'unnamed'}", rr.LineStrips2D([xy[rows]], radii=0.05), static=True)
    edges = 0
    if len(ids) > 1:
        tm = memory.topomap()
        node_xy = np.asarray(tm.positions)
        a, b, _ = tm.edges()
        edges = len(a)
        strips = np.stack([node_xy[a], node_xy[b]], axis=1)
        rec.log("map/edges", rr.LineStrips2D(strips, radii=0.02, colors=[[150, 150, 150]]), static=True)
    logged_tiles = 0
    for k, i in enumerate(ids):
        rec.set_time(TIMELINE, timestamp=float(times[k]))
        rec.log("memory/position", rr.Points2D(xy[k : k + 1], radii=0.6, colors=[[255, 80, 0]], labels=[i]))
        rec.log("memory/caption", rr.TextDocument(captions[k]))
        path = memory.image_path(records[i].image_path) if tiles and i in records else None
        if path is not None and path.is_file():
            rec.log("memory/tile", rr.EncodedImage(contents=path.read_bytes(), media_type="image/jpeg"))
            logged_tiles += 1
    return {"segments": len(ids), "recordings": len(by_recording), "edges": edges, "tiles": logged_tiles}


def log_answer(rec: Any, result: dict[str, Any]) -> None:
    """Log one answer's JSON (what ``ask --json`` prints): position, evidence, route, text."""
    rr = _rerun()
    rec.reset_time()
    answer, seen = result.get("answer"), result.get("seen_from")
    if isinstance(answer, dict) and answer.get("x") is not None:
        rec.log("answer/position", rr.Points2D([[answer["x"], answer["y"]]], radii=0.8, colors=[[30, 200, 60]],
                                               labels=[_short(result.get("question", ""))]), static=True)  # fmt: skip
    if isinstance(seen, dict):
        rec.log("answer/seen_from", rr.Points2D([[seen["x"], seen["y"]]], radii=0.5, colors=[[30, 120, 255]]),
                static=True)  # fmt: skip
    evidence = result.get("evidence") or []
    if evidence:
        rec.log("answer/evidence", rr.Points2D([[e["x"], e["y"]] for e in evidence], radii=0.5,
                colors=[[60, 90, 255]], labels=[_short(e.get("caption", "")) for e in evidence]), static=True)  # fmt: skip
    waypoints = (result.get("route") or {}).get("waypoints") or []
    if len(waypoints) > 1:
        rec.log("answer/route", rr.LineStrips2D([waypoints], radii=0.15, colors=[[255, 160, 0]]), static=True)
    text = f"**{result.get('question', '')}**\n\n{result.get('reasoning') or result.get('reason') or ''}"
    rec.log("answer/text", rr.TextDocument(text, media_type="text/markdown"), static=True)


def write_view(
    memory: MemoryDir,
    path: str | Path | None = None,
    connect: str | None = None,
    answer: dict[str, Any] | None = None,
) -> dict[str, int]:
    """Log ``memory`` (and ``answer``) to ``path`` and/or a viewer at ``connect``; what was logged."""
    rec = open_stream(path, connect, name=Path(memory.root).name)
    try:
        counts = log_memory(rec, memory)
        if answer is not None:
            log_answer(rec, answer)
    finally:
        rec.flush()
        rec.disconnect()
    return counts


__all__ = ["DEFAULT_VIEWER", "TIMELINE", "log_answer", "log_memory", "open_stream", "write_view"]
