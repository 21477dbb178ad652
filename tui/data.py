"""Where the TUI's data comes from: the local SQLite store, or the ``imitate`` CLI (locally or over ssh).

Both sources give the same values, built from the JSON shapes of :mod:`db.views` (``imitate jobs/show/logs
--json``), so the CLI and the TUI show the same numbers:

- :class:`LocalSource` reads the database read-only through :class:`db.Store` and :mod:`db.views`, and
  writes only control requests (pause/resume/cancel) through :meth:`db.Store.request`;
- :class:`CliSource` runs ``imitate [--host H] COMMAND ... --json`` for everything (a remote daemon's jobs).

Anything that needs the engine (queueing a job, trajectories, export) goes through the CLI in both sources:
this module never imports ``engine``, ``robots``, ``motions`` or ``mujoco``. Every method blocks, so the
screens call them from thread workers. Failures raise :class:`DataError` with a message for the user.

Units: concordance in percent, times in seconds (Unix seconds for timestamps), angles in radians.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from db import Store, StoreError, default_db_path, views

ACTIONS = ("pause", "resume", "cancel")
EXPORT_FORMATS = ("rcb", "csv", "json")
METHODS = ("similarity", "mixed", "separated")
"""The paper's three methods (the engine's ``METHODS``; the CLI validates the choice)."""
ENDED = ("done", "failed", "cancelled")

CLI_TIMEOUT_S = 120.0
"""Longest a CLI call may take before the TUI gives up on it (export and trajectory simulate nothing, but
ssh may be slow)."""


READ_BUSY_TIMEOUT_MS = 500
"""How long a read waits for a lock held by another process before the TUI reports it (ms)."""


class DataError(RuntimeError):
    """A read or an action that failed; ``str()`` is a message to show the user as is."""


# ---------------------------------------------------------------------------------------------- values
def _f(v: Any) -> float | None:
    return None if v is None else float(v)


@dataclass(frozen=True)
class JobSummary:
    """One row of the jobs table (``imitate jobs --json``); ``generation`` is the last committed one."""

    id: int
    experiment: str
    method: str
    label: str
    status: str
    requested: str | None
    generation: int
    generations: int
    best_concordance: float | None  # % on the training motions, best individual of the last generation
    test_concordance: float | None  # %
    time_to_fall_s: float | None
    eta_s: float | None
    created_at: float | None
    started_at: float | None
    finished_at: float | None
    worker: str | None
    error: str | None

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> JobSummary:
        return cls(
            id=int(d["id"]), experiment=str(d["experiment"]), method=str(d["method"]), label=str(d.get("label") or ""),
            status=str(d["status"]), requested=d.get("requested"), generation=int(d["generation"]),
            generations=int(d["generations"]), best_concordance=_f(d.get("best_concordance")),
            test_concordance=_f(d.get("test_concordance")), time_to_fall_s=_f(d.get("time_to_fall_s")),
            eta_s=_f(d.get("eta_s")), created_at=_f(d.get("created_at")), started_at=_f(d.get("started_at")),
            finished_at=_f(d.get("finished_at")), worker=d.get("worker"), error=d.get("error"),
        )

    @property
    def name(self) -> str:
        """``experiment/label`` (the label is the method unless the experiment names its runs)."""
        return f"{self.experiment}/{self.label or self.method}"

    @property
    def done_generations(self) -> int:
        """Generations committed so far (generation numbers start at 0)."""
        return self.generation + 1

    @property
    def ended(self) -> bool:
        return self.status in ENDED


@dataclass(frozen=True)
class Generation:
    """One generation's record: fitness statistics, concordance (%), time to fall (s), wall time (s)."""

    generation: int
    phase: str
    training: str
    best_fitness: float | None
    mean_fitness: float | None
    std_fitness: float | None
    min_fitness: float | None
    train_concordance: float | None
    test_concordance: float | None
    best_sse: float | None
    stability: float | None
    time_to_fall_s: float | None
    wall_s: float | None

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Generation:
        return cls(
            generation=int(d["generation"]), phase=str(d.get("phase") or ""), training=str(d.get("training") or ""),
            **{k: _f(d.get(k)) for k in ("best_fitness", "mean_fitness", "std_fitness", "min_fitness",
                                         "train_concordance", "test_concordance", "best_sse", "stability",
                                         "time_to_fall_s", "wall_s")},
        )


