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
                   help=f"SQLite database (default: $IMITATE_DB or {default_db_path()})")


def add_pair_args(p: argparse.ArgumentParser, job_file: bool = False) -> None:
    """``--teacher ROBOT --student ROBOT``: any robot found (the built-ins and the added ones; the folders are
    listed, no model is loaded). ``job_file``: the command also takes a job file, whose pair they override."""
    from engine.contract import robot_names

    names = robot_names()
    extra = ", or the job file's" if job_file else ""
    for role, default in (("teacher", "hoap2"), ("student", "khr2hv")):
        p.add_argument(f"--{role}", choices=names, metavar="ROBOT",
                       help=f"the {role} robot (default {default}{extra}): one of {', '.join(names)}")


def pair_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """``{"teacher": ..., "student": ...}`` for the pair options given (none: the preset's or file's pair)."""
    return {k: getattr(args, k) for k in ("teacher", "student") if getattr(args, k, None)}


def open_store(args: argparse.Namespace, readonly: bool = False) -> Store:
    return Store(args.db if getattr(args, "db", None) else default_db_path(), readonly=readonly)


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
        console.print("[yellow]stopping at the next simulation segment (again to abort)…[/]")

    return stop, signal.signal(signal.SIGINT, on_signal)
