"""Fujitsu's HOAP-2 CSV motion format: the files the real robot (and Webots' HOAP-2 controller) plays.

One row per sampling period (1 ms in every known file, so 1000 rows per second), no header, CRLF line
endings, 27 comma-separated fields (0-based, as Webots' HOAP-2 controller reads them; the whole format):

====== ===================================================================
col    content
====== ===================================================================
0      sampling period in ms (``1``)
1      ``2`` in every known row (meaning unknown; kept as read)
2-7    rleg_joint_1 … rleg_joint_6 (numeric order: yaw, roll, pitch, knee, ankle pitch, ankle roll)
8-11   rarm_joint_1 … rarm_joint_4
12-17  lleg_joint_1 … lleg_joint_6
18-21  larm_joint_1 … larm_joint_4
22     body_joint_1
23     ``60`` in every known row (meaning unknown)
24-26  ``R,R,R``
====== ===================================================================

Joint values are integer *pulses*: ``angle_deg = pulses / (209 * sign)`` with the per-joint sign of
:data:`PULSE_SIGN` (Webots' controller ``hoap2.c``). The format drives 21 of HOAP-2's 25 joints; the hands
(``larm_joint_5``, ``rarm_joint_5``) and the neck (``head_joint_1``, ``head_joint_2``) stay at home.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from motions.limits import MIN_RATE_HZ, read_bounded, short_repr, timing_problem
from motions.motion import Motion, MotionError
from robots import load

ROBOT = "hoap2"
PULSES_PER_DEG = 209
"""Encoder pulses per degree of joint rotation, the same for every joint."""

CSV_JOINTS: tuple[str, ...] = (
    "rleg_joint_1", "rleg_joint_2", "rleg_joint_3", "rleg_joint_4", "rleg_joint_5", "rleg_joint_6",
    "rarm_joint_1", "rarm_joint_2", "rarm_joint_3", "rarm_joint_4",
    "lleg_joint_1", "lleg_joint_2", "lleg_joint_3", "lleg_joint_4", "lleg_joint_5", "lleg_joint_6",
    "larm_joint_1", "larm_joint_2", "larm_joint_3", "larm_joint_4",
    "body_joint_1",
)
"""The joints stored in columns 2-22, in column order."""

FIRST_JOINT_COL = 2
N_FIELDS = 27
TRAILER = ("R", "R", "R")
"""Fields 24-26 of every row."""

PULSE_SIGN: dict[str, int] = {
    "body_joint_1": +1,
    "lleg_joint_1": +1, "lleg_joint_2": +1, "lleg_joint_3": +1,
    "lleg_joint_4": -1, "lleg_joint_5": -1, "lleg_joint_6": -1,
    "rleg_joint_1": +1, "rleg_joint_2": +1, "rleg_joint_3": -1,
    "rleg_joint_4": +1, "rleg_joint_5": +1, "rleg_joint_6": -1,
    "larm_joint_1": -1, "larm_joint_2": +1, "larm_joint_3": -1, "larm_joint_4": +1,
    "rarm_joint_1": +1, "rarm_joint_2": +1, "rarm_joint_3": -1, "rarm_joint_4": -1,
}
"""Sign of the pulses-per-radian factor of each joint (model angle = pulses / (209·sign) degrees)."""

CONSTANT_FIELDS = {1: "2", 23: "60"}
"""Fields :func:`write_hoap2_csv` writes as in Fujitsu's files (their meaning is not established)."""

_SIGN = np.array([PULSE_SIGN[j] for j in CSV_JOINTS], dtype=float)  # (21,) in column order


class Hoap2CsvError(MotionError):
    """A file that is not a well-formed HOAP-2 CSV motion; the message names the file and the line."""


def driven_joints() -> tuple[str, ...]:
    """The 21 joints the format stores, in the HOAP-2 model's joint order (the columns of a read motion)."""
    spec = load(ROBOT)
    return tuple(j for j in spec.joint_names if j in PULSE_SIGN)


def pulses_to_rad(pulses: np.ndarray) -> np.ndarray:
    """Convert ``(..., 21)`` pulses in column order (:data:`CSV_JOINTS`) to model angles in radians."""
    return np.radians(np.asarray(pulses, dtype=float) / (PULSES_PER_DEG * _SIGN))


def rad_to_pulses(angles_rad: np.ndarray) -> np.ndarray:
    """Convert ``(..., 21)`` model angles in column order (:data:`CSV_JOINTS`) to integer pulses."""
    return np.rint(np.degrees(np.asarray(angles_rad, dtype=float)) * PULSES_PER_DEG * _SIGN).astype(np.int64)


def _first_line(path: Path) -> str | None:
    if not path.is_file():  # a FIFO or a device: never opened (read_bounded refuses it with a message)
        return None
    with path.open("rb") as f:
        head = f.read(4096)
    try:
        text = head.decode("ascii")
    except UnicodeDecodeError:
        return None
    for line in text.splitlines():
        if line.strip():
            return line
    return None


