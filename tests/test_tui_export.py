"""The TUI's export dialog with an export that misses its source: refused and said why, written only when
the user asks again ("Export anyway"), and the confirmation shows the export's warnings."""

from __future__ import annotations

import asyncio
import json
import os
import sqlite3
from collections.abc import Callable
from pathlib import Path

import pytest
from textual.widgets import Button, Input, Static
from tui_support import imitate, snapshot_db
from tui_support import until as wait_until

from motions import formats, library
from tui.app import make_app
from tui.data import LocalSource
from tui.screens.export import ExportScreen


def job_tested_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, speed: float) -> Path:
    """The snapshot database whose job 1 is tested on ``name``: the arm motion played ``speed`` times
    as fast, imported as a user motion."""
    monkeypatch.setenv("IMITATE_DATA", str(tmp_path / "data"))
    m = library.get("arm_raise_rotate", "hoap2")
    formats.write_json(m.with_(rate_hz=m.rate_hz * speed, name=name), tmp_path / f"{name}.json")
    imitate("import", str(tmp_path / f"{name}.json"), "--robot", "hoap2")
    db = snapshot_db(tmp_path / "snap.db")
    conn = sqlite3.connect(db)
    with conn:
        spec = json.loads(conn.execute("SELECT spec FROM jobs WHERE id = 1").fetchone()[0])
        conn.execute("UPDATE jobs SET spec = ? WHERE id = 1", (json.dumps({**spec, "test": [name]}),))
    conn.close()
    return db


def slow_motion_job(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Job 1 tested on ``slow_arms``: the arm motion 12 times slower (59 s); as a 30-pose .RCB it replays
    17 deg off and 72 % short."""
    return job_tested_on(tmp_path, monkeypatch, "slow_arms", 1 / 12)


def test_an_inaccurate_export_is_refused_then_written_anyway_with_its_warnings(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    db = slow_motion_job(tmp_path, monkeypatch)
    out = tmp_path / "slow.RCB"
    assert os.environ["IMITATE_DATA"]

    async def main() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=(100, 30)) as pilot:
            await pilot.pause(0.5)
            app.export(1)

            async def until(cond: Callable[[], object], what: str, timeout_s: float = 60.0) -> None:
                await wait_until(pilot, cond, what, timeout_s)

            await until(lambda: isinstance(app.screen, ExportScreen) and app.screen.detail is not None
                        and not app.screen.query_one("#export-go").disabled, "the export form")
            form = app.screen
            assert isinstance(form, ExportScreen)
            form.query_one("#export-path", Input).value = str(out)
            await pilot.click("#export-go")
            await until(lambda: form.refused is not None, "the refusal")
            text = str(form.query_one("#export-status", Static).render())
            assert "not written" in text and "deg RMS from the source" in text and ("Export "
                                                                                    "anyway") in text, text
            assert str(form.query_one("#export-go", Button).label) == "Export anyway"
            assert not out.exists() and form.result is None
            form.query_one("#export-go", Button).press()  # the long message may push it below the screen
            await until(lambda: form.result is not None, "the export anyway")
            text = str(form.query_one("#export-status", Static).render())
            assert out.is_file() and form.result is not None and form.result.warnings
            assert "warning: playback is" in text and "shorter than the source" in text, text
            assert str(form.query_one("#export-go", Button).label) == "Export"

    asyncio.run(main())


def test_an_export_the_servos_cannot_follow_is_refused_then_written_anyway(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The arm motion played 6 times faster: the converted .RCB asks the shoulders for more than the servos'
    7.48 rad/s, so export refuses it naming ``--allow-infeasible``; "Export anyway" passes the flag of every
    refusal the same choice got, and the file is written."""
    db = job_tested_on(tmp_path, monkeypatch, "fast_arms", 6)
    out = tmp_path / "fast.RCB"
    refusals: list[str] = []

    async def main() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=(100, 30)) as pilot:
            await pilot.pause(0.5)
            app.export(1)
            await wait_until(pilot, lambda: isinstance(app.screen, ExportScreen)
                             and app.screen.detail is not None
                             and not app.screen.query_one("#export-go").disabled, "the export form", 60.0)
            form = app.screen
            assert isinstance(form, ExportScreen)
            form.query_one("#export-path", Input).value = str(out)

            def status() -> str:
                return str(form.query_one("#export-status", Static).render())

            for _ in range(3):  # the first press, then "Export anyway" once per refusal
                before = status()
                form.query_one("#export-go", Button).press()
                await wait_until(pilot, lambda b=before: form.result is not None or (
                    status() != b and form.refused is not None
                    and not form.query_one("#export-go").disabled), "a result or a refusal", 60.0)
                if form.result is not None:
                    break
                refusals.append(status())
                assert str(form.query_one("#export-go", Button).label) == "Export anyway"
            assert form.result is not None and out.is_file(), (refusals, status())

    asyncio.run(main())
    assert any("--allow-infeasible" in r for r in refusals), refusals
