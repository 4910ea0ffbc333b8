"""Text from models, made safe to print on a terminal.

Captions, reasoning and reasons come from a model (or a memory someone else built). Printed as
they are, an escape sequence in one can recolour or clear the screen, retitle the window, plant a
hyperlink, write to the clipboard (OSC 52) or hide text. :func:`terminal_safe` removes ANSI
escape sequences (CSI, OSC, DCS and other string sequences, two-character escapes), the 8-bit
C1 controls, every other C0 control but newline and tab, DEL, and the Unicode bidirectional
overrides that reorder what is shown. JSON output needs none of this: ``json.dumps`` escapes
control characters itself.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

_SEQUENCES = re.compile(
    r"""
    \x1b\[[0-?]*[ -/]*[@-~]                        # CSI: ESC [ parameters intermediates final
    | \x9b[0-?]*[ -/]*[@-~]                        # CSI, 8-bit
    | (?:\x1b[\]PX^_]|[\x90\x98\x9d\x9e\x9f])      # OSC, DCS, SOS, PM, APC (7- or 8-bit) ...
      [^\x07\x1b\x9c]*(?:\x07|\x1b\\|\x9c)?        # ... up to BEL or ST (or the end)
    | \x1b[ -/]*[0-~]                              # any other escape: ESC intermediates final
    """,
    re.VERBOSE,
)
# C0 controls but tab and newline, a lone ESC, DEL, C1, and the bidi embeddings/overrides/isolates
_CONTROLS = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def terminal_safe(text: str) -> str:
    """``text`` without escape sequences or control characters (newline and tab kept)."""
    if text.isprintable():  # the common case costs one scan
        return text
    return _CONTROLS.sub("", _SEQUENCES.sub("", text))


@contextmanager
def native_output_to_stderr() -> Iterator[TextIO]:
    """Point file descriptor 1 at stderr for the duration and yield a stream to the real stdout.

    milvus-lite's C++ code (and the server process it starts, which inherits fd 1) prints asserts
    and protobuf errors on stdout; with this, ``ask --json`` stays one JSON document whatever the
    store engine says. Where stdout is not fd 1 (a test's captured stream), it is yielded as is.
    """
    stream = sys.stdout
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        fd = -1
    if fd != 1:
        yield stream
        return
    stream.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    real = open(  # noqa: SIM115 - closed below, after fd 1 is restored
        saved, "w", encoding=getattr(stream, "encoding", None) or "utf-8", errors="replace",
        buffering=1, closefd=True,
    )  # fmt: skip
    try:
        yield real
    finally:
        real.flush()
        os.dup2(saved, 1)
        real.close()
