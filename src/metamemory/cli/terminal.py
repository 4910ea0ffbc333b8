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

import re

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
