"""imitate's own motion files: :class:`Motion` to and from JSON, CSV and NPZ.

**JSON** (``.json``): one object ``{"format": "imitate-motion", "version": 1, "robot", "joint_names",
"rate_hz", "angles_rad": [[...], ...], "name", "role", "provenance", "meta"}``; ``angles_rad`` is
``(frames, joints)`` in radians, written one frame per line.

**CSV** (``.csv``): ``#`` comment lines stating the format, robot, name, rate and units (and role,
provenance and meta as JSON), then the header row ``time_s,<joint>,...`` and one row per frame: the time in
seconds, then the joint angles in **radians**. The time column must be ``i / rate_hz``.

**NPZ** (``.npz``): arrays ``angles_rad`` ``(frames, joints)`` float64, ``joint_names`` (unicode) and
``header`` (a JSON string with the other fields), read without pickles.

Floats are written canonically (:mod:`motions.canonical`: shortest round-trip spelling, no negative zero),
so a motion reads back bit for bit and equal values write equal bytes. Every
reader validates and raises :class:`MotionFormatError` naming the file, the line (and column) and what was
expected. Joint names are checked against the robot's model; angle limits are not (use
:meth:`Motion.validate`).
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import robots
from motions import canonical
from motions.canonical import float_text
from motions.motion import ROLES, Motion, MotionError

FORMAT = "imitate-motion"
VERSION = 1
CSV_TIME_COLUMN = "time_s"
TIME_TOLERANCE_S = 1e-6
"""How far a CSV time may be from ``i / rate_hz`` (the file spells times with 9 significant digits)."""


class MotionFormatError(MotionError):
    """A malformed motion file; the message starts with ``<file>:<line>[:<column>]:``."""

    def __init__(self, source: str, message: str, line: int = 0, column: int = 0) -> None:
        where = source + (f":{line}" if line else "") + (f":{column}" if line and column else "")
        super().__init__(f"{where}: {message}")
        self.source, self.line, self.column, self.message = source, line, column, message


# ---------------------------------------------------------------------------------------------- checks
def _check_fields(source: str, robot: object, joints: object, rate: object, role: object,
                  where: dict[str, tuple[int, int]]) -> tuple[str, tuple[str, ...], float]:
    """Validate the shared fields; ``where`` gives (line, column) of each field for messages."""

    def err(key: str, msg: str) -> MotionFormatError:
        line, col = where.get(key, (0, 0))
        return MotionFormatError(source, msg, line, col)

    if not isinstance(robot, str) or robot not in robots.ROBOT_NAMES:
        raise err("robot", f"robot must be one of {', '.join(robots.ROBOT_NAMES)}, got {robot!r}")
    if (not isinstance(joints, Sequence) or isinstance(joints, str) or not joints
            or not all(isinstance(j, str) for j in joints)):
        raise err("joint_names", f"joint_names must be a non-empty list of joint names, got {joints!r}")
    names = tuple(joints)
    dup = sorted({j for j in names if names.count(j) > 1})
    if dup:
        raise err("joint_names", f"joint_names lists {', '.join(dup)} more than once")
    if robots.scene_path(robot).exists():
        spec = robots.load(robot)
        bad = [j for j in names if j not in spec.joint_names]
        if bad:
            raise err("joint_names", f"{robot} has no joint(s) {', '.join(map(repr, bad))}; "
                                     f"valid joints: {', '.join(spec.joint_names)}")
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not (math.isfinite(rate) and rate > 0):
        raise err("rate_hz", f"rate_hz must be a number > 0 (samples per second), got {rate!r}")
    if not isinstance(role, str) or role not in ROLES:
        raise err("role", f"role must be one of {', '.join(map(repr, ROLES))}, got {role!r}")
    return robot, names, float(rate)


def _line_col(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


# ---------------------------------------------------------------------------------------------- JSON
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
        raise MotionError(f"motion {motion.name or '(unnamed)'}: meta is not JSON-serialisable: {e}") from None
    rows = ",\n".join("    [" + ", ".join(map(float_text, row)) + "]" for row in motion.angles_rad)
    parts.append(f'  "angles_rad": [\n{rows}\n  ]')
    return "{\n" + ",\n".join(parts) + "\n}\n"


def _json_array_rows(text: str, key_offset: int) -> list[int]:
    """Offsets of the elements of the JSON array that follows the key at ``key_offset`` (best effort)."""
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
        except json.JSONDecodeError:
            return out
        while i < len(text) and text[i] in " \t\r\n":
            i += 1
        if i < len(text) and text[i] == ",":
            i += 1
        else:
            return out


def motion_from_json(text: str, source: str = "<json>") -> Motion:
    """Parse the JSON text of a motion; errors name ``source`` with line and column."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise MotionFormatError(source, f"not valid JSON: {e.msg}", e.lineno, e.colno) from None
    if not isinstance(obj, dict):
        raise MotionFormatError(source, f"expected a JSON object with \"format\": \"{FORMAT}\"", 1, 1)
    dec = json.JSONDecoder()
    where: dict[str, tuple[int, int]] = {}
    for key in obj:
        k = text.find(json.dumps(key))
        if k >= 0:
            where[key] = _line_col(text, k)
    if obj.get("format") != FORMAT:
        raise MotionFormatError(source, f"format must be {FORMAT!r}, got {obj.get('format')!r}",
                                *where.get("format", (1, 1)))
    version = obj.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise MotionFormatError(source, f"version must be an integer >= 1, got {version!r}",
                                *where.get("version", (1, 1)))
    if version > VERSION:
        raise MotionFormatError(source, f"version {version} is newer than this imitate reads ({VERSION}); "
                                        f"upgrade imitate", *where.get("version", (1, 1)))
    missing = [k for k in ("robot", "joint_names", "rate_hz", "angles_rad") if k not in obj]
    if missing:
        raise MotionFormatError(source, f"missing key(s) {', '.join(missing)}", 1, 1)
    unknown = sorted(set(obj) - {"format", "version", "robot", "joint_names", "rate_hz", "angles_rad", "name",
                                 "role", "provenance", "meta"})
    if unknown:
        raise MotionFormatError(source, f"unknown key {unknown[0]!r}; valid keys: format, version, robot, "
                                        f"joint_names, rate_hz, angles_rad, name, role, provenance, meta",
                                *where.get(unknown[0], (1, 1)))
    robot, joints, rate = _check_fields(source, obj["robot"], obj["joint_names"], obj["rate_hz"],
                                        obj.get("role", ""), where)
    for key in ("name", "provenance"):
        if not isinstance(obj.get(key, ""), str):
            raise MotionFormatError(source, f"{key} must be a string, got {obj[key]!r}", *where.get(key, (1, 1)))
    meta = obj.get("meta", {})
    if not isinstance(meta, dict):
        raise MotionFormatError(source, f"meta must be an object, got {meta!r}", *where.get("meta", (1, 1)))
    rows = obj["angles_rad"]
    row_at = where.get("angles_rad", (1, 1))
    if not isinstance(rows, list) or not rows:
        raise MotionFormatError(source, "angles_rad must be a non-empty list of frames", *row_at)
    offsets = _json_array_rows(text, text.find('"angles_rad"'))
    for i, row in enumerate(rows):
        at = _line_col(text, offsets[i]) if i < len(offsets) else row_at
        if not isinstance(row, list) or len(row) != len(joints):
            n = len(row) if isinstance(row, list) else "not a list"
            raise MotionFormatError(source, f"angles_rad frame {i} must have {len(joints)} angles "
                                            f"(one per joint name), got {n}", *at)
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise MotionFormatError(source, f"angles_rad frame {i}, joint {joints[j]}: expected a finite "
                                                f"angle in radians, got {x!r}", *at)
    del dec
    return Motion(robot=robot, joint_names=joints, rate_hz=rate, angles_rad=np.array(rows, dtype=float),
                  name=obj.get("name", ""), role=obj.get("role", ""), provenance=obj.get("provenance", ""),
                  meta=meta)


