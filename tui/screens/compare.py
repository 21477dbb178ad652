"""The Compare screen: concordance curves of several jobs overlaid, and a table of their final numbers."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, DataTable, Footer, Header, Label, SelectionList, Static
from textual.widgets.selection_list import Selection
from textual.worker import Worker, get_current_worker

from db.text import literal, printable
from tui.data import DataError, JobDetail, JobSummary, Source
from tui.format import duration, number, status_text, time_to_fall
from tui.messages import JobsCompared, LoadFailed
from tui.screens.base import ImitateScreen
from tui.screens.render import RENDER, RenderScreen
from tui.widgets.plots import COLORS, LinePlot, concordance_lines, rich_color
from tui.widgets.tables import fill_table
from tui.widgets.toggles import MarkedSelectionList

VIEWS = ("train+test", "train", "test")
COMPARE_LEGEND = Text.assemble(("⣀⠤⠒", "bold"), " training   ", ("···", "bold"), " test   ",
                               ("(colours: the jobs' ■ in the table)", "dim"))
COMPARE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("", "color"), ("job", "job"), ("run", "run"), ("status", "status"), ("train", "train"), ("test", "test"),
    ("fall", "fall"), ("gens", "gens"), ("wall", "wall"))


def default_selection(jobs: Sequence[JobSummary], around: JobSummary | None) -> list[int]:
    """Jobs to compare when none are marked: the latest job of each run (label) of ``around``'s experiment
    (e.g. the three methods of the stable experiment)."""
    if around is None:
        return []
    latest: dict[str, int] = {}
    for j in jobs:
        if j.experiment == around.experiment:
            latest[j.label or j.method] = j.id
    return sorted(latest.values())


class CompareScreen(ImitateScreen):
    """Overlaid concordance curves (colour per job) and final training/test concordance, time to fall,
    generations and wall time."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "back", "Back",
                tooltip="back to the previous screen"),
        Binding("a", "choose", "Choose jobs",
                tooltip="choose the jobs to compare"),
        Binding("v", "view", "Train/test",
                tooltip="show training and test, training only, or test only curves"),
        Binding("enter", "open", "Open job", show=False,
                tooltip="open the job under the cursor"),
        RENDER,
    ]

    def __init__(self, source: Source, job_ids: Sequence[int]) -> None:
        super().__init__(source)
        self.job_ids = list(job_ids)
        self.details: list[JobDetail] = []
        self.view = VIEWS[0]
        self._poll: Worker[None] | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        yield LinePlot("concordance", "generation", "%", empty="choose jobs with a", integer_x=True,
                       legend=False, id="compare-plot")
        yield Static(COMPARE_LEGEND, id="compare-legend")
        yield DataTable(id="compare-table", cursor_type="row", zebra_stripes=True)
        yield Static("", id="compare-status")
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.title = "compare"
        t = self.query_one(DataTable)
        self.refresh_jobs()
        self.set_interval(self.source.poll_s, self.refresh_jobs)
        t.focus()

    def refresh_jobs(self) -> None:
        if not self.job_ids or not self.is_current or (self._poll is not None and self._poll.is_running):
            return
        if self.details and all(d.summary.ended for d in self.details) and \
                [d.summary.id for d in self.details] == self.job_ids:
            return
        self._poll = self._load(list(self.job_ids))

    @work(thread=True, exclusive=True, group="compare")
    def _load(self, ids: list[int]) -> None:
        try:
            msg: JobsCompared | LoadFailed = JobsCompared([self.source.job(i) for i in ids])
        except DataError as e:
            msg = LoadFailed(str(e))
        if not get_current_worker().is_cancelled:
            self.post_message(msg)

    @on(JobsCompared)
    def _show(self, message: JobsCompared) -> None:
        self.details = [d for d in message.details if d.summary.id in self.job_ids]
        self.query_one("#compare-status", Static).update(
            f"{len(self.details)} jobs · v: {' / '.join(VIEWS)} (showing {self.view}) · a: choose jobs")
        self.query_one("#compare-status").remove_class("error")
        self._draw()

    @on(LoadFailed)
    def _failed(self, message: LoadFailed) -> None:
        message.stop()  # handled here, not again by the app
        s = self.query_one("#compare-status", Static)
        s.update(literal(message.error, newlines=True))
        s.add_class("error")

    def _draw(self) -> None:
        lines = []
        for k, d in enumerate(self.details):
            color = COLORS[k % len(COLORS)]
            for ln in concordance_lines(d.history, prefix=f"{d.summary.id} ", color=color,
                                        test_color=color + "+",
                                        test_marker="."):
                kind = ln.label.rsplit(" ", 1)[-1]
                if self.view == "train+test" or self.view == kind:
                    lines.append(ln)
        self.query_one(LinePlot).set_lines(lines, y_range=(0.0, 100.0), title=f"concordance ({self.view})")
        rows = []
        for k, d in enumerate(self.details):
            j = d.summary
            rows.append((str(j.id), [
                Text("■", style=rich_color(COLORS[k % len(COLORS)])), Text(str(j.id), justify="right"),
                literal(j.name),
                status_text(j.status, j.requested),
                *(Text(v, justify="right") for v in (
                    number(j.best_concordance, ".1f", "%"), number(j.test_concordance, ".1f", "%"),
                    time_to_fall(j.time_to_fall_s, j.stands), f"{j.done_generations}/{j.generations}",
                    duration(d.wall_s))),
            ]))
        fill_table(self.query_one(DataTable), COMPARE_COLUMNS, rows)

    # ------------------------------------------------------------------ actions
    def action_back(self) -> None:
        self.dismiss()

    def action_view(self) -> None:
        self.view = VIEWS[(VIEWS.index(self.view) + 1) % len(VIEWS)]
        self._draw()
        self.query_one("#compare-status", Static).update(f"showing {self.view} concordance")

    def action_choose(self) -> None:
        def chosen(ids: list[int] | None) -> None:
            if ids is not None:
                self.set_jobs(ids)

        self.app.push_screen(JobPicker(self.imitate.jobs, self.job_ids), chosen)

    def set_jobs(self, ids: Sequence[int]) -> None:
        """Compare these jobs instead (reads them at once)."""
        self.job_ids = list(ids)
        self.details = [d for d in self.details if d.summary.id in self.job_ids]
        self._draw()
        self.refresh_jobs()

    def action_open(self) -> None:
        t = self.query_one(DataTable)
        if t.row_count:
            key = t.coordinate_to_cell_key(t.cursor_coordinate).row_key
            self.imitate.open_job(int(str(key.value)))

    @on(DataTable.RowSelected)
    def _row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.imitate.open_job(int(str(event.row_key.value)))

    def action_render(self) -> None:
        if self.job_ids:
            self.app.push_screen(RenderScreen(self.source, self.job_ids))