@dataclass(frozen=True)
class Matrix:
    """A conversion matrix: ``weights[s][t]`` maps teacher joint ``t`` to student joint ``s``
    (angles relative to home, radians per radian)."""

    teacher: str
    student: str
    teacher_joints: tuple[str, ...]
    student_joints: tuple[str, ...]
    weights: tuple[tuple[float, ...], ...]  # (n_student, n_teacher)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Matrix:
        """Parse the ``imitate-conversion-matrix`` JSON form (see motions/matrix.py)."""
        try:
            t, s = d["teacher"], d["student"]
            w = tuple(tuple(float(x) for x in row) for row in d["weights"])
            m = cls(teacher=str(t["robot"]), student=str(s["robot"]), teacher_joints=tuple(t["joints"]),
                    student_joints=tuple(s["joints"]), weights=w)
        except (KeyError, TypeError, ValueError) as e:
            raise DataError(f"malformed conversion matrix: {e}") from None
        if len(w) != len(m.student_joints) or any(len(r) != len(m.teacher_joints) for r in w):
            raise DataError(f"malformed conversion matrix: weights are not {len(m.student_joints)} x "
                            f"{len(m.teacher_joints)} (student x teacher)")
        return m


@dataclass(frozen=True)
class Best:
    """The best individual of the last committed generation."""

    generation: int
    concordance: float | None
    test_concordance: float | None
    fitness: float | None
    time_to_fall_s: float | None
    matrix: Matrix

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Best:
        return cls(generation=int(d["generation"]), concordance=_f(d.get("concordance")),
                   test_concordance=_f(d.get("test_concordance")), fitness=_f(d.get("fitness")),
                   time_to_fall_s=_f(d.get("time_to_fall_s")), matrix=Matrix.from_json(d["matrix"]))


@dataclass(frozen=True)
class JobDetail:
    """One job (``imitate show JOB --json --history``): summary, spec, best individual, result, history."""

    summary: JobSummary
    spec: dict[str, Any]
    best: Best | None
    result: dict[str, Any] | None
    history: tuple[Generation, ...]

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> JobDetail:
        best = d.get("best") or {}
        summary = JobSummary.from_json({
            **d,
            # db.views.headline: the result's numbers once done, the best individual's before
            **(d.get("headline") or {
                "best_concordance": best.get("concordance"),
                "test_concordance": best.get("test_concordance"),
                "time_to_fall_s": best.get("time_to_fall_s"),
            }),
        })
        return cls(summary=summary, spec=dict(d.get("spec") or {}),
                   best=None if d.get("best") is None else Best.from_json(d["best"]),
                   result=d.get("result"), history=tuple(Generation.from_json(g) for g in d.get("history") or ()))

    @property
    def motions(self) -> tuple[str, ...]:
        """The job's motions: training, then test, then stability-only ones, without repeats."""
        s = self.spec
        return tuple(dict.fromkeys([*s.get("train", ()), *s.get("test", ()), *s.get("stability", ())]))

    @property
    def wall_s(self) -> float:
        """Computing time so far: the sum of the generations' wall times."""
        return sum(g.wall_s or 0.0 for g in self.history)


@dataclass(frozen=True)
class Event:
    """One line of a job's log."""

    id: int
    at: float
    level: str
    message: str

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Event:
        return cls(id=int(d["id"]), at=float(d["at"]), level=str(d["level"]), message=str(d["message"]))


