"""The Export dialog: write a job's converted motion as a KHR-2HV .RCB, CSV, JSON or NPZ file (``imitate
export``). RCB is offered only for a job whose student is the KHR-2HV; another student's motion is CSV, JSON
(the default) or NPZ.

The confirmation shows the file, its number of poses and, for .RCB, its fidelity: the RMS angle error of
the servo playback against the converted motion (degrees), the duration error and the export's warnings.
An .RCB file that misses the motion by more than ``imitate export``'s bounds is not written: the dialog
says why and offers "Export anyway" (``--allow-inaccurate``), and so is one the servos cannot follow or that
collides (``--allow-infeasible``): the dialog passes the flag each refusal named.
"""

from __future__ import annotations

from typing import ClassVar

from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Grid, Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, RadioButton, RadioSet, Select, Static

from db.text import literal
from tui.data import (
    EXPORT_FORMATS,
    OVERRIDES,
    DataError,
    ExportResult,
    JobDetail,
    Source,
    export_formats,
)
from tui.format import number
from tui.messages import Exported, LoadFailed, MotionsLoaded
from tui.screens.trajectory import read_job_motions
from tui.widgets.toggles import MarkedRadioButton

EXTENSIONS = {"rcb": "RCB", "csv": "csv", "json": "json", "npz": "npz"}


def default_path(detail: JobDetail, motion: str, fmt: str) -> str:
    """``<experiment>-<run>-job<id>-<motion>.<ext>`` in the current directory."""
    j = detail.summary
    return f"{j.experiment}-{j.label or j.method}-job{j.id}-{motion}.{EXTENSIONS[fmt]}"


def confirmation(result: ExportResult, fmt: str) -> str:
    """What the dialog says after a successful export."""
    text = f"wrote {result.path}\n{result.poses} poses"
    if fmt == "rcb":
        dur = None if result.duration_error is None else 100 * result.duration_error
        text += (f" · playback fidelity: rms {number(result.rms_deg, '.2f', '°')}, "
                 f"duration error {number(dur, '+.1f', '%')}")
    for w in result.warnings:
        text += f"\nwarning: {w}"
    return text


