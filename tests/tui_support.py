"""Databases for the TUI tests: one filled by real short runs of the stable experiment, and copies of it.

:func:`real_db` runs ``imitate run stable`` three times as subprocesses (the three methods, small enough to
take a few seconds: similarity 30 generations x 20, mixed 8 x 10, separated 20 + 4 x 10) into one database,
once per test process; tests that change a database work on a :func:`copy_db` of it.
"""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
IMITATE = str(BIN / "imitate")
IMITATE_TUI = str(BIN / "imitate-tui")

RUNS: tuple[tuple[str, ...], ...] = (
    ("--method", "similarity", "--generations", "30", "--population", "20"),
    ("--method", "mixed", "--generations", "8", "--population", "10"),
    ("--method", "separated", "--generations", "20", "--stability-generations", "4", "--population", "10"),
)
"""The runs of the stable experiment in the shared database: jobs 1 (similarity), 2 (mixed), 3 (separated)."""

_built: dict[str, Path] = {}


def imitate(*args: str, cwd: Path | None = None, check: bool = True, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run the real ``imitate`` CLI."""
    p = subprocess.run([IMITATE, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"imitate {' '.join(args)} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    return p


def imitate_json(*args: str, cwd: Path | None = None) -> object:
    return json.loads(imitate(*args, "--json", cwd=cwd).stdout)


def real_db(folder: Path) -> Path:
    """The database of the three real stable runs (built in ``folder`` the first time it is asked for)."""
    if "db" not in _built:
        folder.mkdir(parents=True, exist_ok=True)
        db = folder / "stable.db"
        for run in RUNS:
            imitate("run", "stable", *run, "--db", str(db), "--out", str(folder / "matrices"), "--json", cwd=folder)
        _built["db"] = db
    return _built["db"]


def copy_db(src: Path, dst: Path) -> Path:
    """A consistent copy of a (WAL) database through SQLite's backup API."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    with sqlite3.connect(src) as a, sqlite3.connect(dst) as b:
        a.backup(b)
    a.close()
    b.close()
    return dst
