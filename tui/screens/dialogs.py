"""Small dialogs: the key-binding help and a yes/no confirmation."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import ClassVar

from rich.table import Table
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Button, Label, Static

from db.text import literal


def _bindings(b: BindingType) -> Binding:
    if isinstance(b, Binding):
        return b
    return Binding(*b)


def bindings_table(sections: Sequence[tuple[str, Sequence[BindingType]]],
                   key_display: Callable[[Binding], str]) -> Table:
    """One table of every section's keys and what they do (from the classes' own ``BINDINGS``: the
    binding's tooltip, else its footer label)."""
    t = Table(show_header=False, box=None, padding=(0, 1, 0, 0), expand=False)
    t.add_column("key", style="bold cyan", no_wrap=True, min_width=8)
    t.add_column("does")
    for k, (title, bindings) in enumerate(sections):
        if k:
            t.add_row("", "")
        t.add_row(Text(title, style="bold underline"), "")
        for b in map(_bindings, bindings):
            keys = ", ".join(key_display(replace(b, key=key.strip())) for key in b.key.split(","))
            t.add_row(keys, b.tooltip or b.description or b.action)
    return t


class HelpScreen(ModalScreen[None]):
    """Every key binding, per screen."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape,q,question_mark", "close", "Close")]

    def __init__(self, sections: Sequence[tuple[str, Sequence[BindingType]]]) -> None:
        super().__init__()
        self.sections = list(sections)

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="help"):
            yield Label("Keys  (ctrl+p: command palette · escape: back)", classes="dialog-title")
            with VerticalScroll():
                yield Static(bindings_table(self.sections, self.app.get_key_display), id="help-table")

    def action_close(self) -> None:
        self.dismiss()


class ConfirmScreen(ModalScreen[bool]):
    """A question answered with y (or the Yes button) or n / escape."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("y", "answer(True)", "Yes"),
                                             Binding("n,escape", "answer(False)", "No")]

    def __init__(self, question: str, danger: bool = True) -> None:
        super().__init__()
        self.question = question
        self.danger = danger

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="confirm"):
            yield Label(literal(self.question, newlines=True), id="confirm-question")
            with Horizontal(classes="buttons"):
                yield Button("Yes (y)", variant="error" if self.danger else "primary", id="confirm-yes")
                yield Button("No (n)", id="confirm-no")

    def on_mount(self) -> None:
        self.query_one("#confirm-no" if self.danger else "#confirm-yes", Button).focus()

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "confirm-yes")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)
