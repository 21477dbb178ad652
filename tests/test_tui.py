"""The TUI against a real database filled by real short runs: every screen and action through Textual's
Pilot, the import boundary (no engine, no MuJoCo in the TUI's process), the program itself in tmux at
80 x 24, and a remote daemon's jobs over a real ssh server."""

from __future__ import annotations

import asyncio
import functools
import math
import os
import shutil
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

import pytest
from textual.binding import Binding
from textual.command import CommandList
from textual.widgets import DataTable, Input, RichLog, Select, SelectionList, Static, TabbedContent
from tui_support import BIN, IMITATE_TUI, copy_db, imitate, imitate_json, real_db, until

from db import Store
from tui.app import ImitateApp, make_app, source_for
from tui.data import CliSource, LocalSource
from tui.screens.compare import CompareScreen, JobPicker
from tui.screens.dialogs import ConfirmScreen, HelpScreen
from tui.screens.export import ExportScreen
from tui.screens.job import JobScreen
from tui.screens.jobs import JobsScreen
from tui.screens.submit import SubmitScreen
from tui.screens.trajectory import TrajectoryScreen
from tui.widgets.heatmap import MatrixHeatmap
from tui.widgets.jobs_table import JobsTable
from tui.widgets.plots import LinePlot

SIZE = (80, 24)


def pilot_test(fn: Callable[..., Coroutine[Any, Any, None]]) -> Callable[..., None]:
    """Run an async Pilot test body in its own event loop (fixtures pass through by name)."""
    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> None:
        asyncio.run(fn(*args, **kwargs))

    return run


@pytest.fixture(scope="session")
def stable_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return real_db(tmp_path_factory.mktemp("tui-real"))


@pytest.fixture
def db(stable_db: Path, tmp_path: Path) -> Path:
    """A private copy of the real database (tests may queue, pause and cancel in it)."""
    return copy_db(stable_db, tmp_path / "imitate.db")



def jobs_table(app: ImitateApp) -> JobsTable:
    return app.screen_stack[1].query_one(JobsTable)


def row_text(table: DataTable[Any], key: str) -> list[str]:
    return [str(getattr(c, "plain", c)) for c in table.get_row(key)]


def status(screen: Any, selector: str) -> str:
    return str(screen.query_one(selector, Static).render())


def db_status(db: Path, job: int) -> str:
    with Store(db, readonly=True) as s:
        return str(s.job(job)["status"])


def pct(v: float | None) -> str:
    return "—" if v is None else f"{v:.1f}%"


# ---------------------------------------------------------------------------------------------- Jobs
@pytest.mark.parametrize("kind", ["local", "cli"])
@pilot_test
async def test_jobs_table_shows_what_the_cli_shows(db: Path, kind: str) -> None:
    cli = imitate_json("jobs", "--db", str(db))
    assert [j["method"] for j in cli] == ["similarity", "mixed", "separated"]
    source = LocalSource(db) if kind == "local" else CliSource(db=db)
    app = make_app(source)
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "three job rows")
        t = jobs_table(app)
        for j in cli:
            cells = row_text(t, str(j["id"]))
            assert cells[1:5] == [str(j["id"]), "stable", j["label"], "done"]
            assert cells[5] == f"{j['generation'] + 1}/{j['generations']}"
            assert cells[6] == pct(j["best_concordance"]) and cells[7] == pct(j["test_concordance"])
            fall = j["time_to_fall_s"]
            assert cells[8] == ("stands" if j["stands"] else "—" if fall is None else f"{fall:.2f}s")
            assert cells[9] == "—"  # no ETA for a finished job
        assert status(app.screen, "#jobs-status").startswith("3 done")
        assert t.current is not None and t.current.id == 3  # the cursor starts on the newest job


@pilot_test
async def test_missing_then_locked_database_are_messages_not_crashes(stable_db: Path, tmp_path: Path) -> None:
    path = tmp_path / "later.db"
    app = make_app(LocalSource(path))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: "no imitate database at" in status(app.screen, "#jobs-status"),
                    "missing-db message")
        assert app.screen.query_one("#jobs-status").has_class("error")
        copy_db(stable_db, path)  # the database appears (a daemon or a first job created it)
        with sqlite3.connect(path) as c:
            c.execute("PRAGMA journal_mode = DELETE")  # a rollback journal: an exclusive lock blocks readers
        await until(pilot, lambda: jobs_table(app).row_count == 3, "the jobs once the database exists")
        locker = sqlite3.connect(path, isolation_level=None)
        locker.execute("BEGIN EXCLUSIVE")
        try:
            await until(pilot, lambda: "locked" in status(app.screen, "#jobs-status"), "locked-db message")
            assert jobs_table(app).row_count == 3  # the last good table stays
        finally:
            locker.execute("ROLLBACK")
            locker.close()
        await until(pilot, lambda: status(app.screen, "#jobs-status").startswith("3 done"),
                    "recovery after unlock")


