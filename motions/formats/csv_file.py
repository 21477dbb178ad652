"""The CSV motion file (``.csv``): ``#`` comment lines stating the format, robot, name, rate and units (and
role, provenance and meta as JSON), then the header row ``time_s,<joint>,...`` and one row per frame: the
time in seconds, then the joint angles in **radians**. The time column must be ``i / rate_hz``.

:func:`motion_from_csv` reads in three steps: the header (:func:`_read_header`: the first comment line, the
``# key: value`` comments and the column row), the rows (:func:`_read_rows`: numbers, one per column), and
the time steps (:func:`_check_times`: evenly spaced at ``rate_hz``); the header contract is
:func:`motions.formats.header.check_header`, as for JSON and NPZ.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motions import canonical
from motions.canonical import float_text
from motions.formats.header import FORMAT, VERSION, Header, MotionFormatError, check_header, check_version
from motions.formats.text import json_load, read_text, write_text
from motions.limits import MAX_FRAMES, short_repr, timing_problem
from motions.motion import Motion

CSV_TIME_COLUMN = "time_s"
TIME_TOLERANCE_S = 1e-6
"""How far a CSV time may be from ``i / rate_hz`` (the file spells times with 9 significant digits)."""

CSV_KEYS: tuple[str, ...] = ("robot", "name", "rate_hz", "role", "provenance", "meta")
"""The header fields a ``# key: value`` comment states; other comments (``# units: ...``) are comments."""


def motion_to_csv(motion: Motion) -> str:
    """The CSV text of ``motion`` (LF line endings)."""
    meta = canonical.dumps(motion.meta)
    one_line = [(k, str(v).replace("\r", " ").replace("\n", " "))
                for k, v in (("name", motion.name), ("provenance", motion.provenance))]
    lines = [
        f"# {FORMAT} CSV, version {VERSION}",
        f"# robot: {motion.robot}",
        f"# {one_line[0][0]}: {one_line[0][1]}",
        f"# rate_hz: {motion.rate_hz!r}",
        f"# role: {motion.role}",
        f"# {one_line[1][0]}: {one_line[1][1]}",
        f"# meta: {meta}",
        f"# units: {CSV_TIME_COLUMN} in seconds (frame i at i / rate_hz); joint angles in radians",
        ",".join((CSV_TIME_COLUMN, *motion.joint_names)),
    ]
    for i, row in enumerate(motion.angles_rad):
        lines.append(",".join((f"{i / motion.rate_hz:.9g}", *map(float_text, row))))
    return "\n".join(lines) + "\n"


_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_VERSION = re.compile(r".*version ([0-9]{1,9})")
_INTEGER = re.compile(r"[+-]?[0-9]{1,18}")


def _csv_number(text: str) -> float | None:
    """A finite number spelled in ASCII decimal (``-1.5``, ``2e-3``), else ``None``: ``float()`` alone would
    take ``nan``, ``inf``, ``1_0`` and full-width digits."""
    if not _DECIMAL.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


@dataclass
class _Parsed:
    """What the header part of a CSV motion said, with the line of each field."""

    fields: dict[str, str] = field(default_factory=dict)
    lines: dict[str, int] = field(default_factory=dict)
    columns: list[str] = field(default_factory=list)
    column_line: int = 0
    first_row: int = 0
    """Index into the file's lines of the first frame row (after the column row)."""


def _first_line_error(source: str, raw: str, n: int) -> MotionFormatError:
    return MotionFormatError(source, f"expected the first line '# {FORMAT} CSV, version {VERSION}', got "
                                     f"{short_repr(raw)}", n, 1)


def _read_header(lines: list[str], source: str) -> _Parsed:
    """The first comment line (format and version), the ``# key: value`` comments and the column row."""
    out = _Parsed()
    first = True
    for i, raw in enumerate(lines):
        n, line = i + 1, raw.strip()
        if not line:
            continue
        if not line.startswith("#"):
            if first:
                raise _first_line_error(source, raw, n)
            columns = [f.strip() for f in raw.split(",")]
            if columns[0] != CSV_TIME_COLUMN:
                raise MotionFormatError(source, f"expected the header row '{CSV_TIME_COLUMN},<joint>,...', "
                                                f"got {short_repr(raw)}", n, 1)
            out.columns, out.column_line, out.first_row = columns[1:], n, i + 1
            return out
        body = line[1:].strip()
        if first:
            first = False
            if not body.startswith(f"{FORMAT} CSV"):
                raise _first_line_error(source, raw, n)
            m = _VERSION.fullmatch(body)
            if m is None:
                raise MotionFormatError(source, f"cannot read the version in {short_repr(raw)}", n, 1)
            check_version(source, int(m.group(1)), {"version": (n, 1)})
            continue
        key, colon, value = body.partition(":")
        if colon and key.strip() in CSV_KEYS:
            out.fields[key.strip()] = value.strip()
            out.lines[key.strip()] = n
    raise MotionFormatError(source, f"no header row '{CSV_TIME_COLUMN},<joint>,...'")


