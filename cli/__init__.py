"""The ``imitate`` command line.

What lives here: the ``imitate`` command line and nothing else. Each command group lives in its own module
of this package (``*_cmd.py``) with a ``register(subparsers)`` function that adds its sub-commands and sets
``func`` (called with the parsed ``argparse.Namespace``, returns an exit code); ``common.py`` holds the
options and output helpers they share, ``remote.py`` runs a command on another host (which files travel;
``ssh.py`` is the transport).

Command modules import the engine, numpy, MuJoCo and rich inside the functions that run a command, never at
module top, and the parser is built from the one module that registers the command given: ``imitate jobs``,
``show``, ``logs`` and ``daemon status`` load none of them (``tests/test_cli_imports.py``;
``bench/bench_cli.py`` measures it). Domain logic lives in ``engine/`` and ``motions/``; a command module
parses, calls and prints.
"""

from __future__ import annotations

import argparse
import importlib
import sqlite3
import sys
from collections.abc import Sequence

from cli import remote
from db import StoreError
from db.text import printable

COMMANDS: dict[str, str] = {
    "robots": "robots_cmd",
    "run": "run_cmd",
    "cv": "cv_cmd",
    "submit": "queue_cmd",
    "jobs": "queue_cmd",
    "show": "queue_cmd",
    "cancel": "queue_cmd",
    "pause": "queue_cmd",
    "resume": "queue_cmd",
    "logs": "queue_cmd",
    "front": "front_cmd",
    "daemon": "daemon_cmd",
    "scheduler": "worker_cmd",
    "worker": "worker_cmd",
    "simulate": "simulate_cmd",
    "check": "check_cmd",
    "bench": "bench_cmd",
    "rcb": "rcb_cmd",
    "import": "motion_io_cmd",
    "trajectory": "trajectory_cmd",
    "experiments": "trajectory_cmd",
    "motions": "motions_cmd",
    "retarget": "motions_cmd",
    "export": "export_cmd",
    "convert": "export_cmd",
    "render": "render_cmd",
}
"""Each command and the module of ``cli`` that registers it, in the order they appear in ``--help``
(``tests/test_cli_imports.py`` checks this table against what the modules register)."""

COMMAND_MODULES: tuple[str, ...] = tuple(dict.fromkeys(COMMANDS.values()))
"""Modules of ``cli`` that register commands."""


class CliError(Exception):
    """An error the CLI reports as ``imitate: error: <message>`` with exit code 2."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or, if ``command`` is one of :data:`COMMANDS`, only of the commands of its
    module: parsing one command then imports one command module (and nothing heavy: each imports what a
    command needs when it runs), which keeps ``imitate jobs`` and the TUI's polls fast."""
    parser = argparse.ArgumentParser(
        prog="imitate",
        description="Convert motions between humanoid robots (HOAP-2 -> KHR-2HV) with a GA-evolved "
                    "conversion matrix.",
    )
    remote.add_arguments(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES:
        importlib.import_module(f"cli.{mod}").register(sub)
    return parser


SIGPIPE_EXIT = 141
"""Exit status when the reader of the output went away (``imitate motions --json | head -1``): 128 + SIGPIPE,
what a shell shows for a program that SIGPIPE ended."""


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``imitate`` console script."""
    try:
        code = _main(argv)
        sys.stdout.flush()  # inside the try: a closed pipe is met here, not at interpreter exit
        return code
    except BrokenPipeError:
        return _output_closed()


def _output_closed() -> int:
    """The reader of stdout closed it: stop quietly, as ``cat`` or ``grep`` do (the standard way, Python's
    "Note on SIGPIPE"): point stdout at /dev/null so that the interpreter's last flush cannot fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file descriptor (a test's StringIO)
        pass
    return SIGPIPE_EXIT


def _main(argv: Sequence[str] | None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    code, args_list = remote.forward(args_list)  # --host / IMITATE_HOST: run it on that host over ssh
    if code is not None:
        return code
    parser = build_parser(args_list[0] if args_list else None)
    args = parser.parse_args(args_list)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    remote.warn_home_fallback(args)  # run by `imitate --host` on this machine: which database?
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        raise  # not a command's error: main() ends quietly
    except CliError as e:
        print(f"imitate: error: {printable(e)}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, OSError, StoreError) as e:
        msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
        print(f"imitate: error: {printable(msg)}", file=sys.stderr)
        return 2
    except sqlite3.Error as e:  # met outside a `with Store(...)` block, which names the file itself
        print(f"imitate: error: database: {e}; if the file is damaged, restore it from a backup or move it "
              "aside",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("imitate: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