def _write_text(path: str | Path, text: str) -> Path:
    """Write a text file atomically (a temporary file renamed over ``path``): never half a motion."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
    tmp.replace(p)
    return p


def _read_text(path: str | Path) -> str:
    """A UTF-8 text file; a file that is not UTF-8 is an error naming the line."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raw = p.read_bytes()
        raise MotionFormatError(str(p), "not UTF-8 text", raw[: e.start].count(b"\n") + 1) from None


def write_json(motion: Motion, path: str | Path) -> Path:
    return _write_text(path, motion_to_json(motion))


def read_json(path: str | Path) -> Motion:
    return motion_from_json(_read_text(path), str(path))


# ---------------------------------------------------------------------------------------------- CSV
_CSV_KEYS = ("robot", "name", "rate_hz", "role", "provenance", "meta")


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


def motion_from_csv(text: str, source: str = "<csv>") -> Motion:
    """Parse our CSV text; errors name ``source``, the line and the column (1-based field number)."""
    header: dict[str, str] = {}
    header_line: dict[str, int] = {}
    columns: list[str] | None = None
    col_line = 0
    rows: list[list[float]] = []
    row_lines: list[int] = []
    first_comment = True
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            body = line[1:].strip()
            if first_comment:
                first_comment = False
                if not body.startswith(f"{FORMAT} CSV"):
                    raise MotionFormatError(source, f"expected the first line '# {FORMAT} CSV, version "
                                                    f"{VERSION}', got {raw!r}", n, 1)
                try:
                    version = int(body.rsplit("version", 1)[1])
                except (IndexError, ValueError):
                    raise MotionFormatError(source, f"cannot read the version in {raw!r}", n, 1) from None
                if version > VERSION:
                    raise MotionFormatError(source, f"version {version} is newer than this imitate reads "
                                                    f"({VERSION}); upgrade imitate", n, 1)
                continue
            key, colon, value = body.partition(":")
            if colon and key.strip() in _CSV_KEYS:
                header[key.strip()] = value.strip()
                header_line[key.strip()] = n
            continue
        if first_comment:
            raise MotionFormatError(source, f"expected the first line '# {FORMAT} CSV, version {VERSION}', "
                                            f"got {raw!r}", n, 1)
        fields = [f.strip() for f in raw.split(",")]
        if columns is None:
            if fields[0] != CSV_TIME_COLUMN:
                raise MotionFormatError(source, f"expected the header row '{CSV_TIME_COLUMN},<joint>,...', "
                                                f"got {raw!r}", n, 1)
            columns, col_line = fields[1:], n
            continue
        if len(fields) != len(columns) + 1:
            raise MotionFormatError(source, f"expected {len(columns) + 1} fields ({CSV_TIME_COLUMN} and "
                                            f"{len(columns)} joint angles), got {len(fields)}", n)
        vals = []
        for c, f in enumerate(fields):
            try:
                v = float(f)
            except ValueError:
                what = CSV_TIME_COLUMN if c == 0 else f"{columns[c - 1]} (radians)"
                raise MotionFormatError(source, f"{what} must be a number, got {f!r}", n, c + 1) from None
            if not math.isfinite(v):
                raise MotionFormatError(source, f"expected a finite number, got {f!r}", n, c + 1)
            vals.append(v)
        rows.append(vals)
        row_lines.append(n)
    if columns is None:
        raise MotionFormatError(source, f"no header row '{CSV_TIME_COLUMN},<joint>,...'")
    if not rows:
        raise MotionFormatError(source, "no frames after the header row", col_line)
    missing = [k for k in ("robot", "rate_hz") if k not in header]
    if missing:
        raise MotionFormatError(source, f"missing header comment(s) {', '.join(f'# {k}: ...' for k in missing)}", 1)
    where = {k: (header_line[k], 1) for k in header_line}
    where["joint_names"] = (col_line, 2)
    try:
        rate_value: object = float(header["rate_hz"])
    except ValueError:
        rate_value = header["rate_hz"]
    meta: Any = {}
    if header.get("meta"):
        try:
            meta = json.loads(header["meta"])
        except json.JSONDecodeError as e:
            raise MotionFormatError(source, f"meta is not valid JSON: {e.msg}", header_line["meta"]) from None
        if not isinstance(meta, dict):
            raise MotionFormatError(source, "meta must be a JSON object", header_line["meta"])
    robot, joints, rate = _check_fields(source, header["robot"], columns, rate_value, header.get("role", ""),
                                        where)
    data = np.array(rows, dtype=float)
    expected = np.arange(len(rows)) / rate
    off = np.abs(data[:, 0] - expected) > TIME_TOLERANCE_S + 1e-9 * np.abs(expected)
    if off.any():
        i = int(np.argmax(off))
        raise MotionFormatError(source, f"{CSV_TIME_COLUMN} of frame {i} is {data[i, 0]!r} s, expected "
                                        f"{expected[i]:.9g} s: the time column must be evenly spaced at "
                                        f"rate_hz = {rate:g}", row_lines[i], 1)
    return Motion(robot=robot, joint_names=joints, rate_hz=rate, angles_rad=data[:, 1:],
                  name=header.get("name", ""), role=header.get("role", ""),
                  provenance=header.get("provenance", ""), meta=meta)


