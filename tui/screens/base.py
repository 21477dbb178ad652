"""What every page of the TUI shares: its data source and typed access to the app's global actions."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from textual.binding import Binding
from textual.screen import Screen

from tui.data import Source

if TYPE_CHECKING:
    from tui.app import ImitateApp


class ImitateScreen(Screen[None]):
    """A page; ``source`` gives its data (read only in thread workers)."""

    def __init__(self, source: Source) -> None:
        super().__init__()
        self.source = source

    @property
    def imitate(self) -> ImitateApp:
        """The app, for its global actions (open a job, compare, export, …)."""
        return cast("ImitateApp", self.app)


# Key bindings for a job's actions, shared by every screen that shows a job (one definition, one wording).
PAUSE = Binding("p", "control('pause')", "Pause",
                tooltip="pause the job (a running job stops after its generation)")
RESUME = Binding("r", "control('resume')", "Resume",
                 tooltip="queue a paused job again (it continues where it stopped)")
CANCEL = Binding("x", "control('cancel')", "Cancel", tooltip="cancel the job for good (asks first)")
TRAJECTORY = Binding("t", "trajectory", "Traj",
                     tooltip="trajectories: teacher, ideal and converted joint angles")
EXPORT = Binding("e", "export", "Export", tooltip="export the converted motion as .RCB, CSV, JSON or NPZ")
JOB_CONTROL = [PAUSE, RESUME, CANCEL]
