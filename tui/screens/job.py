"""The Job screen: one job's concordance history, fitness statistics, time to fall, best matrix and log."""

from __future__ import annotations

from typing import ClassVar

from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.widgets import Footer, Header, RichLog, Static, TabbedContent, TabPane
from textual.worker import Worker, get_current_worker

from db.text import literal, printable
from db.views import originals_warning
from tui.data import DataError, JobDetail, Source
from tui.format import clock, duration, eta, number, status_text, time_to_fall
from tui.messages import JobLoaded, LoadFailed
from tui.screens.base import EXPORT, JOB_CONTROL, TRAJECTORY, ImitateScreen
from tui.screens.render import RENDER, RenderScreen
from tui.widgets.heatmap import MatrixHeatmap
from tui.widgets.plots import (
    LinePlot,
    concordance_lines,
    fitness_lines,
    run_concordance_lines,
    time_to_fall_lines,
)

LEVEL_STYLES = {"debug": "dim", "info": "", "warning": "yellow", "error": "bold red"}
TABS = ("concordance", "fitness", "fall", "matrix", "log")


class JobScreen(ImitateScreen):
    """One job, polled live while it runs."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "back", "Back",
                tooltip="back to the previous screen"),
        *JOB_CONTROL,
        TRAJECTORY,
        EXPORT,
        RENDER,
        Binding("1", "tab('concordance')", "Conc.", show=False,
                tooltip="tab: training and test concordance"),
        Binding("2", "tab('fitness')", "Fitness", show=False,
                tooltip="tab: fitness statistics of the population"),
        Binding("3", "tab('fall')", "Fall", show=False,
                tooltip="tab: time to fall of the best individual"),
        Binding("4", "tab('matrix')", "Matrix", show=False,
                tooltip="tab: the job's conversion matrix (the result's, else the best so far)"),
        Binding("5", "tab('log')", "Log", show=False,
                tooltip="tab: the job's event log"),
    ]

    def __init__(self, source: Source, job_id: int) -> None:
        super().__init__(source)
        self.job_id = job_id
        self.detail: JobDetail | None = None
        self.last_event = 0
        self._poll: Worker[None] | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static(f"job {self.job_id}: reading…", id="job-summary")
        with TabbedContent(initial="concordance", id="job-tabs"):
            with TabPane("1 Concordance", id="concordance"):
                yield LinePlot("concordance", "generation", "%", empty="waiting for generation 0",
                               integer_x=True,
                               id="plot-concordance")
            with TabPane("2 Fitness", id="fitness"):
                yield LinePlot("fitness of the population", "generation", "fitness", integer_x=True,
                               id="plot-fitness")
            with TabPane("3 Time to fall", id="fall"):
                yield LinePlot("time to fall of the best", "generation", "s",
                               empty="this method does not simulate, or no generation yet", integer_x=True,
                               id="plot-fall")
            with TabPane("4 Matrix", id="matrix"):
                yield Static("no committed generation yet: no matrix", id="heatmap-legend")
                yield MatrixHeatmap(id="heatmap")
            with TabPane("5 Log", id="log"):
                yield RichLog(id="job-log", wrap=True, markup=False, highlight=False)
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.title = f"job {self.job_id}"
        self.refresh_job()
        self.set_interval(self.source.poll_s, self.refresh_job)

    # ------------------------------------------------------------------ polling
    def refresh_job(self) -> None:
        if not self.is_current or (self._poll is not None and self._poll.is_running):
            return
        if self.detail is not None and self.detail.summary.ended:
            return  # an ended job does not change any more
        self._poll = self._load(self.last_event)

    @work(thread=True, exclusive=True, group="job")
    def _load(self, after_event: int) -> None:
        try:
            msg: JobLoaded | LoadFailed = JobLoaded(self.source.job(self.job_id),
                                                     self.source.events(self.job_id, after_id=after_event))
        except DataError as e:
            msg = LoadFailed(str(e))
        if not get_current_worker().is_cancelled:
            self.post_message(msg)

    @on(JobLoaded)
    def _show(self, message: JobLoaded) -> None:
        d = message.detail
        changed = (
            self.detail is None
            or len(d.history) != len(self.detail.history)
            or d.summary != self.detail.summary
        )
        self.detail = d
        self.query_one("#job-summary", Static).update(self._summary(d))
        self.query_one("#job-summary").remove_class("error")
        if changed:
            self._plot(d)
        log = self.query_one(RichLog)
        for e in message.events:
            if e.id <= self.last_event:
                continue
            log.write(Text.assemble((clock(e.at), "dim"), " ",
                                    (e.level.ljust(7), LEVEL_STYLES.get(e.level, "")),
                                    " ", printable(e.message, newlines=True)))
            self.last_event = e.id

    @on(LoadFailed)
    def _failed(self, message: LoadFailed) -> None:
        message.stop()  # handled here, not again by the app
        s = self.query_one("#job-summary", Static)
        s.update(literal(f"job {self.job_id}: {message.error}", newlines=True))
        s.add_class("error")

    def _summary(self, d: JobDetail) -> Text:
        j = d.summary
        spec = d.spec
        line1 = Text.assemble(
            (f"job {j.id} ", "bold"), literal(j.name, style="bold cyan"), " ", literal(j.pair),
            "  ", status_text(j.status, j.requested),
            f"  gen {j.done_generations}/{j.generations}", f"  ETA {eta(j.status, j.eta_s)}",
            f"  wall {duration(d.wall_s)}",
        )
        motions = ", ".join(spec.get("train", ()))
        if spec.get("test"):
            motions += f" → {', '.join(spec['test'])}"
        line2 = Text.assemble(
            "best: train ", (number(j.best_concordance, ".1f", "%"), "bold"),
            "  test ", (number(j.test_concordance, ".1f", "%"), "bold"),
            *(("  ", ("stands", "bold")) if j.stands
              else ("  fall ", (time_to_fall(j.time_to_fall_s, None, " s"), "bold"))),
            "  ·  ", literal(motions),
        )
        lines = [line1, line2]
        warning = originals_warning(d.result)
        if warning:
            lines.append(literal(warning, style="bold yellow"))
        if j.error:
            lines.append(literal(f"error: {j.error}", style="bold red"))
        out = Text("\n").join(lines)
        out.no_wrap = True
        out.overflow = "ellipsis"
        return out

    def _plot(self, d: JobDetail) -> None:
        h = d.history
        plot = self.query_one("#plot-concordance", LinePlot)
        if d.spec.get("kind") == "cv":  # its runs, each over its own generations
            plot.set_lines(run_concordance_lines(h), y_range=(0.0, 100.0),
                           title="concordance per run (solid train, dotted held-out test)")
        else:
            plot.set_lines(concordance_lines(h), y_range=(0.0, 100.0), title="concordance")
        self.query_one("#plot-fitness", LinePlot).set_lines(fitness_lines(h))
        self.query_one("#plot-fall", LinePlot).set_lines(time_to_fall_lines(h))
        found = d.matrix  # the job's matrix: the result's once done, else the best so far
        self.query_one(MatrixHeatmap).set_matrix(found[0] if found else None)
        self.query_one("#heatmap-legend", Static).update(
            f"{found[1]} · student joint (row) ← teacher joints · red +, blue −"
            if found else "no committed generation yet: no matrix")

    # ------------------------------------------------------------------ actions
    def action_back(self) -> None:
        self.dismiss()

    def action_tab(self, tab: str) -> None:
        self.query_one(TabbedContent).active = tab

    def action_control(self, action: str) -> None:
        if self.detail is not None:
            self.imitate.control(self.detail.summary, action)

    def action_trajectory(self) -> None:
        self.imitate.trajectory(self.job_id)

    def action_export(self) -> None:
        self.imitate.export(self.job_id)

    def action_render(self) -> None:
        self.app.push_screen(RenderScreen(self.source, [self.job_id]))
