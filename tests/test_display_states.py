"""What a job's state looks like: a motion that never falls "stands" (not "fall 5.94 s", the episode's
length), a paused job has no ETA ("paused"), an ended one none ("—", not "0s"), a queued job in Compare
no wall time ("—", not "0s") — in ``imitate jobs`` / ``show`` and in every TUI screen."""

from __future__ import annotations

import asyncio
import sqlite3
from collections.abc import Callable
from pathlib import Path

from textual.widgets import DataTable, Static
from tui_support import imitate, imitate_json, snapshot_db
from tui_support import until as wait_until

from tui.app import make_app
from tui.data import LocalSource
from tui.screens.compare import CompareScreen
from tui.screens.job import JobScreen
from tui.widgets.jobs_table import JobsTable


def states_db(tmp_path: Path) -> Path:
    """The snapshot database: job 1 done and its test motion stands (time to fall = episode length), job 2
    paused with every stability motion of its last generation standing, job 3 done and falling, job 4
    queued."""
    db = snapshot_db(tmp_path / "snap.db")
    conn = sqlite3.connect(db)
    with conn:
        conn.execute("UPDATE jobs SET status = 'paused' WHERE id = 2")
        conn.execute("UPDATE generations SET stability = 1.0 WHERE job_id = 2 AND generation = "
                     "(SELECT generation FROM jobs WHERE id = 2)")
        conn.execute("UPDATE jobs SET result = json_set(result, '$.train_rms_deg', 1.5) WHERE result IS NOT "
                     "NULL")
    conn.close()
    return db


def test_the_cli_shows_stands_paused_and_no_eta_for_ended_jobs(tmp_path: Path) -> None:
    db = states_db(tmp_path)
    rows = {j["id"]: j for j in imitate_json("jobs", "--db", str(db))}
    assert (rows[1]["stands"], rows[2]["stands"], rows[3]["stands"], rows[4]["stands"]) == (True, True, False,
                                                                                            None)
    text = imitate("jobs", "--db", str(db)).stdout
    lines = {int(ln.split("│")[1]): ln for ln in text.splitlines() if ln.startswith("│")}
    assert "stands" in lines[1] and "5.94" not in lines[1] and "0s" not in lines[1], lines[1]
    assert "paused" in lines[2].split("│")[9] and "stands" in lines[2], lines[2]
    assert "5.76 s" in lines[3] and "0s" not in lines[3], lines[3]
    show = imitate("show", "1", "--db", str(db)).stdout
    assert "ETA —" in show and "test stands" in show and "5.94" not in show, show
    assert "ETA paused" in imitate("show", "2", "--db", str(db)).stdout


def test_the_tui_shows_stands_paused_and_no_zero_times(tmp_path: Path) -> None:
    db = states_db(tmp_path)

    async def main() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=(100, 30)) as pilot:
            async def until(cond: Callable[[], object], what: str, timeout_s: float = 30.0) -> None:
                await wait_until(pilot, cond, what, timeout_s)

            await until(lambda: app.screen.query_one(JobsTable).row_count == 4, "the job rows")
            table = app.screen.query_one(JobsTable)
            row = {k: [str(c) for c in table.get_row(str(k))] for k in (1, 2, 3, 4)}
            assert row[1][8:] == ["stands", "—"], row[1]  # fall, ETA
            assert row[2][8:] == ["stands", "paused"], row[2]
            assert row[3][8:] == ["5.76s", "—"], row[3]
            app.open_job(1)
            await until(lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None, "job 1")
            summary = str(app.screen.query_one("#job-summary", Static).render())
            assert "stands" in summary and "5.94" not in summary and "ETA —" in summary, summary
            app.open_job(2)
            await until(lambda: isinstance(app.screen, JobScreen) and app.screen.job_id == 2
                        and app.screen.detail is not None, "job 2")
            assert "ETA paused" in str(app.screen.query_one("#job-summary", Static).render())
            app.compare([1, 4])
            await until(lambda: isinstance(app.screen, CompareScreen) and len(app.screen.details) == 2,
                        "Compare")
            t = app.screen.query_one("#compare-table", DataTable)
            cells = {k: [str(c) for c in t.get_row(str(k))] for k in (1, 4)}
            assert cells[1][6] == "stands" and cells[4][8] == "—", cells  # fall; wall of the queued job

    asyncio.run(main())