# ---------------------------------------------------------------------------------------------- Job
@pilot_test
async def test_job_screen_shows_history_fitness_fall_matrix_and_log(db: Path) -> None:
    show = imitate_json("show", "2", "--history", "--db", str(db))  # the mixed run: it simulates
    history = show["history"]
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "job rows")
        jobs_table(app).move_cursor(row=1)
        await pilot.press("enter")
        await until(pilot, lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None,
                    "job 2")
        screen = app.screen
        assert isinstance(screen, JobScreen) and screen.job_id == 2
        conc = screen.query_one("#plot-concordance", LinePlot)
        train, test = conc.lines
        assert list(train.y) == [g["train_concordance"] for g in history]
        assert list(test.y) == [g["test_concordance"] for g in history]
        assert conc.point_count() == 2 * len(history) == 16
        fitness = screen.query_one("#plot-fitness", LinePlot)
        assert [ln.label for ln in fitness.lines] == ["best", "mean", "mean+std", "mean-std", "worst"]
        assert list(fitness.lines[0].y) == [g["best_fitness"] for g in history]
        fall = screen.query_one("#plot-fall", LinePlot)
        assert list(fall.lines[0].y) == [g["time_to_fall_s"] for g in history]
        assert all(v is not None for v in fall.lines[0].y)
        summary = status(screen, "#job-summary")
        assert (
            "stable/mixed" in summary
            and ("gen 8/8") in summary
            and pct(show["best"]["concordance"]) in summary
        )

        await pilot.press("4")
        assert screen.query_one(TabbedContent).active == "matrix"
        heat = screen.query_one(MatrixHeatmap)
        m = show["best"]["matrix"]
        assert heat.row_count == len(m["student"]["joints"]) == 4
        assert len(heat.columns) == 1 + len(m["teacher"]["joints"])
        for s, weights in zip(m["student"]["joints"], m["weights"], strict=True):
            assert row_text(heat, s) == [s, *(f"{w:+.2f}" for w in weights)]

        await pilot.press("5")
        events = imitate_json("logs", "2", "--db", str(db))
        log = screen.query_one(RichLog)
        await until(pilot, lambda: len(log.lines) >= len(events), "the job's log lines")
        assert "done" in "\n".join(str(line.text) for line in log.lines)

        await pilot.press("escape")
        assert isinstance(app.screen, JobsScreen)


