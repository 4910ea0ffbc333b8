"""The ``metamemory`` command line: a thin layer over the library.

Each command is a ``add_<name>(subparsers)`` that registers its flags and a ``cmd_<name>(args)``
that calls library functions and prints, one module per command group (:mod:`.build`,
:mod:`.inspect`, :mod:`.ask` with ``route``, :mod:`.evaluate`, :mod:`.demo`; ``sim`` lives in
:mod:`metamemory.sim.cli`); the flags they share are in :mod:`.common`. Command modules import
only the standard library at the top, so ``--help`` stays light. Errors a user can act on
(MetamemoryError) print one line without a traceback and exit with status 2.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from ..errors import MetamemoryError
from ..redact import ScrubbingStream, install_log_filter, redact_argv, register_secret, scrub, secrets_in_argv
from .ask import add_ask, add_route, cmd_ask, cmd_route, format_answer
from .build import add_build, cmd_build
from .common import EPILOG, add_backend_flags, backend_settings, log
from .demo import add_demo, cmd_demo
from .evaluate import add_eval, cmd_eval
from .inspect import add_inspect, cmd_inspect
from .mcp import add_mcp
from .robot import add_ros1, add_ros2
from .serve import add_serve, cmd_serve
from .terminal import native_output_to_stderr, terminal_safe


class _Parser(argparse.ArgumentParser):
    """argparse, with registered secrets masked in its usage errors ("unrecognized arguments: …"
    would otherwise echo an API key to the terminal and to any log that captures it)."""

    def error(self, message: str) -> NoReturn:
        super().error(scrub(message))


def add_sim(sub: argparse._SubParsersAction) -> None:
    from ..sim import cli as sim_cli

    sim_cli.add_parser(sub)


class _VersionAction(argparse.Action):
    """``--version``: the installed package's version, read from its metadata only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help="print the version and exit"
        )

    def __call__(self, parser: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> None:
        from .. import __version__

        print(f"metamemory {__version__}")
        parser.exit()


COMMANDS = [
    add_build, add_inspect, add_ask, add_route, add_serve, add_sim, add_eval, add_demo, add_mcp, add_ros1, add_ros2,
]  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="metamemory",
        description="A semantic-spatial memory for robots: build a memory from a recording, then ask "
        "where things are and get a position, the evidence and a route (Meta-Memory).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_VersionAction)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    for secret in secrets_in_argv(argv):
        register_secret(secret)
    args = parser.parse_args(argv)
    register_secret(os.environ.get("OPENAI_API_KEY"))
    args.argv = redact_argv(argv)  # what was asked, for reports that say how to reproduce them
    level = logging.DEBUG if args.verbose else logging.WARNING if args.quiet else logging.INFO
    logging.basicConfig(level=level, format="metamemory: %(message)s")
    install_log_filter()
    logging.captureWarnings(True)
    if not args.verbose:  # libraries' own progress chatter
        for noisy in ("sentence_transformers", "httpx", "transformers"):
            logging.getLogger(noisy).setLevel(logging.WARNING)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if getattr(args, "protocol_stdout", False):  # `mcp`: stdout is the protocol (scrubbed per message)
        return _run(args)
    # the one boundary of the CLI's output: whatever a command prints passes scrub(), and what
    # native code (the store engine) writes to fd 1 goes to stderr, not into the command's output
    out, err = sys.stdout, sys.stderr
    with native_output_to_stderr() as real_out:
        sys.stdout, sys.stderr = ScrubbingStream(real_out), ScrubbingStream(err)
        try:
            return _run(args)
        finally:
            sys.stdout, sys.stderr = out, err


def _run(args: argparse.Namespace) -> int:
    from ..extras import hint_for, require

    try:
        require(args.command, ("sim",) if getattr(args, "sim", None) else ())
        return int(args.func(args) or 0)
    except ModuleNotFoundError as exc:  # an optional extra's module: one line, never a traceback
        hint = hint_for(args.command, exc)
        if hint is None:
            raise
        print(f"error: {hint}", file=sys.stderr)
        return 2
    except MetamemoryError as exc:
        print(f"error: {terminal_safe(scrub(str(exc)))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


__all__ = [
    "COMMANDS",
    "EPILOG",
    "add_ask",
    "add_backend_flags",
    "add_build",
    "add_demo",
    "add_eval",
    "add_inspect",
    "add_route",
    "add_serve",
    "add_sim",
    "backend_settings",
    "build_parser",
    "cmd_ask",
    "cmd_build",
    "cmd_demo",
    "cmd_eval",
    "cmd_inspect",
    "cmd_route",
    "cmd_serve",
    "format_answer",
    "log",
    "main",
]
