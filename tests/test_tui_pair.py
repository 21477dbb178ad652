"""The TUI with any teacher/student pair: the jobs table and the job screen name a job's robots, the
heatmap shows the job's matrix (the result's once done, else the best so far: the rule of
``engine.results``, pinned here on one database) labelled with the job's joints, the export dialog offers
.RCB only for a KHR-2HV student (CSV/JSON/NPZ otherwise, JSON first), and the submit form offers every
robot found (an added one too) as teacher and student."""

from __future__ import annotations

import asyncio
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from textual.pilot import Pilot
from textual.widgets import RadioButton, Select, Static
from tui_support import S_JOINTS, T_JOINTS, add_pair_job, snapshot_db

import robots
from db import Store
from db.views import read_job
from engine.results import NoMatrixError, job_matrix, matrix_json
from motions import formats
from tui.app import ImitateApp, make_app
from tui.data import LocalSource, Matrix
from tui.screens.export import ExportScreen
from tui.screens.job import JobScreen
from tui.screens.submit import EXPERIMENT_ROBOT, SubmitScreen
from tui.widgets.heatmap import MatrixHeatmap
from tui.widgets.jobs_table import JobsTable


@pytest.fixture
def db(tmp_path: Path) -> tuple[Path, int]:
    path = snapshot_db(tmp_path / "snap.db")
    return path, add_pair_job(path)


def test_the_tui_reads_the_job_matrix_by_the_rule_of_engine_results(db: tuple[Path, int]) -> None:
    path, pair_job = db
    source = LocalSource(path)
    seen = set()
    for job in range(1, pair_job + 1):
        found = source.job(job).matrix
        with Store(path, readonly=True) as store:
            engine = matrix_json(read_job(store, job))
            if engine is None:
                assert found is None
                with pytest.raises(NoMatrixError):
                    job_matrix(store, job)
                seen.add("none")
                continue
            matrix, _, _ = job_matrix(store, job)
        assert found is not None and found[1] == engine[1] and found[0] == Matrix.from_json(engine[0])
        assert (found[0].teacher, found[0].student) == (matrix.teacher, matrix.student)
        assert found[0].teacher_joints == matrix.teacher_joints
        assert found[0].student_joints == matrix.student_joints
        assert found[0].weights == tuple(map(tuple, matrix.weights.tolist()))
        seen.add(found[1].split(" of ")[0])
    assert seen == {"result", "best", "none"}  # done, running and queued jobs were all compared
    detail = source.job(pair_job)
    assert detail.best is not None and detail.matrix is not None
    assert detail.matrix[0] != detail.best.matrix  # the result, not the last best, for a done job
    assert (detail.summary.teacher, detail.summary.student) == ("khr2hv", "hoap2")
    assert source.jobs()[-1].pair == "khr2hv→hoap2" and source.jobs()[0].paper_pair


def _run(app: ImitateApp, body: Callable[[Pilot[None]], object]) -> None:
    async def main() -> None:
        async with app.run_test(size=(100, 30)) as pilot:
            await pilot.pause(0.3)
            await body(pilot)  # type: ignore[misc]

    asyncio.run(main())


async def _until(pilot: Pilot[None], cond: Callable[[], object], what: str, timeout_s: float = 60.0) -> None:
    for _ in range(int(timeout_s / 0.05)):
        try:
            if cond():
                return
        except Exception:  # not mounted yet
            pass
        await pilot.pause(0.05)
    shown = [str(w.render()) for w in pilot.app.screen.query(Static)]
    raise AssertionError(f"timed out waiting for {what}: {shown}")