@pilot_test
async def test_pause_resume_cancel_write_control_requests(db: Path) -> None:
    ids = imitate_json("submit", "stable", "--method", "similarity", "--generations", "5", "--db", str(db))
    (job,) = ids["ids"]
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 4, "four job rows")
        t = jobs_table(app)
        assert t.current is not None and t.current.id == job and t.current.status == "queued"
        await pilot.press("p")
        await until(pilot, lambda: db_status(db, job) == "paused", "the job paused in the store")
        await until(pilot, lambda: row_text(t, str(job))[4] == "paused", "the row to say paused")
        await pilot.press("r")
        await until(pilot, lambda: db_status(db, job) == "queued", "the job queued again")
        await pilot.press("x")
        await until(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the cancel confirmation")
        await pilot.press("n")  # no: nothing happens
        await pilot.pause(0.5)
        assert db_status(db, job) == "queued"
        await pilot.press("x")
        await until(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the cancel confirmation")
        await pilot.press("y")
        await until(pilot, lambda: db_status(db, job) == "cancelled", "the job cancelled")
        await until(pilot, lambda: row_text(t, str(job))[4] == "cancelled", "the row to say cancelled")
        t.move_cursor(row=0)
        await pilot.press("p")  # a done job cannot be paused: the store refuses, the app says so
        await pilot.pause(0.5)
        assert db_status(db, 1) == "done" and isinstance(app.screen, JobsScreen)


# ---------------------------------------------------------------------------------------------- Submit
@pilot_test
async def test_submit_validates_shows_cli_errors_then_queues_the_three_methods(db: Path) -> None:
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "job rows")
        await pilot.press("n")
        await until(pilot, lambda: isinstance(app.screen, SubmitScreen) and bool(app.screen.experiments),
                    "the experiments from imitate experiments")
        form = app.screen
        assert form.query_one("#submit-experiment", Select).value == "stable"
        assert "default 500" in form.query_one("#submit-generations", Input).placeholder

        form.query_one("#submit-generations", Input).value = "0"
        await pilot.press("ctrl+s")
        await until(pilot, lambda: "generations must be in [1, 100000]" in status(form, "#submit-status"),
                    "the form's own validation")
        form.query_one("#submit-generations", Input).value = "5"
        form.query_one("#submit-population", Input).value = "2"
        await pilot.press("ctrl+s")
        await until(pilot, lambda: "tournament must be in [1, population]" in status(form, "#submit-status"),
                    "imitate submit's error")
        assert form.query_one("#submit-status").has_class("error")
        assert len(imitate_json("jobs", "--db", str(db))) == 3

        form.query_one("#submit-population", Input).value = "10"
        await pilot.press("ctrl+s")
        # the form asks imitate submit --dry-run what the new values queue, then queues: two CLI calls
        await until(pilot, lambda: isinstance(app.screen, ConfirmScreen), "the offer to start a daemon",
                    timeout_s=60)
        await pilot.press("n")
        await until(pilot, lambda: jobs_table(app).row_count == 6, "the three new rows")
    jobs = imitate_json("jobs", "--db", str(db))
    new = jobs[3:]
    assert [j["method"] for j in new] == ["similarity", "mixed", "separated"]
    assert {j["status"] for j in new} == {"queued"}
    spec = imitate_json("show", str(new[0]["id"]), "--db", str(db))["spec"]
    assert (spec["generations"], spec["ga"]["population"], spec["seed"]) == (5, 10, 0)


@pilot_test
async def test_start_a_daemon_and_watch_a_queued_job_run(db: Path) -> None:
    ids = imitate_json("submit", "stable", "--method", "similarity", "--generations", "40", "--population",
                       "16",
                       "--db", str(db))
    (job,) = ids["ids"]
    app = make_app(LocalSource(db))
    try:
        async with app.run_test(size=SIZE) as pilot:
            home = app.screen
            assert isinstance(home, JobsScreen)
            await until(pilot, lambda: home.daemon is not None and jobs_table(app).row_count == 4,
                        "the daemon check")
            assert "no daemon: press D to start one (1 job waits)" in status(home, "#jobs-status")
            await pilot.press("D")
            await until(pilot, lambda: home.daemon is not None and home.daemon.running, "a running daemon",
                        timeout_s=60)
            assert "daemon: " in status(home, "#jobs-status")
            await until(pilot, lambda: row_text(jobs_table(app), str(job))[4] == "done", "the job done",
                        timeout_s=120)
            assert row_text(jobs_table(app), str(job))[5] == "40/40"
    finally:
        imitate("daemon", "stop", "--db", str(db), check=False)
    assert db_status(db, job) == "done"


# ---------------------------------------------------------------------------------------------- Compare
@pilot_test
async def test_compare_the_stable_experiments_three_methods(db: Path) -> None:
    jobs = {j["id"]: j for j in imitate_json("jobs", "--db", str(db))}
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "job rows")
        await pilot.press("c")  # nothing marked: pick, with the experiment's runs preselected
        await until(pilot, lambda: isinstance(app.screen, JobPicker), "the job picker")
        assert sorted(app.screen.query_one(SelectionList).selected) == [1, 2, 3]
        await pilot.press("ctrl+s")
        await until(pilot, lambda: isinstance(app.screen, CompareScreen) and len(app.screen.details) == 3,
                    "the comparison of three jobs")
        screen = app.screen
        plot = screen.query_one(LinePlot)
        assert [ln.label for ln in plot.lines] == ["1 train", "1 test", "2 train", "2 test", "3 train",
                                                   "3 test"]
        table = screen.query_one("#compare-table", DataTable)
        for i, j in jobs.items():
            cells = row_text(table, str(i))
            assert cells[2] == f"stable/{j['label']}" and cells[4] == pct(j["best_concordance"])
            assert (
                cells[5] == pct(j["test_concordance"])
                and cells[7] == f"{j['generations']}/{j['generations']}"
            )
        await pilot.press("v")
        assert [ln.label for ln in plot.lines] == ["1 train", "2 train", "3 train"]
        await pilot.press("escape", "escape")
        assert isinstance(app.screen, JobsScreen)
        t = jobs_table(app)
        t.move_cursor(row=0)
        await pilot.press("space", "down", "down", "space", "c")  # marked jobs 1 and 3: compared at once
        await until(pilot, lambda: isinstance(app.screen, CompareScreen) and len(app.screen.details) == 2,
                    "the comparison of the marked jobs")
        compare = app.screen
        assert isinstance(compare, CompareScreen) and compare.job_ids == [1, 3]


