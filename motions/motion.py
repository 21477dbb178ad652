"""The :class:`Motion` type: joint-angle trajectories of one robot, sampled at a fixed rate."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from robots import RobotSpec, check_joint_names

ROLES = ("train", "test", "source", "")
"""Roles a motion may have in an experiment ("" means none)."""

LIMIT_TOLERANCE_RAD = 1e-6
"""Angles this far outside a joint limit still validate (rounding in file formats)."""

# Bounds on what a motion may be. Every reader refuses a file beyond them with a one-line error naming the
# file (and line); :class:`Motion` itself refuses them too, so no code path builds such a motion. They are
# far beyond any real motion (Kondo's longest file, the scenario demo_all.RCB, plays 75 s; Fujitsu's HOAP-2
# files are sampled at 1 kHz) and keep one simulation bounded: a 600 s episode is 120 000 physics steps at
# 5 ms, seconds of one core, where a 14 000 s motion would hold a GA worker for hours per generation.
MAX_DURATION_S = 600.0
"""Longest motion accepted (s): 8 x Kondo's longest real file."""
MAX_FRAMES = 600_001
"""Most frames accepted: 600 s at 1 kHz, the HOAP-2 CSV's rate (``(frames, 25)`` float64 is 120 MB)."""
MIN_RATE_HZ = 0.01
"""Slowest sample rate accepted (Hz): 100 s between frames (80 frames over 600 s, what a job resamples a
teacher motion to, are 0.13 Hz); a HOAP-2 CSV period of at most 100 000 ms."""
MAX_RATE_HZ = 1_000_000.0
"""Fastest sample rate accepted (Hz): 1 us between frames (a resampled 80-frame copy of Kondo's shortest
file, 0.03 s, is 2.6 kHz)."""
MAX_FILE_BYTES = 128 * 1024 * 1024
"""Largest motion file read (bytes): a 25-joint JSON motion of about 230 000 frames, a HOAP-2 CSV of about
1 M rows; it bounds the memory a crafted file can take."""


def read_bounded(path: str | Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a motion file of at most ``limit`` bytes, else a :class:`MotionError` naming it (never
    reads more than ``limit + 1`` bytes, whatever the file claims)."""
    p = Path(path)
    with p.open("rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise MotionError(f"{p}: larger than the {limit // (1024 * 1024)} MiB a motion file may have")
    return data


def timing_problem(rate_hz: float, frames: int) -> str | None:
    """What is wrong with a motion of ``frames`` samples at ``rate_hz`` against the bounds above, or ``None``.

    The message says the bound and why, for a reader to prefix with its file and line."""
    if not (math.isfinite(rate_hz) and MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ):
        return (f"rate_hz must be a sample rate in [{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
    if frames > MAX_FRAMES:
        return f"{frames} frames is more than the {MAX_FRAMES} imitate reads (600 s at 1 kHz)"
    duration_s = (frames - 1) / rate_hz
    if duration_s > MAX_DURATION_S:
        return (f"the motion lasts {duration_s:.6g} s ({frames} frames at {rate_hz:g} Hz), longer than the "
                f"{MAX_DURATION_S:g} s imitate simulates")
    return None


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
        return cls(robot=spec.name, joint_names=spec.joint_names, rate_hz=rate_hz, angles_rad=angles_rad, **meta)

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
