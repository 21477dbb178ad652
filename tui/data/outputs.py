"""What the TUI gets back from the CLI's other commands: trajectories, exports, experiments, the daemon.

Units: times in seconds, angles in radians (degrees only where a field's name says so).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from tui.data.errors import DataError
from tui.data.jobs import _f

METHODS = ("similarity", "mixed", "separated")
"""The paper's three methods (the engine's ``METHODS``; the CLI validates the choice)."""


@dataclass(frozen=True)
class Series:
    """Joint angles over time: ``angles_rad[frame][k]`` is joint ``joints[k]`` (radians)."""

    joints: tuple[str, ...]
    angles_rad: tuple[tuple[float, ...], ...]  # (frames, len(joints))

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Series:
        return cls(joints=tuple(d["joints"]),
                   angles_rad=tuple(tuple(float(x) for x in r) for r in d["angles_rad"]))

    def column(self, joint: str) -> list[float]:
        """``(frames,)`` angles of one joint (radians); ``KeyError`` if the series has no such joint."""
        try:
            k = self.joints.index(joint)
        except ValueError:
            raise KeyError(f"no joint {joint!r}; valid joints: {', '.join(self.joints)}") from None
        return [r[k] for r in self.angles_rad]


@dataclass(frozen=True)
class Trajectory:
    """A library motion converted by a job's best matrix (``imitate trajectory JOB --motion M --json``)."""

    job: int
    motion: str
    rate_hz: float
    times_s: tuple[float, ...]  # (frames,)
    student_joints: tuple[str, ...]
    teacher: Series
    ideal: Series | None  # the hand-made imitation, when the library has one
    converted: Series
    teacher_for: dict[str, str]  # student joint -> the teacher joint with the largest |weight|
    matrix_source: str = ""  # which matrix converted it: "result", "fold 2/5 (held out)", ...

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Trajectory:
        try:
            return cls(job=int(d["job"]), motion=str(d["motion"]), rate_hz=float(d["rate_hz"]),
                       times_s=tuple(float(t) for t in d["times_s"]),
                       student_joints=tuple(d["student_joints"]),
                       teacher=Series.from_json(d["teacher"]),
                       ideal=None if d.get("ideal") is None else Series.from_json(d["ideal"]),
                       converted=Series.from_json(d["converted"]),
                       teacher_for=dict(d.get("teacher_for") or {}),
                       matrix_source=str((d.get("matrix") or {}).get("source") or ""))
        except (KeyError, TypeError, ValueError) as e:
            raise DataError(f"malformed trajectory from imitate trajectory: {e}") from None


@dataclass(frozen=True)
class ExportResult:
    """What ``imitate export`` wrote: the file, its poses, and (for .RCB) its fidelity to the motion."""

    path: str
    poses: int
    rms_deg: float | None  # RMS angle error of the playback against the converted motion (degrees)
    duration_error: float | None  # playback duration / motion duration - 1 (a fraction; 0.01 is 1 % long)
    warnings: tuple[str, ...] = ()

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> ExportResult:
        return cls(path=str(d["path"]), poses=int(d["poses"]), rms_deg=_f(d.get("rms_deg")),
                   duration_error=_f(d.get("duration_error")),
                   warnings=tuple(str(w) for w in d.get("warnings") or ()))


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments as ``imitate submit`` knows it: its methods, runs and job defaults."""

    name: str
    description: str
    methods: tuple[str, ...]
    runs: tuple[str, ...]
    defaults: dict[str, int]  # generations, stability_generations, population
    limits: dict[str, tuple[int, int]] = field(default_factory=dict)  # the same keys: inclusive ranges

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Experiment:
        return cls(name=str(d["name"]), description=str(d.get("description") or ""),
                   methods=tuple(d.get("methods") or METHODS), runs=tuple(d.get("runs") or ()),
                   defaults={str(k): int(v) for k, v in (d.get("defaults") or {}).items()},
                   limits={str(k): (int(v[0]), int(v[1])) for k, v in (d.get("limits") or {}).items()})


@dataclass(frozen=True)
class DaemonStatus:
    """Whether a daemon runs the database's queued jobs (``imitate daemon status --json``)."""

    running: bool
    pid: int | None
    workers: int
    jobs_running: tuple[int, ...]
    log_file: str | None

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> DaemonStatus:
        return cls(running=bool(d.get("running")), pid=None if d.get("pid") is None else int(d["pid"]),
                   workers=int(d.get("workers") or 0),
                   jobs_running=tuple(int(i) for i in d.get("jobs_running") or ()),
                   log_file=d.get("log_file"))

