"""The Render screen: the teacher, the ideal imitation and the converted student drawn side by side.

It runs ``imitate render JOB... --motion NAME --json`` (the TUI never imports the engine; with ``--host``
the CLI renders on the host and copies the files here), then shows the animation's frames in the terminal
with half-block characters (``▀``: the cell's foreground is the upper pixel, its background the lower one;
truecolor, which tmux and ssh pass through) and the files' paths. ←/→ step one frame, ↑/↓ ten, home/end
jump to the first and last frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, cast

from PIL import Image
from rich.color import Color
from rich.style import Style
from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.message import Message
from textual.widgets import Footer, Header, Static

from tui.data import Cli, DataError, Source
from tui.screens.base import ImitateScreen

RENDER = Binding("w", "render", "Render",
                 tooltip="render teacher, ideal and converted side by side")
"""The binding of the screens that open this one (jobs, job, trajectories, compare)."""

RENDER_TIMEOUT_S = 900.0
DEFAULT_OUT = Path("imitate-render")
"""Where the files go, relative to the directory the TUI runs in."""
MAX_PREVIEW_FRAMES = 1000


def half_blocks(image: Image.Image, cols: int, rows: int) -> Text:
    """``image`` scaled to fit ``cols`` x ``rows`` terminal cells (two pixels per cell, one above the other),
    as rich Text of ``▀`` characters."""
    cols, rows = max(1, cols), max(1, rows)
    w, h = image.size
    scale = min(cols / w, 2 * rows / h)
    nw, nh = max(1, int(w * scale)), max(2, int(h * scale) // 2 * 2)
    px = image.convert("RGB").resize((nw, nh), Image.Resampling.BOX).load()
    assert px is not None
    text = Text(no_wrap=True, overflow="crop")
    styles: dict[tuple[Any, Any], Style] = {}
    for y in range(0, nh, 2):
        for x in range(nw):
            top, bottom = cast("tuple[int, ...]", px[x, y]), cast("tuple[int, ...]", px[x, y + 1])
            key = (top, bottom)
            style = styles.get(key)
            if style is None:
                style = styles[key] = Style(color=Color.from_rgb(*top[:3]),
                                            bgcolor=Color.from_rgb(*bottom[:3]))
            text.append("▀", style)
        if y + 2 < nh:
            text.append("\n")
    return text


def read_frames(path: str | Path) -> list[Image.Image]:
    """The frames of an animated GIF (or the one image of a PNG), as RGB images."""
    out = []
    with Image.open(path) as im:
        for i in range(min(getattr(im, "n_frames", 1), MAX_PREVIEW_FRAMES)):
            im.seek(i)
            out.append(im.convert("RGB"))
    return out


@dataclass(frozen=True)
class RenderReport:
    """What ``imitate render --json`` printed (the fields the screen shows)."""

    sheet: str
    animation: str | None
    frames: int
    duration_s: float
    tracks: tuple[tuple[str, float | None, bool | None], ...]  # (label, time to fall s, fell)
    still: tuple[str, ...] = ()  # labels of the tracks in which no joint moves

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> RenderReport:
        return cls(sheet=str(d["sheet"]), animation=d.get("animation"), frames=int(d.get("frames") or 0),
                   duration_s=float(d["duration_s"]),
                   tracks=tuple((str(t["label"]), t.get("time_to_fall_s"),
                                 t.get("fell")) for t in d["tracks"]),
                   still=tuple(str(t["label"]) for t in d["tracks"] if t.get("moves") is False))


class Rendered(Message):
    """``imitate render`` finished: its report and the frames to preview."""

    def __init__(self, motion: str, report: RenderReport, frames: list[Image.Image],
                 sheet: Image.Image) -> None:
        super().__init__()
        self.motion, self.report, self.frames, self.sheet = motion, report, frames, sheet


class RenderFailed(Message):
    def __init__(self, error: str) -> None:
        super().__init__()
        self.error = error


def render_cli(source: Source) -> Cli:
    """The source's CLI runner with a timeout long enough for a render."""
    cli = getattr(source, "cli", None)
    if not isinstance(cli, Cli):
        return Cli(timeout_s=RENDER_TIMEOUT_S)
    return cli.with_timeout(RENDER_TIMEOUT_S)


def render_args(job_ids: Sequence[int], motion: str, out_dir: Path, frames: int = 80,
                size: str = "320x240") -> list[str]:
    """The ``imitate render`` arguments (``--json`` and ``--db`` are added by :class:`Cli`)."""
    return ["render", *(str(j) for j in job_ids), "--motion", motion, "-o",
            str(out_dir.expanduser().absolute()),
            "--frames", str(frames), "--size", size]


