"""The ``imitate`` command line.

Each command group lives in its own module of this package with a ``register(subparsers)`` function
that adds its sub-commands and sets ``func`` (called with the parsed ``argparse.Namespace``, returns an
exit code).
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

COMMAND_MODULES: tuple[str, ...] = (
    "robots_cmd",
    "run_cmd",
    "queue_cmd",
    "daemon_cmd",
    "worker_cmd",
    "simulate_cmd",
    "bench_cmd",
    "rcb_cmd",
    "motion_io_cmd",
    "trajectory_cmd",
    "motions_cmd",
    "export_cmd",
    "render_cmd",
)
"""Modules of ``cli`` that register commands, in the order they appear in ``--help``."""


class CliError(Exception):
    """An error the CLI reports as ``imitate: error: <message>`` with exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="imitate",
        description="Convert motions between humanoid robots (HOAP-2 -> KHR-2HV) with a GA-evolved conversion matrix.",
    )
    remote.add_arguments(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in COMMAND_MODULES:
        importlib.import_module(f"cli.{mod}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``imitate`` console script."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    code, args_list = remote.forward(args_list)  # --host / IMITATE_HOST: run it on that host over ssh
    if code is not None:
        return code
    parser = build_parser()
    args = parser.parse_args(args_list)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CliError as e:
        print(f"imitate: error: {printable(e)}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, OSError, StoreError) as e:
        msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
        print(f"imitate: error: {printable(msg)}", file=sys.stderr)
        return 2
    except sqlite3.Error as e:  # met outside a `with Store(...)` block, which names the file itself
        print(f"imitate: error: database: {e}; if the file is damaged, restore it from a backup or move it aside",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("imitate: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
