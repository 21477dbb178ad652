"""The TUI at 80 x 24 with a job of every kind in the table (paper preset, corpus cv, another robot pair),
driven with Pilot: the jobs table keeps every column, the plots' y ticks, the cv chart's runs, the keys
shown in the footers, states without colour, notifications beside the submit form."""

from __future__ import annotations

import asyncio
import itertools
import json
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

import pytest
from rich.segment import Segment
from textual.pilot import Pilot
from textual.widgets import Button, Static
from textual.widgets._toast import Toast

from db import Store
from engine.cv import run_cv_job
from tests.test_cv import small_spec
from tests.tui_support import add_pair_job, copy_db, snapshot_db, until
from tui.app import ImitateApp, make_app
from tui.data import LocalSource
from tui.screens.job import JobScreen
from tui.screens.render import RenderScreen
from tui.screens.submit import SubmitScreen
from tui.screens.trajectory import TrajectoryScreen
from tui.widgets.jobs_table import COLUMNS, PADDING, JobsTable
from tui.widgets.plots import LinePlot, nice_ticks, run_concordance_lines
from tui.widgets.toggles import MarkedSelectionList

SMALL, WIDE = (80, 24), (120, 40)


@pytest.fixture(scope="module")
def kinds_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The snapshot jobs (paper presets), a KHR-2HV → HOAP-2 job and a done corpus cv job (3 folds and the
    final fit)."""
    db = snapshot_db(tmp_path_factory.mktemp("kinds") / "kinds.db")
    add_pair_job(db)
    with Store(db) as store:
        job = store.create_job(small_spec(generations=3).to_json(), status="running", worker="w")
        assert run_cv_job(store, job, "w").status == "done"
    return db


@pytest.fixture
def db(kinds_db: Path, tmp_path: Path) -> Path:
    return copy_db(kinds_db, tmp_path / "imitate.db")


def run(body: Callable[[], Coroutine[Any, Any, None]]) -> None:
    asyncio.run(body())


def table(app: ImitateApp) -> JobsTable:
    return app.screen_stack[1].query_one(JobsTable)


def cell(t: JobsTable, job: int, column: str) -> str:
    return str(t.get_cell(str(job), column).plain)


def footer_keys(app: ImitateApp) -> set[str]:
    return {key for key, b in app.screen.active_bindings.items() if b.binding.show}


def with_jobs(db: Path, test: Callable[[ImitateApp, Pilot[Any]], Coroutine[Any, Any, None]],
              **options: Any) -> None:
    """Run ``test(app, pilot)`` in the app on ``db`` at 80 x 24 once its jobs table lists the six jobs
    (``options`` go to ``run_test``)."""
    async def body() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=SMALL, **options) as pilot:
            await until(pilot, lambda: table(app).row_count == 6, "job rows")
            await test(app, pilot)
    run(body)


async def open_job(app: ImitateApp, pilot: Pilot[Any], job: int, what: str) -> None:
    """Open job ``job``'s screen and wait until it shows the job's detail (``what`` names it on a timeout)."""
    app.open_job(job)
    await until(pilot, lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None, what)


def test_the_jobs_table_keeps_every_column_at_80_and_widens_at_120(db: Path) -> None:
    async def one(size: tuple[int, int]) -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=size) as pilot:
            await until(pilot, lambda: table(app).row_count == 6, "six job rows")
            t = table(app)
            widths = [c.width for c in t.columns.values()]
            assert sum(widths) + PADDING * len(COLUMNS) <= size[0] - 2, (size, widths)
            assert cell(t, 2, "eta") == "14s" and cell(t, 2, "status") == "running"
            pair, cv = cell(t, 5, "experiment"), cell(t, 6, "experiment")
            if size == SMALL:
                assert pair.endswith("…") and pair.startswith("pairs")
            else:
                assert pair == "pairs khr2hv→hoap2"  # nothing cut when there is room
            assert cv == "corpus cv" and cell(t, 6, "method") == "similarity"  # the method, not the label

    async def body() -> None:
        for size in (SMALL, WIDE):
            await one(size)
    run(body)


def test_a_cv_jobs_concordance_is_one_line_per_run(db: Path) -> None:
    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        await open_job(app, pilot, 6, "the cv job")
        screen = app.screen
        assert isinstance(screen, JobScreen) and screen.detail is not None
        plot = screen.query_one("#plot-concordance", LinePlot)
        train = [ln for ln in plot.lines if ln.label]
        assert [ln.label for ln in train] == ["fold 1/3", "fold 2/3", "fold 3/3", "all motions"]
        assert all(list(ln.x) == [0.0, 1.0, 2.0] for ln in train)  # each over its own generations
        held_out = [ln for ln in plot.lines if not ln.label]
        assert len(held_out) == 3  # the folds' test curves; the final fit has no held-out motion
        assert run_concordance_lines(screen.detail.history) == list(plot.lines)
    with_jobs(db, body)


def test_y_ticks_are_round_and_fit_the_rows() -> None:
    assert nice_ticks(-35.0, 116.1, 3) == [0.0, 50.0, 100.0]
    assert nice_ticks(0.0, 100.0, 6) == [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
    assert nice_ticks(-5.0, 79.99, 4) == [0.0, 20.0, 40.0, 60.0]  # the smallest round step that fits
    assert nice_ticks(2.0, 2.0, 4) == [2.0]


def test_trajectory_plots_label_round_ticks_on_their_rows_at_80x24(db: Path) -> None:
    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        app.trajectory(1)
        await until(pilot, lambda: isinstance(app.screen, TrajectoryScreen)
                    and app.screen.trajectory is not None
                    and len(app.screen.query(".traj-plot")) == 2, "two plots", 60)
        await pilot.pause(0.5)
        for plot in app.screen.query(".traj-plot"):
            assert isinstance(plot, LinePlot)
            lines = _plot_rows(plot)
            labels = [(r, row.split("┤")[0].strip()) for r, row in enumerate(lines) if "┤" in row]
            values = [float(v) for _, v in labels]
            assert len(values) >= 2 and values == sorted(values, reverse=True), labels
            steps = {round(a - b, 6) for a, b in itertools.pairwise(values)}
            assert len(steps) == 1, labels  # evenly spaced: no tick dropped
            assert all(v == round(v) for v in values), labels  # round numbers
    with_jobs(db, body)


def _plot_rows(plot: LinePlot) -> list[str]:
    """The plot's rendered rows as text."""
    strips = [plot.render_line(y) for y in range(plot.size.height)]
    return ["".join(seg.text for seg in strip if isinstance(seg, Segment)) for strip in strips]


