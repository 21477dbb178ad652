"""Snapshot tests of the TUI's screens at 80 x 24 (pytest-textual-snapshot), stored under tests/snapshots/.

They run on a database with fixed numbers (tui_support.snapshot_db), so a changed SVG means a changed
screen: read the diff (pytest writes an HTML report of it) before accepting it with
``pytest tests/test_tui_snapshots.py --snapshot-update``.
"""

from __future__ import annotations

import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest
from pytest_textual_snapshot import SVGImageExtension
from syrupy.assertion import SnapshotAssertion
from textual.pilot import Pilot
from textual.widgets import Static
from tui_support import snapshot_db

from tui.app import ImitateApp, make_app
from tui.data import LocalSource
from tui.screens.compare import CompareScreen
from tui.screens.export import ExportScreen
from tui.screens.job import JobScreen
from tui.screens.submit import SubmitScreen
from tui.widgets.jobs_table import JobsTable

SNAPSHOTS = Path(__file__).resolve().parent / "snapshots"


class _InSnapshotsDir(SVGImageExtension):
    """pytest-textual-snapshot's SVG files, kept in tests/snapshots/<test module>/ instead of
    __snapshots__."""

    @classmethod
    def dirname(cls, *, test_location: Any) -> str:
        return str(SNAPSHOTS / test_location.basename)


class _Assertion(SnapshotAssertion):
    def use_extension(self, extension_class: Any = None) -> SnapshotAssertion:
        return super().use_extension(
            _InSnapshotsDir if extension_class is SVGImageExtension else extension_class
        )


@pytest.fixture
def snapshot(snapshot: SnapshotAssertion) -> SnapshotAssertion:
    return _Assertion(update_snapshots=snapshot.update_snapshots, extension_class=snapshot.extension_class,
                      test_location=snapshot.test_location, session=snapshot.session)


@pytest.fixture(scope="module")
def snap_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("tui-snap")
    snapshot_db(folder / "imitate.db")
    return folder


@pytest.fixture
def app(snap_folder: Path, monkeypatch: pytest.MonkeyPatch) -> ImitateApp:
    monkeypatch.chdir(snap_folder)  # the title shows the database path: keep it the same on every machine
    return make_app(LocalSource("imitate.db"))


def wait_for(cond: Callable[[ImitateApp], bool], timeout_s: float = 20.0) -> Callable[[Pilot[None]],
                                                                                      Awaitable[None]]:
    """A ``run_before`` that lets the app run until ``cond(app)`` holds (thread workers read the data)."""
    async def run(pilot: Pilot[None]) -> None:
        app = pilot.app
        assert isinstance(app, ImitateApp)
        deadline = time.monotonic() + timeout_s
        while not _holds(cond, app):
            if time.monotonic() > deadline:
                shown = [str(w.render())[:100] for w in app.screen.query(Static)]
                raise AssertionError(f"the app never reached the state to snapshot ({app.screen!r}); it "
                                     f"shows {shown}")
            await pilot.pause(0.05)
        await pilot.pause(0.2)

    return run


def _holds(cond: Callable[[ImitateApp], bool], app: ImitateApp) -> bool:
    try:
        return cond(app)
    except Exception:
        return False


def _home_ready(app: ImitateApp) -> bool:
    home = app.jobs_screen
    return home is not None and home.query_one(JobsTable).row_count == 4 and home.daemon is not None


async def _open(pilot: Pilot[None], action: Callable[[ImitateApp], None], cond: Callable[[ImitateApp], bool],
                timeout_s: float = 20.0) -> None:
    await wait_for(_home_ready)(pilot)
    app = pilot.app
    assert isinstance(app, ImitateApp)
    action(app)
    await wait_for(cond, timeout_s)(pilot)


def test_jobs_screen(snap_compare: Any, app: ImitateApp) -> None:
    assert snap_compare(app, run_before=wait_for(_home_ready))


def test_job_screen_concordance(snap_compare: Any, app: ImitateApp) -> None:
    async def run(pilot: Pilot[None]) -> None:
        await _open(pilot, lambda a: a.open_job(2),
                    lambda a: isinstance(a.screen, JobScreen) and a.screen.detail is not None)

    assert snap_compare(app, run_before=run)


def test_job_screen_matrix(snap_compare: Any, app: ImitateApp) -> None:
    async def run(pilot: Pilot[None]) -> None:
        await _open(pilot, lambda a: a.open_job(3),
                    lambda a: isinstance(a.screen, JobScreen) and a.screen.detail is not None)
        await pilot.press("4")

    assert snap_compare(app, run_before=run)


def test_compare_screen(snap_compare: Any, app: ImitateApp) -> None:
    async def run(pilot: Pilot[None]) -> None:
        await _open(pilot, lambda a: a.compare([1, 2, 3]),
                    lambda a: isinstance(a.screen, CompareScreen) and len(a.screen.details) == 3)

    assert snap_compare(app, run_before=run)


def test_submit_dialog(snap_compare: Any, app: ImitateApp) -> None:
    async def run(pilot: Pilot[None]) -> None:
        # the defaults filled in and what they would queue (imitate submit --dry-run) shown
        await _open(pilot, lambda a: a.submit(),
                    lambda a: isinstance(a.screen, SubmitScreen) and a.screen.plan is not None,
                    timeout_s=60.0)

    assert snap_compare(app, run_before=run)


def test_export_dialog(snap_compare: Any, app: ImitateApp) -> None:
    async def run(pilot: Pilot[None]) -> None:
        await _open(pilot, lambda a: a.export(1), lambda a: isinstance(a.screen, ExportScreen)
                    and a.screen.detail is not None and not a.screen.query_one("#export-go").disabled)

    assert snap_compare(app, run_before=run)


def test_help_screen(snap_compare: Any, app: ImitateApp) -> None:
    async def run(pilot: Pilot[None]) -> None:
        await wait_for(_home_ready)(pilot)
        await pilot.press("question_mark")

    assert snap_compare(app, run_before=run)

