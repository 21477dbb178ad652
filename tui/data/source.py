"""What a data source is (:class:`Source`), and the actions every source runs through the CLI.

Every method blocks, so the screens call them from thread workers. Failures raise
:class:`~tui.data.errors.DataError` with a message for the user.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from tui.data.cli import Cli
from tui.data.errors import DataError
from tui.data.jobs import Event, JobDetail, JobSummary
from tui.data.outputs import DaemonStatus, Experiment, ExportResult, Trajectory
from tui.data.request import JobRequest, Plan

ACTIONS = ("pause", "resume", "cancel")
EXPORT_FORMATS = ("rcb", "csv", "json", "npz")
RCB_ROBOT = "khr2hv"
"""The one robot an .RCB file drives (``imitate export`` refuses RCB for any other student)."""


def export_formats(student: str) -> tuple[str, ...]:
    """The formats a job whose student is ``student`` exports as: RCB only for the KHR-2HV."""
    return EXPORT_FORMATS if student == RCB_ROBOT else tuple(f for f in EXPORT_FORMATS if f != "rcb")

ALLOW_INACCURATE = "--allow-inaccurate"
"""``imitate export``'s flag that writes an .RCB file whose replay misses its source (its error names it)."""
ALLOW_INFEASIBLE = "--allow-infeasible"
"""``imitate export``'s flag that writes an .RCB file the servos cannot follow or that collides (named in its
error)."""
OVERRIDES = (ALLOW_INACCURATE, ALLOW_INFEASIBLE)
"""The refusals of ``imitate export`` that the Export dialog's "Export anyway" overrides, each by its flag."""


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
    def plan(self, request: JobRequest) -> Plan: ...
    def submit(self, request: JobRequest) -> list[int]: ...
    def trajectory(self, job_id: int, motion: str) -> Trajectory: ...
    def export(self, job_id: int, motion: str, fmt: str, out: str,
               allow: tuple[str, ...] = ()) -> ExportResult: ...
    def motions(self) -> list[str]: ...
    def experiments(self) -> list[Experiment]: ...
    def robots(self) -> list[str]: ...
    def daemon_status(self) -> DaemonStatus: ...
    def start_daemon(self) -> int: ...



class CliActions:
    """The actions both sources run through the CLI."""

    cli: Cli

    def plan(self, request: JobRequest) -> Plan:
        """What ``request`` would queue and its expected cost (``imitate submit --dry-run``: validates
        everything, queues nothing)."""
        return Plan.from_json(request, self.cli.run(request.cli_args(dry_run=True)))

    def submit(self, request: JobRequest) -> list[int]:
        out = self.cli.run(request.cli_args())
        try:
            return [int(i) for i in out["ids"]]
        except (KeyError, TypeError, ValueError):
            raise DataError(f"imitate submit printed no job ids: {out!r}") from None

    def trajectory(self, job_id: int, motion: str) -> Trajectory:
        return Trajectory.from_json(self.cli.run(["trajectory", str(job_id), "--motion", motion]))

    def export(self, job_id: int, motion: str, fmt: str, out: str,
               allow: tuple[str, ...] = ()) -> ExportResult:
        """Write the converted motion to ``out`` on this machine (with ``--host`` the CLI copies the file
        back); a relative ``out`` is relative to the directory the TUI runs in. An .RCB file whose replay
        misses the motion by more than ``imitate export``'s bounds, or that the servos cannot follow or that
        collides, is refused (a :class:`DataError` that names the flag of :data:`OVERRIDES` that would write
        it) unless ``allow`` holds that flag."""
        if fmt not in EXPORT_FORMATS:
            raise DataError(f"unknown export format {fmt!r}; valid formats: {', '.join(EXPORT_FORMATS)}")
        if not out.strip():
            raise DataError("give an output file")
        path = str(Path(out.strip()).expanduser().absolute())
        res = self.cli.run(["export", str(job_id), "--motion", motion, "--format", fmt, "-o", path,
                            *(flag for flag in OVERRIDES if flag in allow)])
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

    def robots(self) -> list[str]:
        """Names of every robot found, built in or added (``imitate robots --names --json``: the folders,
        no model compiled, so the form is not kept waiting; ``imitate submit`` checks the robot itself)."""
        out = self.cli.run(["robots", "--names"], db=False)
        if not isinstance(out, list):
            raise DataError(f"imitate robots --names printed an unexpected list: {out!r}")
        return [str(name) for name in out]

    def experiments(self) -> list[Experiment]:
        """The experiments ``imitate submit`` accepts (``imitate experiments --json``)."""
        out = self.cli.run(["experiments"], db=False)
        try:
            return [Experiment.from_json(e) for e in out]
        except (KeyError, TypeError, ValueError):
            raise DataError(f"imitate experiments printed an unexpected list: {out!r}") from None

