"""``metamemory ask`` and ``metamemory route``: a position, evidence and a route for a question,
and the walkable route between two points.

What a model wrote (reasoning, captions, reasons) is printed through
:func:`~.terminal.terminal_safe`. With ``--json``, a question that fails with an error (a dead
endpoint, an unreadable reply) still prints a JSON object on stdout, shaped like an answer with
``answer`` null and the error as ``reason``, and exits with status 2 as other errors do.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any

from ..errors import MetamemoryError
from ..replies import MAX_MODEL_CALLS, failure_json, no_route_message, route_json
from ..validate import InvalidValueError, check_point
from .common import (
    add_backend_flags,
    backend_settings,
    check_backend_limits,
    log,
    positive_int,
    unfinished,
)
from .inspect import add_rerun_flags, write_rerun
from .terminal import terminal_safe

#: model calls (agent LLM + the tools' VLM/LLM) one question may spend, unless --max-model-calls


def _xy(text: str) -> tuple[float, float]:
    try:
        parts = [
            float(v)
            for v in text.replace("[", "").replace("]", "").replace("(", "").replace(")", "").split(",")
        ]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected X,Y (metres), e.g. 12.5,-3, got {text!r}")
    try:
        return check_point(parts[0], parts[1], "position")
    except InvalidValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _now(text: str) -> Any:
    """``--now``: a zone-aware datetime (argparse names the flag in the error)."""
    from ..language.timeref import parse_now

    try:
        return parse_now(text)
    except MetamemoryError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_ask(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "ask",
        help="answer a location question with a position, evidence and a route",
        description="Answer a spatial question over a memory. With --llm an LLM agent calls the SSR, SRR and "
        "MI tools; without one (or with --planner rules) the offline rule planner does, deterministically. "
        "A VLM (--vlm) checks candidates against their raw images and reads cognitive maps; without one, "
        "candidates stay unverified and maps are read by rule. The answer's kind follows the question: "
        "a position (where), a time (when), minutes (how long), yes/no (did I / was there), or text (what "
        "colour, how many: --llm only).",
        epilog="examples:\n"
        '  metamemory ask "Where is the vending machine on the route from the gym to the library?" --memory mem\n'
        '  metamemory ask "When did I last see a fire extinguisher?" --memory mem --json   # a time\n'
        '  metamemory ask "How long was I in the Library?" --memory mem                    # minutes\n'
        '  metamemory ask "Did I pass a vending machine on the way to the Gym?" --memory mem  # yes/no\n'
        '  metamemory ask "What colour was the sofa in the lobby?" --memory mem --llm openai:gpt-4o  # text\n'
        '  metamemory ask "Where was the red toolbox this morning?" --memory mem --now 2026-12-15T17:00\n'
        '  metamemory ask "Where is the nearest restroom?" --memory mem --at 12,-4 --llm openai:gpt-4o '
        "--vlm openai:gpt-4o --map cogmap.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("question", help="the question, in quotes")
    p.add_argument("--memory", help="memory directory (or --server)")
    p.add_argument(
        "--server",
        metavar="URL",
        help="ask a running `metamemory serve` instead, e.g. http://127.0.0.1:8765 (its models answer; "
        "prints what a local ask prints)",
    )
    p.add_argument(
        "--token-file",
        metavar="FILE",
        help="with --server: file holding the server's bearer token (default: $METAMEMORY_TOKEN)",
    )
    p.add_argument("--llm", help="agent LLM, e.g. openai:gpt-4o, ollama:qwen2.5:14b (default: none -> rules)")
    p.add_argument(
        "--planner",
        choices=("auto", "rules", "llm"),
        default="auto",
        help="auto: the LLM agent when --llm is set, else rules (default)",
    )
    p.add_argument("--vlm", help="VLM for image verification and map reading (sim for simulated memories)")
    p.add_argument(
        "--at", type=_xy, metavar="X,Y", help="where the asker is (route start; default: last pose)"
    )
    p.add_argument("--max-steps", type=int, default=8, help="LLM agent step limit (default 8)")
    p.add_argument(
        "--max-model-calls",
        type=positive_int,
        default=MAX_MODEL_CALLS,
        metavar="N",
        help="LLM agent: most model calls (LLM and VLM, the tools' included) for the question "
        f"(default {MAX_MODEL_CALLS})",
    )
    p.add_argument(
        "--no-depth",
        action="store_true",
        help="localise the thing from bearings only, ignoring the depth maps the memory kept",
    )
    p.add_argument(
        "--now",
        type=_now,
        metavar="TIME",
        help="the asker's time, ISO 8601 (2026-12-15T17:00, with or without a zone) or unix seconds: "
        "'this morning' and 'minutes ago' count from it (default: the time the question states, else "
        "the memory's last recorded time)",
    )
    p.add_argument("--json", action="store_true", help="print the answer, evidence, route and trace as JSON")
    p.add_argument("--map", metavar="PNG", help="write the last cognitive map MI drew")
    add_rerun_flags(p)
    add_backend_flags(p)
    p.set_defaults(func=cmd_ask)


def _open_store_in_background(memory: Any) -> Callable[[], None]:
    """Open the store, the topological map and its components in a thread; returns the function
    that waits for it and raises the store's error, if any.

    Starting Milvus Lite's server is mostly waiting for its process (a fixed 0.5 s), so the caller
    imports the agent and opens the models meanwhile; the first tool call needs all of them. A map
    that fails to load is left for the tool that needs it to report.
    """
    import threading

    failure: list[BaseException] = []

    def run() -> None:
        try:
            memory.store  # noqa: B018 - opening is the point
        except BaseException as exc:
            failure.append(exc)
            return
        try:
            memory.topomap().components()
        except Exception as exc:
            log.debug("topological map not preloaded: %s", exc)

    thread = threading.Thread(target=run, name="metamemory-open-store", daemon=True)
    thread.start()

    def wait() -> None:
        thread.join()
        if failure:
            raise failure[0]

    return wait


def cmd_ask(args: argparse.Namespace) -> int:
    try:
        if args.server is not None:
            return _ask_server(args)
        if args.memory is None:
            raise MetamemoryError(
                "ask needs --memory DIR (a memory on this machine) or --server URL (a running `metamemory serve`)"
            )
        if args.token_file is not None:
            raise MetamemoryError("--token-file is for --server; a local --memory needs no token")
        return _ask(args)
    except MetamemoryError as exc:
        if args.json:  # a script reading stdout gets an answer-shaped failure, not nothing
            from ..redact import scrub  # an error may quote a server that echoed the key

            print(json.dumps(failure_json(args.question, scrub(str(exc))), indent=2))
        raise


#: ask flags that choose how a local memory is answered; with --server the server chose at its start
_LOCAL_ONLY = {
    "memory": "--memory",
    "llm": "--llm",
    "vlm": "--vlm",
    "map": "--map",
    "rerun": "--rerun",
    "rerun_connect": "--rerun-connect",
    "embedder": "--embedder",
    "base_url": "--base-url",
    "api_key": "--api-key",
    "max_retries": "--max-retries",
    "config": "--config",
}


def _ask_server(args: argparse.Namespace) -> int:
    """``ask --server``: the question goes to a running server; the standard library only."""
    from ..serve.client import DEFAULT_TIMEOUT, RemoteMemory, answer_view
    from ..serve.security import client_token

    given = [flag for name, flag in _LOCAL_ONLY.items() if getattr(args, name, None) is not None]
    if getattr(args, "now", None) is not None:
        given.append("--now")
    if args.planner != "auto" or args.max_steps != 8 or args.max_model_calls != MAX_MODEL_CALLS:
        given.append("--planner/--max-steps/--max-model-calls")
    if given:
        raise MetamemoryError(
            f"{', '.join(given)} cannot be used with --server: the server answers with the memory and "
            "models it was started with (`metamemory serve --memory DIR --llm ... --vlm ...`); drop them"
        )
    timeout = args.timeout if args.timeout is not None else DEFAULT_TIMEOUT
    check_backend_limits(timeout, 0)
    remote = RemoteMemory(args.server, client_token(args.token_file), timeout=timeout)
    result = remote.ask(args.question, at=args.at)
    code = 0 if result.get("answer") is not None or result.get("not_seen") else 1
    if args.json:
        print(json.dumps(result, indent=2, default=float))
    else:
        print(format_answer(answer_view(result)))
    return code


def _ask(args: argparse.Namespace) -> int:
    from ..memory import Memory
    from ..models import open_models

    settings = backend_settings(args, vlm=args.vlm, llm=args.llm)
    with Memory.open(args.memory, embedder_name=args.embedder) as memory:
        store_opened = _open_store_in_background(memory)
        try:
            from ..agent.ask import answer_question
            from ..topomap import import_dependencies

            vlm, llm = open_models(memory, settings)
            load = getattr(memory.embedder, "load", None)  # embedders of a local model open it now
            if load is not None:
                load()
            import_dependencies()  # here rather than in the store's thread, which waits for Milvus
        finally:
            store_opened()
        incomplete = unfinished(memory)
        if vlm is None:
            log.info("no --vlm: candidates are checked against their captions and maps are read by rule")
        answer = answer_question(
            memory,
            args.question,
            llm=llm,
            vlm=vlm,
            at=args.at,
            planner=args.planner,
            max_steps=args.max_steps,
            max_model_calls=args.max_model_calls,
            use_depth=not args.no_depth,
            now=args.now,
        )
        write_rerun(args, memory, answer.to_json())
    if args.map and answer.cognitive_map is not None:
        from ..tools.cogmap import answer_map

        answer_map(answer).save(args.map)  # with the chosen candidate marked
    if args.json:
        doc = answer.to_json()
        if incomplete:  # in the document too: a script reads stdout only
            doc["incomplete"] = incomplete
        print(json.dumps(doc, indent=2, default=float))
        return 0 if answer.answered or answer.refused else 1
    print(format_answer(answer))
    if args.map:
        print(
            f"map       {args.map}"
            if answer.cognitive_map is not None
            else "map       (MI was not used: no map)"
        )
    return 0 if answer.answered or answer.refused else 1


def format_answer(answer: Any) -> str:
    """The answer as the terminal shows it; text from models is stripped of escape sequences."""
    from ..types import NOT_SEEN

    totals = answer.trace.totals() if answer.trace is not None else {}
    safe = terminal_safe
    kind = getattr(answer, "kind", "position")
    if kind != "position":  # a time, a duration, yes/no: the value describes itself
        value = getattr(answer, "value", None)
        lines = [f"no answer: {safe(answer.reason)}" if value is None else f"answer    {value.describe()}"]
        if value is not None and answer.reasoning:
            lines.append(f"why       {safe(answer.reasoning)}")
    elif answer.position is None and answer.reason.startswith(NOT_SEEN):  # an answer: "I did not see that"
        lines = [f"not seen  {safe(answer.reasoning or answer.reason)}"]
    elif answer.position is None:
        lines = [f"no answer: {safe(answer.reason)}"]
    else:
        lines = [f"answer    ({answer.position[0]:.2f}, {answer.position[1]:.2f})"]
        loc = answer.localization
        if loc is not None and loc.method != "segment":
            lines.append(f"located   by {loc.method}, about {loc.uncertainty_m:.1f} m")
        if answer.seen_from is not None and tuple(answer.seen_from[:2]) != tuple(answer.position):
            lines.append(f"seen from ({answer.seen_from[0]:.2f}, {answer.seen_from[1]:.2f})")
        sighting = getattr(answer, "sighting", None)
        if sighting and (sighting.get("status") != "unconfirmed" or sighting.get("may_have_moved")):
            moved = ", may have moved since" if sighting.get("may_have_moved") else ""
            lines.append(f"seen      {sighting.get('time')} ({sighting.get('status')}{moved})")
        if answer.reasoning:
            lines.append(f"why       {safe(answer.reasoning)}")
    for e in answer.evidence[:5]:
        lines.append(f"evidence  {safe(e.id)} ({e.x:.1f}, {e.y:.1f}) {safe(e.caption)[:90]}")
        if e.image_path:
            lines.append(f"          image {safe(str(e.image_path))}")
    if answer.route:
        start = answer.route_start
        origin = f" from ({start.x:.1f}, {start.y:.1f}) [{start.source}]" if start is not None else ""
        lines.append(f"route     {len(answer.route)} waypoints, {answer.route_length:.1f} m{origin}")
        if start is not None and start.note:
            lines.append(f"          {safe(start.note)}")
    elif answer.route_reason:
        lines.append(f"route     {answer.route_reason}")
    lines.append(
        f"trace     {totals.get('steps', 0)} steps, {totals.get('tool_calls', 0)} tool calls, "
        f"{totals.get('model_calls', 0)} model calls, {totals.get('prompt_tokens', 0) + totals.get('completion_tokens', 0)} "
        f"tokens, {totals.get('seconds', 0):.2f} s"
    )
    return "\n".join(lines)


def add_route(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "route",
        help="waypoints along the topological map between two points",
        description="Shortest walkable route over the memory's topological map (the places the robot went), "
        "as the robot would follow it.",
    )
    p.add_argument("--memory", required=True, help="memory directory")
    p.add_argument("--from", dest="start", type=_xy, required=True, metavar="X,Y", help="start position")
    p.add_argument("--to", dest="goal", type=_xy, required=True, metavar="X,Y", help="goal position")
    p.add_argument("--json", action="store_true", help='print {"waypoints": [[x, y], ...], "length"}')
    p.set_defaults(func=cmd_route)


def cmd_route(args: argparse.Namespace) -> int:
    from ..memory import Memory

    with Memory.open(args.memory) as memory:
        route = memory.topomap().shortest_path(args.start, args.goal)
    if route is None:
        raise MetamemoryError(no_route_message(args.start, args.goal))
    if args.json:
        print(json.dumps(route_json(route)))
    else:
        print(f"route of {route.length:.1f} m through {len(route.waypoints)} waypoints")
        for x, y in route.waypoints:
            print(f"  {x:9.2f} {y:9.2f}")
    return 0
