"""Comparing files of computed numbers across machines: numbers within a stated tolerance, everything else
exactly, and a failure that says the largest difference and where it is.

A float a machine computed through an iterative solve or a BLAS kernel (the retargeter's least squares, a
matrix product) can land on other last digits on another CPU, another OpenBLAS kernel or another numpy SIMD
path, so a byte comparison of such a file holds only on the machine that wrote it. Same seed on the same
machine stays a bit-for-bit check (those tests compare arrays with ``np.array_equal``); a file committed on
one machine and rebuilt on another is compared here.

:func:`json_differences` walks two JSON documents side by side: keys, strings, integers, booleans, nulls and
list lengths must be equal; two floats must agree within ``atol``, or, under a key the writer rounds (named
with its rounding unit in ``rounded``, e.g. an error in degrees kept to 0.01), within one unit: a rounding
flip.
:func:`folder_report` compares the files of two folders that way and keeps byte equality for the files that
are copied, not computed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

LIBRARY_ATOL_RAD = 1e-6
"""How far (rad) a rebuilt angle may be from the committed one. The retargeter's iterative least-squares
solves land on other last digits on another CPU, OpenBLAS kernel or numpy SIMD path (measured: up to 2e-7 rad
on the corpus punches, 1e-10 rounding flips elsewhere). 1e-6 rad (0.00006 deg) is far below anything
physical: an RCB file, the KHR-2HV's only way to a servo, steps positions by 90/256 deg (0.0061 rad, 6000
times more; RCB_FORMAT.md), and the retargeted files keep 1e-10 rad (tools.library_build.DECIMALS)."""

LIBRARY_ROUNDED = {"retarget_worst_error_deg": 0.01, "retarget_mean_error_deg": 0.001,
                   "leg_length_ratio": 1e-4, "max_lift_factor": 1e-3, "teacher_max_clearance_m": 1e-4,
                   "one_foot_deltas_deg": 1e-6}
"""The reports in the files' ``meta`` that library_build rounds (key: rounding unit): another machine's last
digits may flip their last kept decimal, one unit."""



@dataclass(frozen=True)
class Mismatch:
    """One place where a rebuilt file is not the committed one."""

    file: str
    where: str
    """Path inside the document, e.g. ``angles_rad[frame 12][joint rleg_joint_3]``."""
    what: str


@dataclass
class Report:
    """What :func:`folder_report` found: the mismatches, and the largest numeric difference seen (also where
    it was within tolerance)."""

    mismatches: list[Mismatch] = field(default_factory=list)
    largest: float = 0.0
    largest_at: str = ""
    files: int = 0

    @property
    def ok(self) -> bool:
        return not self.mismatches

    def note(self, diff: float, at: str) -> None:
        if diff > self.largest:
            self.largest, self.largest_at = diff, at

    def message(self, limit: int = 10) -> str:
        """One line per mismatch (at most ``limit``), then the largest numeric difference and where."""
        lines = [f"{m.file}: {m.where}: {m.what}" for m in self.mismatches[:limit]]
        if len(self.mismatches) > limit:
            lines.append(f"... and {len(self.mismatches) - limit} more")
        lines.append(f"largest numeric difference {self.largest:.3g} at {self.largest_at or '-'} "
                     f"({self.files} files compared)")
        return "\n".join(lines)


def _label(path: Sequence[str | int], names: Mapping[str, Sequence[str]]) -> str:
    """``angles_rad[frame 3][joint larm_joint_1]`` for a motion's angle, ``meta.x`` otherwise."""
    out = ""
    for i, p in enumerate(path):
        if isinstance(p, str):
            out += ("." if out else "") + p
        elif i >= 1 and path[i - 1] in names:  # the row of a (frames, joints) array: a frame
            out += f"[frame {p}]"
        elif i >= 2 and path[i - 2] in names and p < len(names[str(path[i - 2])]):
            out += f"[joint {names[str(path[i - 2])][p]}]"
        else:
            out += f"[{p}]"
    return out


