"""Secrets never reach a file, a log or a report.

Two guards, both cheap:

- :func:`redact_argv` masks the value of every secret-bearing flag (``--api-key sk-…``,
  ``--api-key=sk-…``, and argparse's accepted abbreviations such as ``--api sk-…``) in a command
  line before it is recorded, e.g. as the "reproduce with" line of an eval report;
- :func:`register_secret` remembers a secret's value for this process (the CLI registers the API key
  from ``--api-key``, the config file and ``OPENAI_API_KEY``); :func:`scrub` replaces every
  registered value in a text, and :class:`ScrubbingFilter` does so for every log record. Writers of
  reports, results and traces call :func:`scrub` on what they write, so a key an endpoint echoes
  back in an error message is masked as well.

Values shorter than :data:`MIN_SECRET_LENGTH` are not registered: masking a two-letter "key"
would garble ordinary text, and no real key is that short.

:func:`scrub` also masks what is a credential by its shape, registered or not: the token after
``Bearer`` (an endpoint that echoes the request's ``Authorization`` header, whichever key it was
sent) and the value of an ``api_key`` / ``x-api-key`` field. Every outgoing path calls it at one
boundary: the CLI's stdout and stderr (:class:`ScrubbingStream`, installed by ``main``), the HTTP
server's JSON replies, the MCP server's tool results and errors, and every log record.
"""

from __future__ import annotations

import io
import logging
import re
from collections.abc import Iterable, Sequence
from typing import Any

#: flags whose value is a secret
SECRET_FLAGS = ("--api-key",)
#: what a secret is replaced with
MASK = "***"
#: shorter values are not treated as secrets (see the module docstring)
MIN_SECRET_LENGTH = 6
#: the shortest abbreviation of a flag argparse would accept and we mask ("--a" is ambiguous anyway)
_MIN_ABBREVIATION = 5

_secrets: set[str] = set()

#: credentials recognised by their shape: ``Bearer <token>``, ``api_key: <value>`` (and variants)
_SHAPED = re.compile(
    r"(?P<lead>\bauthorization[\"']?\s*[:=]\s*[\"']?(?:bearer\s+|basic\s+)?|(?-i:\bBearer|\bBEARER)\s+"
    r"|\b(?:x-)?api[_-]?key[\"']?\s*[:=]\s*[\"']?)"
    rf"(?P<value>(?=[A-Za-z._~+/=-]*\d)[A-Za-z0-9._~+/=-]{{{MIN_SECRET_LENGTH},}})",
    re.IGNORECASE,
)
_MAYBE_SHAPED = re.compile(r"bearer|api.?key|authorization", re.IGNORECASE)


def _secret_flag(token: str) -> bool:
    """Is ``token`` (without any ``=value``) a secret flag or an abbreviation argparse accepts?"""
    return token.startswith("--") and len(token) >= _MIN_ABBREVIATION and any(f.startswith(token) for f in SECRET_FLAGS)


def redact_argv(argv: Sequence[str]) -> list[str]:
    """``argv`` with the value of every secret flag replaced by :data:`MASK`."""
    out: list[str] = []
    mask_next = False
    for token in argv:
        if mask_next:
            out.append(MASK)
            mask_next = False
            continue
        flag, eq, _ = token.partition("=")
        if _secret_flag(flag):
            out.append(f"{flag}={MASK}" if eq else token)
            mask_next = not eq
        else:
            out.append(token)
    return [scrub(t) for t in out]


def secrets_in_argv(argv: Sequence[str]) -> list[str]:
    """The values of the secret flags in ``argv`` (registered before parsing, so that even an
    argparse usage error that echoes them is masked)."""
    found: list[str] = []
    for i, token in enumerate(argv):
        flag, eq, value = token.partition("=")
        if _secret_flag(flag):
            if eq:
                found.append(value)
            elif i + 1 < len(argv):
                found.append(argv[i + 1])
    return found


def register_secret(value: str | None) -> None:
    """Remember ``value`` as a secret of this process (ignored when None or too short)."""
    if value and len(value.strip()) >= MIN_SECRET_LENGTH:
        _secrets.add(value.strip())


def forget_secrets() -> None:
    """Forget every registered secret (for tests)."""
    _secrets.clear()


def scrub(text: str) -> str:
    """``text`` with every registered secret, and every credential recognised by its shape,
    replaced by :data:`MASK`."""
    for value in sorted(_secrets, key=len, reverse=True):  # longest first: one key may contain another
        if value in text:
            text = text.replace(value, MASK)
    return _SHAPED.sub(_mask_shaped, text) if _MAYBE_SHAPED.search(text) else text


def _mask_shaped(match: re.Match[str]) -> str:
    value = match.group("value")
    return match.group(0) if value.strip("*") == "" else match.group("lead") + MASK


class ScrubbingStream(io.TextIOBase):
    """A text stream that writes through :func:`scrub` to ``stream`` (the CLI's stdout/stderr)."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        self.stream.write(scrub(text))
        return len(text)

    def flush(self) -> None:
        self.stream.flush()

    def isatty(self) -> bool:
        return bool(getattr(self.stream, "isatty", lambda: False)())

    def fileno(self) -> int:
        return int(self.stream.fileno())

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return str(getattr(self.stream, "encoding", "utf-8"))


class ScrubbingFilter(logging.Filter):
    """Masks registered secrets in every log record's final message."""

    def filter(self, record: logging.LogRecord) -> bool:
        if _secrets:
            message = record.getMessage()
            cleaned = scrub(message)
            if cleaned != message:
                record.msg, record.args = cleaned, None
        return True


def install_log_filter(handlers: Iterable[logging.Handler] | None = None) -> None:
    """Attach a :class:`ScrubbingFilter` to ``handlers`` (default: the root logger's), once each."""
    for handler in handlers if handlers is not None else logging.getLogger().handlers:
        if not any(isinstance(f, ScrubbingFilter) for f in handler.filters):
            handler.addFilter(ScrubbingFilter())