@dataclass(frozen=True)
class Series:
    """Joint angles over time: ``angles_rad[frame][k]`` is joint ``joints[k]`` (radians)."""

    joints: tuple[str, ...]
    angles_rad: tuple[tuple[float, ...], ...]  # (frames, len(joints))

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Series:
        return cls(joints=tuple(d["joints"]), angles_rad=tuple(tuple(float(x) for x in r) for r in d["angles_rad"]))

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

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Trajectory:
        try:
            return cls(job=int(d["job"]), motion=str(d["motion"]), rate_hz=float(d["rate_hz"]),
                       times_s=tuple(float(t) for t in d["times_s"]), student_joints=tuple(d["student_joints"]),
                       teacher=Series.from_json(d["teacher"]),
                       ideal=None if d.get("ideal") is None else Series.from_json(d["ideal"]),
                       converted=Series.from_json(d["converted"]), teacher_for=dict(d.get("teacher_for") or {}))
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
                   duration_error=_f(d.get("duration_error")), warnings=tuple(str(w) for w in d.get("warnings") or ()))


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments as ``imitate submit`` knows it: its methods, runs and job defaults."""

    name: str
    description: str
    methods: tuple[str, ...]
    runs: tuple[str, ...]
    defaults: dict[str, int]  # generations, stability_generations, population

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Experiment:
        return cls(name=str(d["name"]), description=str(d.get("description") or ""),
                   methods=tuple(d.get("methods") or METHODS), runs=tuple(d.get("runs") or ()),
                   defaults={str(k): int(v) for k, v in (d.get("defaults") or {}).items()})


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
                   workers=int(d.get("workers") or 0), jobs_running=tuple(int(i) for i in d.get("jobs_running") or ()),
                   log_file=d.get("log_file"))


@dataclass(frozen=True)
class JobRequest:
    """The submit form's values, validated before anything is queued."""

    experiment: str
    method: str | None  # None: all of the experiment's methods
    generations: int | None  # None: the experiment's default
    population: int | None
    seed: int

    def __post_init__(self) -> None:
        problems = []
        if not self.experiment.strip():
            problems.append("choose an experiment")
        if self.method is not None and self.method not in METHODS:
            problems.append(f"method must be one of {', '.join(METHODS)} (or all), got {self.method!r}")
        if self.generations is not None and not 1 <= self.generations <= 100_000:
            problems.append(f"generations must be in [1, 100000], got {self.generations}")
        if self.population is not None and not 2 <= self.population <= 100_000:
            problems.append(f"population must be in [2, 100000], got {self.population}")
        if not 0 <= self.seed < 2**63:
            problems.append(f"seed must be in [0, 2^63), got {self.seed}")
        if problems:
            raise DataError("; ".join(problems))

    def cli_args(self) -> list[str]:
        """Arguments of ``imitate submit`` for this request."""
        args = ["submit", self.experiment]
        if self.method:
            args += ["--method", self.method]
        if self.generations is not None:
            args += ["--generations", str(self.generations)]
        if self.population is not None:
            args += ["--population", str(self.population)]
        return [*args, "--seed", str(self.seed)]


# ---------------------------------------------------------------------------------------------- sources
class Source(Protocol):
    """What the screens read and do; every method blocks (call it from a thread worker)."""

    @property
    def where(self) -> str:
        """Where the data lives, for the title bar (a database path or an ssh URL)."""
        ...

    @property
    def poll_s(self) -> float:
        """How often screens should poll this source (seconds)."""
        ...

    def jobs(self) -> list[JobSummary]: ...
    def job(self, job_id: int) -> JobDetail: ...
    def events(self, job_id: int, after_id: int = 0) -> list[Event]: ...
    def control(self, job_id: int, action: str) -> str: ...
    def submit(self, request: JobRequest) -> list[int]: ...
    def trajectory(self, job_id: int, motion: str) -> Trajectory: ...
    def export(self, job_id: int, motion: str, fmt: str, out: str) -> ExportResult: ...
    def motions(self) -> list[str]: ...
    def experiments(self) -> list[Experiment]: ...
    def daemon_status(self) -> DaemonStatus: ...
    def start_daemon(self) -> int: ...


def imitate_command() -> list[str]:
    """The ``imitate`` executable: next to this Python (a venv), else on ``PATH``, else ``python -m``."""
    beside = Path(sys.executable).with_name("imitate")
    if beside.exists():
        return [str(beside)]
    found = shutil.which("imitate")
    return [found] if found else [sys.executable, "-m", "cli"]