@dataclass(frozen=True)
class _Rule:
    atol: float
    rounded: Mapping[str, float]
    names: Mapping[str, Sequence[str]]

    def allowed(self, path: Sequence[str | int]) -> float:
        units = [self.rounded[p] for p in path if isinstance(p, str) and p in self.rounded]
        return max([self.atol, *(u * (1 + 1e-9) for u in units)])


def json_differences(committed: Any, rebuilt: Any, atol: float, file: str = "", report: Report | None = None,
                     rounded: Mapping[str, float] | None = None) -> Report:
    """Compare two parsed JSON documents: floats within ``atol``, or within one rounding unit under a key of
    ``rounded`` (``{key: unit}``), everything else exactly. A motion's ``angles_rad`` mismatch is named by
    frame and joint (from the committed document's ``joint_names``)."""
    rep = report if report is not None else Report()
    names: dict[str, Sequence[str]] = {}
    if isinstance(committed, dict) and isinstance(committed.get("joint_names"), list):
        names = {"angles_rad": committed["joint_names"]}
    _walk(committed, rebuilt, [], file, rep, _Rule(atol, dict(rounded or {}), names))
    return rep


def _walk(a: Any, b: Any, path: list[str | int], file: str, rep: Report, rule: _Rule) -> None:
    where = _label(path, rule.names) or "(document)"
    if isinstance(a, float) or isinstance(b, float):
        _number(a, b, where, rule.allowed(path), file, rep)
    elif isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            rep.mismatches.append(Mismatch(file, where, f"keys {list(a)} became {list(b)}"))
            return
        for k in a:
            _walk(a[k], b[k], [*path, k], file, rep, rule)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            rep.mismatches.append(Mismatch(file, where, f"{len(a)} items became {len(b)}"))
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _walk(x, y, [*path, i], file, rep, rule)
    elif type(a) is not type(b) or a != b:
        rep.mismatches.append(Mismatch(file, where, f"{a!r} became {b!r}"))


def _number(a: Any, b: Any, where: str, allowed: float, file: str, rep: Report) -> None:
    numbers = (int, float)
    if isinstance(a, bool) or isinstance(b, bool) or not (isinstance(a, numbers) and isinstance(b, numbers)):
        rep.mismatches.append(Mismatch(file, where, f"{a!r} became {b!r}"))
        return
    if not (math.isfinite(a) and math.isfinite(b)):
        if not (a == b or (math.isnan(a) and math.isnan(b))):
            rep.mismatches.append(Mismatch(file, where, f"{a!r} became {b!r}"))
        return
    diff = abs(float(a) - float(b))
    rep.note(diff, f"{file}: {where}")
    if diff > allowed:
        rep.mismatches.append(Mismatch(file, where, f"{a!r} became {b!r} (difference {diff:.3g} > "
                                                     f"tolerance {allowed:.3g})"))


def folder_report(committed: Path, rebuilt: Path, names: Iterable[str], atol: float,
                  rounded: Mapping[str, float] | None = None, exact: Iterable[str] = ()) -> Report:
    """Compare the files ``names`` of folder ``rebuilt`` with those of ``committed``: ``.json`` files by
    :func:`json_differences` with ``atol`` and ``rounded``, other files and those in ``exact`` (copied, not
    computed) byte for byte."""
    rep = Report()
    exact_set = set(exact)
    for name in names:
        rep.files += 1
        old, new = committed / name, rebuilt / name
        if not old.is_file():
            rep.mismatches.append(Mismatch(name, "(file)", "not committed"))
            continue
        if not new.is_file():
            rep.mismatches.append(Mismatch(name, "(file)", "not rebuilt"))
            continue
        if name in exact_set or not name.endswith(".json"):
            if old.read_bytes() != new.read_bytes():
                rep.mismatches.append(Mismatch(name, "(file)",
                                               "bytes differ (a copied file, compared exactly)"))
            continue
        json_differences(json.loads(old.read_text(encoding="utf-8")),
                         json.loads(new.read_text(encoding="utf-8")), atol, name, rep, rounded)
    return rep
