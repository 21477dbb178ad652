"""The TUI's submit form: defaults shown as values, a bad number said at once, what will be queued and
how long it is expected to take, and a question before anything long is queued."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path

from textual.widgets import Button, Input, Static
from tui_support import imitate_json, snapshot_db
from tui_support import until as wait_until

from tui.app import make_app
from tui.data import LocalSource
from tui.screens.dialogs import ConfirmScreen
from tui.screens.submit import CONFIRM_OVER_S, SubmitScreen


def test_the_submit_form_shows_defaults_errors_the_plan_and_asks_before_a_long_run(tmp_path: Path) -> None:
    db = snapshot_db(tmp_path / "snap.db")
    before = len(imitate_json("jobs", "--db", str(db)))

    async def main() -> None:
        app = make_app(LocalSource(db))
        async with app.run_test(size=(80, 24)) as pilot:
            async def until(cond: Callable[[], object], what: str, timeout_s: float = 60.0) -> None:
                await wait_until(pilot, cond, what, timeout_s)

            def field(key: str) -> Input:
                return app.screen.query_one(f"#submit-{key}", Input)

            def status() -> str:
                return str(app.screen.query_one("#submit-status", Static).render())

            await pilot.pause(0.3)
            app.submit()
            await until(lambda: isinstance(app.screen, SubmitScreen) and app.screen.plan is not None,
                        "the plan")
            form = app.screen
            assert isinstance(form, SubmitScreen)
            # the defaults are the values, and the form says what they queue and for how long
            assert [field(k).value for k in ("generations", "stability", "population", "seed")] == \
                ["500", "50", "100", "0"]
            assert form.plan is not None and len(form.plan.jobs) == 3
            assert form.plan.expected_s > CONFIRM_OVER_S
            assert (
                "queues similarity 500x100" in status()
                and "mixed 500x100" in status()
                and ("of computing") in status()
            )
            # letters in a number field: said at once, and nothing can be queued
            field("population").value = "1x0"
            await until(lambda: "population must be a whole number, got '1x0'" in status(),
                        "the number error")
            assert form.query_one("#submit-go",
                                  Button).disabled and form.query_one("#submit-status").has_class("error")
            await pilot.press("ctrl+s")
            await pilot.pause(0.3)
            assert isinstance(app.screen, SubmitScreen)
            # an emptied field is the default its placeholder names; a number out of the engine's range
            # (imitate experiments: engine.jobspec.LIMITS) is said at once
            field("population").value = "100"
            field("generations").value = ""
            assert field("generations").placeholder == "default 500"
            await until(lambda: form.plan is not None and "queues similarity 500x100" in status(),
                        "the plan with the default")
            assert not form.query_one("#submit-go", Button).disabled
            field("population").value = "1000001"
            await until(lambda: "population must be in [2, 1000000], got 1000001" in status(),
                        "the engine's population limit")
            field("population").value = "100"
            # the defaults are long: queueing asks first, and No queues nothing
            field("generations").value = "500"
            await until(lambda: form.plan is not None, "the plan again")
            await pilot.press("ctrl+s")
            await until(lambda: isinstance(app.screen, ConfirmScreen), "the question")
            question = str(app.screen.query_one("#confirm-question", Static).render())
            assert "queues 3 jobs" in question and "Queue them?" in question, question
            await pilot.press("n")
            await until(lambda: isinstance(app.screen, SubmitScreen) and "not queued" in status(), "no")
            # a short job is queued without a question
            field("generations").value = "3"
            field("stability").value = "2"
            field("population").value = "6"
            await until(lambda: form.plan is not None and form.plan.expected_s < CONFIRM_OVER_S,
                        "a short plan")
            await pilot.press("ctrl+s")
            await until(lambda: not isinstance(app.screen, SubmitScreen), "the form to close")
            await until(lambda: isinstance(app.screen, ConfirmScreen),
                        "the offer to start a daemon (none runs)")
            await pilot.press("n")
            await until(lambda: not isinstance(app.screen, ConfirmScreen), "the jobs screen")

    asyncio.run(main())
    jobs = imitate_json("jobs", "--db", str(db))
    assert len(jobs) == before + 3
    assert [(j["method"], j["generations"]) for j in jobs[before:]] == [("similarity", 3), ("mixed", 3),
                                                                       ("separated", 5)]