class Cli:
    """Runs ``imitate [--host H] ARGS... --json`` and parses its JSON (strips ``imitate: error:`` from errors)."""

    def __init__(self, host: str | None = None, db: str | Path | None = None, command: Sequence[str] | None = None,
                 timeout_s: float = CLI_TIMEOUT_S) -> None:
        self.host = host
        self.db = str(db) if db is not None else None
        self.command = list(command) if command else imitate_command()
        self.timeout_s = timeout_s

    def argv(self, args: Sequence[str], db: bool = True) -> list[str]:
        """The full command line; ``--db`` goes after the sub-command's own arguments."""
        out = [*self.command]
        if self.host:
            out += ["--host", self.host]
        out += list(args)
        if db and self.db:
            out += ["--db", self.db]
        return [*out, "--json"]

    def run(self, args: Sequence[str], db: bool = True) -> Any:
        argv = self.argv(args, db=db)
        # without a host the command runs here, whatever $IMITATE_HOST says (the source reads a local file)
        env = None if self.host else {k: v for k, v in os.environ.items() if k != "IMITATE_HOST"}
        try:
            p = subprocess.run(argv, capture_output=True, text=True, timeout=self.timeout_s, check=False, env=env)
        except FileNotFoundError:
            raise DataError(f"cannot run {argv[0]!r}: is imitate installed?") from None
        except subprocess.TimeoutExpired:
            raise DataError(f"`imitate {' '.join(args)}` took longer than {self.timeout_s:.0f} s") from None
        if p.returncode != 0:
            raise DataError(_cli_error(p.stderr, p.returncode, args))
        try:
            return json.loads(p.stdout)
        except json.JSONDecodeError as e:
            raise DataError(f"`imitate {' '.join(args)}` printed no valid JSON ({e.msg} at line {e.lineno})") from None


def _cli_error(stderr: str, code: int, args: Sequence[str]) -> str:
    lines = [ln.strip() for ln in stderr.strip().splitlines() if ln.strip()]
    for ln in reversed(lines):
        for prefix in ("imitate: error: ", "imitate: "):
            if ln.startswith(prefix):
                return ln[len(prefix):]
    if lines:
        return lines[-1]
    return f"`imitate {' '.join(args)}` failed (exit code {code})"


class _CliActions:
    """The actions both sources run through the CLI."""

    cli: Cli

    def submit(self, request: JobRequest) -> list[int]:
        out = self.cli.run(request.cli_args())
        try:
            return [int(i) for i in out["ids"]]
        except (KeyError, TypeError, ValueError):
            raise DataError(f"imitate submit printed no job ids: {out!r}") from None

    def trajectory(self, job_id: int, motion: str) -> Trajectory:
        return Trajectory.from_json(self.cli.run(["trajectory", str(job_id), "--motion", motion]))

    def export(self, job_id: int, motion: str, fmt: str, out: str) -> ExportResult:
        """Write the converted motion to ``out`` on this machine (with ``--host`` the CLI copies the file
        back); a relative ``out`` is relative to the directory the TUI runs in."""
        if fmt not in EXPORT_FORMATS:
            raise DataError(f"unknown export format {fmt!r}; valid formats: {', '.join(EXPORT_FORMATS)}")
        if not out.strip():
            raise DataError("give an output file")
        path = str(Path(out.strip()).expanduser().absolute())
        res = self.cli.run(["export", str(job_id), "--motion", motion, "--format", fmt, "-o", path])
        try:
            return ExportResult.from_json(res)
        except (KeyError, TypeError, ValueError):
            raise DataError(f"imitate export printed an unexpected result: {res!r}") from None

    def daemon_status(self) -> DaemonStatus:
        """The database's daemon (``imitate daemon status --json``)."""
        return DaemonStatus.from_json(self.cli.run(["daemon", "status"]))

    def start_daemon(self) -> int:
        """Start a background daemon for the database (``imitate daemon start --json``); returns its pid."""
        out = self.cli.run(["daemon", "start"])
        try:
            return int(out["pid"])
        except (KeyError, TypeError, ValueError):
            raise DataError(f"imitate daemon start printed no pid: {out!r}") from None

    def motions(self) -> list[str]:
        """Names of the library's motions (``imitate motions --json``)."""
        out = self.cli.run(["motions"], db=False)
        items = out.get("motions", out) if isinstance(out, dict) else out
        names = []
        for m in items or ():
            names.append(str(m["name"]) if isinstance(m, dict) else str(m))
        return names

    def experiments(self) -> list[Experiment]:
        """The experiments ``imitate submit`` accepts (``imitate experiments --json``)."""
        out = self.cli.run(["experiments"], db=False)
        try:
            return [Experiment.from_json(e) for e in out]
        except (KeyError, TypeError, ValueError):
            raise DataError(f"imitate experiments printed an unexpected list: {out!r}") from None


