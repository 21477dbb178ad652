"""The Jobs screen: every job with its progress, live; submit, pause, resume, cancel, mark, open."""

from __future__ import annotations

from typing import ClassVar

from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.widgets import Footer, Header, Static
from textual.worker import Worker, get_current_worker

from tui.data import DataError, JobSummary, Source
from tui.messages import JobsLoaded, LoadFailed
from tui.screens.base import ImitateScreen
from tui.widgets.jobs_table import JobsTable


class JobsScreen(ImitateScreen):
    """Home: the jobs table, polled in a thread worker every ``source.poll_s`` seconds."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("enter", "open", "Open", show=False),
        Binding("n", "submit", "New"),
        Binding("p", "control('pause')", "Pause"),
        Binding("r", "control('resume')", "Resume"),
        Binding("x", "control('cancel')", "Cancel"),
        Binding("space", "mark", "Mark"),
        Binding("c", "compare", "Compare"),
        Binding("t", "trajectory", "Traj."),
        Binding("e", "export", "Export"),
    ]

    def __init__(self, source: Source) -> None:
        super().__init__(source)
        self._poll: Worker[None] | None = None
        self.loaded = False

    def compose(self) -> ComposeResult:
        yield Header()
        yield JobsTable(id="jobs-table")
        yield Static("reading jobs…", id="jobs-status")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.refresh_jobs()
        self.set_interval(self.source.poll_s, self.refresh_jobs)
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

    @on(JobsLoaded)
    def _show_jobs(self, message: JobsLoaded) -> None:
        self.loaded = True
        self.table.update_jobs(message.jobs)
        self.imitate.jobs = list(message.jobs)
        self.query_one("#jobs-status", Static).update(self._status_line(message.jobs))
        self.query_one("#jobs-status").remove_class("error")

    @on(LoadFailed)
    def _show_error(self, message: LoadFailed) -> None:
        status = self.query_one("#jobs-status", Static)
        status.update(message.error)
        status.add_class("error")

    def _status_line(self, jobs: list[JobSummary]) -> str:
        if not jobs:
            return "no jobs yet: press n to queue one"
        counts: dict[str, int] = {}
        for j in jobs:
            counts[j.status] = counts.get(j.status, 0) + 1
        text = ", ".join(f"{n} {s}" for s, n in counts.items())
        if self.table.marked:
            text += f" · marked for compare: {', '.join(map(str, sorted(self.table.marked)))}"
        if counts.get("queued") and not counts.get("running"):
            text += " · queued jobs wait for a daemon (imitate daemon)"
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
        self.query_one("#jobs-status", Static).update(self._status_line(list(self.table.jobs.values())))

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
