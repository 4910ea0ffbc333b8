"""Who may reach a served memory: loopback by default, a bearer token for anything else.

Standard library only: ``metamemory serve`` refuses an unsafe command line before it imports
FastAPI or opens the memory, and the client reads its token with the same rules.
"""

from __future__ import annotations

import hmac
import ipaddress
import os
import stat
from pathlib import Path

from ..errors import MetamemoryError

#: the address the server binds unless told otherwise
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: a shorter token is refused: it could be guessed
MIN_TOKEN_CHARS = 16
#: where the client (``ask --server``) finds a token when no --token-file is given
TOKEN_ENV = "METAMEMORY_TOKEN"
#: how to make a token, quoted by the errors
MAKE_TOKEN = 'python -c "import secrets; print(secrets.token_urlsafe(32))" > token && chmod 600 token'


def is_loopback(host: str) -> bool:
    """Whether ``host`` is an address only this machine can reach (127.0.0.0/8, ::1, localhost)."""
    if host.strip().lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a name: it may resolve to anything


def check_bind(host: str, token: str | None, insecure: bool) -> None:
    """Refuse to listen beyond this machine without a token, unless explicitly ``insecure``."""
    if is_loopback(host) or token or insecure:
        return
    raise MetamemoryError(
        f"refusing to serve on {host}: anyone who can reach it could read the memory and post to it. "
        f"Pass --token-file FILE (make one with: {MAKE_TOKEN}) so every /v1 request needs "
        "'Authorization: Bearer <token>', or --insecure if this network is trusted"
    )


def read_token_file(path: str | os.PathLike[str]) -> str:
    """The token in ``path`` (surrounding whitespace stripped), checked to be long enough."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8").strip()
    except FileNotFoundError:
        raise MetamemoryError(f"token file {path} does not exist; make one with: {MAKE_TOKEN}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MetamemoryError(f"cannot read token file {path}: {exc}") from None
    return check_token(text, str(path))


def check_token(token: str, where: str) -> str:
    if len(token) < MIN_TOKEN_CHARS or any(c.isspace() for c in token) or not token.isprintable():
        raise MetamemoryError(
            f"the token in {where} must be one line of at least {MIN_TOKEN_CHARS} printable characters "
            f"without spaces; make one with: {MAKE_TOKEN}"
        )
    return token


def token_file_is_private(path: str | os.PathLike[str]) -> bool:
    """Whether only its owner may read ``path`` (a warning, not a refusal, when not)."""
    try:
        return not (os.stat(path).st_mode & (stat.S_IRWXG | stat.S_IRWXO))
    except OSError:
        return True


def token_matches(given: str | None, expected: str) -> bool:
    """Constant-time comparison: the time taken says nothing about how much of a guess was right."""
    return given is not None and hmac.compare_digest(given.encode("utf-8"), expected.encode("utf-8"))


def client_token(token_file: str | None) -> str | None:
    """The client's token: ``--token-file``, else ``$METAMEMORY_TOKEN``, else none."""
    if token_file:
        return read_token_file(token_file)
    env = os.environ.get(TOKEN_ENV, "").strip()
    return env or None


__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "MIN_TOKEN_CHARS",
    "TOKEN_ENV",
    "check_bind",
    "client_token",
    "is_loopback",
    "read_token_file",
    "token_matches",
]
