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
import re
import zipfile
import zlib
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

import robots
from motions import canonical
from motions.canonical import float_text
from motions.limits import MAX_FILE_BYTES, MAX_FRAMES, read_bounded, short_repr, timing_problem
from motions.motion import ROLES, Motion, MotionError
from robots.discovery import robot_dirs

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

    found = robot_dirs()  # the built-ins and the robots added with `imitate robots add`
    if not isinstance(robot, str) or robot not in found:
        raise err("robot", f"robot must be one of {', '.join(found)}, got {short_repr(robot)}")
    if (not isinstance(joints, Sequence) or isinstance(joints, str) or not joints
            or not all(isinstance(j, str) for j in joints)):
        raise err("joint_names",
                  f"joint_names must be a non-empty list of joint names, got {short_repr(joints)}")
    names = tuple(joints)
    dup = sorted(j for j, n in Counter(names).items() if n > 1)
    if dup:
        raise err("joint_names", f"joint_names lists {short_repr(', '.join(dup))} more than once")
    if robots.scene_path(robot).exists():
        spec = robots.load(robot)
        bad = [j for j in names if j not in spec.joint_names]
        if bad:
            raise err("joint_names", f"{robot} has no joint(s) {', '.join(map(short_repr, bad[:3]))}"
                                     f"{f' (and {len(bad) - 3} more)' if len(bad) > 3 else ''}; "
                                     f"valid joints: {', '.join(spec.joint_names)}")
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not (math.isfinite(rate) and rate > 0):
        raise err("rate_hz", f"rate_hz must be a number > 0 (samples per second), got {short_repr(rate)}")
    if not isinstance(role, str) or role not in ROLES:
        raise err("role", f"role must be one of {', '.join(map(repr, ROLES))}, got {short_repr(role)}")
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
        raise MotionError(f"motion {motion.name or '(unnamed)'}: meta is not JSON-serialisable: "
                          f"{e}") from None
    rows = ",\n".join("    [" + ", ".join(map(float_text, row)) + "]" for row in motion.angles_rad)
    parts.append(f'  "angles_rad": [\n{rows}\n  ]')
    return "{\n" + ",\n".join(parts) + "\n}\n"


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


MAX_JSON_INT_DIGITS = 20
"""Longest integer literal a JSON motion may hold (a 64-bit seed has 20 digits); longer ones are refused,
not converted (a 400-digit integer overflows every float)."""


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


