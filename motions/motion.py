"""The :class:`Motion` type: joint-angle trajectories of one robot, sampled at a fixed rate."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from motions.limits import MAX_FRAMES, timing_problem

if TYPE_CHECKING:
    from robots import RobotSpec

ROLES = ("train", "test", "source", "corpus", "")
"""Roles a motion may have in an experiment ("" means none; "corpus": a motion of the cross-validation corpus,
training or held out by turns, see motions/corpus.py)."""

LIMIT_TOLERANCE_RAD = 1e-6
"""Angles this far outside a joint limit still validate (rounding in file formats)."""

class MotionError(ValueError):
    """A motion that does not fit its robot (unknown joint, angle out of range, wrong shape)."""


@dataclass(frozen=True, eq=False)
class Motion:
    """A robot motion: joint angles over time.

    Attributes:
        robot: robot name (``"hoap2"`` or ``"khr2hv"``).
        joint_names: the model's names of the columns of ``angles_rad`` (a subset of the robot's joints,
            in any order; joints not listed are at home).
        rate_hz: sample rate; frame ``i`` is at time ``i / rate_hz`` seconds.
        angles_rad: ``(frames, len(joint_names))`` joint angles in radians.
        name, role, provenance: metadata; ``meta`` holds anything else (JSON-serialisable).
    """

    robot: str
    joint_names: tuple[str, ...]
    rate_hz: float
    angles_rad: np.ndarray
    name: str = ""
    role: str = ""
    provenance: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        a = np.asarray(self.angles_rad, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(self.joint_names):
            raise MotionError(
                f"motion {self.name or '(unnamed)'}: angles must be (frames, {len(self.joint_names)}) "
                f"for joints {list(self.joint_names)}, got shape {a.shape}"
            )
        if a.shape[0] < 1:
            raise MotionError(f"motion {self.name or '(unnamed)'} has no frames")
        if not np.all(np.isfinite(a)):
            raise MotionError(f"motion {self.name or '(unnamed)'} has non-finite angles")
        problem = timing_problem(self.rate_hz, a.shape[0])
        if problem:
            raise MotionError(f"motion {self.name or '(unnamed)'}: {problem}")
        if len(set(self.joint_names)) != len(self.joint_names):
            raise MotionError(f"motion {self.name or '(unnamed)'} lists a joint twice: {self.joint_names}")
        a.setflags(write=False)
        object.__setattr__(self, "angles_rad", a)
        object.__setattr__(self, "joint_names", tuple(self.joint_names))

    # ------------------------------------------------------------------ shape and time
    @property
    def frames(self) -> int:
        return int(self.angles_rad.shape[0])

    @property
    def duration_s(self) -> float:
        """Time of the last frame (s); a one-frame motion lasts 0 s."""
        return (self.frames - 1) / self.rate_hz

    @property
    def times_s(self) -> np.ndarray:
        """``(frames,)`` sample times in seconds."""
        return np.arange(self.frames) / self.rate_hz

    def with_(self, **changes: Any) -> Motion:
        """A copy with some fields replaced."""
        return replace(self, **changes)

    # ------------------------------------------------------------------ robot checks
    def validate(self, spec: RobotSpec, where: str | None = None) -> Motion:
        """Check the motion against its robot; raises :class:`MotionError` naming joint and frame."""
        src = where or f"motion {self.name or '(unnamed)'}"
        if spec.name != self.robot:
            raise MotionError(f"{src} is for robot {self.robot!r}, not {spec.name!r}")
        from robots import check_joint_names

        try:
            check_joint_names(spec, self.joint_names, src)
        except KeyError as e:
            raise MotionError(str(e)) from None
        idx = spec.indices(self.joint_names)
        lo = spec.lower_rad[idx] - LIMIT_TOLERANCE_RAD
        hi = spec.upper_rad[idx] + LIMIT_TOLERANCE_RAD
        bad = (self.angles_rad < lo) | (self.angles_rad > hi)
        if bad.any():
            f, j = map(int, np.argwhere(bad)[0])
            raise MotionError(
                f"{src}: joint {self.joint_names[j]} at frame {f} (t={f / self.rate_hz:.3f} s) is "
                f"{np.degrees(self.angles_rad[f, j]):.2f} deg, outside its range "
                f"[{np.degrees(spec.lower_rad[idx[j]]):.2f}, {np.degrees(spec.upper_rad[idx[j]]):.2f}] deg "
                f"({int(bad.sum())} sample(s) out of range in all)"
            )
        return self

    def full(self, spec: RobotSpec) -> np.ndarray:
        """``(frames, spec.dof)`` angles for every joint of the robot, home where the motion has none."""
        out = np.tile(spec.home_rad, (self.frames, 1))
        out[:, spec.indices(self.joint_names)] = self.angles_rad
        return out

    def select(self, joints: Sequence[str], spec: RobotSpec | None = None) -> np.ndarray:
        """``(frames, len(joints))`` angles of the given joints; joints the motion lacks are at home
        (which needs ``spec``)."""
        cols = []
        for j in joints:
            if j in self.joint_names:
                cols.append(self.angles_rad[:, self.joint_names.index(j)])
            elif spec is not None:
                cols.append(np.full(self.frames, spec.home_rad[spec.index(j)]))
            else:
                raise MotionError(f"motion {self.name or '(unnamed)'} has no joint {j!r}")
        return np.stack(cols, axis=1) if cols else np.zeros((self.frames, 0))

    @classmethod
    def from_full(cls, spec: RobotSpec, angles_rad: np.ndarray, rate_hz: float, **meta: Any) -> Motion:
        """A motion over all joints of ``spec`` from a ``(frames, spec.dof)`` array."""
        return cls(robot=spec.name, joint_names=spec.joint_names, rate_hz=rate_hz, angles_rad=angles_rad,
                   **meta)

    # ------------------------------------------------------------------ resampling
    def resample(self, rate_hz: float, frames: int | None = None) -> Motion:
        """Linearly interpolated copy at ``rate_hz``; ``frames`` defaults to covering the same duration."""
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise MotionError(f"resample rate must be > 0, got {rate_hz}")
        n = frames if frames is not None else round(min(self.duration_s * rate_hz, MAX_FRAMES)) + 1
        problem = timing_problem(rate_hz, n)
        if problem:
            raise MotionError(f"motion {self.name or '(unnamed)'} resampled: {problem}")
        t_new = np.arange(n) / rate_hz
        t_old = self.times_s
        out = np.empty((n, self.angles_rad.shape[1]))
        for j in range(out.shape[1]):
            out[:, j] = np.interp(t_new, t_old, self.angles_rad[:, j])
        return replace(self, rate_hz=float(rate_hz), angles_rad=out)

    def resample_frames(self, frames: int) -> Motion:
        """Copy with exactly ``frames`` samples spanning the same duration (the paper uses 80 over 5 s)."""
        if frames < 2:
            raise MotionError(f"need at least 2 frames, got {frames}")
        if self.frames < 2:
            return replace(self, angles_rad=np.repeat(self.angles_rad, frames, axis=0))
        rate = (frames - 1) / self.duration_s
        return self.resample(rate, frames=frames)
