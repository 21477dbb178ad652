"""The Submit dialog: queue an experiment's runs (one method or all) through ``imitate submit``.

The form checks its numbers first; ``imitate submit`` then validates the whole job (experiment, method,
GA settings) before it queues anything, and its error message is shown as is if it refuses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Grid, Horizontal, Vertical
from textual.screen import ModalScreen
from textual.validation import Integer
from textual.widgets import Button, Input, Label, Select, Static

from db.text import literal
from tui.data import METHODS, DataError, Experiment, JobRequest, Source
from tui.messages import ExperimentsLoaded, LoadFailed, Submitted

ALL_METHODS = "all"


def parse_form(experiment: object, method: object, generations: str, population: str, seed: str) -> JobRequest:
    """The form's values as a :class:`JobRequest`; ``DataError`` names the field that is wrong."""
    def integer(name: str, text: str) -> int | None:
        text = text.strip()
        if not text:
            return None
        try:
            return int(text)
        except ValueError:
            raise DataError(f"{name} must be a whole number, got {text!r}") from None

    if not isinstance(experiment, str) or not experiment:
        raise DataError("choose an experiment")
    m = method if isinstance(method, str) and method != ALL_METHODS else None
    return JobRequest(experiment=experiment, method=m, generations=integer("generations", generations),
                      population=integer("population", population), seed=integer("seed", seed) or 0)


class SubmitScreen(ModalScreen[list[int] | None]):
    """Experiment, method (or all), generations, population, seed → ``imitate submit``; returns the ids."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel"), Binding("ctrl+s", "submit", "Queue")]

    def __init__(self, source: Source, known: Sequence[str] = ()) -> None:
        super().__init__()
        self.source = source
        self.known = list(known)
        self.experiments: dict[str, Experiment] = {}

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="submit"):
            yield Label("Queue a job", classes="dialog-title")
            with Grid(id="submit-form", classes="form"):
                yield Label("experiment")
                yield Select[str]([(literal(e), e) for e in self.known], prompt="experiment", id="submit-experiment",
                                  compact=True)
                yield Label("method")
                yield Select[str](self._method_options(METHODS), value=ALL_METHODS, allow_blank=False,
                                  id="submit-method", compact=True)
                yield Label("generations")
                yield Input(placeholder="default", id="submit-generations", type="integer",
                            validators=[Integer(minimum=1, maximum=100_000)], compact=True)
                yield Label("population")
                yield Input(placeholder="default", id="submit-population", type="integer",
                            validators=[Integer(minimum=2, maximum=100_000)], compact=True)
                yield Label("seed")
                yield Input("0", id="submit-seed", type="integer", validators=[Integer(minimum=0)], compact=True)
            yield Static("listing the experiments…", id="submit-status")
            with Horizontal(classes="buttons"):
                yield Button("Queue", variant="primary", id="submit-go", compact=True)
                yield Button("Cancel", id="submit-cancel", compact=True)

    @staticmethod
    def _method_options(methods: Sequence[str]) -> list[tuple[str, str]]:
        return [(f"all ({', '.join(methods)})" if len(methods) > 1 else "all", ALL_METHODS),
                *((m, m) for m in methods)]

    def on_mount(self) -> None:
        self._load_experiments()
        self.query_one("#submit-experiment", Select).focus()

    @work(thread=True, exclusive=True, group="experiments")
    def _load_experiments(self) -> None:
        try:
            self.post_message(ExperimentsLoaded(self.source.experiments()))
        except DataError as e:
            self.post_message(LoadFailed(f"cannot list the experiments: {e}", what="list"))

    @on(ExperimentsLoaded)
    def _experiments(self, message: ExperimentsLoaded) -> None:
        self.experiments = {e.name: e for e in message.experiments}
        select = self.query_one("#submit-experiment", Select)
        current = select.value
        names = list(dict.fromkeys([*self.experiments, *self.known]))
        select.set_options([(literal(e), e) for e in names])
        if isinstance(current, str) and current in names:
            select.value = current
        elif names:
            select.value = names[0]
        self._describe()

    @on(Select.Changed, "#submit-experiment")
    def _describe(self) -> None:
        """Show the experiment's description, offer only its methods and its defaults as placeholders."""
        name = self.query_one("#submit-experiment", Select).value
        exp = self.experiments.get(name) if isinstance(name, str) else None
        if exp is None:
            return
        method = self.query_one("#submit-method", Select)
        previous = method.value
        method.set_options(self._method_options(exp.methods))
        method.value = previous if previous in exp.methods else ALL_METHODS
        d = exp.defaults
        self.query_one("#submit-generations", Input).placeholder = (
            f"default {d.get('generations', '?')}" + (f" (+{d['stability_generations']} stability for separated)"
                                                      if "separated" in exp.methods and "stability_generations" in d
                                                      else ""))
        self.query_one("#submit-population", Input).placeholder = f"default {d.get('population', '?')}"
        self._status(f"{exp.name}: {exp.description}")

    @on(Button.Pressed, "#submit-go")
    @on(Input.Submitted)
    def action_submit(self) -> None:
        try:
            request = parse_form(
                self.query_one("#submit-experiment", Select).value,
                self.query_one("#submit-method", Select).value,
                self.query_one("#submit-generations", Input).value,
                self.query_one("#submit-population", Input).value,
                self.query_one("#submit-seed", Input).value,
            )
        except DataError as e:
            self._status(str(e), error=True)
            return
        self.query_one("#submit-go", Button).disabled = True
        self._status(f"imitate {' '.join(request.cli_args())} …")
        self._submit(request)

    @work(thread=True, exclusive=True, group="submit")
    def _submit(self, request: JobRequest) -> None:
        try:
            self.post_message(Submitted(self.source.submit(request)))
        except DataError as e:
            self.post_message(LoadFailed(str(e), what="submit"))

    @on(Submitted)
    def _submitted(self, message: Submitted) -> None:
        self.dismiss(message.ids)

    @on(LoadFailed)
    def _failed(self, message: LoadFailed) -> None:
        message.stop()  # handled here, not again by the app
        self._status(message.error, error=True)
        self.query_one("#submit-go", Button).disabled = False

    def _status(self, text: str, error: bool = False) -> None:
        s = self.query_one("#submit-status", Static)
        s.update(literal(text, newlines=True))
        s.set_class(error, "error")

    @on(Button.Pressed, "#submit-cancel")
    def action_cancel(self) -> None:
        self.dismiss(None)