class _KeyLocations(dict[str, tuple[int, int]]):
    """``key -> (line, column)`` of the first spelling of each top-level key, found when first asked for."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    def __missing__(self, key: str) -> tuple[int, int]:
        k = self.text.find(json.dumps(key))
        self[key] = _line_col(self.text, k) if k >= 0 else (1, 1)
        return self[key]

    def get(self, key: str, default: object = None) -> tuple[int, int]:
        return self[key]


def _json_load(text: str, source: str) -> Any:
    """``json.loads`` that refuses NaN, infinities, overlong integers and nesting too deep for Python, each
    as a :class:`MotionFormatError` naming the line."""
    try:
        return json.loads(text, parse_int=_parse_int, parse_float=_parse_float,
                          parse_constant=_parse_constant)
    except json.JSONDecodeError as e:
        raise MotionFormatError(source, f"not valid JSON: {e.msg}", e.lineno, e.colno) from None
    except _BadNumberError as e:
        at = _line_col(text, max(text.find(e.token), 0))
        raise MotionFormatError(source, f"{short_repr(e.token)}: expected a finite number, got {e.why}",
                                *at) from None
    except RecursionError:
        depth = re.match(r"[\s\[{]*", text)
        at = _line_col(text, depth.end() if depth else 0)
        raise MotionFormatError(source, "arrays or objects nested too deeply (a motion file nests 3 levels)",
                                *at) from None


def motion_from_json(text: str, source: str = "<json>") -> Motion:
    """Parse the JSON text of a motion; errors name ``source`` with line and column.

    Bounds: the frames, rate and duration of :func:`motions.limits.timing_problem`, integers of at most
    :data:`MAX_JSON_INT_DIGITS` digits, no NaN or infinity anywhere. Linear in the size of the text."""
    obj = _json_load(text, source)
    if not isinstance(obj, dict):
        raise MotionFormatError(source, f"expected a JSON object with \"format\": \"{FORMAT}\"", 1, 1)
    where = _KeyLocations(text)
    if obj.get("format") != FORMAT:
        raise MotionFormatError(source, f"format must be {FORMAT!r}, got {short_repr(obj.get('format'))}",
                                *where["format"])
    version = obj.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise MotionFormatError(source, f"version must be an integer >= 1, got {short_repr(version)}",
                                *where["version"])
    if version > VERSION:
        raise MotionFormatError(source, f"version {version} is newer than this imitate reads ({VERSION}); "
                                        f"upgrade imitate", *where["version"])
    missing = [k for k in ("robot", "joint_names", "rate_hz", "angles_rad") if k not in obj]
    if missing:
        raise MotionFormatError(source, f"missing key(s) {', '.join(missing)}", 1, 1)
    unknown = sorted(set(obj) - {"format", "version", "robot", "joint_names", "rate_hz", "angles_rad", "name",
                                 "role", "provenance", "meta"})
    if unknown:
        raise MotionFormatError(source,
                                f"unknown key {short_repr(unknown[0])}; valid keys: format, version, robot, "
                                        f"joint_names, rate_hz, angles_rad, name, role, provenance, meta",
                                *where[unknown[0]])
    robot, joints, rate = _check_fields(source, obj["robot"], obj["joint_names"], obj["rate_hz"],
                                        obj.get("role", ""), where)
    for key in ("name", "provenance"):
        if not isinstance(obj.get(key, ""), str):
            raise MotionFormatError(source, f"{key} must be a string, got {short_repr(obj[key])}",
                                    *where[key])
    meta = obj.get("meta", {})
    if not isinstance(meta, dict):
        raise MotionFormatError(source, f"meta must be an object, got {short_repr(meta)}", *where["meta"])
    rows = obj["angles_rad"]
    if not isinstance(rows, list) or not rows:
        raise MotionFormatError(source, "angles_rad must be a non-empty list of frames", *where["angles_rad"])
    problem = timing_problem(rate, len(rows))
    if problem:
        raise MotionFormatError(source, problem,
                                *where["angles_rad" if len(rows) > MAX_FRAMES else "rate_hz"])
    angles = _angles(rows, len(joints))
    if angles is None:
        _frame_error(text, source, rows, joints, where["angles_rad"])
    return Motion(robot=robot, joint_names=joints, rate_hz=rate, angles_rad=angles,
                  name=obj.get("name", ""), role=obj.get("role", ""), provenance=obj.get("provenance", ""),
                  meta=meta)


def _angles(rows: list[Any], n_joints: int) -> np.ndarray | None:
    """``(frames, n_joints)`` float angles if every row is a list of ``n_joints`` JSON numbers, else
    ``None``."""
    if not all(type(r) is list and len(r) == n_joints for r in rows):
        return None
    if not all(type(x) is float or type(x) is int for r in rows for x in r):
        return None  # booleans, strings, nulls (numpy would turn "1" and true into numbers)
    return np.array(rows, dtype=float)


def _frame_error(text: str, source: str, rows: list[Any], joints: tuple[str, ...],
                 at: tuple[int, int]) -> NoReturn:
    """Raise the error for the first malformed frame of ``angles_rad``, placed on its line."""
    offsets = _json_array_rows(text, text.find('"angles_rad"'))
    for i, row in enumerate(rows):
        here = _line_col(text, offsets[i]) if i < len(offsets) else at
        if not isinstance(row, list) or len(row) != len(joints):
            n = len(row) if isinstance(row, list) else "not a list"
            raise MotionFormatError(source, f"angles_rad frame {i} must have {len(joints)} angles "
                                            f"(one per joint name), got {n}", *here)
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, int | float):
                raise MotionFormatError(source, f"angles_rad frame {i}, joint {joints[j]}: expected a finite "
                                                f"angle in radians, got {short_repr(x)}", *here)
    raise AssertionError("unreachable: _angles refused a valid frame list")


def _write_text(path: str | Path, text: str) -> Path:
    """Write a text file atomically (a temporary file renamed over ``path``): never half a motion."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
    tmp.replace(p)
    return p


