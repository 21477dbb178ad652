"""The jobs table: one row per job, refreshed in place (the cursor stays on its job).

The ``method`` column shows the job's method; what its label adds (``double-sequential``, ``cv`` of a
cross-validation job) and a robot pair other than the paper's go into the ``experiment`` column, which is
cut (``…``) to what the terminal leaves and widens with it: every other column always fits at 80
columns."""

from __future__ import annotations

from dataclasses import dataclass

from rich.text import Text
from textual import on
from textual.message import Message
from textual.widgets import DataTable

from db.text import literal, printable
from tui.data import JobSummary
from tui.format import eta, number, status_text, time_to_fall
from tui.widgets.tables import column_widths, fill_table

COLUMNS: tuple[tuple[str, str], ...] = (("", "mark"), ("id", "id"), ("experiment", "experiment"),
                                        ("method", "method"), ("status", "status"),
           ("gen", "gen"), ("train", "train"), ("test", "test"), ("fall", "fall"), ("ETA", "eta"))
FLEX = 2
"""Index of the column cut to the width left (experiment)."""
FLEX_MIN = 10
PADDING = 2
"""Cells a DataTable adds to each column (one each side)."""


def experiment_cell(j: JobSummary) -> str:
    """The experiment, what the label says beyond the method, and the pair when it is not the paper's."""
    label = (j.label or "").removeprefix(f"{j.experiment}-")  # double-sequential: "sequential"
    extra = " ".join(w for w in label.split() if w != j.method)
    parts = [j.experiment, extra, "" if j.paper_pair else j.pair]
    return " ".join(p for p in parts if p)


def fit_widths(widths: list[int], room: int) -> list[int]:
    """Column widths that fit ``room`` cells: the flexible column cut (to no less than its minimum)."""
    over = sum(widths) + PADDING * len(widths) - room
    if over <= 0:
        return widths
    out = list(widths)
    out[FLEX] = max(min(FLEX_MIN, widths[FLEX]), widths[FLEX] - over)
    return out


def _cut(text: Text, width: int) -> Text:
    if text.cell_len <= width:
        return text
    cut = text.copy()
    cut.truncate(width - 1)
    cut.append("…")
    return cut


class JobsTable(DataTable[Text]):
    """Jobs with progress, best concordance (training/test, %), time to fall (s) and ETA; a job of another
    pair than the paper's (HOAP-2 → KHR-2HV) names its robots beside its experiment."""

    @dataclass
    class JobOpened(Message):
        """The user chose a job (enter)."""

        job_id: int

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes, cursor_type="row", zebra_stripes=True)
        self.jobs: dict[int, JobSummary] = {}
        self.marked: set[int] = set()

    @property
    def current(self) -> JobSummary | None:
        """The job under the cursor."""
        if not self.jobs or self.cursor_row < 0 or self.cursor_row >= self.row_count:
            return None
        key = self.coordinate_to_cell_key(self.cursor_coordinate).row_key
        return self.jobs.get(int(str(key.value)))

    def _cells(self, j: JobSummary) -> list[Text]:
        return [
            Text("●" if j.id in self.marked else " ", style="bold magenta"),
            Text(str(j.id), justify="right"),
            literal(experiment_cell(j)),
            Text(printable(j.method)),
            status_text(j.status, j.requested),
            Text(f"{j.done_generations}/{j.generations}", justify="right"),
            Text(number(j.best_concordance, ".1f", "%"), justify="right"),
            Text(number(j.test_concordance, ".1f", "%"), justify="right"),
            Text(time_to_fall(j.time_to_fall_s, j.stands), justify="right"),
            Text(eta(j.status, j.eta_s), justify="right"),
        ]

    @property
    def room(self) -> int:
        """Cells the columns may take: the table's width (the screen's before the first layout) less a
        vertical scrollbar."""
        return max(40, (self.size.width or self.app.size.width) - 2)

    def update_jobs(self, jobs: list[JobSummary]) -> None:
        """Show ``jobs`` (oldest first), updating changed cells and keeping the cursor on its job."""
        current = self.current
        keep = current.id if current else None
        new = {j.id: j for j in jobs}
        self.marked &= set(new)
        cells = {j.id: self._cells(j) for j in jobs}
        widths = fit_widths(column_widths([c[0] for c in COLUMNS], list(cells.values())), self.room)
        for row in cells.values():
            row[FLEX] = _cut(row[FLEX], widths[FLEX])
        if list(new) != list(self.jobs) or widths != [c.width for c in self.columns.values()]:
            fill_table(self, COLUMNS, [(str(i), c) for i, c in cells.items()])
            if keep in new:
                self.move_cursor(row=self.get_row_index(str(keep)))
            elif jobs:
                self.move_cursor(row=len(jobs) - 1)
        else:
            for j in jobs:
                if self.jobs[j.id] != j:
                    for (_, col), cell in zip(COLUMNS, cells[j.id], strict=True):
                        self.update_cell(str(j.id), col, cell)
        self.jobs = new

    def on_resize(self) -> None:
        if self.jobs:
            self.update_jobs(list(self.jobs.values()))  # the experiment column follows the width

    def toggle_mark(self) -> int | None:
        """Mark or unmark the job under the cursor (for Compare); returns its id."""
        j = self.current
        if j is None:
            return None
        self.marked ^= {j.id}
        self.update_cell(str(j.id), "mark", self._cells(j)[0])
        return j.id

    @on(DataTable.RowSelected)
    def _opened(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.post_message(self.JobOpened(int(str(event.row_key.value))))
