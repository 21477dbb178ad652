"""Where the TUI's data comes from: the local SQLite store, or the ``imitate`` CLI (locally or over ssh).

Both sources give the same values, built from the JSON shapes of :mod:`db.views` (``imitate jobs/show/logs
--json``), so the CLI and the TUI show the same numbers:

- :class:`LocalSource` (:mod:`tui.data.local`) reads the database read-only through :class:`db.Store` and
  :mod:`db.views`, and writes only control requests (pause/resume/cancel) through :meth:`db.Store.request`;
- :class:`CliSource` (:mod:`tui.data.remote`) runs ``imitate [--host H] COMMAND ... --json`` for everything.

Anything that needs the engine (queueing a job, trajectories, export) goes through the CLI in both sources
(:mod:`tui.data.source`, :mod:`tui.data.cli`): this package never imports ``engine``, ``robots``,
``motions`` or ``mujoco``. The values live in :mod:`tui.data.jobs` (a job, its generations and log) and
:mod:`tui.data.outputs` (what the other commands print); the submit form's request in
:mod:`tui.data.request`.
"""

from tui.data.cli import CLI_TIMEOUT_S, Cli, imitate_command
from tui.data.errors import DataError
from tui.data.jobs import Best, Event, Generation, JobDetail, JobSummary, Matrix
from tui.data.local import READ_BUSY_TIMEOUT_MS, LocalSource
from tui.data.outputs import METHODS, DaemonStatus, Experiment, ExportResult, Series, Trajectory
from tui.data.remote import CliSource
from tui.data.request import JobRequest, Plan, PlannedJob
from tui.data.source import ACTIONS, EXPORT_FORMATS, OVERRIDES, CliActions, Source, export_formats

__all__ = [
    "ACTIONS", "CLI_TIMEOUT_S", "EXPORT_FORMATS", "METHODS", "OVERRIDES", "READ_BUSY_TIMEOUT_MS",
    "Best", "Cli", "CliActions",
    "CliSource", "DaemonStatus", "DataError", "Event", "Experiment", "ExportResult", "Generation",
    "JobDetail",
    "JobRequest", "JobSummary", "LocalSource", "Matrix", "Plan", "PlannedJob", "Series", "Source",
    "Trajectory", "export_formats", "imitate_command",
]
