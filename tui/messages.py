"""Messages the thread workers post back to their screens (past tense: something was loaded or done).

Workers never touch widgets; they post one of these and the screen's ``@on`` handler updates the UI.
"""

from __future__ import annotations

from dataclasses import dataclass

from textual.message import Message

from tui.data import DaemonStatus, Event, Experiment, ExportResult, JobDetail, JobSummary, Plan, Trajectory


@dataclass
class JobsLoaded(Message):
    """The jobs table was read."""

    jobs: list[JobSummary]


@dataclass
class JobLoaded(Message):
    """One job's detail and its new log lines were read."""

    detail: JobDetail
    events: list[Event]


@dataclass
class JobsCompared(Message):
    """The details of the jobs on the Compare screen were read."""

    details: list[JobDetail]


@dataclass
class MotionsLoaded(Message):
    """The motions a job can convert were listed (the job's own first, then the library's)."""

    detail: JobDetail
    motions: list[str]


@dataclass
class TrajectoryLoaded(Message):
    """A motion converted by a job's best matrix was computed by ``imitate trajectory``."""

    trajectory: Trajectory


@dataclass
class Exported(Message):
    """``imitate export`` wrote a file."""

    result: ExportResult
    fmt: str


@dataclass
class Submitted(Message):
    """``imitate submit`` queued jobs."""

    ids: list[int]


@dataclass
class Planned(Message):
    """``imitate submit --dry-run`` said what the submit form's values would queue."""

    plan: Plan


@dataclass
class ExperimentsLoaded(Message):
    """The experiments ``imitate submit`` accepts were listed."""

    experiments: list[Experiment]


@dataclass
class RobotsLoaded(Message):
    """The robots a job can have as teacher or student were listed (``imitate robots --json``)."""

    robots: list[str]


@dataclass
class ControlDone(Message):
    """A pause/resume/cancel request was written; ``status`` is what the store answered."""

    job_id: int
    action: str
    status: str


@dataclass
class DaemonChecked(Message):
    """The daemon's status was read (``None``: it could not be, e.g. an older imitate without a daemon)."""

    status: DaemonStatus | None
    error: str | None = None


@dataclass
class DaemonStarted(Message):
    """``imitate daemon start`` started a daemon."""

    pid: int


@dataclass
class LoadFailed(Message):
    """A read or an action failed; ``error`` is a message for the user."""

    error: str
    what: str = "read"
