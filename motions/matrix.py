"""The conversion matrix: student joint angles as weighted sums of teacher joint angles.

The matrix acts on angles measured from each robot's home pose, so the teacher standing still maps to the
student standing still::

    student[:, s] = home_s[s] + W @ (teacher[:, t] - home_t[t]) (+ b)     clipped to the student's limits

``W`` is ``(len(student_joints), len(teacher_joints))``; student joints outside ``student_joints`` stay at
home. The JSON form (``"format": "imitate-conversion-matrix"``) is documented in ``docs/usage.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import robots
from motions import canonical
from motions.motion import Motion, MotionError

FORMAT = "imitate-conversion-matrix"
VERSION = 1


class MatrixError(ValueError):
    """A conversion matrix file or value that is malformed or does not fit its robots."""


@dataclass(frozen=True, eq=False)
class ConversionMatrix:
    """Weights ``(n_student, n_teacher)`` and an optional bias ``(n_student,)`` in radians."""

    teacher: str
    student: str
    teacher_joints: tuple[str, ...]
    student_joints: tuple[str, ...]
    weights: np.ndarray
    bias_rad: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = np.asarray(self.weights, dtype=float)
        shape = (len(self.student_joints), len(self.teacher_joints))
        if w.shape != shape:
            raise MatrixError(f"weights must be (student x teacher) = {shape}, got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise MatrixError("weights contain non-finite values")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "teacher_joints", tuple(self.teacher_joints))
        object.__setattr__(self, "student_joints", tuple(self.student_joints))
        if self.bias_rad is not None:
            b = np.asarray(self.bias_rad, dtype=float)
            if b.shape != (shape[0],):
                raise MatrixError(f"bias_rad must have {shape[0]} values (one per student joint), got "
                                  f"{b.shape}")
            object.__setattr__(self, "bias_rad", b)

    # ------------------------------------------------------------------ applying
    def apply_full(self, teacher_full_rad: np.ndarray) -> np.ndarray:
        """Convert ``(frames, teacher.dof)`` teacher angles to ``(frames, student.dof)`` student angles."""
        ts, ss = robots.load(self.teacher), robots.load(self.student)
        ti, si = ts.indices(self.teacher_joints), ss.indices(self.student_joints)
        delta = teacher_full_rad[:, ti] - ts.home_rad[ti]
        out = np.tile(ss.home_rad, (teacher_full_rad.shape[0], 1))
        conv = delta @ self.weights.T + ss.home_rad[si]
        if self.bias_rad is not None:
            conv = conv + self.bias_rad
        out[:, si] = conv
        return ss.clip(out)

    def apply(self, teacher_motion: Motion) -> Motion:
        """Convert a teacher motion into a student motion over all student joints (same rate and frames)."""
        if teacher_motion.robot != self.teacher:
            raise MotionError(
                f"motion {teacher_motion.name!r} is for {teacher_motion.robot}, but this matrix converts "
                f"{self.teacher} motions"
            )
        ts, ss = robots.load(self.teacher), robots.load(self.student)
        student = self.apply_full(teacher_motion.full(ts))
        return Motion.from_full(
            ss,
            student,
            teacher_motion.rate_hz,
            name=f"{teacher_motion.name}@{self.student}" if teacher_motion.name else "",
            role=teacher_motion.role,
            provenance=f"converted from {teacher_motion.name or 'a teacher motion'} by a conversion matrix",
        )

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "teacher": {"robot": self.teacher, "joints": list(self.teacher_joints)},
            "student": {"robot": self.student, "joints": list(self.student_joints)},
            "relative_to_home": True,
            "weights": self.weights.tolist(),
            "bias_rad": None if self.bias_rad is None else self.bias_rad.tolist(),
            "meta": self.meta,
        }

    def save(self, path: str | Path) -> Path:
        """Write the JSON form atomically (a temporary file renamed over ``path``)."""
        p = Path(path)
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(canonical.dumps(self.to_json(), indent=2) + "\n", encoding="utf-8")
        tmp.replace(p)
        return p

    @classmethod
    def from_json(cls, data: Any, where: str = "matrix") -> ConversionMatrix:
        """Parse the JSON form; errors name ``where`` and the offending key."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise MatrixError(f"{where}: not a conversion matrix (expected \"format\": \"{FORMAT}\")")
        if data.get("version") != VERSION:
            raise MatrixError(f"{where}: unsupported version {data.get('version')!r} (expected {VERSION})")
        try:
            teacher, student = data["teacher"], data["student"]
            m = cls(
                teacher=str(teacher["robot"]),
                student=str(student["robot"]),
                teacher_joints=tuple(teacher["joints"]),
                student_joints=tuple(student["joints"]),
                weights=np.asarray(data["weights"], dtype=float),
                bias_rad=None if data.get("bias_rad") is None else np.asarray(data["bias_rad"], dtype=float),
                meta=dict(data.get("meta") or {}),
            )
        except KeyError as e:
            raise MatrixError(f"{where}: missing key {e.args[0]!r}") from None
        except (TypeError, ValueError) as e:
            raise MatrixError(f"{where}: {e}") from None
        for role, name, joints in (("teacher", m.teacher, m.teacher_joints),
                                   ("student", m.student, m.student_joints)):
            try:
                robots.check_joint_names(robots.load(name), joints, f"{where}: {role}")
            except KeyError as e:
                raise MatrixError(str(e)) from None
        return m

    @classmethod
    def load(cls, path: str | Path) -> ConversionMatrix:
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise MatrixError(f"{p}:{e.lineno}:{e.colno}: invalid JSON: {e.msg}") from None
        return cls.from_json(data, where=str(p))
