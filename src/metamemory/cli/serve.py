"""``metamemory serve``: one memory over HTTP, for robots, scripts, agents and browsers: the API
under ``/v1``, the MCP server at ``/mcp`` and the live web map at ``/`` (:mod:`metamemory.serve.assemble`).

Safe by default: it listens on 127.0.0.1 only; any other address needs ``--token-file`` (every
``/v1`` request must then carry ``Authorization: Bearer <token>``) or an explicit ``--insecure``,
and the command refuses to start otherwise, before it opens anything. CORS is off unless
``--cors-origin`` names the origins a browser page may call from.

FastAPI and uvicorn are imported inside :func:`cmd_serve`, so ``metamemory --help`` stays light.
"""

from __future__ import annotations

import argparse
import socket
import sys

from ..errors import MetamemoryError
from ..serve.security import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    check_bind,
    is_loopback,
    read_token_file,
    token_file_is_private,
)
from .common import add_backend_flags, backend_settings, log, positive_int

EXAMPLES = """\
examples:
  metamemory serve --memory mem                                  # http://127.0.0.1:8765, this machine only
  metamemory ask "Where is the nearest fire extinguisher?" --server http://127.0.0.1:8765

  python -c "import secrets; print(secrets.token_urlsafe(32))" > token && chmod 600 token
  metamemory serve --memory mem --host 0.0.0.0 --token-file token --llm openai:gpt-4o --vlm openai:gpt-4o
  metamemory ask "Where is the vending machine?" --server http://robot-pc:8765 --token-file token

  curl -s localhost:8765/v1/ask -H 'content-type: application/json' -d '{"question": "Where is the gym?"}'
  curl -s 'localhost:8765/v1/route?from=0,0&to=40,12'
  curl -s 'localhost:8765/v1/memories?q=vending+machine&limit=5'
  curl -s localhost:8765/v1/segments -H 'content-type: application/json' \\
       -d '[{"caption": "a red fire extinguisher", "time": 1700000012.5, "position": [3.2, -1.0]}]'

endpoints (JSON; the OpenAPI document is at /openapi.json, interactive docs at /docs):
  POST /v1/ask  GET /v1/route  GET /v1/memories  GET /v1/memories/{id}  GET /v1/memories/{id}/image
  POST /v1/segments  GET /v1/status  GET /healthz (no token needed)
  /      the live web map (open it in a browser; it reads /v1 with the token you type in)
  /mcp   the MCP server over streamable HTTP (tools ask, route, search_memories, memory_status)
"""


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port from 1 to 65535 (0: any free port), got {text!r}")
    return value


def add_serve(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="serve a memory over HTTP: ask, route, browse memories, post segments",
        description="Open a memory once (store, embedder, models) and answer over HTTP: questions "
        "(the same JSON as `ask --json`), routes, memories and their images, status; robots post new "
        "captioned segments, stored before the reply. Listens on 127.0.0.1 unless --host says "
        "otherwise, and then only with --token-file (or an explicit --insecure).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--memory", required=True, help="memory directory to serve")
    p.add_argument(
        "--host",
        default=DEFAULT_HOST,
        help=f"address to listen on (default {DEFAULT_HOST}: this machine only; 0.0.0.0 for every "
        "interface, which needs --token-file or --insecure)",
    )
    p.add_argument(
        "--port", type=_port, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0 picks a free one)"
    )
    p.add_argument(
        "--token-file",
        metavar="FILE",
        help="file holding the bearer token every /v1 request must send (Authorization: Bearer ...); "
        "required off loopback",
    )
    p.add_argument(
        "--insecure",
        action="store_true",
        help="serve off loopback without a token: anyone who reaches the port can read and write the memory",
    )
    p.add_argument(
        "--cors-origin",
        action="append",
        metavar="ORIGIN",
        help="let browser pages from ORIGIN call the API, e.g. http://localhost:3000 (repeatable; default: none)",
    )
    p.add_argument(
        "--allowed-host",
        action="append",
        metavar="NAME",
        help="also answer requests whose Host header names NAME, e.g. robot.local (repeatable; default: "
        "only the --host address, and localhost names on loopback: a DNS-rebinding guard)",
    )
    p.add_argument(
        "--workers", type=positive_int, default=4, metavar="N", help="questions answered at once (default 4)"
    )
    p.add_argument("--llm", help="agent LLM, e.g. openai:gpt-4o (default: none -> the offline rule planner)")
    p.add_argument("--vlm", help="VLM for image verification and map reading (sim for simulated memories)")
    add_backend_flags(p)
    p.set_defaults(func=cmd_serve)


def _listen(host: str, port: int) -> socket.socket:
    """A bound socket (uvicorn listens on it): a busy port is one clear error before anything starts,
    and port 0 tells us which port it got."""
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )[0]
        sock = socket.socket(family, kind, proto)
    except OSError as exc:
        raise MetamemoryError(f"cannot listen on {host}:{port}: {exc}; check --host") from None
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(128)  # connections made before uvicorn's loop runs wait instead of being refused
    except OSError as exc:
        sock.close()
        raise MetamemoryError(
            f"cannot listen on {host}:{port}: {exc.strerror or exc}; choose another --port"
        ) from None
    return sock


def cmd_serve(args: argparse.Namespace) -> int:
    from ..redact import register_secret

    token = read_token_file(args.token_file) if args.token_file else None
    register_secret(token)  # masked in every log line from now on
    check_bind(args.host, token, args.insecure)  # before anything is opened
    if args.token_file and not token_file_is_private(args.token_file):
        log.warning("token file %s is readable by other users; chmod 600 it", args.token_file)
    if not is_loopback(args.host) and token is None:
        log.warning(
            "serving on %s WITHOUT a token (--insecure): anyone who reaches it can read and write the memory",
            args.host,
        )
    settings = backend_settings(args, vlm=args.vlm, llm=args.llm)
    sock = _listen(args.host, args.port)
    try:
        import uvicorn

        from ..serve.app import closing_service
        from ..serve.assemble import service_app
        from ..serve.service import MemoryService

        service = MemoryService.open(args.memory, settings, workers=args.workers)
    except BaseException:
        sock.close()
        raise
    try:
        app = service_app(
            service, token=token, cors_origins=args.cors_origin, host=args.host, allowed_hosts=args.allowed_host
        )
        # log_config None: uvicorn's loggers propagate to ours, whose filter masks secrets
        config = uvicorn.Config(closing_service(app, service), log_config=None, timeout_graceful_shutdown=10)
        server = uvicorn.Server(config)
        host, port = sock.getsockname()[:2]
        shown = f"[{host}]" if ":" in host else host
        status = service.status()
        print(
            f"serving {args.memory} ({status['count']} memories, {status['models']['planner']} planner) on "
            f"http://{shown}:{port} ({'token required' if token else 'no token'}); Ctrl-C stops",
            file=sys.stderr,
            flush=True,
        )
        server.run(sockets=[sock])
    finally:
        sock.close()
        service.close()
    return 0
