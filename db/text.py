"""How text that comes from a user or a file is shown, by the CLI and the TUI alike.

Job labels, experiment and motion names, RCB item names, paths and error messages are shown literally:
never parsed as console markup (a label ``[/]x`` or ``arms [v2]`` is shown as typed), and with every
control character made visible as a Python-style escape (``\\x1b``, ``\\r``, ``\\u202e``), so a name read
from a file cannot move the cursor, recolour the terminal or reorder the line it is shown in.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.text import Text

_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u200b-\u200f\u2028-\u202e\u2060-\u2069\ufeff]")
"""C0 and C1 controls, DEL, zero-width and bidirectional formatting characters, line/paragraph separators."""

_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(m: re.Match[str]) -> str:
    c = m.group()
    if c in _NAMED:
        return _NAMED[c]
    return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"


def printable(text: object, newlines: bool = False) -> str:
    """``str(text)`` with every control character replaced by a visible escape (a newline too, unless
    ``newlines``: then lines stay lines). Plain text, for ``print``; see :func:`literal` for rich."""
    s = str(text)
    if newlines:
        return "\n".join(_CONTROL.sub(_escape, line) for line in s.split("\n"))
    return _CONTROL.sub(_escape, s)


def literal(text: object, style: str = "", newlines: bool = False, justify: str | None = None) -> Text:
    """:func:`printable` text as a rich ``Text`` (what rich and Textual show as is, never as markup)."""
    from rich.text import Text

    return Text(printable(text, newlines=newlines), style=style, justify=justify)  # type: ignore[arg-type]