def is_hoap2_csv(path: str | Path) -> bool:
    """True if the file's first non-empty line looks like a HOAP-2 CSV row (27 fields ending ``R,R,R``).

    A sniff for format detection: it reads only the start of the file and never raises for a readable
    path (a directory or a missing file gives ``False``).
    """
    p = Path(path)
    try:
        line = _first_line(p)
    except OSError:
        return False
    if line is None:
        return False
    fields = [f.strip() for f in line.split(",")]
    return len(fields) == N_FIELDS and tuple(fields[-3:]) == TRAILER


MAX_PULSES = 10 * 360 * PULSES_PER_DEG
"""Largest pulse magnitude read (ten turns); a larger value is refused as malformed before the joint-limit
check (a pulse of 10^30 would overflow the integer array)."""
MAX_PERIOD_MS = round(1000 / MIN_RATE_HZ)
"""Longest sampling period read (ms): the slowest rate a motion may have (Fujitsu's files use 1 ms)."""

_INTEGER = re.compile(r"[+-]?[0-9]{1,12}")


def _int_field(text: str, path: Path, lineno: int, col: int, what: str) -> int:
    """An ASCII integer field (``int()`` alone would take ``1_0`` and full-width digits)."""
    if not _INTEGER.fullmatch(text):
        raise Hoap2CsvError(f"{path}, line {lineno}: field {col + 1} ({what}) must be an integer, "
                            f"got {short_repr(text)}")
    return int(text)


def _text(path: Path) -> str:
    """The file's text (bounded in size, ASCII), or a :class:`Hoap2CsvError` naming the file (and line)."""
    try:
        raw = read_bounded(path, lambda message: Hoap2CsvError(f"{path}: {message}"))
    except OSError as e:
        raise Hoap2CsvError(f"cannot read HOAP-2 CSV {path}: {e.strerror or e}") from None
    try:
        return raw.decode("ascii")
    except UnicodeDecodeError as e:
        lineno = raw[: e.start].count(b"\n") + 1
        raise Hoap2CsvError(f"{path}, line {lineno}: not ASCII text (a HOAP-2 CSV is plain ASCII)") from None


def _period(field: str, path: Path, lineno: int, first_ms: int | None) -> int:
    """The sampling period (ms) of one row, which must equal the first row's ``first_ms`` when given."""
    period = _int_field(field, path, lineno, 0, "sampling period in ms")
    if not 0 < period <= MAX_PERIOD_MS:
        raise Hoap2CsvError(f"{path}, line {lineno}: sampling period must be 1 to {MAX_PERIOD_MS} ms "
                            f"(Fujitsu's files use 1), got {period}")
    if first_ms is not None and period != first_ms:
        raise Hoap2CsvError(
            f"{path}, line {lineno}: sampling period {period} ms differs from the first row's "
            f"{first_ms} ms (imitate reads fixed-rate files only)"
        )
    return period


def _parse(path: Path) -> tuple[np.ndarray, int, list[int]]:
    """Pulses ``(rows, 21)`` in column order, the sampling period (ms) and the file line of each row."""
    text = _text(path)
    rows: list[list[int]] = []
    linenos: list[int] = []
    period_ms: int | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != N_FIELDS:
            raise Hoap2CsvError(
                f"{path}, line {lineno}: expected {N_FIELDS} comma-separated fields "
                f"(period, 2, 21 joint pulses, 60, R, R, R), got {len(fields)}"
            )
        if tuple(fields[-3:]) != TRAILER:
            raise Hoap2CsvError(
                f"{path}, line {lineno}: fields 25-27 must be R,R,R, got {short_repr(','.join(fields[-3:]))}"
            )
        period_ms = _period(fields[0], path, lineno, period_ms)
        _int_field(fields[1], path, lineno, 1, "constant, 2 in Fujitsu's files")
        _int_field(fields[23], path, lineno, 23, "constant, 60 in Fujitsu's files")
        row = [_int_field(fields[FIRST_JOINT_COL + k], path, lineno, FIRST_JOINT_COL + k, f"{name} pulses")
               for k, name in enumerate(CSV_JOINTS)]
        big = [k for k, v in enumerate(row) if abs(v) > MAX_PULSES]
        if big:
            k = big[0]
            raise Hoap2CsvError(f"{path}, line {lineno}: field {FIRST_JOINT_COL + k + 1} ({CSV_JOINTS[k]} "
                                f"pulses) is {row[k]}, beyond +-{MAX_PULSES} (ten turns of the joint)")
        rows.append(row)
        linenos.append(lineno)
        problem = timing_problem(1000.0 / period_ms, len(rows))
        if problem:
            raise Hoap2CsvError(f"{path}, line {lineno}: {problem}")
    if period_ms is None:
        raise Hoap2CsvError(f"{path}: no motion rows (expected lines of {N_FIELDS} comma-separated fields)")
    return np.array(rows, dtype=np.int64), period_ms, linenos


