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
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence

#: flags whose value is a secret
SECRET_FLAGS = ("--api-key",)
#: what a secret is replaced with
MASK = "***"
#: shorter values are not treated as secrets (see the module docstring)
MIN_SECRET_LENGTH = 6
#: the shortest abbreviation of a flag argparse would accept and we mask ("--a" is ambiguous anyway)
_MIN_ABBREVIATION = 5

_secrets: set[str] = set()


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
    """``text`` with every registered secret replaced by :data:`MASK`."""
    for value in sorted(_secrets, key=len, reverse=True):  # longest first: one key may contain another
        if value in text:
            text = text.replace(value, MASK)
    return text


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