# ---------------------------------------------------------------------------------------------- Trajectories
@pilot_test
async def test_trajectory_screen_plots_what_imitate_trajectory_computes(db: Path) -> None:
    expected = imitate_json("trajectory", "1", "--motion", "arm_raise_rotate", "--db", str(db))
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "job rows")
        jobs_table(app).move_cursor(row=0)
        await pilot.press("t")
        await until(pilot,
                    lambda: isinstance(app.screen, TrajectoryScreen) and app.screen.trajectory is not None
                    and len(app.screen.query(LinePlot)) == 2, "two joint plots")
        screen = app.screen
        assert isinstance(screen, TrajectoryScreen)
        assert screen.query_one("#traj-motion", Select).value == "arm_raise_rotate"
        plots = list(screen.query(LinePlot))
        joints = expected["student_joints"]
        first = joints[0]
        teacher_joint = expected["teacher_for"][first]
        teacher, ideal, converted = plots[0].lines
        k_t = expected["teacher"]["joints"].index(teacher_joint)
        assert teacher.label == f"teacher {teacher_joint}"
        assert list(teacher.y) == pytest.approx(
            [math.degrees(r[k_t]) for r in expected["teacher"]["angles_rad"]]
        )
        assert list(ideal.y) == pytest.approx([math.degrees(r[0]) for r in expected["ideal"]["angles_rad"]])
        assert list(converted.y) == pytest.approx(
            [math.degrees(r[0]) for r in expected["converted"]["angles_rad"]]
        )
        assert list(converted.x) == pytest.approx(expected["times_s"])

        screen.query_one("#traj-joints", SelectionList).select(joints[3])
        await until(pilot, lambda: len(screen.query(LinePlot)) == 3, "a third joint plot")
        assert [p.plot_title.split(" ")[0] for p in screen.query(LinePlot)] == [joints[0], joints[1],
                                                                                joints[3]]

        screen.query_one("#traj-motion", Select).value = "arm_test_reach"
        await until(pilot,
                    lambda: screen.trajectory is not None and screen.trajectory.motion == "arm_test_reach"
                    and "arm_test_reach" in status(screen, "#traj-status"), "the test motion's trajectory")


@pilot_test
async def test_trajectory_of_a_job_without_generations_says_so(db: Path) -> None:
    imitate("submit", "stable", "--method", "similarity", "--generations", "5", "--db", str(db))
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 4, "four job rows")
        await pilot.press("t")
        await until(pilot, lambda: "no committed generation yet" in status(app.screen, "#traj-status"),
                    "the no-matrix message")


def test_imitate_trajectory_and_experiments_cli(db: Path) -> None:
    last = imitate_json("trajectory", "1", "--motion", "arm_test_reach", "--db", str(db))
    first = imitate_json("trajectory", "1", "--motion", "arm_test_reach", "--generation", "0", "--db",
                         str(db))
    assert (last["generation"], first["generation"]) == (29, 0)
    assert len(last["times_s"]) == len(last["converted"]["angles_rad"]) == 80  # the job's frames
    assert last["teacher"]["joints"] == ["larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2"]
    assert last["converted"]["joints"] == last["ideal"]["joints"] == last["student_joints"]
    assert last["converted"] != first["converted"]  # the matrix of generation 0 converts differently
    assert set(last["rms_deg"]) == set(last["student_joints"])
    imitate("submit", "stable", "--method", "similarity", "--generations", "5", "--db", str(db))
    for args, message in (
        (("99",), "no job 99"),
        (("4",), "job 4 has no committed generation yet"),
        (("1", "--generation", "500"), "no best individual for generation 500"),
    ):
        p = imitate("trajectory", *args, "--motion", "arm_test_reach", "--db", str(db), check=False)
        assert p.returncode == 2 and message in p.stderr, p.stderr
    p = imitate("trajectory", "1", "--motion", "no_such_motion", "--db", str(db), check=False)
    assert p.returncode == 2 and "arm_test_reach" in p.stderr  # the error lists the motions there are
    table = imitate("trajectory", "1", "--motion", "arm_test_reach", "--db", str(db)).stdout
    assert "Left_Shoulder" in table and "rms vs ideal" in table
    exps = {e["name"]: e for e in imitate_json("experiments")}
    assert exps["stable"]["methods"] == ["similarity", "mixed", "separated"]
    assert exps["unstable"]["methods"] == ["similarity", "separated"]
    assert exps["stable"]["defaults"] == {"generations": 500, "stability_generations": 50, "population": 100}


