"""A robot folder's optional ``roles.toml``: fixes to the roles :mod:`robots.roles` derives from the model.

The file is small and every name in it is checked against the model::

    # roles.toml (next to scene.xml)
    [bends]                 # the elbow of an arm, the knee of a leg: a hinge of that limb's chain
    left_arm = "left_elbow"
    right_arm = "right_elbow"

    [joints]                # a hinge's limb and/or axis kind (roll, pitch, yaw: torso-frame x, y, z)
    waist_yaw = { limb = "torso", axis = "yaw" }

Limbs are :data:`robots.roles.LIMBS`. ``[joints]`` applies first, then ``[bends]`` (a joint moved to a limb
can be its bend); the bend a ``[bends]`` line replaces takes the axis kind of its home axis. Ordinals are
counted again afterwards. A wrong name, limb, axis or key is a one-line error naming the file and line.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from robots.roles import AXES, LIMBS, JointRole, Roles

ROLES_FILE = "roles.toml"
"""The file name, in a robot folder beside ``scene.xml``."""

MAX_ROLES_FILE_BYTES = 64 * 1024
"""A roles file is a few lines; a larger one is refused unread."""

_BENDABLE = ("left_arm", "right_arm", "left_leg", "right_leg")


class RolesFileError(ValueError):
    """A ``roles.toml`` that cannot be applied; the message names the file and line."""


def _line_of(text: str, section: str, key: str | None = None) -> int:
    """1-based line of ``[section]`` (or of ``key = ...`` inside it); 0 when not found."""
    head = re.compile(r"^\s*\[\s*" + re.escape(section) + r"\s*\]")
    item = re.compile(r"^\s*[\"']?" + re.escape(key) + r"[\"']?\s*=") if key is not None else None
    inside = False
    for n, line in enumerate(text.splitlines(), 1):
        if re.match(r"^\s*\[", line):
            inside = bool(head.match(line))
            if inside and item is None:
                return n
        elif inside and item is not None and item.match(line):
            return n
    return 0


def _kind_of(axis_torso: tuple[float, float, float]) -> str:
    return AXES[int(np.argmax(np.abs(axis_torso)))]


def _read(path: Path) -> tuple[str, dict[str, Any]]:
    """The roles file's text and its TOML tables, checked to be at most [bends] and [joints]."""
    if path.stat().st_size > MAX_ROLES_FILE_BYTES:
        raise RolesFileError(f"{path}: {path.stat().st_size} bytes; a roles file is at most "
                             f"{MAX_ROLES_FILE_BYTES} bytes")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        data = tomllib.loads(text)
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise RolesFileError(f"{path}: nested too deeply to be a roles file (a [bends] and a [joints] table "
                             "of names)") from None
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column \d+\)", str(e))
        where = f":{m.group(1)}" if m else ""
        raise RolesFileError(f"{path}{where}: not valid TOML: {str(e).split(' (at line')[0]}") from None
    for section in data:
        if section not in ("bends", "joints") or not isinstance(data[section], dict):
            n = next((i for i, ln in enumerate(text.splitlines(), 1) if section in ln), 0)
            raise RolesFileError(f"{path}{f':{n}' if n else ''}: unknown entry {section!r}; a roles file "
                                 "has the tables [bends] and [joints]")
    return text, data


def apply_roles_file(roles: Roles, path: Path) -> tuple[Roles, tuple[str, ...]]:
    """``roles`` with the fixes of ``path`` applied, and one line per change (what it was, what it is)."""
    text, data = _read(path)

    def fail(msg: str, section: str, key: str | None = None) -> RolesFileError:
        n = _line_of(text, section, key)
        return RolesFileError(f"{path}{f':{n}' if n else ''}: {msg}")

    by_joint = {r.joint: r for r in roles.joints}
    changes: list[str] = []
    for joint, fix in data.get("joints", {}).items():
        if joint not in by_joint:
            raise fail(f"[joints]: no hinge {joint!r} in the model; hinges: {', '.join(by_joint)}",
                       "joints", joint)
        if not isinstance(fix, dict) or not fix or set(fix) - {"limb", "axis"}:
            raise fail(f"[joints] {joint}: expected {{ limb = \"...\", axis = \"...\" }} (either or both)",
                       "joints", joint)
        r = by_joint[joint]
        limb, axis = fix.get("limb", r.limb), fix.get("axis", r.axis)
        if limb not in LIMBS:
            raise fail(f"[joints] {joint}: unknown limb {limb!r}; limbs: {', '.join(LIMBS)}", "joints", joint)
        if axis not in AXES:
            raise fail(f"[joints] {joint}: unknown axis {axis!r}; axes: {', '.join(AXES)} (an elbow or knee "
                       "is set in [bends])", "joints", joint)
        if (limb, axis) != (r.limb, r.axis):
            changes.append(f"{joint}: {r.limb} {r.axis} -> {limb} {axis}")
            by_joint[joint] = replace(r, limb=limb, axis=axis)
    for limb, joint in data.get("bends", {}).items():
        change = _move_bend(limb, joint, by_joint, fail)
        if change:
            changes.append(change)
    return _renumbered(roles, by_joint), tuple(changes)


def _move_bend(limb: str, joint: Any, by_joint: dict[str, JointRole],
               fail: Callable[[str, str, str], RolesFileError]) -> str | None:
    """Make ``joint`` the elbow or knee of ``limb`` in ``by_joint`` (the old one gets its axis back); the
    change line, or None when it already is."""
    if limb not in _BENDABLE:
        raise fail(f"[bends]: unknown limb {limb!r}; limbs with a bend: {', '.join(_BENDABLE)}",
                   "bends", limb)
    chain = [j for j in by_joint if by_joint[j].limb == limb]
    if not isinstance(joint, str) or joint not in chain:
        raise fail(f"[bends] {limb}: {joint!r} is not a hinge of the {limb}; its hinges: "
                   f"{', '.join(chain) or '-'}", "bends", limb)
    bend = "elbow" if limb.endswith("_arm") else "knee"
    old = [j for j in chain if by_joint[j].axis == bend]
    if old == [joint]:
        return None
    for j in old:
        by_joint[j] = replace(by_joint[j], axis=_kind_of(by_joint[j].axis_torso))
    by_joint[joint] = replace(by_joint[joint], axis=bend)
    return f"{limb} {bend}: {', '.join(old) or 'none'} -> {joint}"


def _renumbered(roles: Roles, by_joint: dict[str, JointRole]) -> Roles:
    """Roles in the model's hinge order with ordinals and chains counted again."""
    counts: dict[tuple[str, str], int] = {}
    joints: list[JointRole] = []
    chains: dict[str, tuple[str, ...]] = {limb: () for limb in LIMBS}
    for r0 in roles.joints:
        r = by_joint[r0.joint]
        n = counts.get((r.limb, r.axis), 0)
        counts[(r.limb, r.axis)] = n + 1
        joints.append(replace(r, ordinal=n))
        chains[r.limb] = (*chains[r.limb], r.joint)
    return Roles(joints=tuple(joints), chains=chains, leaves=dict(roles.leaves))