class ExportScreen(ModalScreen[ExportResult | None]):
    """Choose motion, format and file; export; show what was written."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "close", "Close")]

    def __init__(self, source: Source, job_id: int, motion: str | None = None) -> None:
        super().__init__()
        self.source = source
        self.job_id = job_id
        self.motion = motion
        self.detail: JobDetail | None = None
        self.result: ExportResult | None = None
        self._auto_path = ""
        self.refused: tuple[str, str, str] | None = None
        """``(motion, format, file)`` of a refused export: Export again writes it anyway."""
        self.overrides: tuple[str, ...] = ()
        """The flags (:data:`tui.data.OVERRIDES`) the refusals of :attr:`refused` named."""

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="export"):
            yield Label(f"Export job {self.job_id}'s converted motion", classes="dialog-title")
            with Grid(classes="form"):
                yield Label("motion")
                yield Select[str]([], prompt="motion", id="export-motion", compact=True)
                yield Label("format")
                with RadioSet(id="export-format", compact=True):
                    for k, fmt in enumerate(EXPORT_FORMATS):
                        yield MarkedRadioButton(f".{EXTENSIONS[fmt]}", value=k == 0, id=f"fmt-{fmt}",
                                                compact=True)
                yield Label("file")
                yield Input(placeholder="output file", id="export-path", compact=True)
            yield Static("reading the job's motions…", id="export-status")
            with Horizontal(classes="buttons"):
                yield Button("Export", variant="primary", id="export-go", disabled=True, compact=True)
                yield Button("Close", id="export-close", compact=True)

    def on_mount(self) -> None:
        self.query_one("#export-motion", Select).focus()
        self._load()

    @work(thread=True, exclusive=True, group="export-motions")
    def _load(self) -> None:
        self.post_message(read_job_motions(self.source, self.job_id))

    @on(MotionsLoaded)
    def _motions(self, message: MotionsLoaded) -> None:
        self.detail = message.detail
        self._offer_formats(export_formats(message.detail.summary.student))
        if message.detail.best is None:
            self._status("this job has no committed generation yet: nothing to export", error=True)
            return
        select = self.query_one("#export-motion", Select)
        select.set_options([(literal(m), m) for m in message.motions])
        default = message.detail.spec.get("test") or message.detail.motions
        motion = self.motion if self.motion in message.motions else (default[0] if default else None)
        if motion is not None:
            select.value = motion
        self.query_one("#export-go", Button).disabled = False
        self._status("choose the motion, the format and the file, then Export")
        self._update_path()

    def _offer_formats(self, formats: tuple[str, ...]) -> None:
        """Show only ``formats`` (the student's); if the pressed one is not among them, press RCB for the
        KHR-2HV, else JSON (``imitate export``'s default for another student)."""
        for fmt in EXPORT_FORMATS:
            button = self.query_one(f"#fmt-{fmt}", RadioButton)
            button.display = fmt in formats
            button.disabled = fmt not in formats
        if self.fmt not in formats:
            default = "rcb" if "rcb" in formats else "json"
            self.query_one(f"#fmt-{default}", RadioButton).value = True

    @property
    def fmt(self) -> str:
        pressed = self.query_one(RadioSet).pressed_button
        if pressed is None or not pressed.id:
            return EXPORT_FORMATS[0]
        return str(pressed.id).removeprefix("fmt-")

    @on(Select.Changed, "#export-motion")
    @on(RadioSet.Changed)
    @on(Input.Changed, "#export-path")
    def _changed(self) -> None:
        self._update_path()
        if self.refused is not None and self.refused != self._choice():
            self._set_refused(None)

    def _choice(self) -> tuple[str, str, str]:
        motion = self.query_one("#export-motion", Select).value
        return (motion if isinstance(motion, str) else "", self.fmt,
                self.query_one("#export-path", Input).value.strip())

    def _set_refused(self, choice: tuple[str, str, str] | None, flags: tuple[str, ...] = ()) -> None:
        self.overrides = (*self.overrides, *flags) if choice is not None and choice == self.refused else flags
        self.refused = choice
        go = self.query_one("#export-go", Button)
        go.label = "Export anyway" if choice else "Export"
        go.variant = "warning" if choice else "primary"

    def _update_path(self) -> None:
        """Keep the suggested file name in step with motion and format, unless the user typed one."""
        path = self.query_one("#export-path", Input)
        motion = self.query_one("#export-motion", Select).value
        if self.detail is None or not isinstance(motion, str):
            return
        if path.value in ("", self._auto_path):
            self._auto_path = default_path(self.detail, motion, self.fmt)
            path.value = self._auto_path

    @on(Button.Pressed, "#export-go")
    @on(Input.Submitted, "#export-path")
    def _export(self) -> None:
        motion = self.query_one("#export-motion", Select).value
        out = self.query_one("#export-path", Input).value.strip()
        if not isinstance(motion, str):
            self._status("choose a motion", error=True)
            return
        if not out:
            self._status("give an output file", error=True)
            return
        anyway = self.refused == self._choice()
        self.query_one("#export-go", Button).disabled = True
        self._status(f"exporting {motion} as .{EXTENSIONS[self.fmt]}{' anyway' if anyway else ''}…")
        self._run(motion, self.fmt, out, self.overrides if anyway else ())

    @work(thread=True, exclusive=True, group="export")
    def _run(self, motion: str, fmt: str, out: str, allow: tuple[str, ...]) -> None:
        try:
            self.post_message(Exported(self.source.export(self.job_id, motion, fmt, out, allow=allow), fmt))
        except DataError as e:
            self.post_message(LoadFailed(str(e), what="export"))

    @on(Exported)
    def _done(self, message: Exported) -> None:
        self.result = message.result
        self._set_refused(None)
        self._status(confirmation(message.result, message.fmt), ok=not message.result.warnings,
                     warn=bool(message.result.warnings))
        self.query_one("#export-go", Button).disabled = False
        self.query_one("#export-close", Button).focus()

    @on(LoadFailed)
    def _failed(self, message: LoadFailed) -> None:
        message.stop()  # handled here, not again by the app
        named = tuple(flag for flag in OVERRIDES if flag in message.error)
        if message.what == "export" and named:
            self._set_refused(self._choice(), named)
            self._status(f"{message.error}\n(Export anyway writes it)", error=True)
        else:
            self._status(f"{message.what} failed: "
                         f"{message.error}" if message.what != "read" else message.error,
                         error=True)
        self.query_one("#export-go", Button).disabled = self.detail is None or self.detail.best is None

    def _status(self, text: str, error: bool = False, ok: bool = False, warn: bool = False) -> None:
        s = self.query_one("#export-status", Static)
        s.update(literal(text, newlines=True))
        s.set_class(error, "error")
        s.set_class(ok, "ok")
        s.set_class(warn, "warn")

    @on(Button.Pressed, "#export-close")
    def action_close(self) -> None:
        self.dismiss(self.result)
