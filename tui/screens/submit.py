"""The Submit dialog: queue an experiment's runs (one method or all) through ``imitate submit``, for the
experiment's robots or any teacher/student pair found (``imitate robots --json``: built in or added).

Every field shows its value: choosing an experiment fills in its defaults; an emptied field is the default
again (its placeholder says which). A field that is not a whole number in the engine's range (``imitate
experiments --json``: ``engine.jobspec.LIMITS``) says so at once (and nothing can be queued). Whenever the
values are valid the dialog asks ``imitate submit --dry-run`` what they would queue (which validates the
whole job: experiment, method, GA settings) and shows the jobs and their expected computing time; queueing
anything expected to take longer than :data:`CONFIRM_OVER_S` asks first. A refusal of ``imitate submit`` is
shown as is.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar

from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Grid, Horizontal, Vertical
from textual.screen import ModalScreen
from textual.timer import Timer
from textual.widgets import Button, Input, Label, Select, Static

from db.text import literal
from tui.data import METHODS, DataError, Experiment, JobRequest, Plan, Source
from tui.format import duration
from tui.messages import ExperimentsLoaded, LoadFailed, Planned, RobotsLoaded, Submitted
from tui.screens.dialogs import ConfirmScreen

ALL_METHODS = "all"
EXPERIMENT_ROBOT = "(experiment's)"
"""The robot choice that passes no ``--teacher``/``--student``: the experiment's own (the paper's pair)."""

CONFIRM_OVER_S = 180.0
"""Queueing jobs expected to compute longer than this (seconds) asks for confirmation first."""

PLAN_DELAY_S = 0.4
"""Typing pauses this long (seconds) before the dialog asks what the values would queue."""

FIELDS: tuple[tuple[str, str], ...] = (
    ("generations", "generations"), ("stability", "stab. gens"), ("population", "population"),
    ("seed", "seed"))
"""The number fields: ``(id suffix, label)`` (their ranges: :class:`~tui.data.JobRequest`)."""


def parse_form(experiment: object, method: object, generations: str, population: str, seed: str,
               stability: str | None = None, teacher: object = None, student: object = None,
               limits: Mapping[str, tuple[int, int]] | None = None) -> JobRequest:
    """The form's values as a :class:`JobRequest` (an empty field: the experiment's default, as its
    placeholder says); ``DataError`` names every field that is wrong, against ``limits`` (the experiment's
    ranges)."""
    problems: list[str] = []

    def integer(name: str, text: str | None) -> int | None:
        if text is None:
            return None
        text = text.strip()
        if not text:
            return None
        try:
            return int(text)
        except ValueError:
            problems.append(f"{name} must be a whole number, got {text!r}")
            return None

    if not isinstance(experiment, str) or not experiment:
        raise DataError("choose an experiment")
    m = method if isinstance(method, str) and method != ALL_METHODS else None
    values = {"generations": integer("generations", generations),
              "population": integer("population", population),
              "seed": integer("seed", seed), "stability": integer("stability generations", stability)}
    if problems:
        raise DataError("; ".join(problems))

    def robot(choice: object) -> str | None:
        return choice if isinstance(choice, str) and choice and choice != EXPERIMENT_ROBOT else None

    return JobRequest(experiment=experiment, method=m, generations=values["generations"],
                      population=values["population"], seed=values["seed"] or 0,
                      stability_generations=values["stability"], teacher=robot(teacher),
                      student=robot(student), limits=limits or {})


def describe_plan(plan: Plan) -> str:
    """What the confirmation says a request would queue: one line per job and the expected computing time."""
    lines = [f"queues {len(plan.jobs)} job{'s' if len(plan.jobs) != 1 else ''}, expected about "
             f"{duration(plan.expected_s)} of computing (at most; less when motions fall early):"]
    for j in plan.jobs:
        sims = f", {j.episodes:,} simulations" if j.episodes else ", no simulation"
        lines.append(f"  {j.name}: {j.generations} generations x {j.population}{sims}, "
                     f"~{duration(j.expected_s)}")
    return "\n".join(lines)


def plan_summary(plan: Plan) -> str:
    """The same in a line or two, for the form (it must fit 80 x 24)."""
    jobs = ", ".join(f"{j.label} {j.generations}x{j.population} ~{duration(j.expected_s)}" for j in plan.jobs)
    return f"queues {jobs}: about {duration(plan.expected_s)} of computing at most"


class SubmitScreen(ModalScreen[list[int] | None]):
    """Experiment, method (or all), teacher and student robots, generations, stability generations,
    population, seed → ``imitate submit``; returns the ids of the queued jobs."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel"),
                                             Binding("ctrl+s", "submit", "Queue")]

    def __init__(self, source: Source, known: Sequence[str] = ()) -> None:
        super().__init__()
        self.source = source
        self.known = list(known)
        self.experiments: dict[str, Experiment] = {}
        self.robots: list[str] = []
        """Every robot found (a teacher or student choice), once ``imitate robots`` answered."""
        self.plan: Plan | None = None
        """What the current values would queue (None until ``imitate submit --dry-run`` answered)."""
        self.description = ""
        self._filled_for: str | None = None
        """The experiment whose defaults the fields were last filled with (they are kept until it changes)."""
        self._submit_when_planned = False
        self._plan_timer: Timer | None = None

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="submit"):
            yield Label("Queue a job", classes="dialog-title")
            with Grid(id="submit-form", classes="form"):
                yield Label("experiment")
                yield Select[str]([(literal(e), e) for e in self.known], prompt="experiment",
                                  id="submit-experiment",
                                  compact=True)
                yield Label("method")
                yield Select[str](self._method_options(METHODS), value=ALL_METHODS, allow_blank=False,
                                  id="submit-method", compact=True)
                yield Label("robots")
                with Horizontal(id="submit-robots"):
                    for role in ("teacher", "student"):
                        if role == "student":
                            yield Label(" → ")
                        yield Select[str](self._robot_options(role, ()), value=EXPERIMENT_ROBOT,
                                          allow_blank=False, id=f"submit-{role}", compact=True)
                for key, label in FIELDS:
                    yield Label(label)
                    yield Input("0" if key == "seed" else "",
                                placeholder="default 0" if key == "seed" else "a whole number",
                                id=f"submit-{key}",
                                compact=True)
            yield Static("listing the experiments…", id="submit-status")
            with Horizontal(classes="buttons"):
                yield Button("Queue", variant="primary", id="submit-go", compact=True)
                yield Button("Cancel", id="submit-cancel", compact=True)

    @staticmethod
    def _method_options(methods: Sequence[str]) -> list[tuple[str, str]]:
        return [(f"all ({', '.join(methods)})" if len(methods) > 1 else "all", ALL_METHODS),
                *((m, m) for m in methods)]

    @staticmethod
    def _robot_options(role: str, robots: Sequence[str]) -> list[tuple[Text, str]]:
        return [(Text(f"{role}: experiment's"), EXPERIMENT_ROBOT), *((literal(r), r) for r in robots)]

    def on_mount(self) -> None:
        # the last notification (e.g. "queued job 7") would hide the cost line and the buttons: it goes, also
        # from the screen below, which shows through; later ones appear at the top (imitate.tcss)
        self.app.clear_notifications()
        for below in self.app.screen_stack[:-1]:
            for rack in below.query("#textual-toastrack"):
                rack.remove_children()
        self._load_experiments()
        self._load_robots()
        self.query_one("#submit-experiment", Select).focus()

    @work(thread=True, exclusive=True, group="experiments")
    def _load_experiments(self) -> None:
        try:
            self.post_message(ExperimentsLoaded(self.source.experiments()))
        except DataError as e:
            self.post_message(LoadFailed(f"cannot list the experiments: {e}", what="list"))

    @work(thread=True, exclusive=True, group="robots")
    def _load_robots(self) -> None:
        try:
            self.post_message(RobotsLoaded(self.source.robots()))
        except DataError as e:
            self.post_message(LoadFailed(f"cannot list the robots: {e}", what="list"))

    @on(RobotsLoaded)
    def _robots(self, message: RobotsLoaded) -> None:
        self.robots = list(message.robots)
        for role in ("teacher", "student"):
            select = self.query_one(f"#submit-{role}", Select)
            current = select.value
            select.set_options(self._robot_options(role, self.robots))
            select.value = current if current in self.robots else EXPERIMENT_ROBOT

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
        """Offer only the experiment's methods, fill in its defaults (when it changes), and say what it is."""
        name = self.query_one("#submit-experiment", Select).value
        exp = self.experiments.get(name) if isinstance(name, str) else None
        if exp is None:
            return
        method = self.query_one("#submit-method", Select)
        previous = method.value
        method.set_options(self._method_options(exp.methods))
        method.value = previous if previous in exp.methods else ALL_METHODS
        d = exp.defaults
        refill = self._filled_for != exp.name
        self._filled_for = exp.name
        for key, default in (("generations", d.get("generations")), ("population", d.get("population")),
                             ("stability", d.get("stability_generations"))):
            field = self.query_one(f"#submit-{key}", Input)
            field.placeholder = f"default {default}" if default is not None else "a whole number"
            if default is not None and refill:
                field.value = str(default)
        self.query_one("#submit-stability", Input).disabled = "separated" not in exp.methods
        self.description = f"{exp.name}: {exp.description}"
        self._changed()

    # ------------------------------------------------------------------ checking and planning
    def _request(self) -> JobRequest:
        stability = self.query_one("#submit-stability", Input)
        name = self.query_one("#submit-experiment", Select).value
        exp = self.experiments.get(name) if isinstance(name, str) else None
        return parse_form(
            self.query_one("#submit-experiment", Select).value,
            self.query_one("#submit-method", Select).value,
            self.query_one("#submit-generations", Input).value,
            self.query_one("#submit-population", Input).value,
            self.query_one("#submit-seed", Input).value,
            None if stability.disabled else stability.value,
            teacher=self.query_one("#submit-teacher", Select).value,
            student=self.query_one("#submit-student", Select).value,
            limits=exp.limits if exp is not None else None,
        )

    @on(Input.Changed)
    @on(Select.Changed, "#submit-method")
    @on(Select.Changed, "#submit-teacher")
    @on(Select.Changed, "#submit-student")
    def _changed(self) -> None:
        """Check the values at once; once they are valid, ask (after a pause in typing) what they queue."""
        self.plan = None
        if self._plan_timer is not None:
            self._plan_timer.stop()
        if not self.experiments:
            return  # still listing them: nothing to check yet
        try:
            self._request()
        except DataError as e:
            self._status(str(e), error=True)
            self.query_one("#submit-go", Button).disabled = True
            return
        self.query_one("#submit-go", Button).disabled = False
        self._status(f"{self.description}\nworking out what this queues…")
        self._plan_timer = self.set_timer(PLAN_DELAY_S, self._start_plan)

    def _start_plan(self) -> None:
        try:
            self._plan(self._request())
        except DataError as e:
            self._status(str(e), error=True)

    @work(thread=True, exclusive=True, group="submit-plan")
    def _plan(self, request: JobRequest) -> None:
        try:
            self.post_message(Planned(self.source.plan(request)))
        except DataError as e:
            self.post_message(LoadFailed(str(e), what="plan"))

    @on(Planned)
    def _planned(self, message: Planned) -> None:
        try:
            current = self._request()
        except DataError:
            return
        if message.plan.request != current:
            return  # the values changed while imitate was asked
        self.plan = message.plan
        self._status(f"{self.description}\n{plan_summary(message.plan)}")
        if self._submit_when_planned:
            self._submit_when_planned = False
            self._confirm(message.plan)

    # ------------------------------------------------------------------ queueing
    @on(Button.Pressed, "#submit-go")
    @on(Input.Submitted)
    def action_submit(self) -> None:
        try:
            request = self._request()
        except DataError as e:
            self._status(str(e), error=True)
            return
        self.query_one("#submit-go", Button).disabled = True
        if self.plan is not None and self.plan.request == request:
            self._confirm(self.plan)
            return
        self._submit_when_planned = True
        if self._plan_timer is not None:
            self._plan_timer.stop()
        self._status(f"{self.description}\nworking out what this queues…")
        self._plan(request)

    def _confirm(self, plan: Plan) -> None:
        """Queue ``plan`` (asking first if it is expected to take long)."""
        if plan.expected_s <= CONFIRM_OVER_S:
            self._queue(plan.request)
            return

        def answered(yes: bool | None) -> None:
            if yes:
                self._queue(plan.request)
            else:
                self.query_one("#submit-go", Button).disabled = False
                self._status(f"{self.description}\n{plan_summary(plan)} · not queued")

        self.app.push_screen(ConfirmScreen(f"{describe_plan(plan)}\n\nQueue "
                                           f"{'them' if len(plan.jobs) > 1 else 'it'}?",
                                           danger=False), answered)

    def _queue(self, request: JobRequest) -> None:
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
        self._submit_when_planned = False
        self._status(message.error, error=True)
        self.query_one("#submit-go", Button).disabled = False

    def _status(self, text: str, error: bool = False) -> None:
        s = self.query_one("#submit-status", Static)
        s.update(literal(text, newlines=True))
        s.set_class(error, "error")

    @on(Button.Pressed, "#submit-cancel")
    def action_cancel(self) -> None:
        self.dismiss(None)
