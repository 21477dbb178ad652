"""The Trajectories screen: per-joint plots over time of a motion as the teacher does it, the ideal
imitation and the motion converted by the job's best matrix (from ``imitate trajectory``; for a
cross-validation job the matrix of the fold that held the motion out, named in the status line).

Angles are shown in degrees; the teacher curve of a student joint is the teacher joint with the largest
|weight| in that joint's row of the matrix.
"""

from __future__ import annotations

import math
from typing import ClassVar

from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import Footer, Header, Label, Select, SelectionList, Static
from textual.widgets.selection_list import Selection
from textual.worker import Worker

from db.text import literal, printable
from tui.data import DataError, JobDetail, Source, Trajectory
from tui.messages import LoadFailed, MotionsLoaded, TrajectoryLoaded
from tui.screens.base import EXPORT, ImitateScreen
from tui.screens.render import RENDER, RenderScreen
from tui.widgets.plots import Line, LinePlot, rich_color
from tui.widgets.toggles import MarkedSelectionList

DEFAULT_JOINTS = 2
"""Joints plotted when the screen opens (more fit only with scrolling at 80 x 24)."""
TEACHER, IDEAL, CONVERTED = "gray", "green", "orange"
"""Colours of the three curves (plotext names)."""


def read_job_motions(source: Source, job_id: int) -> MotionsLoaded | LoadFailed:
    """Read a job and the motions it can convert (in a thread worker, which posts the result); the library
    listing is optional, the job's own motions are enough to work with."""
    try:
        detail = source.job(job_id)
    except DataError as e:
        return LoadFailed(str(e))
    try:
        library = source.motions()
    except DataError:
        library = []
    return MotionsLoaded(detail, job_motions(detail, library))


def job_motions(detail: JobDetail, library: list[str]) -> list[str]:
    """The job's own motions first (training, test, stability), then the rest of the library."""
    return list(dict.fromkeys([*detail.motions, *library]))


def joint_lines(traj: Trajectory, joint: str) -> list[Line]:
    """Teacher (dominant teacher joint), ideal and converted angles of one student joint, in degrees."""
    t = list(traj.times_s)

    def deg(values: list[float]) -> list[float | None]:
        return [math.degrees(v) for v in values]

    lines = []
    teacher_joint = traj.teacher_for.get(joint)
    if teacher_joint and teacher_joint in traj.teacher.joints:
        lines.append(Line(f"teacher {teacher_joint}", t, deg(traj.teacher.column(teacher_joint)), TEACHER))
    if traj.ideal is not None and joint in traj.ideal.joints:
        lines.append(Line("ideal", t, deg(traj.ideal.column(joint)), IDEAL))
    lines.append(Line("converted", t, deg(traj.converted.column(joint)), CONVERTED))
    return lines


def legend(traj: Trajectory) -> Text:
    """One line saying which colour is which curve."""
    parts: list[str | tuple[str, str]] = [("━━ ", rich_color(TEACHER)), "teacher  "]
    if traj.ideal is not None:
        parts += [("━━ ", rich_color(IDEAL)), "ideal  "]
    parts += [("━━ ", rich_color(CONVERTED)), "converted  ", ("deg over s", "dim")]
    return Text.assemble(*parts)


