"""``metamemory mcp``: serve a memory to an agent host over MCP's stdio transport.

The host (Claude Desktop, an IDE, any MCP client) starts this command and speaks JSON-RPC over its
stdin/stdout, so nothing else may write to stdout: logs go to stderr (the CLI's logging does by
default) and the SDK points file descriptor 1 at stderr while it serves. The memory and its models
are opened once, before the first message, by :class:`metamemory.serve.service.MemoryService`.
"""

from __future__ import annotations

import argparse

from .common import add_backend_flags, backend_settings, log, positive_int


def add_mcp(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "mcp",
        help="serve a memory to an agent host over MCP (stdio)",
        description="Serve a memory as an MCP server over stdin/stdout, for an agent host to start: tools ask, "
        "route, search_memories and memory_status. Without --llm questions are answered by the offline rule "
        "planner. Logs go to stderr; stdout carries the protocol.",
        epilog="example host configuration (mcpServers):\n"
        '  {"mcpServers": {"metamemory": {"command": "metamemory", "args": ["mcp", "--memory", "/path/to/mem"]}}}',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--memory", required=True, help="memory directory")
    p.add_argument("--llm", help="agent LLM for ask, e.g. openai:gpt-4o (default: none -> the rule planner)")
    p.add_argument("--vlm", help="VLM for image verification and map reading (sim for simulated memories)")
    p.add_argument(
        "--workers", type=positive_int, default=4, metavar="N", help="questions answered at once (default 4)"
    )
    add_backend_flags(p)
    p.set_defaults(func=cmd_mcp, protocol_stdout=True)


def cmd_mcp(args: argparse.Namespace) -> int:
    from ..errors import MetamemoryError

    try:
        from ..mcp_server import run_stdio
    except ModuleNotFoundError as exc:  # the SDK is the serve extra (and 1.x lacks mcp.server.mcpserver)
        if (exc.name or "").split(".")[0] not in ("mcp", "mcp_types", "starlette", "anyio"):
            raise
        raise MetamemoryError(
            f"metamemory mcp needs the MCP SDK 2.x ({exc}); install it with: pip install 'metamemory[serve]'"
        ) from exc
    from ..serve.service import MemoryService

    settings = backend_settings(args, vlm=args.vlm, llm=args.llm)
    service = MemoryService.open(args.memory, settings, workers=args.workers)
    try:
        log.info("serving %s over MCP (stdio); stop with Ctrl-C or by closing stdin", args.memory)
        run_stdio(service)
    finally:
        service.close()
    return 0