def read_hoap2_csv(path: str | Path, rate_hz: float | None = None, *, check_limits: bool = True) -> Motion:
    """Read a HOAP-2 CSV file as a :class:`Motion` of robot ``"hoap2"``.

    Args:
        path: the CSV file.
        rate_hz: resample (linear interpolation) to this rate; ``None`` keeps the file's rate,
            ``1000 / sampling period`` Hz (1000 Hz for Fujitsu's files).
        check_limits: refuse angles outside the model's joint limits (half a pulse of tolerance).

    Returns:
        A motion over the 21 driven joints (:func:`driven_joints`, model order), angles in radians,
        ``(rows, 21)`` before resampling.

    Bounds (each refused with the line): at most :data:`~motions.limits.MAX_FILE_BYTES`, a sampling period
    of 1 to :data:`MAX_PERIOD_MS` ms, pulses within +-:data:`MAX_PULSES`, and the frames and duration of
    :func:`motions.limits.timing_problem` (600 s: 600 001 rows at 1 ms).

    Raises:
        Hoap2CsvError: the file cannot be read, a row is malformed, or (with ``check_limits``) an angle is
            outside its joint's range; the message names the file, the line and what was expected.
    """
    p = Path(path)
    pulses, period_ms, linenos = _parse(p)
    angles_csv = pulses_to_rad(pulses)  # (rows, 21) column order
    spec = load(ROBOT)
    joints = driven_joints()
    order = [CSV_JOINTS.index(j) for j in joints]
    angles = angles_csv[:, order]
    idx = spec.indices(joints)
    tol = math.radians(0.5 / PULSES_PER_DEG)  # half a pulse of rounding
    bad = (angles < spec.lower_rad[idx] - tol) | (angles > spec.upper_rad[idx] + tol)
    if check_limits and bad.any():
        r, j = map(int, np.argwhere(bad)[0])
        raise Hoap2CsvError(
            f"{p}, line {linenos[r]}: {joints[j]} = {math.degrees(angles[r, j]):.2f} deg "
            f"({pulses[r, order[j]]} pulses) is outside its range "
            f"[{math.degrees(spec.lower_rad[idx[j]]):.2f}, {math.degrees(spec.upper_rad[idx[j]]):.2f}] deg "
            f"(pass check_limits=False to read it anyway)"
        )
    motion = Motion(
        robot=ROBOT,
        joint_names=joints,
        rate_hz=1000.0 / period_ms,
        angles_rad=angles,
        name=p.stem,
        provenance=f"HOAP-2 CSV {p.name}",
        meta={"format": "hoap2-csv", "sampling_period_ms": period_ms, "source_rows": len(pulses)},
    )
    return motion if rate_hz is None else motion.resample(rate_hz)


def write_hoap2_csv(motion: Motion, path: str | Path) -> Path:
    """Write a HOAP-2 motion in Fujitsu's CSV format (1 ms rows, CRLF, no header).

    The motion is resampled to 1000 Hz if it has another rate. Joints it lacks are written at home.
    Joints the format cannot store (hands, neck) must stay at their home angle, else ``MotionError``.
    Angles are rounded to whole pulses (1/209 degree).

    Returns:
        The path written.
    """
    if motion.robot != ROBOT:
        raise MotionError(f"a HOAP-2 CSV holds hoap2 motions, not {motion.robot!r} "
                          f"({motion.name or 'unnamed'})")
    spec = load(ROBOT)
    motion.validate(spec)
    unstored = [j for j in motion.joint_names if j not in PULSE_SIGN]
    for j in unstored:
        col = motion.angles_rad[:, motion.joint_names.index(j)]
        if np.abs(col - spec.home_rad[spec.index(j)]).max() > 1e-9:
            raise MotionError(
                f"motion {motion.name or '(unnamed)'} moves {j}, which a HOAP-2 CSV cannot store "
                f"(it holds only {', '.join(CSV_JOINTS)}); keep {j} at home or drop it"
            )
    m = motion if motion.rate_hz == 1000.0 else motion.resample(1000.0)
    pulses = rad_to_pulses(m.select(CSV_JOINTS, spec))  # (frames, 21)
    p = Path(path)
    lines = [_row(r) for r in pulses]
    p.write_bytes(("\r\n".join(lines) + "\r\n").encode("ascii"))
    return p


def _row(pulses: Sequence[int]) -> str:
    fields = ["1", CONSTANT_FIELDS[1], *(str(int(v)) for v in pulses), CONSTANT_FIELDS[23], *TRAILER]
    return ",".join(fields)