class TrajectoryScreen(ImitateScreen):
    """Choose a motion and the student joints; one plot per joint."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "back", "Back",
                tooltip="back to the previous screen"),
        EXPORT,
        RENDER,
        Binding("m", "focus_motion", "Motion",
                tooltip="open the motion list"),
        Binding("j", "focus_joints", "Joints",
                tooltip="choose the joints (space toggles)"),
        Binding("u", "update", "Update",
                tooltip="convert again with the job's current best matrix (while it runs)"),
    ]

    def __init__(self, source: Source, job_id: int, motion: str | None = None) -> None:
        super().__init__(source)
        self.job_id = job_id
        self.motion = motion
        self.trajectory: Trajectory | None = None
        self.detail: JobDetail | None = None
        self._load_worker: Worker[None] | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        with Horizontal(id="traj-body"):
            with Vertical(id="traj-side"):
                yield Label("motion")
                yield Select[str]([], prompt="motion", allow_blank=True, id="traj-motion", compact=True)
                yield Label("student joints")
                yield MarkedSelectionList(id="traj-joints", compact=True)
            with Vertical(id="traj-main"):
                yield Static("", id="traj-legend")
                yield VerticalScroll(id="traj-plots")
        yield Static(f"job {self.job_id}: reading its motions…", id="traj-status")
        yield Footer(compact=True, show_command_palette=False)

    def on_mount(self) -> None:
        self.title = f"trajectories · job {self.job_id}"
        self._load_motions()

    # ------------------------------------------------------------------ loading
    @work(thread=True, exclusive=True, group="traj-motions")
    def _load_motions(self) -> None:
        self.post_message(read_job_motions(self.source, self.job_id))

    @on(MotionsLoaded)
    def _motions(self, message: MotionsLoaded) -> None:
        self.detail = message.detail
        if message.detail.best is None:
            self._status("this job has no committed generation yet: no matrix to convert with", error=True)
            return
        select = self.query_one("#traj-motion", Select)
        select.set_options([(literal(m), m) for m in message.motions])
        joints = self.query_one("#traj-joints", SelectionList)
        joints.clear_options()
        student = message.detail.best.matrix.student_joints
        joints.add_options([Selection(literal(j), j, k < DEFAULT_JOINTS) for k, j in enumerate(student)])
        motion = (
            self.motion
            if self.motion in message.motions
            else (message.motions[0] if message.motions else None)
        )
        if motion is None:
            self._status("no motions to convert", error=True)
            return
        select.value = motion  # posts Select.Changed, which loads the trajectory

    @on(Select.Changed, "#traj-motion")
    def _motion_changed(self, event: Select.Changed) -> None:
        if event.value is Select.BLANK or not isinstance(event.value, str):
            return
        self.motion = event.value
        self._status(f"converting {self.motion} with job {self.job_id}'s best matrix…")
        self._load_worker = self._load_trajectory(self.motion)

    @work(thread=True, exclusive=True, group="traj")
    def _load_trajectory(self, motion: str) -> None:
        try:
            self.post_message(TrajectoryLoaded(self.source.trajectory(self.job_id, motion)))
        except DataError as e:
            self.post_message(LoadFailed(str(e)))

    @on(TrajectoryLoaded)
    def _loaded(self, message: TrajectoryLoaded) -> None:
        if message.trajectory.motion != self.motion:
            return  # an older request finished after the user chose another motion
        self.trajectory = message.trajectory
        tr = message.trajectory
        ideal = "with its ideal imitation" if tr.ideal is not None else "no ideal imitation in the library"
        by = f" · matrix: {tr.matrix_source}" if tr.matrix_source else ""
        self._status(f"{tr.motion}: {len(tr.times_s)} frames at {tr.rate_hz:g} Hz, {ideal}{by} · degrees")
        self._draw()

    @on(LoadFailed)
    def _failed(self, message: LoadFailed) -> None:
        message.stop()  # handled here, not again by the app
        self._status(message.error, error=True)

    @on(SelectionList.SelectedChanged, "#traj-joints")
    def _joints_changed(self) -> None:
        self._draw()

    def _status(self, text: str, error: bool = False) -> None:
        s = self.query_one("#traj-status", Static)
        s.update(literal(text, newlines=True))
        s.set_class(error, "error")

    # ------------------------------------------------------------------ plots
    @property
    def joints(self) -> list[str]:
        """The chosen student joints, in the matrix's order."""
        sel = set(self.query_one("#traj-joints", SelectionList).selected)
        order = self.detail.best.matrix.student_joints if self.detail and self.detail.best else ()
        return [j for j in order if j in sel]

    def _draw(self) -> None:
        box = self.query_one("#traj-plots", VerticalScroll)
        box.remove_children()
        tr = self.trajectory
        if tr is None:
            return
        self.query_one("#traj-legend", Static).update(legend(tr))
        plots = []
        for joint in self.joints:
            p = LinePlot(joint, "", "", legend=False, classes="traj-plot")
            teacher = tr.teacher_for.get(joint)
            p.set_lines(joint_lines(tr, joint),
                        title=printable(joint + (f" ← teacher {teacher}" if teacher else "")))
            plots.append(p)
        if not plots:
            box.mount(Static("choose one or more joints on the left (space toggles)", classes="hint"))
        else:
            box.mount_all(plots)
        box.set_class(len(plots) > DEFAULT_JOINTS, "many")

    # ------------------------------------------------------------------ actions
    def action_back(self) -> None:
        self.dismiss()

    def action_export(self) -> None:
        self.imitate.export(self.job_id, motion=self.motion)

    def action_update(self) -> None:
        if self.motion is not None and (self.detail is None or self.detail.best is not None):
            self._status(f"converting {self.motion} with job {self.job_id}'s current best matrix…")
            self._load_worker = self._load_trajectory(self.motion)

    def action_focus_motion(self) -> None:
        select = self.query_one("#traj-motion", Select)
        select.focus()
        select.action_show_overlay()

    def action_focus_joints(self) -> None:
        self.query_one("#traj-joints", SelectionList).focus()

    def action_render(self) -> None:
        self.app.push_screen(RenderScreen(self.source, [self.job_id], self.motion))
