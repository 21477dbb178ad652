"""What the text formats share: strict JSON parsing (no NaN, no overlong integers, nesting bounded), line and
column of an offset, the top-level keys' positions, and reading / writing a bounded UTF-8 file atomically."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from motions.formats.header import MotionFormatError
from motions.limits import read_bounded, short_repr

MAX_JSON_INT_DIGITS = 20
"""Longest integer literal a JSON motion may hold (a 64-bit seed has 20 digits); longer ones are refused,
not converted (a 400-digit integer overflows every float)."""


def line_col(text: str, offset: int) -> tuple[int, int]:
    """1-based (line, column) of ``offset`` in ``text``."""
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


class _BadNumberError(ValueError):
    """A JSON number literal refused while parsing (non-finite, or an integer too long)."""

    def __init__(self, token: str, why: str) -> None:
        super().__init__(token)
        self.token, self.why = token, why


def _parse_int(token: str) -> int:
    if len(token.lstrip("-")) > MAX_JSON_INT_DIGITS:
        raise _BadNumberError(token, f"an integer of more than {MAX_JSON_INT_DIGITS} digits")
    return int(token)


def _parse_float(token: str) -> float:
    value = float(token)
    if not math.isfinite(value):
        raise _BadNumberError(token, "a number beyond the range of a float")
    return value


def _parse_constant(token: str) -> float:
    raise _BadNumberError(token, "not a number (JSON has no NaN or Infinity)")


class KeyLocations(dict[str, tuple[int, int]]):
    """``key -> (line, column)`` of the first spelling of each top-level key, found when first asked for."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    def __missing__(self, key: str) -> tuple[int, int]:
        k = self.text.find(json.dumps(key))
        self[key] = line_col(self.text, k) if k >= 0 else (1, 1)
        return self[key]

    def get(self, key: str, default: object = None) -> tuple[int, int]:
        return self[key]


def json_load(text: str, source: str) -> Any:
    """``json.loads`` that refuses NaN, infinities, overlong integers and nesting too deep for Python, each
    as a :class:`MotionFormatError` naming the line."""
    try:
        return json.loads(text, parse_int=_parse_int, parse_float=_parse_float,
                          parse_constant=_parse_constant)
    except json.JSONDecodeError as e:
        raise MotionFormatError(source, f"not valid JSON: {e.msg}", e.lineno, e.colno) from None
    except _BadNumberError as e:
        at = line_col(text, max(text.find(e.token), 0))
        raise MotionFormatError(source, f"{short_repr(e.token)}: expected a finite number, got {e.why}",
                                *at) from None
    except RecursionError:
        depth = re.match(r"[\s\[{]*", text)
        at = line_col(text, depth.end() if depth else 0)
        raise MotionFormatError(source, "arrays or objects nested too deeply (a motion file nests 3 levels)",
                                *at) from None


def write_text(path: str | Path, text: str) -> Path:
    """Write a text file atomically (a temporary file renamed over ``path``): never half a motion."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
    tmp.replace(p)
    return p


def read_text(path: str | Path) -> str:
    """A UTF-8 text file of at most :data:`~motions.limits.MAX_FILE_BYTES`; a file that is not UTF-8 is an
    error naming the line."""
    raw = read_bounded(path, lambda message: MotionFormatError(str(path), message))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise MotionFormatError(str(path), "not UTF-8 text", raw[: e.start].count(b"\n") + 1) from None
