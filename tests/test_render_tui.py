"""The TUI's Render screen with Pilot, against the real CLI and a real database: ``w`` on a job opens it, it
runs ``imitate render``, previews the frames in half-block characters at 80 x 24, steps with the arrow keys
and shows the files' paths; the TUI's process still never loads the engine or MuJoCo."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image
from textual.widgets import Static

from tests.tui_support import copy_db, real_db, until
from tui.app import make_app
from tui.data import LocalSource
from tui.screens.job import JobScreen
from tui.screens.render import RenderScreen, half_blocks

SIZE = (80, 24)


@pytest.fixture
def db(tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> Path:
    return copy_db(real_db(tmp_path_factory.mktemp("render-tui")), tmp_path / "imitate.db")



def text_of(screen: RenderScreen, selector: str) -> str:
    return str(screen.query_one(selector, Static).render())


def test_half_blocks_two_pixels_per_cell() -> None:
    im = Image.new("RGB", (8, 4), (255, 0, 0))
    for x in range(8):
        for y in (2, 3):
            im.putpixel((x, y), (0, 0, 255))
    t = half_blocks(im, 4, 1)  # scaled to 4 x 2 pixels: one row of cells, top red, bottom blue
    assert t.plain == "▀▀▀▀"
    style = t.spans[0].style
    assert not isinstance(style, str)
    assert style.color is not None and style.color.get_truecolor() == (255, 0, 0)
    assert style.bgcolor is not None and style.bgcolor.get_truecolor() == (0, 0, 255)
    wide = half_blocks(Image.new("RGB", (960, 264)), 78, 15)
    lines = wide.plain.split("\n")
    assert max(len(line) for line in lines) <= 78 and len(lines) <= 15


def test_render_screen_previews_steps_and_shows_the_paths(db: Path, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the screen opened by `w` renders into ./imitate-render

    async def body() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=SIZE) as pilot:
            await pilot.pause(0.5)
            app.open_job(1)
            await until(pilot, lambda: isinstance(app.screen, JobScreen), "the job screen", 30)
            await pilot.press("w")
            await until(pilot, lambda: isinstance(app.screen, RenderScreen), "the render screen", 10)
            await pilot.press("escape")  # the hook works; render a small one for the test
            app.push_screen(RenderScreen(app.source, [1], "arm_test_reach", tmp_path / "out", frames=5,
                                         size="160x120"))
            await until(pilot, lambda: isinstance(app.screen, RenderScreen) and bool(app.screen.frames),
                        "the rendered frames", 600)
            screen = app.screen
            assert isinstance(screen, RenderScreen)
            assert len(screen.frames) == 5
            preview = text_of(screen, "#render-preview")
            assert "▀" in preview and max(len(ln) for ln in preview.splitlines()) <= SIZE[0]
            info = text_of(screen, "#render-info")
            sheet = tmp_path / "out" / "job1-arm_test_reach-sheet.png"
            assert sheet.exists() and (tmp_path / "out" / "job1-arm_test_reach.gif").exists()
            assert "stands" in info and "sheet" in info and "animation" in info
            assert "frame 1/5" in text_of(screen, "#render-status")
            first = screen.preview
            assert first is not None
            await pilot.press("right")
            await pilot.pause(0.2)
            assert "frame 2/5" in text_of(screen, "#render-status")
            await pilot.press("end")
            await pilot.pause(0.2)
            assert "frame 5/5" in text_of(screen, "#render-status")
            last = screen.preview
            assert last is not None and [sp.style for sp in last.spans] != [sp.style for sp in first.spans]
            await pilot.press("s")
            await pilot.pause(0.2)
            assert "contact sheet" in text_of(screen, "#render-status")
    asyncio.run(body())


def test_the_render_screen_keeps_the_tui_free_of_the_engine() -> None:
    code = ("import sys, tui.app, tui.screens.render, tui.screens.job, tui.screens.compare, "
            "tui.screens.trajectory; bad = [m for m in ('mujoco', 'engine', 'engine.render') if m in "
            "sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parent.parent)
    assert out.stdout.strip() == "[]", out.stdout
