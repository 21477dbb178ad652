"""Check boxes and radio buttons whose state shows without colour.

Textual draws a selected and an unselected item of a ``SelectionList`` (and a pressed and a released
``RadioButton``) with the same character, told apart only by its colour: on a monochrome terminal, or to a
colour-blind user, every joint looks chosen. Here an unchosen item's box is empty.
"""

from __future__ import annotations

from typing import Any

from rich.segment import Segment
from textual.strip import Strip
from textual.widgets import RadioButton, SelectionList
from textual.widgets._toggle_button import ToggleButton

OFF = " "
"""The inside of an unchosen box (a chosen one keeps Textual's ``X`` or ``●``)."""


class MarkedSelectionList(SelectionList[Any]):
    """A ``SelectionList`` whose unselected items show an empty box."""

    def render_line(self, y: int) -> Strip:
        strip = super().render_line(y)
        segments = list(strip)
        if len(segments) < 3 or segments[1].text != ToggleButton.BUTTON_INNER:
            return strip  # a continuation line of a long prompt, or nothing: no box
        style = segments[1].style
        index = (style.meta or {}).get("option") if style is not None else None
        if index is None:
            return strip
        if self.get_option_at_index(int(index)).value in self.selected:
            return strip
        segments[1] = Segment(OFF, style)
        return Strip(segments, strip.cell_length)


class MarkedRadioButton(RadioButton):
    """A ``RadioButton`` whose released state shows an empty circle's inside."""

    def watch_value(self) -> None:
        self.BUTTON_INNER = RadioButton.BUTTON_INNER if self.value else OFF
        super().watch_value()  # posts Changed and redraws

    def on_mount(self) -> None:
        self.BUTTON_INNER = RadioButton.BUTTON_INNER if self.value else OFF
        self.refresh()