def _read_text(path: str | Path) -> str:
    """A UTF-8 text file of at most :data:`~motions.motion.MAX_FILE_BYTES`; a file that is not UTF-8 is an
    error naming the line."""
    raw = read_bounded(path, lambda message: MotionFormatError(str(path), message))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise MotionFormatError(str(path), "not UTF-8 text", raw[: e.start].count(b"\n") + 1) from None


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


_DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")


def _csv_number(text: str) -> float | None:
    """A finite number spelled in ASCII decimal (``-1.5``, ``2e-3``), else ``None``: ``float()`` alone would
    take ``nan``, ``inf``, ``1_0`` and full-width digits."""
    if not _DECIMAL.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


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
                                                    f"{VERSION}', got {short_repr(raw)}", n, 1)
                m = re.fullmatch(r".*version ([0-9]{1,9})", body)
                if m is None:
                    raise MotionFormatError(source, f"cannot read the version in {short_repr(raw)}", n, 1)
                version = int(m.group(1))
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
                                            f"got {short_repr(raw)}", n, 1)
        fields = [f.strip() for f in raw.split(",")]
        if columns is None:
            if fields[0] != CSV_TIME_COLUMN:
                raise MotionFormatError(source, f"expected the header row '{CSV_TIME_COLUMN},<joint>,...', "
                                                f"got {short_repr(raw)}", n, 1)
            columns, col_line = fields[1:], n
            continue
        if len(fields) != len(columns) + 1:
            raise MotionFormatError(source, f"expected {len(columns) + 1} fields ({CSV_TIME_COLUMN} and "
                                            f"{len(columns)} joint angles), got {len(fields)}", n)
        vals = []
        for c, f in enumerate(fields):
            v = _csv_number(f)
            if v is None:
                what = CSV_TIME_COLUMN if c == 0 else f"{columns[c - 1]} (radians)"
                raise MotionFormatError(source,
                                        f"{what} must be a number (finite, ASCII decimal), got "
                                        f"{short_repr(f)}",
                                        n, c + 1)
            vals.append(v)
        rows.append(vals)
        row_lines.append(n)
        if len(rows) > MAX_FRAMES:
            raise MotionFormatError(source,
                                    f"more than the {MAX_FRAMES} frames imitate reads (600 s at 1 kHz)", n)
    if columns is None:
        raise MotionFormatError(source, f"no header row '{CSV_TIME_COLUMN},<joint>,...'")
    if not rows:
        raise MotionFormatError(source, "no frames after the header row", col_line)
    missing = [k for k in ("robot", "rate_hz") if k not in header]
    if missing:
        raise MotionFormatError(source,
                                f"missing header comment(s) {', '.join(f'# {k}: ...' for k in missing)}", 1)
    where = {k: (header_line[k], 1) for k in header_line}
    where["joint_names"] = (col_line, 2)
    rate_number = _csv_number(header["rate_hz"])
    rate_value: object = header["rate_hz"] if rate_number is None else rate_number
    meta: Any = {}
    if header.get("meta"):
        try:
            meta = _json_load(header["meta"], source)
        except MotionFormatError as e:
            raise MotionFormatError(source, f"meta: {e.message}", header_line["meta"]) from None
        if not isinstance(meta, dict):
            raise MotionFormatError(source, "meta must be a JSON object", header_line["meta"])
    robot, joints, rate = _check_fields(source, header["robot"], columns, rate_value, header.get("role", ""),
                                        where)
    problem = timing_problem(rate, len(rows))
    if problem:
        raise MotionFormatError(source, problem, *where["rate_hz"])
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
    """Read our NPZ (never with pickles). Bounds: the file and the arrays' total size at most
    :data:`~motions.limits.MAX_FILE_BYTES` (checked before anything is decompressed), and the frames, rate
    and duration of :func:`motions.limits.timing_problem`."""
    p = Path(path)
    src = str(p)
    raw = read_bounded(p, lambda message: MotionFormatError(src, message))
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            unpacked = sum(info.file_size for info in z.infolist())
        if unpacked > MAX_FILE_BYTES:
            raise MotionFormatError(src, f"its arrays unpack to {unpacked} bytes, more than the "
                                         f"{MAX_FILE_BYTES // (1024 * 1024)} MiB a motion file may have")
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            missing = [k for k in ("angles_rad", "joint_names", "header") if k not in npz.files]
            if missing:
                raise MotionFormatError(src, f"missing array(s) {', '.join(missing)}; an imitate NPZ holds "
                                             f"angles_rad, joint_names and header")
            angles = npz["angles_rad"]
            names = npz["joint_names"]
            header_array = npz["header"]
    except MotionFormatError:
        raise
    except ValueError as e:
        if "pickle" in str(e):
            raise MotionFormatError(src, "an array needs pickles, which imitate never reads") from None
        raise MotionFormatError(src,
                                f"not an NPZ archive of numpy arrays ({short_repr(str(e), 80)})") from None
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError,
            UnicodeDecodeError) as e:
        raise MotionFormatError(src, f"not an NPZ archive ({type(e).__name__}: "
                                     f"{short_repr(str(e), 80)})") from None
    if header_array.ndim != 0 or header_array.dtype.kind != "U":
        raise MotionFormatError(src, f"array 'header' must be one JSON string, got {header_array.dtype} "
                                     f"{header_array.shape}")
    try:
        header = _json_load(str(header_array), src)
    except MotionFormatError as e:
        raise MotionFormatError(src, f"array 'header': {e.message}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise MotionFormatError(src, f"array 'header' must be a JSON object with format {FORMAT!r}")
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= VERSION:
        raise MotionFormatError(src,
                                f"header version {short_repr(version)} is not one this imitate reads "
                                f"({VERSION})")
    if names.ndim != 1 or names.dtype.kind != "U":
        raise MotionFormatError(src, f"array 'joint_names' must be 1-D text, got {names.dtype} {names.shape}")
    robot, joints, rate = _check_fields(src, header.get("robot"), [str(n) for n in names],
                                        header.get("rate_hz"),
                                        header.get("role", ""), {})
    if angles.ndim != 2 or angles.shape[1] != len(joints) or angles.shape[0] < 1 or angles.dtype.kind != "f":
        raise MotionFormatError(src, f"array 'angles_rad' must be float (frames >= 1, {len(joints)}), got "
                                     f"{angles.dtype} {angles.shape}")
    problem = timing_problem(rate, angles.shape[0])
    if problem:
        raise MotionFormatError(src, problem)
    angles = angles.astype(float)
    if not np.all(np.isfinite(angles)):
        f, j = map(int, np.argwhere(~np.isfinite(angles))[0])
        raise MotionFormatError(src, f"angles_rad frame {f}, joint {joints[j]} is {angles[f, j]}")
    for key in ("name", "role", "provenance"):
        if not isinstance(header.get(key, ""), str):
            raise MotionFormatError(src, f"header {key} must be a string, got {short_repr(header[key])}")
    meta = header.get("meta", {})
    if not isinstance(meta, dict):
        raise MotionFormatError(src, "header meta must be an object")
    return Motion(robot=robot, joint_names=joints, rate_hz=rate, angles_rad=angles,
                  name=header.get("name", ""), role=header.get("role", ""),
                  provenance=header.get("provenance", ""), meta=meta)
