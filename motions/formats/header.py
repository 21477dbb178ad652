"""The header contract of imitate's motion files, one for JSON, CSV and NPZ: what every file states besides
its angles, and the checks every reader applies to it in the same order with the same messages.

A header holds ``format`` (``"imitate-motion"``), ``version`` (an integer, 1 … :data:`VERSION`), ``robot``
(a robot imitate finds), ``joint_names`` (distinct joints of that robot, at least one), ``rate_hz`` (a
finite number > 0; its bounds with the frame count: :func:`motions.limits.timing_problem`), and the optional
``name``, ``role`` (one of :data:`motions.motion.ROLES`), ``provenance`` (strings) and ``meta`` (a JSON
object). Each format spells them its own way (JSON keys, CSV ``#`` comments and header row, the NPZ
``header`` array and ``joint_names`` array); :func:`check_header` checks what was read.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import robots
from motions.limits import short_repr
from motions.motion import ROLES, MotionError
from robots.discovery import robot_dirs

FORMAT = "imitate-motion"
VERSION = 1

HEADER_KEYS: tuple[str, ...] = ("format", "version", "robot", "joint_names", "rate_hz", "name", "role",
                                "provenance", "meta")
"""Every header field, in the order the files write them."""
REQUIRED_KEYS: tuple[str, ...] = ("robot", "joint_names", "rate_hz")
"""The fields a file must state (``format`` and ``version`` are checked first, by each reader's framing)."""

Where = Mapping[str, tuple[int, int]]
"""``field -> (line, column)`` of each field in the file, for messages; (0, 0) or absent: no line."""


class MotionFormatError(MotionError):
    """A malformed motion file; the message starts with ``<file>:<line>[:<column>]:``."""

    def __init__(self, source: str, message: str, line: int = 0, column: int = 0) -> None:
        where = source + (f":{line}" if line else "") + (f":{column}" if line and column else "")
        super().__init__(f"{where}: {message}")
        self.source, self.line, self.column, self.message = source, line, column, message


@dataclass(frozen=True)
class Header:
    """A checked header: everything of a motion but its angles."""

    robot: str
    joint_names: tuple[str, ...]
    rate_hz: float
    name: str = ""
    role: str = ""
    provenance: str = ""
    meta: dict[str, Any] = field(default_factory=dict)


def _error(source: str, where: Where, key: str, message: str) -> MotionFormatError:
    line, col = where.get(key, (0, 0))
    return MotionFormatError(source, message, line, col)


def check_version(source: str, version: object, where: Where) -> int:
    """``version`` if it is an integer 1 … :data:`VERSION`, else the error every reader gives."""
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise _error(source, where, "version", f"version must be an integer >= 1, got {short_repr(version)}")
    if version > VERSION:
        raise _error(source, where, "version", f"version {version} is newer than this imitate reads "
                                               f"({VERSION}); upgrade imitate")
    return version


def check_unknown(source: str, keys: Sequence[str], where: Where,
                  allowed: Sequence[str] = HEADER_KEYS) -> None:
    """Refuse a key that is not a header field (a typo would otherwise be ignored silently)."""
    unknown = sorted(set(keys) - set(allowed))
    if unknown:
        raise _error(source, where, unknown[0], f"unknown key {short_repr(unknown[0])}; valid keys: "
                                                f"{', '.join(allowed)}")


def check_header(source: str, fields: Mapping[str, object], where: Where) -> Header:
    """The :class:`Header` of ``fields`` (as read: any types), or the first problem as a
    :class:`MotionFormatError` placed by ``where``. The same checks, in the same order, for every format."""
    missing = [k for k in REQUIRED_KEYS if k not in fields]
    if missing:
        raise MotionFormatError(source, f"missing field(s) {', '.join(missing)}", 1 if where else 0,
                                1 if where else 0)
    robot = _robot(source, fields["robot"], where)
    joints = _joints(source, robot, fields["joint_names"], where)
    rate = fields["rate_hz"]
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not (math.isfinite(rate) and rate > 0):
        raise _error(source, where, "rate_hz",
                     f"rate_hz must be a number > 0 (samples per second), got {short_repr(rate)}")
    role = fields.get("role", "")
    if not isinstance(role, str) or role not in ROLES:
        raise _error(source, where, "role", f"role must be one of {', '.join(map(repr, ROLES))}, got "
                                            f"{short_repr(role)}")
    for key in ("name", "provenance"):
        if not isinstance(fields.get(key, ""), str):
            raise _error(source, where, key, f"{key} must be a string, got {short_repr(fields[key])}")
    meta = fields.get("meta", {})
    if not isinstance(meta, dict):
        raise _error(source, where, "meta", f"meta must be a JSON object, got {short_repr(meta)}")
    return Header(robot=robot, joint_names=joints, rate_hz=float(rate), name=str(fields.get("name", "")),
                  role=role, provenance=str(fields.get("provenance", "")), meta=meta)


def _robot(source: str, robot: object, where: Where) -> str:
    found = robot_dirs()  # the built-ins and the robots added with `imitate robots add`
    if not isinstance(robot, str) or robot not in found:
        raise _error(source, where, "robot",
                     f"robot must be one of {', '.join(found)}, got {short_repr(robot)}")
    return robot


def _joints(source: str, robot: str, joints: object, where: Where) -> tuple[str, ...]:
    if (not isinstance(joints, Sequence) or isinstance(joints, str) or not joints
            or not all(isinstance(j, str) for j in joints)):
        raise _error(source, where, "joint_names",
                     f"joint_names must be a non-empty list of joint names, got {short_repr(joints)}")
    names = tuple(joints)
    dup = sorted(j for j, n in Counter(names).items() if n > 1)
    if dup:
        raise _error(source, where, "joint_names",
                     f"joint_names lists {short_repr(', '.join(dup))} more than once")
    if robots.scene_path(robot).exists():
        spec = robots.load(robot)
        bad = [j for j in names if j not in spec.joint_names]
        if bad:
            raise _error(source, where, "joint_names",
                         f"{robot} has no joint(s) {', '.join(map(short_repr, bad[:3]))}"
                         f"{f' (and {len(bad) - 3} more)' if len(bad) > 3 else ''}; "
                         f"valid joints: {', '.join(spec.joint_names)}")
    return names