# ---------------------------------------------------------------------------------------------- Export
@pilot_test
async def test_export_writes_an_rcb_and_confirms_its_fidelity(db: Path, tmp_path: Path) -> None:
    out = tmp_path / "best.RCB"
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "job rows")
        jobs_table(app).move_cursor(row=0)
        await pilot.press("e")
        await until(pilot, lambda: isinstance(app.screen, ExportScreen) and app.screen.detail is not None
                    and not app.screen.query_one("#export-go").disabled, "the export form")
        form = app.screen
        assert isinstance(form, ExportScreen)
        assert form.query_one("#export-motion", Select).value == "arm_test_reach"  # the job's test motion
        assert form.query_one("#export-path", Input).value == "stable-similarity-job1-arm_test_reach.RCB"
        form.query_one("#export-path", Input).value = str(out)
        await pilot.click("#export-go")
        await until(pilot, lambda: form.result is not None, "the export", timeout_s=60)
        text = status(form, "#export-status")
        result = form.result
        assert result is not None and result.path == str(out) and out.is_file()
        assert f"{result.poses} poses" in text and "rms" in text and "duration error" in text
        assert result.rms_deg is not None and f"{result.rms_deg:.2f}°" in text
    info = imitate_json("rcb", "info", str(out))
    assert info  # imitate reads back what the TUI exported


# ---------------------------------------------------------------------------------------------- help, palette
@pilot_test
async def test_help_lists_every_screens_keys_and_the_palette_opens_a_job(db: Path) -> None:
    app = make_app(LocalSource(db))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: jobs_table(app).row_count == 3, "job rows")
        await pilot.press("question_mark")
        assert isinstance(app.screen, HelpScreen)
        text = "\n".join(line.text for line in app.screen.query_one("#help-table").render_lines(
            app.screen.query_one("#help-table").region.reset_offset))
        for cls in (ImitateApp, JobsScreen, JobScreen, CompareScreen, TrajectoryScreen):
            for b in cls.BINDINGS:
                assert isinstance(b, Binding) and b.tooltip and b.tooltip[:24] in text, (cls, b)
        await pilot.press("escape")
        await pilot.press("ctrl+p")
        await pilot.press(*"open job 2")
        await until(pilot, lambda: app.screen.query_one(CommandList).option_count > 0, "palette hits")
        await pilot.press("enter")
        await until(pilot, lambda: isinstance(app.screen, JobScreen), "the job screen from the palette")
        opened = app.screen
        assert isinstance(opened, JobScreen) and opened.job_id == 2