class JobPicker(ModalScreen[list[int] | None]):
    """Pick the jobs to compare (space toggles, ctrl+s or the button confirms)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel"),
                                             Binding("ctrl+s", "confirm", "Compare")]

    def __init__(self, jobs: Sequence[JobSummary], selected: Sequence[int]) -> None:
        super().__init__()
        self.jobs = list(jobs)
        self.selected = set(selected)

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="picker"):
            yield Label("Compare which jobs?  space toggles · ctrl+s compares · esc cancels",
                        classes="dialog-title")
            yield MarkedSelectionList(
                *(Selection(literal(f"{j.id:>4}  {printable(j.name):<24} {j.status:<10} "
                                    f"{number(j.best_concordance, '.1f', '%')}"),
                            j.id, j.id in self.selected) for j in self.jobs),
                id="picker-list", compact=True,
            )
            with Horizontal(classes="buttons"):
                yield Button("Compare", variant="primary", id="picker-ok", compact=True)

    def on_mount(self) -> None:
        self.query_one(SelectionList).focus()

    @on(Button.Pressed, "#picker-ok")
    def action_confirm(self) -> None:
        ids = sorted(self.query_one(SelectionList).selected)
        if len(ids) < 1:
            self.notify("select at least one job", severity="warning")
            return
        self.dismiss(ids)

    def action_cancel(self) -> None:
        self.dismiss(None)
