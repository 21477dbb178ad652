"""The JSON motion file (``.json``): one object ``{"format": "imitate-motion", "version": 1, "robot",
"joint_names", "rate_hz", "angles_rad": [[...], ...], "name", "role", "provenance", "meta"}``; ``angles_rad``
is ``(frames, joints)`` in radians, written one frame per line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from motions import canonical
from motions.canonical import float_text
from motions.formats.header import (
    FORMAT,
    HEADER_KEYS,
    VERSION,
    MotionFormatError,
    check_header,
    check_unknown,
    check_version,
)
from motions.formats.text import KeyLocations, json_load, line_col, read_text, write_text
from motions.limits import MAX_FRAMES, short_repr, timing_problem
from motions.motion import Motion, MotionError

JSON_KEYS: tuple[str, ...] = (*HEADER_KEYS, "angles_rad")
"""The keys of a JSON motion: the header's and the angles."""


def motion_to_json(motion: Motion) -> str:
    """The JSON text of ``motion`` (one frame of ``angles_rad`` per line)."""
    head = {
        "format": FORMAT, "version": VERSION, "robot": motion.robot, "joint_names": list(motion.joint_names),
        "rate_hz": motion.rate_hz, "name": motion.name, "role": motion.role, "provenance": motion.provenance,
        "meta": motion.meta,
    }
    try:
        parts = [f"  {json.dumps(k)}: {canonical.dumps(v)}"
                 for k, v in head.items()]
    except (TypeError, ValueError) as e:
        raise MotionError(f"motion {motion.name or '(unnamed)'}: meta is not JSON-serialisable: "
                          f"{e}") from None
    rows = ",\n".join("    [" + ", ".join(map(float_text, row)) + "]" for row in motion.angles_rad)
    parts.append(f'  "angles_rad": [\n{rows}\n  ]')
    return "{\n" + ",\n".join(parts) + "\n}\n"


def motion_from_json(text: str, source: str = "<json>") -> Motion:
    """Parse the JSON text of a motion; errors name ``source`` with line and column.

    Bounds: the frames, rate and duration of :func:`motions.limits.timing_problem`, integers of at most
    :data:`~motions.formats.text.MAX_JSON_INT_DIGITS` digits, no NaN or infinity anywhere. Linear in the
    size of the text."""
    obj = json_load(text, source)
    if not isinstance(obj, dict):
        raise MotionFormatError(source, f"expected a JSON object with \"format\": \"{FORMAT}\"", 1, 1)
    where = KeyLocations(text)
    if obj.get("format") != FORMAT:
        raise MotionFormatError(source, f"format must be {FORMAT!r}, got {short_repr(obj.get('format'))}",
                                *where["format"])
    check_version(source, obj.get("version"), where)
    missing = [k for k in ("robot", "joint_names", "rate_hz", "angles_rad") if k not in obj]
    if missing:
        raise MotionFormatError(source, f"missing key(s) {', '.join(missing)}", 1, 1)
    check_unknown(source, list(obj), where, JSON_KEYS)
    head = check_header(source, obj, where)
    rows = obj["angles_rad"]
    if not isinstance(rows, list) or not rows:
        raise MotionFormatError(source, "angles_rad must be a non-empty list of frames", *where["angles_rad"])
    problem = timing_problem(head.rate_hz, len(rows))
    if problem:
        raise MotionFormatError(source, problem,
                                *where["angles_rad" if len(rows) > MAX_FRAMES else "rate_hz"])
    angles = _angles(rows, len(head.joint_names))
    if angles is None:
        _frame_error(text, source, rows, head.joint_names, where["angles_rad"])
    return Motion(robot=head.robot, joint_names=head.joint_names, rate_hz=head.rate_hz, angles_rad=angles,
                  name=head.name, role=head.role, provenance=head.provenance, meta=head.meta)


def _angles(rows: list[Any], n_joints: int) -> np.ndarray | None:
    """``(frames, n_joints)`` float angles if every row is a list of ``n_joints`` JSON numbers, else
    ``None``."""
    if not all(type(r) is list and len(r) == n_joints for r in rows):
        return None
    if not all(type(x) is float or type(x) is int for r in rows for x in r):
        return None  # booleans, strings, nulls (numpy would turn "1" and true into numbers)
    return np.array(rows, dtype=float)


def _json_array_rows(text: str, key_offset: int) -> list[int]:
    """Offsets of the elements of the JSON array that follows the key at ``key_offset`` (best effort; one
    linear pass, used only to place an error)."""
    dec = json.JSONDecoder()
    i = text.find("[", key_offset)
    out: list[int] = []
    if i < 0:
        return out
    i += 1
    while True:
        while i < len(text) and text[i] in " \t\r\n":
            i += 1
        if i >= len(text) or text[i] == "]":
            return out
        out.append(i)
        try:
            _, i = dec.raw_decode(text, i)
        except (json.JSONDecodeError, RecursionError):
            return out
        while i < len(text) and text[i] in " \t\r\n":
            i += 1
        if i < len(text) and text[i] == ",":
            i += 1
        else:
            return out


def _frame_error(text: str, source: str, rows: list[Any], joints: tuple[str, ...],
                 at: tuple[int, int]) -> NoReturn:
    """Raise the error for the first malformed frame of ``angles_rad``, placed on its line."""
    offsets = _json_array_rows(text, text.find('"angles_rad"'))
    for i, row in enumerate(rows):
        here = line_col(text, offsets[i]) if i < len(offsets) else at
        if not isinstance(row, list) or len(row) != len(joints):
            n = len(row) if isinstance(row, list) else "not a list"
            raise MotionFormatError(source, f"angles_rad frame {i} must have {len(joints)} angles "
                                            f"(one per joint name), got {n}", *here)
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, int | float):
                raise MotionFormatError(source, f"angles_rad frame {i}, joint {joints[j]}: expected a finite "
                                                f"angle in radians, got {short_repr(x)}", *here)
    raise AssertionError("unreachable: _angles refused a valid frame list")


def write_json(motion: Motion, path: str | Path) -> Path:
    return write_text(path, motion_to_json(motion))


def read_json(path: str | Path) -> Motion:
    return motion_from_json(read_text(path), str(path))