def _read_rows(lines: list[str], start: int, columns: list[str], source: str) -> tuple[list[list[float]],
                                                                                        list[int]]:
    """The frame rows from ``lines[start:]``: ``(rows, their line numbers)``; each row is the time and one
    finite number per joint column."""
    rows: list[list[float]] = []
    row_lines: list[int] = []
    for i in range(start, len(lines)):
        n, raw = i + 1, lines[i]
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in raw.split(",")]
        if len(fields) != len(columns) + 1:
            raise MotionFormatError(source, f"expected {len(columns) + 1} fields ({CSV_TIME_COLUMN} and "
                                            f"{len(columns)} joint angles), got {len(fields)}", n)
        vals = []
        for c, f in enumerate(fields):
            v = _csv_number(f)
            if v is None:
                what = CSV_TIME_COLUMN if c == 0 else f"{columns[c - 1]} (radians)"
                raise MotionFormatError(source, f"{what} must be a number (finite, ASCII decimal), got "
                                                f"{short_repr(f)}", n, c + 1)
            vals.append(v)
        rows.append(vals)
        row_lines.append(n)
        if len(rows) > MAX_FRAMES:
            raise MotionFormatError(source,
                                    f"more than the {MAX_FRAMES} frames imitate reads (600 s at 1 kHz)", n)
    return rows, row_lines


def _check_header(parsed: _Parsed, source: str) -> Header:
    """The header contract applied to what the comments and the column row said."""
    missing = [k for k in ("robot", "rate_hz") if k not in parsed.fields]
    if missing:
        raise MotionFormatError(source,
                                f"missing header comment(s) {', '.join(f'# {k}: ...' for k in missing)}", 1)
    where = {k: (line, 1) for k, line in parsed.lines.items()}
    where["joint_names"] = (parsed.column_line, 2)
    fields: dict[str, Any] = {**parsed.fields, "joint_names": parsed.columns}
    text = parsed.fields["rate_hz"]
    rate: object = _csv_number(text)
    if rate is not None and _INTEGER.fullmatch(text):
        rate = int(text)  # as JSON reads "16": the messages show it as written
    fields["rate_hz"] = text if rate is None else rate
    fields["meta"] = {}
    if parsed.fields.get("meta"):
        try:
            fields["meta"] = json_load(parsed.fields["meta"], source)
        except MotionFormatError as e:
            raise MotionFormatError(source, f"meta: {e.message}", parsed.lines["meta"]) from None
    return check_header(source, fields, where)


def _check_times(data: np.ndarray, rate_hz: float, row_lines: list[int], source: str) -> None:
    """The time column (``data[:, 0]``, s) must be frame ``i`` at ``i / rate_hz``."""
    expected = np.arange(len(data)) / rate_hz
    off = np.abs(data[:, 0] - expected) > TIME_TOLERANCE_S + 1e-9 * np.abs(expected)
    if off.any():
        i = int(np.argmax(off))
        raise MotionFormatError(source, f"{CSV_TIME_COLUMN} of frame {i} is {data[i, 0]!r} s, expected "
                                        f"{expected[i]:.9g} s: the time column must be evenly spaced at "
                                        f"rate_hz = {rate_hz:g}", row_lines[i], 1)


def motion_from_csv(text: str, source: str = "<csv>") -> Motion:
    """Parse our CSV text; errors name ``source``, the line and the column (1-based field number)."""
    lines = text.splitlines()
    parsed = _read_header(lines, source)
    rows, row_lines = _read_rows(lines, parsed.first_row, parsed.columns, source)
    if not rows:
        raise MotionFormatError(source, "no frames after the header row", parsed.column_line)
    head = _check_header(parsed, source)
    problem = timing_problem(head.rate_hz, len(rows))
    if problem:
        raise MotionFormatError(source, problem, parsed.lines["rate_hz"], 1)
    data = np.array(rows, dtype=float)
    _check_times(data, head.rate_hz, row_lines, source)
    return Motion(robot=head.robot, joint_names=head.joint_names, rate_hz=head.rate_hz,
                  angles_rad=data[:, 1:], name=head.name, role=head.role, provenance=head.provenance,
                  meta=head.meta)


def write_csv(motion: Motion, path: str | Path) -> Path:
    return write_text(path, motion_to_csv(motion))


def read_csv(path: str | Path) -> Motion:
    return motion_from_csv(read_text(path), str(path))


def is_our_csv(path: str | Path) -> bool:
    """True if the file starts with our CSV's first comment line (a sniff; never raises)."""
    try:
        if not Path(path).is_file():  # a FIFO or a device: never opened here
            return False
        with Path(path).open("rb") as f:
            head = f.read(256).decode("utf-8", errors="replace")
    except OSError:
        return False
    return head.lstrip().startswith(f"# {FORMAT} CSV")
