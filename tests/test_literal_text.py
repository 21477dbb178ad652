"""Text from users and files is shown literally: never parsed as console markup, control characters
escaped visibly — in the CLI (``imitate jobs``, ``show``, ``logs``, ``rcb info``) and in the TUI (the jobs
table, the Compare picker, the Job screen), which keeps answering keys."""

from __future__ import annotations

import asyncio
import json
import sqlite3
from pathlib import Path

from textual.widgets import RichLog, SelectionList, Static
from tui_support import imitate, snapshot_db

from db.text import literal, printable
from tests.conftest import KONDO_DIR
from tui.app import make_app
from tui.data import LocalSource
from tui.screens.compare import JobPicker
from tui.screens.job import JobScreen
from tui.widgets.jobs_table import JobsTable

KONDO = KONDO_DIR / "2HV000_StartupMotion.RCB"
ESC = "\x1b"
LABELS = {1: "[/]x", 2: "arms [v2]", 3: f"red{ESC}[31m\rover"}
"""Labels of the snapshot database's jobs 1-3: a closing tag with nothing open (a MarkupError when parsed),
a tag-like word (vanishes when parsed), and an ANSI escape with a carriage return."""
SHOWN = {1: "[/]x", 2: "arms [v2]", 3: "red\\x1b[31m\\rover"}


def labelled_db(tmp_path: Path) -> Path:
    """The snapshot database with :data:`LABELS` as job labels and an event full of markup and escapes."""
    db = snapshot_db(tmp_path / "labels.db")
    conn = sqlite3.connect(db)
    with conn:
        for job_id, label in LABELS.items():
            spec = json.loads(conn.execute("SELECT spec FROM jobs WHERE id = ?", (job_id,)).fetchone()[0])
            conn.execute("UPDATE jobs SET label = ?, spec = ? WHERE id = ?",
                         (label, json.dumps({**spec, "label": label}), job_id))
        # the snapshot's results carry only what the TUI shows; `imitate show` also prints the RMS
        conn.execute("UPDATE jobs SET result = json_set(result, '$.train_rms_deg', 1.5) WHERE result IS NOT "
                     "NULL")
        conn.execute("INSERT INTO events (job_id, at, level, message) VALUES (1, 1800000000, 'info', ?)",
                     (f"motion [bold]{ESC}[2Jgone[/bold]",))
    conn.close()
    return db


def test_printable_escapes_control_characters_and_keeps_markup_as_text() -> None:
    assert printable("[/]x") == "[/]x"
    assert printable(f"a{ESC}[31mb\rc\td\x00e\x9bf\u202eg") == "a\\x1b[31mb\\rc\\td\\x00e\\x9bf\\u202eg"
    assert printable("two\nlines") == "two\\nlines"
    assert printable("two\nlines\x07", newlines=True) == "two\nlines\\x07"
    assert printable("日本語 é") == "日本語 é"
    assert literal("[bold]x[/bold]").plain == "[bold]x[/bold]"


# ---------------------------------------------------------------------------------------------- CLI
def test_imitate_jobs_show_and_logs_show_labels_literally(tmp_path: Path) -> None:
    db = labelled_db(tmp_path)
    p = imitate("jobs", "--db", str(db), check=False)
    assert p.returncode == 0, p.stderr
    for label in SHOWN.values():
        assert label in p.stdout, p.stdout
    assert ESC not in p.stdout and "\r" not in p.stdout
    for job_id, label in SHOWN.items():
        s = imitate("show", str(job_id), "--db", str(db), "--history", check=False)
        assert s.returncode == 0, s.stderr
        assert label in s.stdout and ESC not in s.stdout
    lg = imitate("logs", "1", "--db", str(db), check=False)
    assert lg.returncode == 0, lg.stderr
    assert "motion [bold]\\x1b[2Jgone[/bold]" in lg.stdout and ESC not in lg.stdout