def test_w_renders_from_the_jobs_screen_and_is_in_every_footer(db: Path, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the render goes to ./imitate-render

    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        assert "w" in footer_keys(app)
        t = table(app)
        t.move_cursor(row=0)
        await pilot.press("w")
        await until(pilot, lambda: isinstance(app.screen, RenderScreen), "the render screen")
        screen = app.screen
        assert isinstance(screen, RenderScreen) and screen.job_ids == [1]
        await until(pilot, lambda: screen.report is not None, "the render", 300)
        assert screen.report is not None and Path(screen.report.sheet).is_file()
        await pilot.press("escape")
        await until(pilot, lambda: not isinstance(app.screen, RenderScreen), "back to the jobs")
        await pilot.pause(0.3)
        await open_job(app, pilot, 1, "the job screen")
        assert "w" in footer_keys(app)
        await pilot.pause(0.3)
    with_jobs(db, body)


def test_m_opens_the_motion_list_and_unchosen_joints_show_an_empty_box(db: Path) -> None:
    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        app.trajectory(1)
        await until(pilot, lambda: isinstance(app.screen, TrajectoryScreen)
                    and app.screen.trajectory is not None, "the trajectory", 60)
        joints = app.screen.query_one(MarkedSelectionList)
        boxes = []
        for y in range(4):
            segments = list(joints.render_line(y))
            boxes.append(segments[1].text)
        assert boxes == ["X", "X", " ", " "], boxes  # the first two joints are chosen
        await pilot.press("m")
        await pilot.pause(0.3)
        select = app.screen.query_one("#traj-motion")
        assert select.has_focus_within and getattr(select, "expanded", False)
    with_jobs(db, body)


def test_a_notification_never_covers_the_submit_forms_cost_line_and_buttons(db: Path) -> None:
    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        app.notify("queued job 7", title="submit")  # what the form opened next would sit under
        await pilot.pause(0.2)
        app.submit()
        await until(pilot, lambda: isinstance(app.screen, SubmitScreen) and app.screen.plan is not None,
                    "the form's plan", 60)
        app.notify("job 2: pausing", title="pause")  # and one while it is open
        await pilot.pause(0.5)
        form = app.screen
        keep = [form.query_one("#submit-status", Static).region,
                *(b.region for b in form.query(Button))]
        toasts = [t.region for s in app.screen_stack for t in s.query(Toast)]
        assert len(toasts) == 1, toasts  # the one before the form is gone, the new one shown
        for toast in toasts:
            assert all(not toast.overlaps(r) for r in keep), (toast, keep)
    with_jobs(db, body, notifications=True)


def test_a_cv_job_whose_ideals_all_fall_says_its_stability_numbers_mean_nothing(db: Path) -> None:
    with Store(db) as store:  # as on a robot where even the retargeted ideals fall
        result = json.loads(store.job(6)["result"])
        result["summary"]["original"]["stands"] = 0
        with store.conn:
            store.conn.execute("UPDATE jobs SET result = ? WHERE id = 6", (json.dumps(result),))

    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        await open_job(app, pilot, 6, "the cv job")
        text = str(app.screen.query_one("#job-summary", Static).render())
        assert "warning: none of the 3 ideals stands on khr2hv" in text, text
        await pilot.pause(0.3)
    with_jobs(db, body)


def test_trajectories_of_a_cv_job_name_the_held_out_fold(db: Path) -> None:
    async def body(app: ImitateApp, pilot: Pilot[Any]) -> None:
        app.trajectory(6, "turn_right")
        await until(pilot, lambda: isinstance(app.screen, TrajectoryScreen)
                    and app.screen.trajectory is not None, "the trajectory", 60)
        screen = app.screen
        assert isinstance(screen, TrajectoryScreen) and screen.trajectory is not None
        assert screen.trajectory.matrix_source == "fold 2/3 (held out)"
        assert "matrix: fold 2/3 (held out)" in str(screen.query_one("#traj-status", Static).render())
        await pilot.pause(0.3)
    with_jobs(db, body)
