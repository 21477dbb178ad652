"""How numbers and statuses look in the TUI (degrees only here, at the edge)."""

from __future__ import annotations

import math
import time

from rich.text import Text

from db.views import ENDED

STATUS_STYLES = {
    "queued": "dim",
    "running": "bold green",
    "paused": "yellow",
    "interrupted": "bold yellow",
    "done": "bold",
    "failed": "bold red",
    "cancelled": "dim strike",
}

REQUESTED = {"pause": "pausing", "cancel": "cancelling"}


def number(v: float | None, spec: str = ".1f", suffix: str = "") -> str:
    """A possibly-missing number for a table cell ("—" when missing)."""
    if v is None or not math.isfinite(v):
        return "—"
    return f"{v:{spec}}{suffix}"


def duration(seconds: float | None) -> str:
    """``42s``, ``3m05s``, ``2h07m``; ``—`` when unknown."""
    if seconds is None or not math.isfinite(seconds):
        return "—"
    s = round(seconds)
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


def clock(unix_s: float | None) -> str:
    """Local wall-clock time ``HH:MM:SS`` of a Unix timestamp."""
    if unix_s is None:
        return "—"
    return time.strftime("%H:%M:%S", time.localtime(unix_s))


def time_to_fall(seconds: float | None, stands: bool | None, suffix: str = "s") -> str:
    """``stands`` for a motion that never fell (its time to fall is the episode's length), else the time
    to fall (``—`` when not simulated)."""
    return "stands" if stands else number(seconds, ".2f", suffix)


def eta(status: str, seconds: float | None) -> str:
    """The time left: ``paused`` for a paused job, ``—`` for one that ended or not started."""
    if status == "paused":
        return "paused"
    if status in ENDED:
        return "—"
    return duration(seconds)


def status_text(status: str, requested: str | None = None) -> Text:
    """The status, styled; a running job with a pending request shows ``pausing`` or ``cancelling``."""
    label = REQUESTED.get(requested, f"{status}→{requested}") if requested else status
    return Text(label, style=STATUS_STYLES.get(status, ""))
