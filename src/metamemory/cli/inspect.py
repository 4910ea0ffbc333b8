"""``metamemory inspect``: summarise a memory and draw its map.

Besides what :func:`metamemory.summary.summarize` reports, it says how many idle segments the
builds consolidated away (per recording and in all): ``segments_stored + consolidated`` of a
recording is every segment its build cut, so a memory that holds far fewer segments than its
recording's length suggests is explained, not suspect.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def add_inspect(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("inspect", help="summarise a memory (counts, time span, extent) and draw its map")
    p.add_argument("--memory", required=True, help="memory directory")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--map", metavar="PNG", help="write a PNG of the memory positions coloured by time")
    add_rerun_flags(p)
    p.set_defaults(func=cmd_inspect)


#: where ``--rerun-connect`` sends by default: a ``rerun`` viewer started on this machine
DEFAULT_VIEWER = "rerun+http://127.0.0.1:9876/proxy"


def add_rerun_flags(p: argparse.ArgumentParser) -> None:
    """``--rerun FILE`` / ``--rerun-connect [URL]`` (inspect, ask): see :mod:`metamemory.robot.rerun_view`."""
    p.add_argument(
        "--rerun", metavar="RRD", help="write a Rerun recording of the memory (needs metamemory[rerun])"
    )
    p.add_argument(
        "--rerun-connect", nargs="?", const=DEFAULT_VIEWER, metavar="URL",
        help=f"send it to a running Rerun viewer (default {DEFAULT_VIEWER})",
    )  # fmt: skip


def write_rerun(
    args: argparse.Namespace, memory: Any, answer: dict[str, Any] | None = None
) -> dict[str, int] | None:
    """Log the memory (and an answer) to ``--rerun`` / ``--rerun-connect`` when either is given."""
    if not (args.rerun or args.rerun_connect):
        return None
    from ..robot.rerun_view import write_view

    return write_view(memory, args.rerun, args.rerun_connect, answer=answer)


def cmd_inspect(args: argparse.Namespace) -> int:
    from ..memory import Memory
    from ..summary import format_summary, summarize, write_trajectory_map

    with Memory.open(args.memory) as memory:
        summary = add_consolidation(summarize(memory))
        if args.map:
            summary["map"] = str(write_trajectory_map(memory, args.map))
        if (logged := write_rerun(args, memory)) is not None:
            summary["rerun"] = {"file": args.rerun, "viewer": args.rerun_connect, **logged}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print("\n".join([format_summary(summary), *consolidation_lines(summary)]))
    if args.map and not args.json:
        print(f"map         {summary['map']}")
    if "rerun" in summary and not args.json:
        print(f"rerun       {args.rerun or args.rerun_connect} ({summary['rerun']['segments']} segments)")
    return 0


def add_consolidation(summary: dict[str, Any]) -> dict[str, Any]:
    """``summary`` with each recording's ``consolidated`` count (0 where none was recorded) and
    their sum as ``consolidated``."""
    recordings = {rid: {"consolidated": 0, **entry} for rid, entry in summary["recordings"].items()}
    total = sum(int(entry["consolidated"]) for entry in recordings.values())
    return {**summary, "recordings": recordings, "consolidated": total}


def consolidation_lines(summary: dict[str, Any]) -> list[str]:
    """The text lines on consolidated segments: one per recording that had any, and the total."""
    lines = []
    for rid, entry in summary["recordings"].items():
        merged = int(entry.get("consolidated", 0))
        if merged:
            stored = int(entry.get("segments_stored", 0))
            lines.append(
                f"consolidated {rid}: {merged} idle segments merged away ({stored} stored of "
                f"{stored + merged} cut)"
            )
    return [*lines, f"consolidated {summary['consolidated']} idle segments in all (not stored)"]
