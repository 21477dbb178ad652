"""What every page of the TUI shares: its data source and typed access to the app's global actions."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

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
