"""Options and output helpers shared by the CLI's command modules."""

from __future__ import annotations

import argparse
import json
import math
import threading
from pathlib import Path
from typing import Any

from db import Store, default_db_path


def add_db_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--db", type=Path, default=None,
                   help=f"SQLite database (default: $IMITATE_DB, else imitate.db in $IMITATE_DATA_DIR; "
                        f"here {default_db_path()})")


def add_pair_args(p: argparse.ArgumentParser, job_file: bool = False) -> None:
    """``--teacher ROBOT --student ROBOT``: any robot found (the built-ins and the added ones; the folders are
    listed, no model is loaded). ``job_file``: the command also takes a job file, whose pair they override."""
    from engine.contract import robot_names

    names = robot_names()
    extra = ", or the job file's" if job_file else ""
    for role, default in (("teacher", "hoap2"), ("student", "khr2hv")):
        p.add_argument(f"--{role}", choices=names, metavar="ROBOT",
                       help=f"the {role} robot (default {default}{extra}): any robot in 'imitate robots' "
                            f"(here {', '.join(names)}; add one with 'imitate robots add DIR')")


def pair_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """``{"teacher": ..., "student": ...}`` for the pair options given (none: the preset's or file's pair)."""
    return {k: getattr(args, k) for k in ("teacher", "student") if getattr(args, k, None)}


def open_store(args: argparse.Namespace, readonly: bool = False) -> Store:
    """The command's database (``--db``, else the default), opened by the one rule of every command
    (:func:`db.checked.open_checked`: a damaged or zero-length file is refused by readers and writers)."""
    from db.checked import open_checked

    return open_checked(args.db if getattr(args, "db", None) else default_db_path(), readonly=readonly)


def print_json(obj: Any) -> None:
    """Print JSON on stdout (NaN becomes null, so the output is strict JSON)."""
    print(json.dumps(_clean(obj), indent=2))


def _clean(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    return o


def check_robot(name: str, option: str = "--robot") -> str:
    """``name`` if it is a robot found (:func:`robots.discovery.robot_dirs`: the built-ins and the added
    ones), else a :class:`cli.CliError` listing the valid names. Reads folders only (no MuJoCo), at run
    time: the parser cannot list added robots as choices without scanning the disk for every command."""
    from cli import CliError
    from robots.discovery import robot_dirs

    found = robot_dirs()
    if name not in found:
        raise CliError(f"{option} {name!r}: no such robot; valid robots: {', '.join(found)} "
                       "(add one with 'imitate robots add DIR')")
    return name


PIPED_WIDTH = 160
"""Columns of a table printed to a pipe or file (a terminal's own width otherwise; ``COLUMNS`` wins)."""


def stdout_console() -> Any:
    """A rich ``Console`` on stdout; piped (not a terminal, no ``COLUMNS``) it is :data:`PIPED_WIDTH` wide
    instead of rich's 80, so a table's motion names are not cut."""
    import os

    console = rich_console()
    if not console.is_terminal and not os.environ.get("COLUMNS"):
        console = rich_console(width=PIPED_WIDTH)
    return console


def fmt(v: float | None, spec: str = ".1f", suffix: str = "") -> str:
    """Format a possibly-missing number for a table cell."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:{spec}}{suffix}"


def foreground_worker() -> str:
    """The worker name of a run in this process (``foreground:HOST:PID``), as the daemon's workers have
    one."""
    import os
    import socket

    return f"foreground:{socket.gethostname()}:{os.getpid()}"


def stop_on_sigint(console: Any) -> tuple[threading.Event, Any]:
    """Install a SIGINT handler for a foreground run: the first Ctrl-C sets the returned event (the run
    stops within a simulation segment and keeps its last committed generation), a second one aborts.
    Returns the event and the previous handler (restore it with ``signal.signal(signal.SIGINT, old)``).
    The handler runs on the main thread, which only reads the event (``is_set``), so ``set`` never waits
    for a lock the interrupted code holds."""
    import signal

    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        from rich.text import Text

        console.print(Text("stopping at the next simulation segment (again to abort)…", style="yellow"))

    return stop, signal.signal(signal.SIGINT, on_signal)


def rich_console(stderr: bool = False, width: int | None = None) -> Any:
    """The CLI's rich ``Console``, the only one its commands print through: console markup is off, so a
    string (a job label, a motion, file or robot name, an error message) is shown as typed, never parsed
    (``x[/]y`` once ended ``imitate cv`` in a MarkupError). Styles are given as ``rich.text.Text`` objects;
    control characters are escaped by :func:`db.text.printable` / :func:`db.text.literal`."""
    from rich.console import Console

    return Console(stderr=stderr, width=width, markup=False)


def progress_bar(console: Any, disable: bool = False) -> Any:
    """The progress bar of a foreground run: title, bar, generations, status, elapsed time. The title and the
    status are task fields shown literally (never markup, never a format string): add the task with
    ``title=printable(...)`` and ``status=""``."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.fields[title]}", style="bold", markup=False), BarColumn(bar_width=8),
                    MofNCompleteColumn(), TextColumn("{task.fields[status]}", markup=False),
                    TimeElapsedColumn(), console=console, disable=disable)
