"""The Jobs screen: every job with its progress, live; submit, pause, resume, cancel, mark, open."""

from __future__ import annotations

from typing import ClassVar

from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.widgets import Footer, Header, Static
from textual.worker import Worker, get_current_worker

from db.text import literal
from tui.data import DaemonStatus, DataError, JobSummary, Source
from tui.messages import DaemonChecked, DaemonStarted, JobsLoaded, LoadFailed
from tui.screens.base import EXPORT, JOB_CONTROL, TRAJECTORY, ImitateScreen
from tui.screens.render import RENDER, RenderScreen
from tui.widgets.jobs_table import JobsTable


class JobsScreen(ImitateScreen):
    """Home: the jobs table, polled in a thread worker every ``source.poll_s`` seconds."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("enter", "open", "Open", show=False,
                tooltip="open the job under the cursor"),
        Binding("n", "submit", "New",
                tooltip="queue an experiment's runs (all methods or one)"),
        *JOB_CONTROL,
        Binding("space", "mark", "Mark", key_display="␣",
                tooltip="mark or unmark the job for Compare"),
        Binding("c", "compare", "Compare",
                tooltip="compare the marked jobs (or pick them)"),
        TRAJECTORY,
        RENDER,
        EXPORT,
        Binding("q", "app.quit", "Quit", show=False,  # in ? Help: the footer has no room at 80 columns
                tooltip="leave imitate-tui (jobs keep running in the daemon)"),
        Binding("D", "start_daemon", "Start daemon", show=False,
                tooltip="start a daemon that runs the queued jobs"),
    ]

    DAEMON_POLL_S = 5.0
    """How often the daemon's status is checked (it costs an ``imitate`` process)."""

    def __init__(self, source: Source) -> None:
        super().__init__(source)
        self._poll: Worker[None] | None = None
        self._daemon_poll: Worker[None] | None = None
        self.loaded = False
        self.daemon: DaemonStatus | None = None
        self.daemon_error: str | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        yield JobsTable(id="jobs-table")
        yield Static("reading jobs…", id="jobs-status")
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.refresh_jobs()
        self.set_interval(self.source.poll_s, self.refresh_jobs)
        self.check_daemon()
        self.set_interval(self.DAEMON_POLL_S, self.check_daemon)
        self.query_one(JobsTable).focus()

    @property
    def table(self) -> JobsTable:
        return self.query_one(JobsTable)

    # ------------------------------------------------------------------ polling
    def refresh_jobs(self) -> None:
        """Start a read unless one is still under way (a slow ssh round trip must not pile up)."""
        if not self.is_current or (self._poll is not None and self._poll.is_running):
            return
        self._poll = self._load()

    @work(thread=True, exclusive=True, group="jobs")
    def _load(self) -> None:
        try:
            jobs = self.source.jobs()
        except DataError as e:
            msg: JobsLoaded | LoadFailed = LoadFailed(str(e))
        else:
            msg = JobsLoaded(jobs)
        if not get_current_worker().is_cancelled:
            self.post_message(msg)

    def check_daemon(self) -> None:
        if not self.is_current or (self._daemon_poll is not None and self._daemon_poll.is_running):
            return
        self._daemon_poll = self._load_daemon()

    @work(thread=True, exclusive=True, group="daemon")
    def _load_daemon(self) -> None:
        try:
            self.post_message(DaemonChecked(self.source.daemon_status()))
        except DataError as e:
            self.post_message(DaemonChecked(None, str(e)))

    @on(DaemonChecked)
    def _daemon_checked(self, message: DaemonChecked) -> None:
        self.daemon, self.daemon_error = message.status, message.error
        if self.loaded:
            self._update_status()

    @on(JobsLoaded)
    def _show_jobs(self, message: JobsLoaded) -> None:
        self.loaded = True
        self.table.update_jobs(message.jobs)
        self.imitate.jobs = list(message.jobs)
        self._update_status()

    @on(LoadFailed)
    def _show_error(self, message: LoadFailed) -> None:
        message.stop()  # handled here, not again by the app
        if message.what != "read":
            self.notify(message.error, title=f"{message.what} failed", severity="error")
            return
        status = self.query_one("#jobs-status", Static)
        status.update(literal(message.error, newlines=True))
        status.add_class("error")

    def _update_status(self) -> None:
        status = self.query_one("#jobs-status", Static)
        status.update(self._status_line(list(self.table.jobs.values())))
        status.remove_class("error")

    def _status_line(self, jobs: list[JobSummary]) -> str:
        counts: dict[str, int] = {}
        for j in jobs:
            counts[j.status] = counts.get(j.status, 0) + 1
        text = ", ".join(f"{n} {s}" for s,
                         n in counts.items()) if jobs else "no jobs yet: press n to queue one"
        if self.table.marked:
            text += f" · marked: {', '.join(map(str, sorted(self.table.marked)))} (c compares)"
        d = self.daemon
        if d is not None and d.running:
            text += f" · daemon: {d.workers} worker{'s' if d.workers != 1 else ''}"
        elif d is not None:
            waiting = counts.get("queued", 0) + counts.get("interrupted", 0)
            text += " · no daemon: press D to start one" + (
                f" ({waiting} job{' waits' if waiting == 1 else 's wait'})" if waiting else "")
        return text

    # ------------------------------------------------------------------ actions
    def _current(self) -> JobSummary | None:
        job = self.table.current
        if job is None:
            self.notify("no job selected", severity="warning")
        return job

    def action_open(self) -> None:
        job = self._current()
        if job is not None:
            self.imitate.open_job(job.id)

    @on(JobsTable.JobOpened)
    def _opened(self, message: JobsTable.JobOpened) -> None:
        self.imitate.open_job(message.job_id)

    def action_submit(self) -> None:
        self.imitate.submit()

    def action_control(self, action: str) -> None:
        job = self._current()
        if job is not None:
            self.imitate.control(job, action)

    def action_mark(self) -> None:
        self.table.toggle_mark()
        self._update_status()

    def action_start_daemon(self) -> None:
        if self.daemon is not None and self.daemon.running:
            self.notify(f"a daemon is already running (pid {self.daemon.pid})")
            return
        self.notify("starting the daemon…")
        self._start_daemon()

    @work(thread=True, exclusive=True, group="daemon-start")
    def _start_daemon(self) -> None:
        try:
            self.post_message(DaemonStarted(self.source.start_daemon()))
        except DataError as e:
            self.post_message(LoadFailed(str(e), what="daemon start"))

    @on(DaemonStarted)
    def _daemon_started(self, message: DaemonStarted) -> None:
        self.notify(f"daemon started (pid {message.pid})", title="daemon")
        self._daemon_poll = None
        self.check_daemon()

    def action_compare(self) -> None:
        marked = sorted(self.table.marked)
        job = self.table.current
        self.imitate.compare(marked, around=job)

    def action_trajectory(self) -> None:
        job = self._current()
        if job is not None:
            self.imitate.trajectory(job.id)

    def action_export(self) -> None:
        job = self._current()
        if job is not None:
            self.imitate.export(job.id)

    def action_render(self) -> None:
        """Render the marked jobs (the first one's test motion), else the job under the cursor."""
        marked = sorted(self.table.marked)
        job = self._current()
        ids = marked or ([job.id] if job is not None else [])
        if ids:
            self.app.push_screen(RenderScreen(self.source, ids))
