"""The TUI's data layer on its own: the local source read from several threads at once, and the TUI's
generation record against the store's schema."""

from __future__ import annotations

import dataclasses
import sqlite3
import subprocess
import sys
from pathlib import Path

from tui_support import ROOT, snapshot_db

from db import Store
from tui.data import Generation

HAMMER = """
import sys, threading
from tui.data import DataError, LocalSource

source = LocalSource(sys.argv[1])
expected = [j.id for j in source.jobs()]
errors = []

def reader(k):
    try:
        for _ in range(int(sys.argv[2])):
            assert [j.id for j in source.jobs()] == expected
            d = source.job(expected[k % len(expected)])
            assert d.summary.id == expected[k % len(expected)]
            source.events(d.summary.id)
    except BaseException as e:  # any failure of a reader thread counts
        errors.append(f"thread {k}: {type(e).__name__}: {e}")

threads = [threading.Thread(target=reader, args=(k,)) for k in range(int(sys.argv[3]))]
for t in threads:
    t.start()
for t in threads:
    t.join()
print("ERRORS:", len(errors))
for e in errors[:5]:
    print(e)
"""


def test_the_local_source_reads_from_several_threads_at_once(tmp_path: Path) -> None:
    """Six threads read jobs, a job's detail and its log in loops through one LocalSource (as the screens'
    thread workers do); in a subprocess, so a crash of the interpreter fails the test instead of ending it.
    With one shared connection this gave "cannot start a transaction within a transaction" and segfaults."""
    db = snapshot_db(tmp_path / "snap.db")
    p = subprocess.run([sys.executable, "-c", HAMMER, str(db), "150", "6"], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert p.returncode == 0, f"exit code {p.returncode}\n{p.stdout}\n{p.stderr[-2000:]}"
    assert "ERRORS: 0" in p.stdout, p.stdout


def test_the_tui_generation_has_the_store_s_generation_columns(tmp_path: Path) -> None:
    """The TUI keeps its own reader of a generation (it may not import the engine): its fields are the
    generations table's columns of a migrated database, except the keys and the commit time."""
    with Store(tmp_path / "m.db"):
        pass
    conn = sqlite3.connect(tmp_path / "m.db")
    columns = [r[1] for r in conn.execute("PRAGMA table_info(generations)")]
    conn.close()
    assert "generation" in columns and "wall_s" in columns, columns
    store_fields = [c for c in columns if c not in ("job_id", "committed_at")]
    assert [f.name for f in dataclasses.fields(Generation)] == store_fields