class RenderScreen(ImitateScreen):
    """Render a motion converted by one or more jobs and preview the animation."""

    DEFAULT_CSS = """
    RenderScreen #render-preview { height: 1fr; }
    RenderScreen #render-info { height: auto; max-height: 6; }
    RenderScreen #render-status { height: 1; }
    RenderScreen #render-status.error { color: $error; }
    """

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "back", "Back", tooltip="back to the previous screen"),
        Binding("left", "step(-1)", "◀ frame", key_display="←"),
        Binding("right", "step(1)", "frame ▶", key_display="→"),
        Binding("up", "step(-10)", "-10", show=False),
        Binding("down", "step(10)", "+10", show=False),
        Binding("home", "first", "First", show=False),
        Binding("end", "last", "Last", show=False),
        Binding("s", "toggle_sheet", "Sheet", tooltip="show the contact sheet instead of the animation"),
    ]

    def __init__(self, source: Source, job_ids: Sequence[int], motion: str | None = None,
                 out_dir: Path = DEFAULT_OUT, frames: int = 80, size: str = "320x240") -> None:
        super().__init__(source)
        self.frame_count, self.frame_size = frames, size
        self.job_ids = list(job_ids)
        self.motion = motion
        self.out_dir = out_dir
        self.report: RenderReport | None = None
        self.frames: list[Image.Image] = []
        self.sheet: Image.Image | None = None
        self.index = 0
        self.show_sheet = False
        self.preview: Text | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static("", id="render-preview")
        yield Static("", id="render-info")
        yield Static(f"rendering job {', '.join(map(str, self.job_ids))}…", id="render-status")
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.title = f"render · job {', '.join(map(str, self.job_ids))}"
        self._run_render()

    @work(thread=True, exclusive=True, group="render")
    def _run_render(self) -> None:
        try:
            motion = self.motion or self._default_motion()
            out = render_cli(self.source).run(render_args(self.job_ids, motion, self.out_dir,
                                                             self.frame_count, self.frame_size))
            report = RenderReport.from_json(out)
            sheet = read_frames(report.sheet)[0]
            frames = read_frames(report.animation) if report.animation else [sheet]
            self.post_message(Rendered(motion, report, frames, sheet))
        except (DataError, OSError, KeyError, TypeError, ValueError) as e:
            self.post_message(RenderFailed(str(e)))

    def _default_motion(self) -> str:
        """The first job's test motion (else its first motion)."""
        detail = self.source.job(self.job_ids[0])
        tests = list(detail.spec.get("test") or ())
        motions = tests or list(detail.motions)
        if not motions:
            raise DataError(f"job {self.job_ids[0]} names no motion to render")
        return str(motions[0])

    @on(Rendered)
    def _rendered(self, message: Rendered) -> None:
        self.report, self.frames, self.sheet, self.index = message.report, message.frames, message.sheet, 0
        self.motion = message.motion
        r = message.report
        info = Text()
        for label, ttf, fell in r.tracks:
            state = "kinematic" if fell is None else (f"falls at {ttf:.2f} s" if fell else "stands")
            info.append(f"{label}: ", "bold")
            info.append(state, "red" if fell else "")
            info.append(" · no joint moves (nothing to see in this row)\n" if label in r.still else "\n",
                        "bold yellow")
        info.append(f"sheet {r.sheet}")
        if r.animation:
            info.append(f"\nanimation {r.animation}")
        self.query_one("#render-info", Static).update(info)
        self._draw()

    @on(RenderFailed)
    def _failed(self, message: RenderFailed) -> None:
        status = self.query_one("#render-status", Static)
        status.update(Text(message.error))
        status.set_class(True, "error")

    def on_resize(self) -> None:
        self._draw()

    def _draw(self) -> None:
        if not self.frames:
            return
        preview = self.query_one("#render-preview", Static)
        cols = max(10, preview.size.width or self.size.width)
        rows = max(3, preview.size.height or (self.size.height - 8))
        image = self.sheet if self.show_sheet and self.sheet is not None else self.frames[self.index]
        self.preview = half_blocks(image, cols, rows)
        preview.update(self.preview)
        status = self.query_one("#render-status", Static)
        if self.show_sheet:
            status.update(Text("contact sheet · s: back to the animation"))
        else:
            n = len(self.frames)
            t = self.report.duration_s * self.index / max(1, n - 1) if self.report else 0.0
            status.update(Text(f"{self.motion} · frame {self.index + 1}/{n} · t = {t:.2f} s · ←/→ step, ↑/↓ "
                               "±10"))

    # ------------------------------------------------------------------ actions
    def action_back(self) -> None:
        self.dismiss()

    def action_step(self, delta: int) -> None:
        if self.frames:
            self.index = min(len(self.frames) - 1, max(0, self.index + delta))
            self._draw()

    def action_first(self) -> None:
        self.action_step(-len(self.frames))

    def action_last(self) -> None:
        self.action_step(len(self.frames))

    def action_toggle_sheet(self) -> None:
        self.show_sheet = not self.show_sheet
        self._draw()