def test_table_job_screen_and_export_of_a_job_whose_student_is_not_the_khr2hv(
        db: tuple[Path, int], tmp_path: Path) -> None:
    path, job = db
    app = make_app(LocalSource(path))
    out = tmp_path / "reach-on-hoap2"

    async def body(pilot: Pilot[None]) -> None:
        home = app.jobs_screen
        assert home is not None
        table = home.query_one(JobsTable)
        await _until(pilot, lambda: table.row_count == job, "the jobs")
        cells = [str(c) for c in table.get_row(str(job))]
        assert "pairs khr2hv→hoap2" in cells and "pairs" not in cells
        assert "stable" in [str(c) for c in table.get_row("1")]  # the paper's pair is not spelled out
        app.push_screen(JobScreen(app.source, job))
        await _until(pilot, lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None,
                     "the job")
        screen = app.screen
        assert "khr2hv→hoap2" in str(screen.query_one("#job-summary", Static).render())
        heat = screen.query_one(MatrixHeatmap)
        assert heat.matrix is not None and heat.matrix.teacher_joints == S_JOINTS
        assert heat.matrix.student_joints == T_JOINTS and heat.matrix.weights[0][0] == pytest.approx(0.9)
        assert [str(c.label) for c in heat.columns.values()][1:] == list(S_JOINTS)
        assert str(screen.query_one("#heatmap-legend", Static).render()).startswith("result ·")

        app.export(job)
        await _until(pilot, lambda: isinstance(app.screen, ExportScreen) and app.screen.detail is not None
                     and not app.screen.query_one("#export-go").disabled, "the export form")
        shown = app.screen
        assert isinstance(shown, ExportScreen)
        form: ExportScreen = shown  # typed for the lambda below
        offered = [b.id for b in form.query(RadioButton) if b.display and not b.disabled]
        assert offered == ["fmt-csv", "fmt-json", "fmt-npz"] and form.fmt == "json"
        form.query_one("#export-path").value = str(out)  # type: ignore[attr-defined]
        await pilot.click("#export-go")
        await _until(pilot, lambda: form.result is not None, "the export")
        motion = formats.read_json(out)
        assert motion.robot == "hoap2" and set(T_JOINTS) <= set(motion.joint_names)
        form.dismiss(None)
        app.export(1)  # a KHR-2HV student: .RCB offered, and first
        await _until(pilot, lambda: isinstance(app.screen, ExportScreen) and app.screen.job_id == 1
                     and app.screen.detail is not None, "the paper job's export form")
        paper = app.screen
        assert isinstance(paper, ExportScreen)
        offered = [b.id for b in paper.query(RadioButton) if b.display and not b.disabled]
        assert offered == ["fmt-rcb", "fmt-csv", "fmt-json", "fmt-npz"] and paper.fmt == "rcb"

    _run(app, body)


def test_the_submit_form_offers_every_robot_found_as_teacher_and_student(
        db: tuple[Path, int], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = tmp_path / "data"
    shutil.copytree(robots.scene_path("khr2hv").parent, data / "robots" / "mykhr")  # an added robot
    monkeypatch.setenv("IMITATE_DATA_DIR", str(data))
    monkeypatch.delenv("IMITATE_ROBOT_PATH", raising=False)
    app = make_app(LocalSource(db[0]))

    async def body(pilot: Pilot[None]) -> None:
        app.submit()
        await _until(pilot, lambda: isinstance(app.screen, SubmitScreen) and app.screen.robots, "the robots")
        form = app.screen
        assert isinstance(form, SubmitScreen)
        assert form.robots == ["hoap2", "khr2hv", "mykhr"]
        teacher, student = (form.query_one(f"#submit-{r}", Select) for r in ("teacher", "student"))
        assert teacher.value == student.value == EXPERIMENT_ROBOT
        await _until(pilot, lambda: form.experiments, "the experiments")
        request = form._request()
        assert (request.teacher, request.student) == (None, None)
        assert "--teacher" not in request.cli_args() and "--student" not in request.cli_args()
        teacher.value, student.value = "khr2hv", "mykhr"
        await pilot.pause(0.1)
        args = form._request().cli_args(dry_run=True)
        assert args[args.index("--teacher") + 1] == "khr2hv" and args[args.index("--student") + 1] == "mykhr"

    _run(app, body)