def write_csv(motion: Motion, path: str | Path) -> Path:
    return _write_text(path, motion_to_csv(motion))


def read_csv(path: str | Path) -> Motion:
    return motion_from_csv(_read_text(path), str(path))


def is_our_csv(path: str | Path) -> bool:
    """True if the file starts with our CSV's first comment line (a sniff; never raises)."""
    try:
        with Path(path).open("rb") as f:
            head = f.read(256).decode("utf-8", errors="replace")
    except OSError:
        return False
    return head.lstrip().startswith(f"# {FORMAT} CSV")


# ---------------------------------------------------------------------------------------------- NPZ
def write_npz(motion: Motion, path: str | Path) -> Path:
    p = Path(path)
    header = {"format": FORMAT, "version": VERSION, "robot": motion.robot, "rate_hz": motion.rate_hz,
              "name": motion.name, "role": motion.role, "provenance": motion.provenance, "meta": motion.meta}
    buf = io.BytesIO()
    np.savez(buf, angles_rad=np.asarray(motion.angles_rad, dtype=np.float64),
             joint_names=np.array(motion.joint_names, dtype=np.str_),
             header=np.array(canonical.dumps(header), dtype=np.str_))
    p.write_bytes(buf.getvalue())
    return p


def read_npz(path: str | Path) -> Motion:
    p = Path(path)
    src = str(p)
    try:
        npz = np.load(p, allow_pickle=False)
    except (ValueError, OSError, zipfile.BadZipFile) as e:
        if isinstance(e, FileNotFoundError):
            raise
        raise MotionFormatError(src, f"not an NPZ archive ({e})") from None
    with npz:
        missing = [k for k in ("angles_rad", "joint_names", "header") if k not in npz.files]
        if missing:
            raise MotionFormatError(src, f"missing array(s) {', '.join(missing)}; an imitate NPZ holds "
                                         f"angles_rad, joint_names and header")
        try:
            angles = npz["angles_rad"]
            names = npz["joint_names"]
            header_text = str(npz["header"])
        except ValueError as e:
            raise MotionFormatError(src, f"an array needs pickles, which imitate never reads ({e})") from None
    try:
        header = json.loads(header_text)
    except json.JSONDecodeError as e:
        raise MotionFormatError(src, f"array 'header' is not valid JSON: {e.msg}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise MotionFormatError(src, f"array 'header' must be a JSON object with format {FORMAT!r}")
    if not isinstance(header.get("version"), int) or header["version"] > VERSION:
        raise MotionFormatError(src, f"header version {header.get('version')!r} is not one this imitate "
                                     f"reads ({VERSION})")
    if names.ndim != 1 or names.dtype.kind != "U":
        raise MotionFormatError(src, f"array 'joint_names' must be 1-D text, got {names.dtype} {names.shape}")
    robot, joints, rate = _check_fields(src, header.get("robot"), [str(n) for n in names], header.get("rate_hz"),
                                        header.get("role", ""), {})
    if angles.ndim != 2 or angles.shape[1] != len(joints) or angles.shape[0] < 1 or angles.dtype.kind != "f":
        raise MotionFormatError(src, f"array 'angles_rad' must be float (frames >= 1, {len(joints)}), got "
                                     f"{angles.dtype} {angles.shape}")
    if not np.all(np.isfinite(angles)):
        f, j = map(int, np.argwhere(~np.isfinite(angles))[0])
        raise MotionFormatError(src, f"angles_rad frame {f}, joint {joints[j]} is {angles[f, j]}")
    meta = header.get("meta", {})
    if not isinstance(meta, dict):
        raise MotionFormatError(src, "header meta must be an object")
    return Motion(robot=robot, joint_names=joints, rate_hz=rate, angles_rad=angles.astype(float),
                  name=str(header.get("name", "")), role=str(header.get("role", "")),
                  provenance=str(header.get("provenance", "")), meta=meta)