# ---------------------------------------------------------------------------------------------- boundaries
def test_the_tui_never_imports_the_engine_or_mujoco(stable_db: Path) -> None:
    """Import every tui module and drive the app through its screens (trajectories via the CLI), in a fresh
    interpreter; then neither mujoco nor anything of the engine, robots or motions may be loaded."""
    code = f"""
import asyncio, importlib, pkgutil, sys
import tui
for m in pkgutil.walk_packages(tui.__path__, "tui."):
    importlib.import_module(m.name)
from tui.app import make_app
from tui.data import LocalSource
from tui.screens.trajectory import TrajectoryScreen

async def main():
    app = make_app(LocalSource({str(stable_db)!r}))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause(1.0)
        app.open_job(1)
        await pilot.pause(1.0)
        await pilot.press("escape")
        app.trajectory(1)
        for _ in range(200):
            await pilot.pause(0.05)
            if isinstance(app.screen, TrajectoryScreen) and app.screen.trajectory is not None:
                break
        assert app.screen.trajectory is not None, "no trajectory"

asyncio.run(main())
bad = sorted(m for m in sys.modules if m.split(".")[0] in ("mujoco", "engine", "robots", "motions"))
print("LOADED:" + ",".join(bad))
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "LOADED:" in p.stdout
    assert p.stdout.strip().rsplit("LOADED:", 1)[1] == "", p.stdout


def test_host_must_be_an_ssh_url() -> None:
    with pytest.raises(Exception, match="ssh://user@host"):
        source_for(None, "example.org")
    assert isinstance(source_for(None, "ssh://me@example.org:2222"), CliSource)
    assert isinstance(source_for(None, "local"), LocalSource)


def test_remote_daemon_jobs_over_ssh(stable_db: Path, tmp_path: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from ssh_server import start_sshd

    server = start_sshd(tmp_path / "sshd", [str(BIN)])
    try:
        monkeypatch.setenv("IMITATE_SSH_COMMAND", server.ssh_command())

        async def run() -> None:
            app = make_app(source_for(stable_db, server.url))
            async with app.run_test(size=SIZE) as pilot:
                await until(pilot, lambda: jobs_table(app).row_count == 3, "the remote jobs", timeout_s=60)
                assert app.sub_title == server.url
                app.open_job(3)
                await until(pilot,
                            lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None,
                            "a remote job's detail", timeout_s=60)
                assert app.screen.query_one("#plot-concordance", LinePlot).point_count() == 2 * 24

        asyncio.run(run())
    finally:
        server.stop()


# ---------------------------------------------------------------------------------------------- the real
# program
class Tmux:
    """A detached tmux session of 80 x 24 running one command."""

    def __init__(self, command: str) -> None:
        if shutil.which("tmux") is None:
            pytest.fail("tmux is missing: install it (`apt-get install -y tmux`; .ci/run does it)")
        self.session = f"imitate-tui-test-{os.getpid()}-{time.monotonic_ns()}"
        subprocess.run(["tmux", "new-session", "-d", "-s", self.session, "-x", "80", "-y", "24", command],
                       check=True, env={**os.environ, "TERM": "xterm-256color"})

    def capture(self) -> str:
        return subprocess.run(["tmux", "capture-pane", "-p", "-t", self.session], capture_output=True,
                              text=True).stdout

    def keys(self, *keys: str) -> None:
        subprocess.run(["tmux", "send-keys", "-t", self.session, *keys], check=True)

    def wait_for(self, cond: Callable[[str], bool], what: str, timeout_s: float = 30) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            screen = self.capture()
            if cond(screen):
                return screen
            time.sleep(0.2)
        pytest.fail(f"tmux never showed {what}; last screen:\n{self.capture()}")

    def close(self) -> None:
        subprocess.run(["tmux", "kill-session", "-t", self.session], capture_output=True)


def test_the_program_in_tmux_at_80x24(stable_db: Path) -> None:
    tmux = Tmux(f"{IMITATE_TUI} --db {stable_db}")
    wait_for = tmux.wait_for
    try:
        screen = wait_for(lambda s: "similarity" in s and "separated" in s, "the job rows")
        lines = screen.splitlines()
        assert len(lines) <= 24 and max(len(ln) for ln in lines) <= 80
        row = next(ln for ln in lines if " similarity " in ln)
        assert "stable" in row and "done" in row and "30/30" in row and "%" in row
        tmux.keys("Enter")  # the newest job: separated
        screen = wait_for(lambda s: "job 3" in s and "generation" in s and "┤" in s and "esc Back" in s,
                          "job 3's concordance plot and footer")
        assert "concordance" in screen and "100┤" in screen  # round y ticks (tui.widgets.plots)
        tmux.keys("q")
        wait_for(lambda s: "similarity" not in s, "the program quitting")
    finally:
        tmux.close()


def test_ssh_t_host_imitate_tui(stable_db: Path, tmp_path: Path) -> None:
    """``ssh -t host imitate-tui``: the TUI running on the host, in this terminal."""
    from ssh_server import start_sshd

    server = start_sshd(tmp_path / "sshd", [str(BIN)])
    tmux = Tmux(f"{server.ssh_command()} -t -p {server.port} {server.user}@127.0.0.1 "
                f"imitate-tui --db {stable_db}")
    try:
        tmux.wait_for(lambda s: "similarity" in s and "stable" in s and "30/30" in s, "the job rows over ssh")
        tmux.keys("c")
        tmux.wait_for(lambda s: "Compare which jobs?" in s, "the job picker over ssh")
        tmux.keys("C-s")
        screen = tmux.wait_for(lambda s: "stable/separated" in s and "generation" in s,
                               "the comparison over ssh")
        assert "stable/similarity" in screen and "stable/mixed" in screen
        tmux.keys("q")
        tmux.wait_for(lambda s: "stable/similarity" not in s, "the program quitting")
    finally:
        tmux.close()
        server.stop()