def test_rcb_info_shows_item_and_motion_names_literally(tmp_path: Path) -> None:
    """Markup in a name is shown as typed; a control character in a name is refused by the reader (RCB names
    are printable CP932 text), its error showing it escaped (more mutants: tests/test_file_mutants.py)."""
    text = KONDO.read_bytes().decode("cp932")
    assert "Name=Free(All servos)" in text and "Name=StartUP" in text
    rcb = tmp_path / "names.RCB"
    rcb.write_bytes(text.replace("Name=Free(All servos)", "Name=[bold]free[2J[/]")
                    .replace("Name=StartUP", "Name=up [v2]").encode("cp932"))
    p = imitate("rcb", "info", str(rcb), check=False)
    assert p.returncode == 0, p.stderr
    assert "[bold]free[2J[/]" in p.stdout and "up [v2]" in p.stdout, p.stdout
    rcb.write_bytes(text.replace("Name=Free(All servos)", f"Name=[bold]free{ESC}[2J[/]").encode("cp932"))
    p = imitate("rcb", "info", str(rcb), check=False)
    assert p.returncode == 2 and "[bold]free\\x1b[2J[/]" in p.stderr, p.stderr
    assert ESC not in p.stdout + p.stderr


def test_errors_with_file_text_are_escaped(tmp_path: Path) -> None:
    """An error message that quotes a file name shows its control characters escaped."""
    bad = tmp_path / f"no{ESC}[31msuch.RCB"
    p = imitate("rcb", "info", str(bad), check=False)
    assert p.returncode == 2
    assert "no\\x1b[31msuch.RCB" in p.stderr and ESC not in p.stderr, p.stderr


# ---------------------------------------------------------------------------------------------- TUI
def _cells(app: object) -> str:
    table = app.screen.query_one(JobsTable)  # type: ignore[attr-defined]
    return "\n".join(str(c) for r in range(table.row_count) for c in table.get_row_at(r))


async def _until(pilot: object, cond: object, what: str, timeout_s: float = 20.0) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while loop.time() < deadline:
        try:
            if cond():  # type: ignore[operator]
                return
        except Exception:
            pass
        await pilot.pause(0.05)  # type: ignore[attr-defined]
    raise AssertionError(f"timed out waiting for {what}")


def test_the_tui_shows_labels_literally_and_keeps_answering_keys(tmp_path: Path) -> None:
    db = labelled_db(tmp_path)

    async def main() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=(100, 30)) as pilot:
            await _until(pilot, lambda: app.screen.query_one(JobsTable).row_count == 4, "the job rows")
            cells = _cells(app)
            assert "[/]x" in cells and "arms [v2]"[:9] in cells and ESC not in cells, cells
            # the Compare picker lists every job by name
            await pilot.press("c")
            await _until(pilot, lambda: isinstance(app.screen, JobPicker), "the Compare picker")
            picker = app.screen.query_one(SelectionList)
            prompts = [str(picker.get_option_at_index(k).prompt) for k in range(picker.option_count)]
            for label in SHOWN.values():
                assert any(label in p for p in prompts), prompts
            await pilot.press("escape")
            await _until(pilot, lambda: not isinstance(app.screen, JobPicker), "the picker to close")
            # the Job screen's summary and log
            app.open_job(1)
            await _until(pilot, lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None,
                         "job 1's screen")
            summary = str(app.screen.query_one("#job-summary", Static).render())
            assert "[/]x" in summary, summary
            await pilot.press("5")
            await pilot.pause(0.3)
            log = "\n".join(str(line.text) for line in app.screen.query_one("#job-log", RichLog).lines)
            assert "motion [bold]\\x1b[2Jgone[/bold]" in log, log
            app.open_job(3)
            await _until(pilot, lambda: isinstance(app.screen, JobScreen) and app.screen.job_id == 3
                         and app.screen.detail is not None, "job 3's screen")
            summary = str(app.screen.query_one("#job-summary", Static).render())
            assert SHOWN[3] in summary and ESC not in summary, summary
            # the command palette lists and highlights the jobs by name
            await pilot.press("g")
            await _until(pilot, lambda: isinstance(app.screen, type(app.jobs_screen)), "the jobs screen")
            await pilot.press("ctrl+p")
            await pilot.pause(0.3)
            await pilot.press(*"job 1 [/]x")
            await pilot.pause(0.5)
            await pilot.press("escape")
            await pilot.pause(0.2)
            # a notification quoting user text (a screen's notify asks for markup)
            app.screen.notify(f"exported [/]x{ESC}[2J", title="[/]")
            await pilot.pause(0.5)
            assert [n.message for n in app._notifications][-1] == "exported [/]x\\x1b[2J"
            # and the app still answers keys
            await pilot.press("g")
            await _until(pilot, lambda: isinstance(app.screen, type(app.jobs_screen)), "the jobs screen")
            await pilot.press("question_mark")
            await _until(pilot, lambda: type(app.screen).__name__ == "HelpScreen", "the help screen")

    asyncio.run(main())
