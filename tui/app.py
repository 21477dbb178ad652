"""``imitate-tui``: the Textual terminal UI of imitate.

It shows the jobs of a local database (read-only, polled) or of a remote daemon (``--host ssh://…``, through
the ``imitate`` CLI's JSON commands), and queues, pauses, resumes, cancels, compares, plots and exports
them. It never imports the engine or MuJoCo: whatever needs them runs as an ``imitate`` subprocess.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar

from textual import on, work
from textual.app import App
from textual.binding import Binding, BindingType
from textual.notifications import SeverityLevel

from db.text import printable
from tui.commands import ImitateCommands
from tui.data import CliSource, DataError, JobSummary, LocalSource, Source
from tui.messages import ControlDone, LoadFailed
from tui.screens.compare import CompareScreen, JobPicker, default_selection
from tui.screens.dialogs import ConfirmScreen, HelpScreen
from tui.screens.export import ExportScreen
from tui.screens.job import JobScreen
from tui.screens.jobs import JobsScreen
from tui.screens.submit import SubmitScreen
from tui.screens.trajectory import TrajectoryScreen


class ImitateApp(App[None]):
    """The app: global bindings, the command palette, and the actions every screen shares."""

    CSS_PATH = "imitate.tcss"
    TITLE = "imitate"
    COMMANDS = App.COMMANDS | {ImitateCommands}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("question_mark", "help", "Help",
                tooltip="this list of keys"),
        Binding("q", "quit", "Quit",
                tooltip="leave imitate-tui (jobs keep running in the daemon)"),
        Binding("g", "jobs", "Jobs", show=False,
                tooltip="back to the jobs table from anywhere"),
    ]

    def __init__(self, source: Source) -> None:
        super().__init__()
        self.source = source
        self.jobs: list[JobSummary] = []
        """The jobs the Jobs screen last read (for the palette and the Compare picker)."""

    def on_mount(self) -> None:
        self.sub_title = printable(self.source.where)
        self.push_screen(JobsScreen(self.source))

    def notify(self, message: str, *, title: str = "", severity: SeverityLevel = "information",
               timeout: float | None = None, markup: bool = False) -> None:
        """A notification whose message and title are shown literally (they quote job names, paths and
        errors: never parsed as markup, whatever ``markup`` says — a screen's ``notify`` passes True —
        control characters escaped)."""
        super().notify(printable(message, newlines=True), title=printable(title), severity=severity,
                       timeout=timeout, markup=False)

    # ------------------------------------------------------------------ navigation
    @property
    def jobs_screen(self) -> JobsScreen | None:
        """The home screen (under every other page)."""
        return next((s for s in self.screen_stack if isinstance(s, JobsScreen)), None)

    def show_jobs(self) -> None:
        """Back to the Jobs screen (closing every page above it)."""
        while len(self.screen_stack) > 2 and not isinstance(self.screen, JobsScreen):
            self.pop_screen()

    def action_jobs(self) -> None:
        self.show_jobs()

    def open_job(self, job_id: int) -> None:
        self.push_screen(JobScreen(self.source, job_id))

    def trajectory(self, job_id: int, motion: str | None = None) -> None:
        self.push_screen(TrajectoryScreen(self.source, job_id, motion))

    def compare(self, job_ids: Sequence[int], around: JobSummary | None = None) -> None:
        """Compare ``job_ids``; with fewer than two, pick them first (pre-selecting the runs of ``around``'s
        experiment)."""
        if len(job_ids) >= 2:
            self.push_screen(CompareScreen(self.source, job_ids))
            return
        preselect = list(job_ids) or default_selection(self.jobs, around)

        def picked(ids: list[int] | None) -> None:
            if ids:
                self.push_screen(CompareScreen(self.source, ids))

        self.push_screen(JobPicker(self.jobs, preselect), picked)

    def export(self, job_id: int, motion: str | None = None) -> None:
        def done(result: object) -> None:
            if result is not None:
                self.notify(f"exported {getattr(result, 'path', '')}", title="export")

        self.push_screen(ExportScreen(self.source, job_id, motion), done)

    def submit(self) -> None:
        def done(ids: list[int] | None) -> None:
            if not ids:
                return
            self.notify(f"queued job{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))}", title="submit")
            home = self.jobs_screen
            if home is not None and home.daemon is not None and not home.daemon.running:
                def answered(yes: bool | None) -> None:
                    if yes:
                        home.action_start_daemon()

                self.push_screen(ConfirmScreen("No daemon runs this database's jobs, so they will wait. "
                                               "Start one now?", danger=False), answered)

        self.push_screen(SubmitScreen(self.source, sorted({j.experiment for j in self.jobs})), done)

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            return
        sections = [
            ("Everywhere", self.BINDINGS),
            # the Jobs screen rebinds q only to keep it out of its footer: it is in "Everywhere" already
            ("Jobs", [b for b in JobsScreen.BINDINGS if not (isinstance(b, Binding) and b.key == "q")]),
            ("Job", JobScreen.BINDINGS),
            ("Compare", CompareScreen.BINDINGS),
            ("Trajectories", TrajectoryScreen.BINDINGS),
        ]
        self.push_screen(HelpScreen(sections))

    # ------------------------------------------------------------------ control requests
    def control(self, job: JobSummary, action: str) -> None:
        """Pause, resume or cancel ``job`` (cancel asks first)."""
        if action == "cancel":
            def answered(yes: bool | None) -> None:
                if yes:
                    self._control(job.id, action)

            self.push_screen(ConfirmScreen(f"Cancel job {job.id} ({job.name}, {job.status})? It cannot be "
                                           "resumed."),
                             answered)
            return
        self._control(job.id, action)

    @work(thread=True, group="control")
    def _control(self, job_id: int, action: str) -> None:
        try:
            self.post_message(ControlDone(job_id, action, self.source.control(job_id, action)))
        except DataError as e:
            self.post_message(LoadFailed(str(e), what=action))

    @on(ControlDone)
    def _controlled(self, message: ControlDone) -> None:
        self.notify(f"job {message.job_id}: {message.status}", title=message.action)

    @on(LoadFailed)
    def _failed(self, message: LoadFailed) -> None:
        self.notify(message.error, title=f"{message.what} failed", severity="error")


def make_app(source: Source) -> ImitateApp:
    """The app over a data source (the CLI and the tests build it the same way)."""
    return ImitateApp(source)


def source_for(db: str | Path | None = None, host: str | None = None, remote: Sequence[str] = ()) -> Source:
    """A :class:`CliSource` for ``--host`` (a remote daemon; ``remote``: the CLI's ``--remote-imitate`` and
    ``--remote-env`` options for it), else a :class:`LocalSource` on ``db`` (``host`` ``"local"`` is this
    machine, as for the CLI)."""
    if host and host != "local":
        if not host.startswith("ssh://"):
            raise DataError(f"--host must look like ssh://user@host[:port], got {host!r}")
        return CliSource(host=host, db=db, remote=remote)
    if remote:
        raise DataError("--remote-imitate and --remote-env need --host (or IMITATE_HOST)")
    return LocalSource(db)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="imitate-tui",
                                description="The terminal UI of imitate: jobs, plots, export.")
    p.add_argument("--db", type=Path, default=None,
                   help="SQLite database (default: $IMITATE_DB, else imitate.db in $IMITATE_DATA_DIR or "
                        "~/.local/share/imitate; "
                        "with --host, the path on the remote host)")
    p.add_argument("--host", default=None,
                   help="show a remote daemon's jobs: ssh://user@host[:port] (runs imitate there over ssh; "
                        "default: $IMITATE_HOST; 'local' for this machine)")
    p.add_argument("--remote-imitate", metavar="PATH",
                   help="with --host: imitate's path on the host (default: $IMITATE_REMOTE_COMMAND or "
                        "'imitate')")
    p.add_argument("--remote-env", metavar="KEY=VALUE", action="append", default=[],
                   help="with --host: set this variable on the host (repeatable), e.g. "
                        "IMITATE_DATA_DIR=/data/imitate")
    return p


def remote_options(args: argparse.Namespace) -> list[str]:
    """The CLI's options for the host from the parsed ``imitate-tui`` arguments."""
    out = ["--remote-imitate", args.remote_imitate] if args.remote_imitate else []
    for pair in args.remote_env:
        out += ["--remote-env", pair]
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``imitate-tui`` console script."""
    args = build_parser().parse_args(argv)
    try:
        source = source_for(args.db, args.host or os.environ.get("IMITATE_HOST"), remote_options(args))
    except DataError as e:
        print(f"imitate-tui: error: {e}", file=sys.stderr)
        return 2
    try:
        make_app(source).run()
    finally:
        close = getattr(source, "close", None)
        if close is not None:
            close()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
