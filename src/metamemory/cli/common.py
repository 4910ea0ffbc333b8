"""What the commands share: the logger, the examples epilog and the model-backend flags.

:func:`backend_settings` checks the merged timeout and retry count (flags, config file) before any
command uses them, so nonsense like ``--timeout nan`` is one line naming the flag, not a traceback
from a socket or a misleading "connection failed".
"""

from __future__ import annotations

import argparse
import logging
import math
from typing import TYPE_CHECKING, Any

from ..errors import MetamemoryError

if TYPE_CHECKING:
    from ..config import Settings

log = logging.getLogger("metamemory")

EPILOG = """\
examples:
  metamemory build recordings/campus --memory mem --vlm openai:gpt-4o
  metamemory build run1.bag --memory mem --vlm ollama:qwen2.5vl:7b --image-topic /camera/image_raw/compressed
  metamemory build captions.json --memory mem          # captions made elsewhere: no VLM needed
  metamemory inspect --memory mem --map overview.png
"""


def add_backend_flags(p: argparse.ArgumentParser) -> None:
    """The flags naming and reaching the model backends (read by :func:`backend_settings`)."""
    g = p.add_argument_group(
        "model backends (provider:model, e.g. openai:gpt-4o, ollama:qwen2.5vl:7b, st:all-MiniLM-L6-v2)"
    )
    g.add_argument("--embedder", help="text embedder (default: st:all-MiniLM-L6-v2, bundled, offline)")
    g.add_argument(
        "--base-url", help="OpenAI-compatible endpoint, e.g. http://localhost:11434/v1 (env OPENAI_BASE_URL)"
    )
    g.add_argument("--api-key", help="API key for the endpoint (env OPENAI_API_KEY)")
    g.add_argument(
        "--timeout",
        type=float,
        help="seconds one model request may take in all, from connecting to the last byte of the "
        "reply (per attempt; default 60)",
    )
    g.add_argument("--max-retries", type=int, help="retries on 429/5xx/connection errors (default 4)")
    g.add_argument("--config", help="TOML settings file (default: $METAMEMORY_CONFIG or ./metamemory.toml)")


def backend_settings(args: argparse.Namespace, **extra: Any) -> Settings:
    """The settings (file, environment, then these flags and ``extra``) of a command with
    :func:`add_backend_flags`."""
    from ..config import load_settings

    settings = load_settings(
        args.config,
        embedder=args.embedder,
        base_url=args.base_url,
        api_key=args.api_key,
        timeout=args.timeout,
        max_retries=args.max_retries,
        **extra,
    )
    check_backend_limits(settings.timeout, settings.max_retries)
    return settings


def check_backend_limits(timeout: Any, max_retries: Any) -> None:
    """Raise MetamemoryError (one line naming the flag) for a timeout that is not a finite number
    of seconds above 0 or a retry count that is not a whole number >= 0."""
    number = isinstance(timeout, int | float) and not isinstance(timeout, bool)
    if not number or not math.isfinite(timeout) or timeout <= 0:
        raise MetamemoryError(
            f"--timeout must be a number of seconds above 0, e.g. 60; got {timeout!r:.40} "
            "(from the flag or timeout in the config file)"
        )
    if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
        raise MetamemoryError(
            f"--max-retries must be a whole number >= 0, e.g. 4; got {max_retries!r:.40} "
            "(from the flag or max_retries in the config file)"
        )


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def unfinished(memory: Any) -> str | None:
    """What builds left unfinished (killed before they could finish), warned on stderr and returned
    as one line, or None: the answers then cover only what they stored, which is incompleteness,
    not "not seen". A memory that holds no segment at all (a build killed before its first batch
    was stored, or none run yet) raises a MetamemoryError: it can answer nothing."""
    from ..memory_meta import PROGRESS_KEY

    recordings = memory.recordings()
    if memory.store.count() == 0:
        path = next((r["path"] for r in recordings.values() if r.get("path")), None)
        why = (
            f"the build of {path} stopped before storing any (it was interrupted)"
            if path
            else "no build has stored any yet (a build killed before its first batch leaves it so)"
        )
        raise MetamemoryError(
            f"the memory {memory.root} holds no segments: {why}; build into it first: "
            f"`metamemory build {path or 'RECORDING'} --memory {memory.root}`"
        )
    lines = []
    for rid, entry in recordings.items():
        if (done := entry.get(PROGRESS_KEY)) is not None:
            path = entry.get("path", rid)
            lines.append(
                f"the build of {path} stopped after storing {done} segments (it was interrupted); "
                f"answers cover only those: re-run `metamemory build {path} --memory {memory.root}` to finish it"
            )
            log.warning("%s", lines[-1])
    return "; ".join(lines) or None