class LocalSource(_CliActions):
    """Reads a local database read-only; writes only control requests; queues through the CLI."""

    def __init__(self, db: str | Path | None = None, cli: Cli | None = None) -> None:
        self.path = Path(db) if db is not None else default_db_path()
        self.cli = cli or Cli(db=self.path)
        self._store: Store | None = None

    @property
    def where(self) -> str:
        return str(self.path)

    @property
    def poll_s(self) -> float:
        return 1.0

    def _read(self, fn: Any, *args: Any, **kw: Any) -> Any:
        """Run a read on the read-only store, reconnecting after errors; errors become :class:`DataError`."""
        try:
            if self._store is None:
                self._store = Store(self.path, readonly=True)
                # a poll that waits on a lock only delays the next one: give up quickly and say so
                self._store.conn.execute(f"PRAGMA busy_timeout = {READ_BUSY_TIMEOUT_MS}")
            return fn(self._store, *args, **kw)
        except FileNotFoundError:
            self._close()
            raise DataError(f"no imitate database at {self.path} yet: queue a job with n, "
                            f"or start a daemon with D (imitate daemon start --db {self.path})") from None
        except StoreError as e:
            raise DataError(str(e)) from None
        except sqlite3.OperationalError as e:
            self._close()
            if "locked" in str(e) or "busy" in str(e):
                raise DataError(f"the database {self.path} is locked by another process; retrying") from None
            if "no such table" in str(e):
                raise DataError(f"{self.path} is not an imitate database (or not migrated yet): {e}") from None
            raise DataError(f"cannot read {self.path}: {e}") from None
        except sqlite3.DatabaseError as e:
            self._close()
            raise DataError(f"cannot read {self.path}: {e}") from None

    def _close(self) -> None:
        if self._store is not None:
            try:
                self._store.close()
            finally:
                self._store = None

    def jobs(self) -> list[JobSummary]:
        return [JobSummary.from_json(d) for d in self._read(views.read_jobs)]

    def job(self, job_id: int) -> JobDetail:
        return JobDetail.from_json(self._read(views.read_job, job_id, history=True))

    def events(self, job_id: int, after_id: int = 0) -> list[Event]:
        return [Event.from_json(d) for d in self._read(views.read_events, job_id, after_id=after_id)]

    def control(self, job_id: int, action: str) -> str:
        """Pause, resume or cancel (a control row the job's worker acts on); returns the new status."""
        if action not in ACTIONS:
            raise DataError(f"unknown action {action!r}; valid actions: {', '.join(ACTIONS)}")
        if not self.path.exists():
            raise DataError(f"no imitate database at {self.path}")
        try:
            with Store(self.path) as store:
                return store.request(job_id, action)
        except StoreError as e:
            raise DataError(str(e)) from None
        except sqlite3.OperationalError as e:
            raise DataError(f"cannot {action} job {job_id}: {e}") from None


class CliSource(_CliActions):
    """Everything through ``imitate [--host H] ... --json``: a remote daemon's jobs over ssh."""

    def __init__(self, host: str | None = None, db: str | Path | None = None, cli: Cli | None = None) -> None:
        self.host = host
        self.cli = cli or Cli(host=host, db=db)

    @property
    def where(self) -> str:
        return self.host or "imitate CLI"

    @property
    def poll_s(self) -> float:
        return 2.0 if self.host else 1.0

    def jobs(self) -> list[JobSummary]:
        out = self.cli.run(["jobs"])
        items = out.get("jobs", out) if isinstance(out, dict) else out
        return [JobSummary.from_json(d) for d in items]

    def job(self, job_id: int) -> JobDetail:
        return JobDetail.from_json(self.cli.run(["show", str(job_id), "--history"]))

    def events(self, job_id: int, after_id: int = 0) -> list[Event]:
        out = self.cli.run(["logs", str(job_id)])
        items = out.get("events", out) if isinstance(out, dict) else out
        return [e for e in (Event.from_json(d) for d in items) if e.id > after_id]

    def control(self, job_id: int, action: str) -> str:
        if action not in ACTIONS:
            raise DataError(f"unknown action {action!r}; valid actions: {', '.join(ACTIONS)}")
        out = self.cli.run([action, str(job_id)])  # [{"id", "status"}, ...]
        rows = out if isinstance(out, list) else [out]
        for row in rows:
            if isinstance(row, dict) and int(row.get("id", -1)) == job_id:
                return str(row.get("status"))
        raise DataError(f"imitate {action} printed no status for job {job_id}: {out!r}")
