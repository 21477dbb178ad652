"""Save SVG screenshots of every screen for the README: ``python -m tui.screenshots --db DB --out DIR``.

It drives the real app headless at 80 x 24 (Textual's ``run_test`` and ``save_screenshot``) on the jobs of
``DB``: the jobs table, a job's concordance curves and matrix, the comparison of the first experiment's
runs, a trajectory, the export confirmation (written into a temporary folder), the submit form and the
help screen. Run it from any directory; the title bar shows only the database's file name.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from textual.pilot import Pilot

from tui.app import ImitateApp, make_app
from tui.data import LocalSource
from tui.screens.compare import CompareScreen, default_selection
from tui.screens.export import ExportScreen
from tui.screens.job import JobScreen
from tui.screens.submit import SubmitScreen
from tui.screens.trajectory import TrajectoryScreen

SIZE = (80, 24)


async def _until(pilot: Pilot[None], cond: Callable[[], bool], what: str, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            if cond():
                break
        except Exception:  # not mounted yet
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        await pilot.pause(0.05)
    await pilot.pause(0.3)


async def take(db: Path, out: Path) -> list[Path]:
    """Write the screenshots into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    saved: list[Path] = []
    app: ImitateApp = make_app(LocalSource(db.name))
    async with app.run_test(size=SIZE) as pilot:
        home = app.jobs_screen

        def shot(name: str) -> None:
            saved.append(Path(app.save_screenshot(f"{name}.svg", path=str(out))))

        await _until(pilot, lambda: home is not None and bool(app.jobs) and home.daemon is not None,
                     "the jobs")
        jobs = app.jobs
        around = jobs[0]
        picked = default_selection(jobs, around)
        best = max((j for j in jobs if j.id in picked), key=lambda j: j.best_concordance or 0.0)
        shot("jobs")

        app.open_job(best.id)
        await _until(pilot, lambda: isinstance(app.screen, JobScreen) and app.screen.detail is not None,
                     "the job")
        shot("job")
        await pilot.press("4")
        shot("job-matrix")
        await pilot.press("escape")

        app.compare(picked)
        await _until(pilot,
                     lambda: isinstance(app.screen, CompareScreen) and len(app.screen.details) == len(picked),
                     "the comparison")
        shot("compare")
        await pilot.press("escape")

        app.trajectory(best.id)
        await _until(pilot,
                     lambda: isinstance(app.screen, TrajectoryScreen) and app.screen.trajectory is not None
                     and len(app.screen.query("LinePlot")) > 0, "the trajectories")
        shot("trajectories")
        await pilot.press("escape")

        app.export(best.id)
        await _until(pilot, lambda: isinstance(app.screen, ExportScreen)
                     and not app.screen.query_one("#export-go").disabled, "the export form")
        screen = app.screen
        assert isinstance(screen, ExportScreen)
        with tempfile.TemporaryDirectory() as tmp:
            path_input = screen.query_one("#export-path")
            value = getattr(path_input, "value", "")
            path_input.value = str(Path(tmp) / Path(value).name)  # type: ignore[attr-defined]
            await pilot.click("#export-go")
            await _until(pilot, lambda: screen.result is not None, "the export")
            shot("export")
        await pilot.press("escape")

        app.submit()
        await _until(pilot, lambda: isinstance(app.screen, SubmitScreen) and bool(app.screen.experiments),
                     "the submit form")
        shot("submit")
        await pilot.press("escape")

        await pilot.press("question_mark")
        await pilot.pause(0.3)
        shot("help")
    return saved


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tui.screenshots", description=__doc__.splitlines()[0])
    p.add_argument("--db", type=Path, required=True, help="database with the jobs to show")
    p.add_argument("--out", type=Path, default=Path("docs/screenshots"), help="folder for the SVG files")
    args = p.parse_args(argv)
    db, out = args.db.resolve(), args.out.resolve()
    if not db.is_file():
        print(f"tui.screenshots: error: no database at {db}", file=sys.stderr)
        return 2
    os.chdir(db.parent)  # the title bar shows the database as LocalSource names it: its file name
    for path in asyncio.run(take(db, out)):
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
