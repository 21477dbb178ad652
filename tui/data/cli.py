"""Running the ``imitate`` CLI (here, or over ssh with ``--host``) and parsing the JSON it prints."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tui.data.errors import DataError

CLI_TIMEOUT_S = 120.0
"""Longest a CLI call may take before the TUI gives up on it (export and trajectory simulate nothing, but
ssh may be slow)."""


def imitate_command() -> list[str]:
    """The ``imitate`` executable: next to this Python (a venv), else on ``PATH``, else ``python -m``."""
    beside = Path(sys.executable).with_name("imitate")
    if beside.exists():
        return [str(beside)]
    found = shutil.which("imitate")
    return [found] if found else [sys.executable, "-m", "cli"]


class Cli:
    """Runs ``imitate [--host H] ARGS... --json`` and parses its JSON (strips ``imitate: error:`` from
    errors)."""

    def __init__(self, host: str | None = None, db: str | Path | None = None,
                 command: Sequence[str] | None = None,
                 timeout_s: float = CLI_TIMEOUT_S, remote: Sequence[str] = ()) -> None:
        """``remote``: the CLI's options for the host, passed with ``--host`` (``--remote-imitate PATH``,
        ``--remote-env KEY=VALUE``)."""
        self.host = host
        self.db = str(db) if db is not None else None
        self.command = list(command) if command else imitate_command()
        self.timeout_s = timeout_s
        self.remote = tuple(remote)
        self.env: dict[str, str] = {}
        """Variables set for the CLI's process with a host (the source's shared ssh connection)."""

    def with_timeout(self, timeout_s: float) -> Cli:
        """The same runner with another timeout (s)."""
        out = Cli(host=self.host, db=self.db, command=self.command, timeout_s=timeout_s, remote=self.remote)
        out.env = self.env
        return out

    def argv(self, args: Sequence[str], db: bool = True) -> list[str]:
        """The full command line; ``--db`` goes after the sub-command's own arguments."""
        out = [*self.command]
        if self.host:
            out += ["--host", self.host, *self.remote]
        out += list(args)
        if db and self.db:
            out += ["--db", self.db]
        return [*out, "--json"]

    def run(self, args: Sequence[str], db: bool = True) -> Any:
        argv = self.argv(args, db=db)
        # without a host the command runs here, whatever $IMITATE_HOST says (the source reads a local file)
        env = ({**os.environ, **self.env} if self.env else None) if self.host else {
            k: v for k, v in os.environ.items() if k != "IMITATE_HOST"}
        try:
            p = subprocess.run(argv, capture_output=True, text=True, timeout=self.timeout_s, check=False,
                               env=env)
        except FileNotFoundError:
            raise DataError(f"cannot run {argv[0]!r}: is imitate installed?") from None
        except subprocess.TimeoutExpired:
            raise DataError(f"`imitate {' '.join(args)}` took longer than {self.timeout_s:.0f} s") from None
        if p.returncode != 0:
            raise DataError(cli_error(p.stderr, p.returncode, args))
        try:
            return json.loads(p.stdout)
        except json.JSONDecodeError as e:
            raise DataError(f"`imitate {' '.join(args)}` printed no valid JSON ({e.msg} at line "
                            f"{e.lineno})") from None


def cli_error(stderr: str, code: int, args: Sequence[str]) -> str:
    lines = [ln.strip() for ln in stderr.strip().splitlines() if ln.strip()]
    for ln in reversed(lines):
        for prefix in ("imitate: error: ", "imitate: "):
            if ln.startswith(prefix):
                return ln[len(prefix):]
    if lines:
        return lines[-1]
    return f"`imitate {' '.join(args)}` failed (exit code {code})"

