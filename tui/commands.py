"""Command-palette entries (ctrl+p) for the main actions, including per-job ones for the known jobs."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING, cast

from textual.command import DiscoveryHit, Hit, Hits, Provider
from textual.content import Content
from textual.fuzzy import Matcher

from db.text import printable

if TYPE_CHECKING:
    from tui.app import ImitateApp

Command = tuple[str, str, Callable[[], object]]
"""``(name, help, callback)``."""


def commands(app: ImitateApp) -> list[Command]:
    """The palette's commands: global ones, then per-job ones for every job the Jobs screen last read."""
    out: list[Command] = [
        ("Jobs", "the jobs table", app.show_jobs),
        ("New job", "queue an experiment's runs (imitate submit)", app.submit),
        ("Compare jobs", "overlay the concordance curves of several jobs", partial(app.compare, [])),
        ("Help", "all key bindings", app.action_help),
    ]
    for j in reversed(app.jobs):
        name = printable(j.name)  # shown literally (see highlight)
        out += [
            (f"Open job {j.id} {name}", f"{j.status}, generation {j.done_generations}/{j.generations}",
             partial(app.open_job, j.id)),
            (f"Trajectories of job {j.id} {name}", "teacher, ideal and converted joint angles",
             partial(app.trajectory, j.id)),
            (f"Export job {j.id} {name}", "write the converted motion as .RCB, CSV, JSON or NPZ",
             partial(app.export, j.id)),
        ]
        if not j.ended:
            action = "resume" if j.status == "paused" else "pause"
            out += [
                (f"{action.capitalize()} job {j.id} {name}", f"the job is {j.status}",
                 partial(app.control, j, action)),
                (f"Cancel job {j.id} {name}", "stop it for good", partial(app.control, j, "cancel")),
            ]
    return out


def highlight(matcher: Matcher, name: str) -> Content:
    """``name`` as plain content with the query's matches highlighted (``Matcher.highlight`` would parse
    ``name`` as markup, and job names are user text)."""
    content = Content(name)
    score, offsets = matcher.fuzzy_search.match(matcher.query, name)
    for offset in offsets if score else ():
        if not name[offset].isspace():
            content = content.stylize(matcher.match_style, offset, offset + 1)
    return content


class ImitateCommands(Provider):
    """Provides :func:`commands` to the command palette."""

    @property
    def imitate(self) -> ImitateApp:
        return cast("ImitateApp", self.app)

    async def discover(self) -> Hits:
        for name, help_text, callback in commands(self.imitate)[:4]:
            yield DiscoveryHit(Content(name), callback, help=help_text)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for name, help_text, callback in commands(self.imitate):
            score = matcher.match(name)
            if score > 0:
                yield Hit(score, highlight(matcher, name), callback, help=help_text)
